"""Frame times of an image folder: stamp files and stamps in file names.

:func:`read_stamp_file` reads the stamp files cameras and tools write, recognised by their lines:

* one stamp per line: seconds (``10.25``), KITTI ``YYYY-MM-DD HH:MM:SS.fffffffff``, or epoch
  integers in ms, µs or ns (about 13, 16 or 19 digits; any other integer is seconds);
* ``index time`` lines (two columns, whitespace or comma): the frame index, then its stamp (as
  above) -- a camera's own stamp file, which may list more frames than were saved;
* ``time name`` (or ``name time``) lines, the second (first) column an image file name: TUM RGB-D's
  ``rgb.txt``, ROS extractions.

Lines starting with ``#`` and a first line without a number (a header) are skipped.
:func:`match_stamps` gives each image of a folder its stamp: by file name when the file names
them; by the image's index -- the number its name ends with (``0000000123.png`` is frame 123) --
for an ``index time`` file when every image has one, and for a file with more stamps than images
(one stamp per line: the line number is the index); otherwise in order, one stamp per image.
:func:`stamps_from_names` reads one stamp per image from the names themselves
(``1513274400.123456.png``, or epoch ms/µs/ns integers as above). Times are returned in seconds
since the first image.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass
from decimal import Decimal, InvalidOperation
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from frontal3d.errors import InputDataError
from frontal3d.validation import read_text

__all__ = ["StampTable", "read_stamp_file", "match_stamps", "stamps_from_names", "image_index"]

_DATE = re.compile(r"^\d{4}-\d{2}-\d{2}[ T]\d{2}:\d{2}:\d{2}")
_IMAGE_NAME = re.compile(r"\.(png|jpe?g|bmp|tiff?|ppm|pgm)$", re.IGNORECASE)
_NAME_STAMP = re.compile(r"(?:^|[^0-9.])(\d+\.\d+|\d{12,19})$")
_TRAILING_INT = re.compile(r"(\d+)$")
_UNITS = {"s": 10**9, "ms": 10**6, "us": 10**3, "ns": 1}


@dataclass(frozen=True)
class StampTable:
    """The stamps of a stamp file (:func:`read_stamp_file`).

    Attributes
    ----------
    stamps_ns : tuple of int
        Each row's stamp, integer ns on the file's clock (seconds x 1e9 for seconds).
    indices : tuple of int or None
        Frame index of each row (``index time`` files); None for one stamp per line.
    names : tuple of str or None
        Image file name of each row (``time name`` files).
    form : str
        What the lines are, for run summaries (``"index time, ns"``).
    path : pathlib.Path
    """

    stamps_ns: tuple[int, ...]
    indices: tuple[int, ...] | None
    names: tuple[str, ...] | None
    form: str
    path: Path


def _unit(tokens: Sequence[str]) -> str:
    """``"s"``, or ``"ms"``/``"us"``/``"ns"`` for integers of about 13/16/19 digits (epoch stamps)."""
    if not all(t.lstrip("+-").isdigit() for t in tokens):
        return "s"
    digits = max(len(t.lstrip("+-").lstrip("0") or "0") for t in tokens)
    return "ns" if digits >= 18 else "us" if digits >= 15 else "ms" if digits >= 12 else "s"


def _to_ns(token: str, unit: str, where: str) -> int:
    try:
        d = Decimal(token)
    except InvalidOperation:
        raise InputDataError(f"{where}: expected a time stamp, got {token!r:.60}") from None
    if not d.is_finite() or abs(d) > Decimal(10) ** 20:
        raise InputDataError(f"{where}: timestamps must be finite and strictly increasing, and below 1e20 in "
                             f"size, got {token!r:.60}")
    return int(d * _UNITS[unit])


def read_stamp_file(path: str | Path) -> StampTable:
    """Read a stamp file in any of the forms of the module docstring.

    Raises
    ------
    InputDataError
        A missing or empty file, lines of none of the forms, stamps that are not numbers.
    """
    p = Path(path)
    if not p.is_file():
        raise InputDataError(f"timestamps file not found: {str(p)!r}")
    rows: list[tuple[int, list[str]]] = []
    for lineno, line in enumerate(read_text(p, what="timestamps").splitlines(), start=1):
        s = line.strip()
        if not s or s.startswith("#"):
            continue
        if _DATE.match(s):
            from frontal3d.io.kitti import read_timestamps_ns

            ns = read_timestamps_ns(p)
            return StampTable(tuple(int(v) for v in ns), None, None, "KITTI date-time lines", p)
        toks = [t for t in re.split(r"[\s,;]+", s) if t]
        if not rows and not any(re.fullmatch(r"[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?", t) for t in toks):
            continue  # a header line
        rows.append((lineno, toks))
    if not rows:
        raise InputDataError(f"{p}: no timestamps in file")
    widths = {len(t) for _, t in rows}
    if len(widths) != 1 or widths.pop() not in (1, 2):
        lineno, toks = next((r for r in rows if len(r[1]) != len(rows[0][1])), rows[0])
        raise InputDataError(
            f"{p}:{lineno}: expected one stamp per line, 'index time' or 'time name' lines, got "
            f"{' '.join(toks)!r:.80}"
        )
    if len(rows[0][1]) == 1:
        toks1 = [t[0] for _, t in rows]
        unit = _unit(toks1)
        stamps = tuple(_to_ns(t, unit, f"{p}:{n}") for (n, _), t in zip(rows, toks1, strict=True))
        return StampTable(stamps, None, None, f"one stamp per line ({unit})", p)
    name_col = next((c for c in (1, 0) if all(_IMAGE_NAME.search(t[c]) for _, t in rows)), None)
    if name_col is not None:
        stamp_toks = [t[1 - name_col] for _, t in rows]
        unit = _unit(stamp_toks)
        stamps = tuple(_to_ns(t, unit, f"{p}:{n}") for (n, _), t in zip(rows, stamp_toks, strict=True))
        names = tuple(Path(t[name_col]).name for _, t in rows)
        return StampTable(stamps, None, names, f"'time name' lines ({unit})", p)
    for lineno, toks in rows:
        if not toks[0].isdigit():
            raise InputDataError(
                f"{p}:{lineno}: expected 'index time' (a frame index >= 0, then its stamp) or 'time name' "
                f"lines, got {' '.join(toks)!r:.80}"
            )
    stamp_toks = [t[1] for _, t in rows]
    unit = _unit(stamp_toks)
    stamps = tuple(_to_ns(t, unit, f"{p}:{n}") for (n, _), t in zip(rows, stamp_toks, strict=True))
    indices = tuple(int(t[0]) for _, t in rows)
    if len(set(indices)) != len(indices):
        dup = next(i for i in indices if indices.count(i) > 1)
        raise InputDataError(f"{p}: frame index {dup} appears twice")
    return StampTable(stamps, indices, None, f"'index time' lines ({unit})", p)


def image_index(path: Path) -> int | None:
    """The frame index an image's name ends with (``frame_000123.png`` -> 123), or None."""
    m = _TRAILING_INT.search(path.stem)
    return int(m.group(1)) if m else None


