"""Shared by the CLI tests: run ``frontal3d ARGS`` in-process and return its exit code.

Imported as ``from cli_helpers import cli`` (``tests/cli`` is on ``sys.path`` under pytest's
default import mode, as ``tests/pipeline/pipeline_helpers.py`` is for the pipeline tests).
"""

from __future__ import annotations

import sys

import pytest

from frontal3d.cli import main


def cli(monkeypatch: pytest.MonkeyPatch, *args: str, width: int | None = None) -> int:
    """Run ``frontal3d *args`` through :func:`frontal3d.cli.main` (as the console script does).

    ``width``: the terminal's columns for rich (``COLUMNS``), e.g. to keep a table row unwrapped.
    """
    monkeypatch.setattr(sys, "argv", ["frontal3d", *args])
    if width is not None:
        monkeypatch.setenv("COLUMNS", str(width))
    with pytest.raises(SystemExit) as info:
        main()
        raise SystemExit(0)
    return int(info.value.code or 0)
