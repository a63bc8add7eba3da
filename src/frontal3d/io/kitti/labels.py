"""Labels of the KITTI tracking format (``label_02/SSSS.txt``): reading and selecting them; results too.

A tracking *result* file is the label format with one more field, ``score``
(:func:`read_tracking_results`; ``frontal3d run --format kitti`` writes one).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from pathlib import Path

import numpy as np
import pandas as pd

from frontal3d.errors import InputDataError
from frontal3d.io.kitti._checks import _check_file
from frontal3d.validation import read_text

__all__ = ["LABEL_COLUMNS", "RESULT_COLUMNS", "DONTCARE_TRACK_ID", "VEHICLE_CLASSES", "read_labels",
           "read_tracking_results", "select_labels"]  # fmt: skip

#: Columns of a KITTI tracking label file, in file order.
LABEL_COLUMNS: tuple[str, ...] = (
    "frame",
    "track_id",
    "type",
    "truncated",
    "occluded",
    "alpha",
    "x1",
    "y1",
    "x2",
    "y2",
    "h",
    "w",
    "l",
    "x",
    "y",
    "z",
    "rotation_y",
)
#: Columns of a KITTI tracking result file: the label columns and the detection ``score``.
RESULT_COLUMNS: tuple[str, ...] = (*LABEL_COLUMNS, "score")
_INT_COLUMNS = ("frame", "track_id", "occluded")

#: Track id of the ``DontCare`` regions in KITTI tracking labels.
DONTCARE_TRACK_ID = -1
#: The classes scored as vehicles by default.
VEHICLE_CLASSES: tuple[str, ...] = ("Car", "Van")


def _empty_labels(columns: tuple[str, ...] = LABEL_COLUMNS) -> pd.DataFrame:
    data = {}
    for col in columns:
        if col in _INT_COLUMNS:
            data[col] = pd.Series([], dtype=np.int64)
        elif col == "type":
            data[col] = pd.Series([], dtype=object)
        else:
            data[col] = pd.Series([], dtype=np.float64)
    return pd.DataFrame(data)


def read_labels(path: str | Path) -> pd.DataFrame:
    """Read a KITTI tracking label file (``label_02/SSSS.txt``).

    Parameters
    ----------
    path : str or pathlib.Path
        The file: one object per line, 17 whitespace-separated fields (DESIGN.md section 7).

    Returns
    -------
    pandas.DataFrame
        Columns :data:`LABEL_COLUMNS`: ``frame, track_id, occluded`` int64, ``type`` str, the rest
        float64. ``x1 y1 x2 y2`` are full-resolution image_02 pixels; ``h w l`` (m) the box size;
        ``x y z`` (m) the bottom centre of the 3-D box in ``rect0``; ``rotation_y``, ``alpha`` (rad).
        ``DontCare`` regions are kept with ``track_id == -1``; use :func:`select_labels`.

    Raises
    ------
    InputDataError
        If the file is missing or not text, or a line does not have 17 valid fields (integers
        that fit int64, finite numbers).
    """
    return _read_fields(path, LABEL_COLUMNS, "labels")


def read_tracking_results(path: str | Path) -> pd.DataFrame:
    """Read a KITTI tracking result file: the label format with an 18th field, ``score``.

    Parameters
    ----------
    path : str or pathlib.Path
        One object per line, 18 whitespace-separated fields
        ``frame track_id type truncated occluded alpha x1 y1 x2 y2 h w l x y z rotation_y score``.

    Returns
    -------
    pandas.DataFrame
        Columns :data:`RESULT_COLUMNS`, typed as :func:`read_labels` (``score`` float64). Unknown
        fields are as the file has them (KITTI writes ``-1``, ``-10`` for the angles).

    Raises
    ------
    InputDataError
        If the file is missing or not text, or a line does not have 18 valid fields.
    """
    return _read_fields(path, RESULT_COLUMNS, "tracking results")


def _read_fields(path: str | Path, columns: tuple[str, ...], what: str) -> pd.DataFrame:
    """The whitespace-separated lines of ``path``, one field per column of ``columns``."""
    p = _check_file(path, what)
    rows: list[list[object]] = []
    for lineno, line in enumerate(read_text(p, what=what).splitlines(), start=1):
        tokens = line.split()
        if not tokens:
            continue
        if len(tokens) != len(columns):
            raise InputDataError(
                f"{p}:{lineno}: expected {len(columns)} fields ({' '.join(columns)}), "
                f"got {len(tokens)}: {line.strip()!r:.120}"
            )
        row: list[object] = []
        for col, tok in zip(columns, tokens, strict=True):
            if col == "type":
                row.append(tok)
                continue
            integer = col in _INT_COLUMNS
            try:
                value: float = int(tok) if integer else float(tok)
            except ValueError:
                value = math.nan
            if not (-(2**63) <= value < 2**63 if integer else math.isfinite(value)):
                kind = "an integer" if integer else "a finite number"
                beyond = " (outside int64)" if integer and value == value else ""
                raise InputDataError(
                    f"{p}:{lineno}: field {col!r}: expected {kind}, got {tok!r:.40}{beyond}"
                )
            row.append(value)
        rows.append(row)
    if not rows:
        return _empty_labels(columns)
    df = pd.DataFrame(rows, columns=list(columns))
    for col in _INT_COLUMNS:
        df[col] = df[col].astype(np.int64)
    return df


def select_labels(
    labels: pd.DataFrame,
    *,
    classes: Iterable[str] | None = VEHICLE_CLASSES,
    frames: Iterable[int] | None = None,
    include_dontcare: bool = False,
) -> pd.DataFrame:
    """Filter labels by class and frame; ``DontCare`` rows are dropped unless asked for.

    Parameters
    ----------
    labels : pandas.DataFrame
        As returned by :func:`read_labels`.
    classes : iterable of str or None, keyword-only
        Types to keep (default ``("Car", "Van")``); None keeps every type.
    frames : iterable of int or None, keyword-only
        Frames to keep; None keeps all.
    include_dontcare : bool, keyword-only
        Keep ``DontCare`` rows (``track_id == -1``) whatever ``classes`` says.

    Returns
    -------
    pandas.DataFrame
        A new frame with a fresh index; ``labels`` is not modified.
    """
    missing = [c for c in ("frame", "track_id", "type") if c not in labels.columns]
    if missing:
        raise InputDataError(f"labels: missing columns {missing}; found {list(labels.columns)}")
    dontcare = labels["track_id"] == DONTCARE_TRACK_ID
    keep = ~dontcare
    if classes is not None:
        if isinstance(classes, str):
            classes = (classes,)
        keep &= labels["type"].isin(list(classes))
    if include_dontcare:
        keep |= dontcare
    if frames is not None:
        keep &= labels["frame"].isin(list(frames))
    return labels.loc[keep].reset_index(drop=True)
