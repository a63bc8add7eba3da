"""``run.json`` of a command: its warnings collected while it runs, written into its output folder.

:class:`RunRecord` attaches a handler to frontal3d's logger for the command's life (every warning,
also with ``-q``, which only hides them on the terminal) and writes ``run.json``
(:func:`frontal3d.pipeline.runinfo.run_document`) when the command ends, failed or not
(:meth:`RunRecord.writing`).
"""

from __future__ import annotations

import contextlib
import logging
import sys
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

__all__ = ["RunRecord", "recorded"]


class _Collect(logging.Handler):
    def __init__(self) -> None:
        super().__init__(logging.WARNING)
        self.messages: list[str] = []

    def emit(self, record: logging.LogRecord) -> None:
        self.messages.append(record.getMessage())


class RunRecord:
    """What ``run.json`` says of one command: its options, the setup of its distances, its warnings.

    Parameters
    ----------
    command : str
    options : mapping
        The command's parameters (``locals()`` at its start).
    """

    def __init__(self, command: str, options: Mapping[str, Any]) -> None:
        self.command = command
        self.options = dict(options)
        self.setup: dict[str, Any] | None = None
        self.extra: dict[str, Any] = {}
        self.status = "completed"
        self._handler = _Collect()
        logging.getLogger("frontal3d").addHandler(self._handler)

    @property
    def warnings(self) -> list[str]:
        """The warnings logged so far."""
        return list(self._handler.messages)

    def close(self) -> None:
        """Stop collecting warnings."""
        logging.getLogger("frontal3d").removeHandler(self._handler)

    def write(self, folder: str | Path, *, status: str | None = None, error: str | None = None) -> Path:
        """Write ``folder/run.json``."""
        from frontal3d.pipeline.runinfo import run_document, write_run_json

        doc = run_document(self.command, options=self.options, argv=sys.argv[1:], setup=self.setup,
                           warnings=self.warnings, status=status or self.status, error=error,
                           extra=self.extra)  # fmt: skip
        return write_run_json(folder, doc)

    @contextlib.contextmanager
    def writing(self, folder: str | Path) -> Iterator[RunRecord]:
        """Write ``run.json`` into ``folder`` when the block ends: ``status`` as set, or what ended it."""
        try:
            yield self
        except KeyboardInterrupt:
            self._write_anyway(folder, "interrupted", None)
            raise
        except SystemExit as exc:
            self._write_anyway(folder, "interrupted" if exc.code == 130 else self.status, None)
            raise
        except BaseException as exc:
            self._write_anyway(folder, "failed", f"{type(exc).__name__}: {exc}")
            raise
        self.write(folder)

    def _write_anyway(self, folder: str | Path, status: str, error: str | None) -> None:
        with contextlib.suppress(Exception):  # the error in flight is the one to report
            self.write(folder, status=status, error=error)


@contextlib.contextmanager
def recorded(command: str, options: Mapping[str, Any]) -> Iterator[RunRecord]:
    """A :class:`RunRecord` collecting the warnings of the ``with`` block."""
    rec = RunRecord(command, options)
    try:
        yield rec
    finally:
        rec.close()
