"""MOTChallenge CSV results (``--format mot``): ``frame,id,bb_left,bb_top,bb_width,bb_height,conf,x,y,z``.

One line per track and frame, no header, the MOTChallenge (MOT15/16/17) result layout:

========== ==========================================================================================
field      written
========== ==========================================================================================
frame      the frame index **plus 1** (MOTChallenge counts frames from 1: frame 1 is the first image)
id         the track id, as ``tracks.csv`` (unchanged, so the two files join on it)
bb_left    ``box_x1_px + 1`` (px: MOTChallenge's pixels are 1-based, its devkit's Matlab convention,
           which readers such as ``motmetrics`` undo on reading)
bb_top     ``box_y1_px + 1``
bb_width   ``box_x2_px - box_x1_px``
bb_height  ``box_y2_px - box_y1_px`` (the four ``-1`` when the observations came without boxes)
conf       ``score`` of ``tracks.csv``, ``-1`` when unknown (truth boxes, a file without scores)
x, y, z    the estimated ground-contact point in the run's camera frame (m; x right, y down,
           z forward: ``x_lat_m``, the contact ray's height, ``z_long_m``;
           :func:`~frontal3d.pipeline.formats.points.contact_points_m`), where the 2-D challenges
           write ``-1``
========== ==========================================================================================

Pixels with 2 decimals, metres and the confidence with 4. Any MOTChallenge reader takes it (e.g.
``motmetrics.io.loadtxt(path, fmt="mot15-2D")``); :func:`read_motchallenge` reads it back with the
column names above.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pandas as pd

from frontal3d.camera import CameraIntrinsics
from frontal3d.errors import InputDataError
from frontal3d.pipeline.formats._lines import LineFileWriter, number
from frontal3d.pipeline.formats.points import contact_points_m
from frontal3d.pipeline.types import FrameResult

__all__ = ["MOT_COLUMNS", "motchallenge_writer", "read_motchallenge"]

#: The fields of a MOTChallenge result line, in order.
MOT_COLUMNS: tuple[str, ...] = (
    "frame", "id", "bb_left", "bb_top", "bb_width", "bb_height", "conf", "x", "y", "z",
)  # fmt: skip


def _lines(result: FrameResult, camera: CameraIntrinsics) -> Iterator[str]:
    cols = result.columns()
    xyz = contact_points_m(result, camera)
    x1, y1 = cols["box_x1_px"], cols["box_y1_px"]
    w, h = cols["box_x2_px"] - x1, cols["box_y2_px"] - y1
    for i in range(len(result)):
        box = ",".join(number(v, 2, "-1") for v in (x1[i] + 1, y1[i] + 1, w[i], h[i]))
        loc = ",".join(f"{v:.4f}" for v in xyz[i])
        conf = number(cols["score"][i], 4, "-1")
        yield f"{result.frame_index + 1},{int(result.track_ids[i])},{box},{conf},{loc}"


def motchallenge_writer(path: str | Path, *, camera: CameraIntrinsics) -> LineFileWriter:
    """A result sink writing MOTChallenge CSV results (the module docstring says what each field holds).

    Parameters
    ----------
    path : path
        The file (e.g. ``tracks_mot.txt``); overwritten.
    camera : CameraIntrinsics, keyword-only
        The run's camera (for ``y``).
    """
    return LineFileWriter(path, lambda r: _lines(r, camera))


def read_motchallenge(path: str | Path) -> pd.DataFrame:
    """Read a MOTChallenge result or ground-truth file (10 comma-separated fields, no header).

    Returns
    -------
    pandas.DataFrame
        Columns :data:`MOT_COLUMNS`, the values as in the file (``frame`` and the pixels 1-based);
        ``frame`` and ``id`` int64, the rest float64.

    Raises
    ------
    InputDataError
        When the file is missing or a line does not have 10 numeric fields.
    """
    p = Path(path)
    if not p.is_file():
        raise InputDataError(f"MOTChallenge file not found: {str(p)!r}")
    try:
        df = pd.read_csv(p, header=None, names=list(MOT_COLUMNS), dtype=np.float64, skip_blank_lines=True)
    except (ValueError, pd.errors.ParserError) as exc:
        raise InputDataError(f"{p}: expected lines of {len(MOT_COLUMNS)} numbers "
                             f"({','.join(MOT_COLUMNS)}): {exc}") from None  # fmt: skip
    if df[["frame", "id"]].isna().any().any() or (df["frame"] != np.round(df["frame"])).any():
        raise InputDataError(f"{p}: frame and id must be integers on every line")
    return df.astype({"frame": np.int64, "id": np.int64})
