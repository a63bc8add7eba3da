"""A text results file written line by line, one flushed write per frame, renamed into place at the end.

The shared body of the text formats (:mod:`~frontal3d.pipeline.formats.kitti_tracking`,
:mod:`~frontal3d.pipeline.formats.motchallenge`): the lines go to ``NAME.partial`` while the run
lasts and :meth:`LineFileWriter.close` renames it to ``NAME``, so a finished file is never half
written and an interrupted run's file still holds every frame estimated before.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable
from pathlib import Path

from frontal3d.io.files import output_error
from frontal3d.pipeline.types import FrameResult

__all__ = ["LineFileWriter", "number"]


def number(value: float, decimals: int, missing: str) -> str:
    """``value`` with ``decimals`` decimals, or ``missing`` when it is not finite."""
    v = float(value)
    return f"{v:.{decimals}f}" if v == v and abs(v) != float("inf") else missing


class LineFileWriter:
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
        self.path = Path(path)
        self.partial = self.path.with_name(self.path.name + ".partial")
        self._lines = lines
        self.n_rows = 0
        try:
            self._f = open(self.partial, "w", encoding="utf-8", newline="\n")  # noqa: SIM115 - closed in close()
            if header is not None:
                self._f.write(header + "\n")
        except OSError as exc:
            raise output_error(exc, self.path) from None

    def write(self, result: FrameResult) -> None:
        """Append the lines of one frame and flush them."""
        rows = list(self._lines(result))
        if not rows:
            return
        try:
            self._f.write("".join(r + "\n" for r in rows))
            self._f.flush()
        except OSError as exc:
            self._f.close()
            raise output_error(exc, self.path) from None
        self.n_rows += len(rows)

    def close(self) -> None:
        """Close the file and give it its name."""
        if self._f.closed and not self.partial.exists():
            return
        self._f.close()
        try:
            os.replace(self.partial, self.path)
        except OSError as exc:
            raise output_error(exc, self.path, "cannot rename the finished") from None