def _relative(stamps_ns: Sequence[int], where: str) -> NDArray[np.float64]:
    rel = [(s - stamps_ns[0]) / 1e9 for s in stamps_ns]
    t = np.asarray(rel, dtype=np.float64)
    if not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        bad = int(np.flatnonzero(np.diff(t) <= 0)[0]) + 1 if np.any(np.diff(t) <= 0) else 0
        raise InputDataError(f"{where}: timestamps must be finite and strictly increasing (image {bad} is "
                             "not)")
    return t


def match_stamps(paths: Sequence[Path], table: StampTable) -> tuple[NDArray[np.float64], str]:
    """Each image's time (s since the first image) from a stamp file, and how they were matched.

    Raises
    ------
    InputDataError
        An image without a stamp, fewer stamps than images (in order), times not increasing.
    """
    where = str(table.path)
    n = len(paths)
    if table.names is not None:
        by_name = dict(zip(table.names, table.stamps_ns, strict=True))
        missing = [q.name for q in paths if q.name not in by_name]
        if missing:
            raise InputDataError(f"{where}: no stamp for the image {missing[0]!r} ({len(missing)} of {n} "
                                 "missing)")
        chosen, how = [by_name[q.name] for q in paths], "by file name"
    elif len(table.stamps_ns) == n and (table.indices is None or any(image_index(q) is None for q in paths)):
        chosen, how = list(table.stamps_ns), "in order"
    elif len(table.stamps_ns) < n:
        raise InputDataError(f"{where}: {len(table.stamps_ns)} timestamps for {n} images")
    else:  # more stamps than images, or an index file: by the images' indices
        idx = [image_index(q) for q in paths]
        if any(i is None for i in idx):
            bad = next(q for q, i in zip(paths, idx, strict=True) if i is None)
            raise InputDataError(
                f"{where}: {len(table.stamps_ns)} timestamps for {n} images, and {bad.name!r} is not named "
                "by its frame index (e.g. 000123.png) to find its stamp"
            )
        keys = table.indices if table.indices is not None else tuple(range(len(table.stamps_ns)))
        by_index = dict(zip(keys, table.stamps_ns, strict=True))
        missing_i = [i for i in idx if i not in by_index]
        if missing_i:
            name = paths[idx.index(missing_i[0])].name
            raise InputDataError(f"{where}: no stamp for frame index {missing_i[0]} ({name})")
        chosen, how = [by_index[i] for i in idx if i is not None], "by the frame index in the image names"
    t = _relative(chosen, where)
    return t, f"{table.path.name} ({table.form}, {len(table.stamps_ns)} stamps, {how})"


def stamps_from_names(paths: Sequence[Path]) -> tuple[NDArray[np.float64], str] | None:
    """Times (s since the first image) from stamps in the image names, or None when not every name has one.

    A name stamp is seconds with a decimal point (``1513274400.123456.png``) or an epoch integer of
    12 to 19 digits (ms, µs or ns by its length); a 10-digit zero-padded index (KITTI's
    ``0000000123.png``) is not a stamp.

    Raises
    ------
    InputDataError
        Stamps that do not increase in the images' order.
    """
    toks = []
    for q in paths:
        m = _NAME_STAMP.search(q.stem)
        if m is None or (m.group(1).isdigit() and m.group(1).startswith("0")):
            return None
        toks.append(m.group(1))
    unit = _unit(toks)
    stamps = [_to_ns(t, unit, str(q)) for t, q in zip(toks, paths, strict=True)]
    t = _relative(stamps, f"{paths[0].parent} (stamps in the file names)")
    return t, f"stamps in the image names ({unit})"
