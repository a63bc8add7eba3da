"""Timestamps of KITTI raw recordings (``timestamps.txt``), exact to the nanosecond."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from frontal3d.errors import InputDataError
from frontal3d.io.kitti._checks import _check_file
from frontal3d.validation import read_text

__all__ = ["read_timestamps_ns", "read_timestamps"]

_TS_RE = re.compile(r"^(\d{4}-\d{2}-\d{2})[ T](\d{2}):(\d{2}):(\d{2})(?:\.(\d{1,9}))?$")


def read_timestamps_ns(path: str | Path) -> NDArray[np.int64]:
    """Read a KITTI raw ``timestamps.txt`` as integer nanoseconds since the Unix epoch.

    Parameters
    ----------
    path : str or pathlib.Path
        One ``YYYY-MM-DD HH:MM:SS.fffffffff`` per line (time zone ignored).

    Returns
    -------
    numpy.ndarray of int64, shape (N,)
        Exact to the nanosecond (no float or microsecond rounding); non-negative, so differences
        of two values never overflow.

    Raises
    ------
    InputDataError
        If the file is missing, empty or not text, a line does not match the format, or a time
        is outside 1970-01-01 .. 2262-04-11 (int64 nanoseconds since the epoch).
    """
    p = _check_file(path, "timestamps")
    out: list[int] = []
    for lineno, line in enumerate(read_text(p, what="timestamps").splitlines(), start=1):
        s = line.strip()
        if not s:
            continue
        m = _TS_RE.match(s)
        if m is None:
            raise InputDataError(
                f"{p}:{lineno}: expected a timestamp like '2011-09-26 13:02:25.594360375', "
                f"got {s!r:.80}"
            )
        date, hh, mm, ss, frac = m.groups()
        try:
            days = int(np.datetime64(date, "D").astype(np.int64))
        except ValueError as exc:
            raise InputDataError(f"{p}:{lineno}: invalid date {date!r}") from exc
        if int(hh) > 23 or int(mm) > 59 or int(ss) > 60:
            raise InputDataError(f"{p}:{lineno}: invalid time of day in {s!r}")
        ns = int((frac or "").ljust(9, "0"))
        t_ns = ((days * 24 + int(hh)) * 60 + int(mm)) * 60 * 10**9 + int(ss) * 10**9 + ns
        if not 0 <= t_ns < 2**63:
            raise InputDataError(
                f"{p}:{lineno}: {s!r} is outside 1970-01-01 .. 2262-04-11, the range of int64 "
                "nanoseconds since the Unix epoch"
            )
        out.append(t_ns)
    if not out:
        raise InputDataError(f"{p}: no timestamps in file")
    return np.array(out, dtype=np.int64)


def read_timestamps(path: str | Path, *, require_increasing: bool = True) -> NDArray[np.float64]:
    """Read a KITTI raw ``timestamps.txt`` as seconds since its first line.

    Parameters
    ----------
    path : str or pathlib.Path
        The file (see :func:`read_timestamps_ns`).
    require_increasing : bool, default True, keyword-only
        Raise if the times are not strictly increasing.

    Returns
    -------
    numpy.ndarray of float64, shape (N,)
        ``t[0] == 0`` (s); differences are computed in integer nanoseconds, then converted.

    Raises
    ------
    InputDataError
        As :func:`read_timestamps_ns`, or on a non-increasing time.
    """
    ns = read_timestamps_ns(path)
    d = np.diff(ns)
    if require_increasing and np.any(d <= 0):
        k = int(np.argmax(d <= 0))
        raise InputDataError(
            f"{path}: timestamps must increase; line {k + 2} ({ns[k + 1]} ns) is not after "
            f"line {k + 1} ({ns[k]} ns)"
        )
    return (ns - ns[0]).astype(np.float64) / 1e9
