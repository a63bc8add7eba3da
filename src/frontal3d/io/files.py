"""Writing output files safely: whole files under a temporary name, OS errors as one clear error.

:func:`write_atomic` writes a file under ``NAME.partial`` and renames it into place, so that a
reader never sees half a ``metrics.json``; :func:`output_error` turns the ``OSError`` of a write
(disk full, read-only disk, a name too long, no permission) into an
:class:`~frontal3d.errors.OutputError` saying what, where and what to do.
"""

from __future__ import annotations

import contextlib
import errno
import os
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import pandas as pd

from frontal3d.errors import InputDataError, OutputError

__all__ = ["RowFile", "write_atomic", "output_error", "read_csv_table"]


def output_error(
    exc: OSError, where: Path | str, what: str = "cannot write", detail: str = ""
) -> OutputError:
    """An OS error of writing outputs as an :class:`OutputError` saying what, where and what to do."""
    hint = {errno.ENOSPC: "free disk space or choose another --out", errno.EROFS: "choose a writable --out",
            errno.EACCES: "check its permissions or choose another --out",
            errno.ENAMETOOLONG: "choose a shorter name (at most 255 bytes per name)"}.get(
                exc.errno or 0, "check the path and choose another --out")  # fmt: skip
    reason = exc.strerror or type(exc).__name__
    more = f" ({detail})" if detail else ""
    return OutputError(f"{what} {str(where)!r}: {reason}{more}; {hint}")


def write_atomic(path: str | Path, data: str | bytes) -> Path:
    """Write ``data`` to ``path`` under a temporary name, then rename it into place.

    Raises
    ------
    OutputError
        When the file cannot be written (the temporary file is removed; ``path`` is untouched).
    """
    p = Path(path)
    tmp = p.with_name(p.name + ".partial")
    try:
        if isinstance(data, bytes):
            tmp.write_bytes(data)
        else:
            tmp.write_text(data, encoding="utf-8")
        os.replace(tmp, p)
    except OSError as exc:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise output_error(exc, p) from None
    return p


class RowFile:
    """A file of whole rows written while a run lasts, straight to disk, renamed into place at the end.

    The rows go to ``NAME.partial`` (after a crash that file holds every whole row written);
    :meth:`close` renames it to ``NAME``, so a finished file is never half written. When a write fails
    (a full disk) the file is cut back to its last whole row, closed and renamed into place, and
    :class:`~frontal3d.errors.OutputError` says where and how many rows it keeps. The base of the
    run's text outputs (``tracks.csv``, the KITTI and MOTChallenge results files).

    Parameters
    ----------
    path : path
        The file (its folder must exist); overwritten.
    header : str, optional
        A first line, with its newline.
    """

    def __init__(self, path: str | Path, header: str | None = None) -> None:
        self.path = Path(path)
        self.partial = self.path.with_name(self.path.name + ".partial")
        self.n_rows = 0
        try:
            self._f = open(self.partial, "wb", buffering=0)  # noqa: SIM115 - closed in close()
        except OSError as exc:
            raise output_error(exc, self.path) from None
        if header:
            self._append(header.encode("utf-8"))

    def _append(self, data: bytes) -> None:
        f = self._f
        start = f.tell()
        try:
            view = memoryview(data)
            while view:
                n = f.write(view)
                view = view[n or 0:]
        except OSError as exc:
            with contextlib.suppress(OSError):
                f.truncate(start)
            self.close()
            kept = f"the file keeps its {self.n_rows} whole rows written before"
            raise output_error(exc, self.path, detail=kept) from None

    def append_rows(self, text: str, n_rows: int) -> None:
        """Append ``n_rows`` whole rows (``text``, each ending in a newline) in one write."""
        if n_rows:
            self._append(text.encode("utf-8"))
            self.n_rows += n_rows

    def close(self) -> None:
        """Close the file and give it its name."""
        if self._f.closed:
            return
        self._f.close()
        try:
            os.replace(self.partial, self.path)
        except OSError as exc:
            raise output_error(exc, self.path, "cannot rename the finished") from None


def read_csv_table(path: str | Path, *, what: str) -> pd.DataFrame:
    """A CSV file with a header as a table, or an :class:`~frontal3d.errors.InputDataError`.

    Parameters
    ----------
    path : path
    what : str, keyword-only
        What the file holds, for the messages (``"truth CSV"``, ``"tracked boxes"``).
    """
    import pandas as pd

    p = Path(path)
    if not p.is_file():
        raise InputDataError(f"{what}: file not found: {str(p)!r}")
    try:
        return pd.read_csv(p)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError, OSError) as exc:
        raise InputDataError(f"{p}: not a readable {what} ({exc})") from None
