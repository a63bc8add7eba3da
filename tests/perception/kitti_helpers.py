"""Ground truth of KITTI sequence 0000 (camera 3, 621x187) in the form the perception tests score.

Imported by the perception tests (``tests/perception`` is on ``sys.path`` under pytest's default
import mode); the data itself is read from ``kitti_dir`` and never copied.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from pathlib import Path

import numpy as np
import pandas as pd

from frontal3d.io.kitti import BOX3D_XYXY_COLUMNS, KittiSequence, ground_truth, select_labels

SCORED_TYPES = ("Car", "Van")
NEIGHBOUR_TYPES = ("Truck", "Tram")  # ignored, never false positives (KITTI: neighbouring classes)
MIN_HEIGHT_PX = 20.0
#: DontCare boxes are drawn in image_02; moving them to image_03 needs a depth they lack. They are
#: widened to the left by the disparity of a point 10 m away (farther objects shift less).
DONTCARE_DEPTH_M = 10.0


@dataclass(frozen=True)
class FrameTruth:
    boxes_xyxy: np.ndarray  # (G, 4) px, projected 3-D boxes, clipped
    eligible: np.ndarray  # (G,) bool
    track_id: np.ndarray  # (G,)
    occluded: np.ndarray  # (G,)
    truncated_any: np.ndarray  # (G,) bool: label truncation or clipped by the image
    dontcare_xyxy: np.ndarray  # (C, 4) px


@cache
def open_sequence(root: Path) -> tuple[KittiSequence, pd.DataFrame, pd.DataFrame]:
    seq = KittiSequence.open(root, camera=3)
    gt = ground_truth(seq, classes=SCORED_TYPES + NEIGHBOUR_TYPES)
    dc = select_labels(seq.labels, classes=(), include_dontcare=True)
    return seq, gt, dc


def frame_truth(root: Path, frame: int) -> FrameTruth:
    seq, gt, dc = open_sequence(root)
    g = gt[gt["frame"] == frame]
    boxes = g[list(BOX3D_XYXY_COLUMNS)].to_numpy(np.float64).reshape(-1, 4)
    height = boxes[:, 3] - boxes[:, 1]
    trunc = (g["truncated"].to_numpy() > 0) | g["box3d_truncated"].to_numpy(bool)
    eligible = (
        g["type"].isin(SCORED_TYPES).to_numpy()
        & (g["occluded"].to_numpy() == 0)
        & ~trunc
        & (height > MIN_HEIGHT_PX)
    )
    P2, P3 = seq.calib.P[2], seq.calib.P[3]
    shift = (P2[0, 3] - P3[0, 3]) / DONTCARE_DEPTH_M * seq.scale
    d = dc[dc["frame"] == frame][["x1", "y1", "x2", "y2"]].to_numpy(np.float64).reshape(-1, 4) * seq.scale
    d[:, 0] -= shift
    return FrameTruth(
        boxes_xyxy=boxes,
        eligible=eligible,
        track_id=g["track_id"].to_numpy(),
        occluded=g["occluded"].to_numpy(),
        truncated_any=trunc,
        dontcare_xyxy=d,
    )


def load_frames(root: Path) -> list[np.ndarray]:
    seq, _, _ = open_sequence(root)
    return [seq.image(k) for k in range(seq.n_frames)]
