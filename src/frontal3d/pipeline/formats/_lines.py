"""A text results file written line by line, one flushed write per frame, renamed into place at the end.

The shared body of the text formats (:mod:`~frontal3d.pipeline.formats.kitti_tracking`,
:mod:`~frontal3d.pipeline.formats.motchallenge`), a :class:`~frontal3d.io.files.RowFile`: the
lines go to ``NAME.partial`` while the run lasts and :meth:`LineFileWriter.close` renames it to
``NAME``, so a finished file is never half written, an interrupted run's file still holds every
frame estimated before, and a full disk cuts it back to its last whole row.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from pathlib import Path

from frontal3d.io.files import RowFile
from frontal3d.pipeline.types import FrameResult

__all__ = ["LineFileWriter", "number"]


def number(value: float, decimals: int, missing: str) -> str:
    """``value`` with ``decimals`` decimals, or ``missing`` when it is not finite."""
    v = float(value)
    return f"{v:.{decimals}f}" if v == v and abs(v) != float("inf") else missing


class LineFileWriter(RowFile):
    """A :class:`~frontal3d.pipeline.types.ResultSink` writing the lines ``lines(result)`` gives.

    Parameters
    ----------
    path : path
        The file (its folder must exist); overwritten.
    lines : callable
        ``FrameResult -> iterable of str``, one line per row (without the newline).
    header : str, optional
        A first line (without the newline).
    """

    def __init__(
        self, path: str | Path, lines: Callable[[FrameResult], Iterable[str]], *, header: str | None = None
    ) -> None:
        super().__init__(path, None if header is None else header + "\n")
        self._lines = lines

    def write(self, result: FrameResult) -> None:
        """Append the lines of one frame (one write, straight to disk)."""
        rows = list(self._lines(result))
        self.append_rows("".join(r + "\n" for r in rows), len(rows))
