"""The command line as a clean install runs it: usage errors without the click package, and text
printed literally (no rich markup interpretation of paths and messages).

Each case runs ``frontal3d`` in a subprocess. ``click`` is hidden from the interpreter
(``sys.modules["click"] = None``), as in the README's ``pip install -e .`` without extras, where
typer (which vendors its click) does not bring it.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow  # about 10 interpreter start-ups

NO_CLICK = ("import sys; sys.modules['click'] = None; sys.argv[0] = 'frontal3d'; "
            "from frontal3d.cli import main; main()")  # fmt: skip


def _cli(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONWARNINGS": "ignore"}
    env.pop("COLUMNS", None)  # as in a pipe or a CI log
    return subprocess.run([sys.executable, "-c", NO_CLICK, *args], capture_output=True, text=True, env=env,
                          cwd=cwd, timeout=120)  # fmt: skip


@pytest.mark.parametrize(("args", "fragment"), [
    (["--nonsense-option"], "No such option: --nonsense-option"),
    ([], "Missing command. (try 'frontal3d --help')"),
    (["run", "--detect-every", "0", "x", "--out", "o"], "Invalid value for '--detect-every'"),
    (["demo", "--frames", "1"], "Invalid value for '--frames'"),
    (["run", "--out", "o"], "Invalid value for 'source': missing: give SOURCE (one drive) or --drives"),
    (["run", "x"], "Missing option '--out'"),
])  # fmt: skip
def test_usage_errors_are_one_line_exit_2_without_click(tmp_path, args, fragment):
    r = _cli(*args, cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    assert "Traceback" not in r.stderr and "click" not in r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and fragment in lines[0], r.stderr
    assert lines[0].endswith("--help')"), r.stderr  # where to look


def test_error_text_is_printed_literally(tmp_path):
    """Brackets in paths and messages survive, and ``[/x]`` does not crash the printer."""
    for name in ("clip[night].mp4", "a_[/x].mp4", "K = [[fx, 0, cx]].mp4"):
        r = _cli("run", str(tmp_path / name), "--out", str(tmp_path / "o"), cwd=tmp_path)
        assert r.returncode == 2, r.stderr
        assert r.stderr.strip() == f"error: InputDataError: source not found: {str(tmp_path / name)!r}"
