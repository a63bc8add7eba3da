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

__all__ = ["write_atomic", "output_error", "read_csv_table"]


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
