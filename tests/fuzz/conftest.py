"""Fuzz-session report: how many inputs each parser saw and how they ended (see fuzzlib.py)."""

from __future__ import annotations

import json
import os
from pathlib import Path

from fuzzlib import COUNTS, EXAMPLES


def pytest_terminal_summary(terminalreporter) -> None:  # noqa: ANN001
    if not COUNTS:
        return
    tr = terminalreporter
    tr.section(f"fuzz inputs per parser (FRONTAL3D_FUZZ_EXAMPLES={EXAMPLES})")
    for name in sorted(COUNTS):
        c = COUNTS[name]
        tr.write_line(f"{name:32s} {c['inputs']:7d} inputs: {c['valid']:6d} valid, "
                      f"{c['own_error']:6d} own error, {c['known_bug']:5d} known bug (xfail)")
    out = os.environ.get("FRONTAL3D_FUZZ_REPORT")
    if out:
        doc = {"examples_setting": EXAMPLES, "parsers": {k: dict(v) for k, v in sorted(COUNTS.items())}}
        Path(out).write_text(json.dumps(doc, indent=2) + "\n")
