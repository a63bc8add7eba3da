"""Association of detections to tracks: pairwise IoU, a gated optimal assignment, and its two-stage form.

:func:`associate_two_stage` is the association of ByteTrack (Zhang et al., *ByteTrack: Multi-Object
Tracking by Associating Every Detection Box*, ECCV 2022): the detections scoring at least a start
threshold are matched to every track first; the tracks left over may then take a low-score
detection, which only extends a track and never starts one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import linear_sum_assignment

from frontal3d.errors import ShapeError
from frontal3d.validation import as_array

__all__ = ["Assignment", "associate_iou", "associate_two_stage", "iou_matrix"]


def iou_matrix(boxes_a_xyxy: ArrayLike, boxes_b_xyxy: ArrayLike) -> NDArray[np.float64]:
    """Intersection over union of every pair of boxes.

    Parameters
    ----------
    boxes_a_xyxy : array_like, shape (N, 4)
        Boxes ``[x1, y1, x2, y2]``, px (continuous coordinates: a box's area is ``w * h``).
    boxes_b_xyxy : array_like, shape (M, 4)
        Boxes in the same pixel frame.

    Returns
    -------
    numpy.ndarray, shape (N, M)
        IoU in ``[0, 1]``; a pair of zero-area boxes has IoU 0.
    """
    a = as_array(boxes_a_xyxy, name="boxes_a_xyxy", shape=(None, 4))
    b = as_array(boxes_b_xyxy, name="boxes_b_xyxy", shape=(None, 4))
    ix1 = np.maximum(a[:, None, 0], b[None, :, 0])
    iy1 = np.maximum(a[:, None, 1], b[None, :, 1])
    ix2 = np.minimum(a[:, None, 2], b[None, :, 2])
    iy2 = np.minimum(a[:, None, 3], b[None, :, 3])
    inter = np.clip(ix2 - ix1, 0.0, None) * np.clip(iy2 - iy1, 0.0, None)
    area_a = np.clip(a[:, 2] - a[:, 0], 0.0, None) * np.clip(a[:, 3] - a[:, 1], 0.0, None)
    area_b = np.clip(b[:, 2] - b[:, 0], 0.0, None) * np.clip(b[:, 3] - b[:, 1], 0.0, None)
    union = area_a[:, None] + area_b[None, :] - inter
    with np.errstate(invalid="ignore", divide="ignore"):
        iou = np.where(union > 0.0, inter / np.where(union > 0.0, union, 1.0), 0.0)
    return iou


@dataclass(frozen=True)
class Assignment:
    """Result of associating ``N`` tracks with ``M`` detections.

    Attributes
    ----------
    matches : numpy.ndarray of int, shape (K, 2)
        Rows ``[track_index, detection_index]``, sorted by track index.
    unmatched_tracks : numpy.ndarray of int, shape (N - K,)
    unmatched_detections : numpy.ndarray of int, shape (M - K,)
    """

    matches: NDArray[np.int64]
    unmatched_tracks: NDArray[np.int64]
    unmatched_detections: NDArray[np.int64]


def associate_iou(
    track_boxes_xyxy: ArrayLike,
    detection_boxes_xyxy: ArrayLike,
    *,
    iou_gate: float = 0.3,
) -> Assignment:
    """Match tracks to detections maximising the total IoU (Hungarian algorithm) under a gate.

    Parameters
    ----------
    track_boxes_xyxy : array_like, shape (N, 4)
        Predicted track boxes in the current frame, px.
    detection_boxes_xyxy : array_like, shape (M, 4)
        Detector boxes in the same frame, px.
    iou_gate : float, default 0.3
        Pairs with IoU below this are never matched.

    Returns
    -------
    Assignment
        The matches and the unmatched indices of each side.
    """
    if not 0.0 <= iou_gate <= 1.0:
        raise ShapeError(f"iou_gate: expected a value in [0, 1], got {iou_gate!r}")
    iou = iou_matrix(track_boxes_xyxy, detection_boxes_xyxy)
    n, m = iou.shape
    if n == 0 or m == 0:
        rows = cols = np.zeros(0, np.int64)
    else:
        # Gated pairs get a cost above any admissible one, then are dropped after the solve.
        cost = np.where(iou >= iou_gate, -iou, 1.0)
        rows, cols = linear_sum_assignment(cost)
        ok = iou[rows, cols] >= iou_gate
        if iou_gate == 0.0:
            ok &= iou[rows, cols] > 0.0
        rows, cols = rows[ok].astype(np.int64), cols[ok].astype(np.int64)
    order = np.argsort(rows, kind="stable")
    matches = np.stack([rows[order], cols[order]], axis=1).reshape(-1, 2)
    return Assignment(
        matches=matches,
        unmatched_tracks=np.setdiff1d(np.arange(n), rows).astype(np.int64),
        unmatched_detections=np.setdiff1d(np.arange(m), cols).astype(np.int64),
    )


def associate_two_stage(
    track_boxes_xyxy: ArrayLike,
    detection_boxes_xyxy: ArrayLike,
    detection_scores: ArrayLike,
    *,
    start_score: float,
    extendable: ArrayLike | None = None,
    iou_gate: float = 0.3,
    extend_iou_gate: float = 0.5,
) -> Assignment:
    """Match tracks to detections in two stages: high-score detections first, then low-score ones.

    Stage 1 matches every track to the detections scoring at least ``start_score``
    (:func:`associate_iou` with ``iou_gate``). Stage 2 matches the ``extendable`` tracks left over to
    the detections scoring under ``start_score``, with the stricter ``extend_iou_gate``: a low score
    is believed only where a track already is. Low-score detections left over are discarded; only
    high-score ones are returned unmatched (the detections that may start tracks).

    Parameters
    ----------
    track_boxes_xyxy : array_like, shape (N, 4)
        Predicted track boxes, px.
    detection_boxes_xyxy : array_like, shape (M, 4)
        Detector boxes in the same frame, px.
    detection_scores : array_like, shape (M,)
        Their confidences, 0..1.
    start_score : float, keyword-only
        Detections scoring at least this are matched in stage 1 and may start tracks; those under it
        only extend a track in stage 2. 0 makes it :func:`associate_iou`.
    extendable : array_like of bool, shape (N,), optional, keyword-only
        Which tracks may take a low-score detection (default all; e.g. only confirmed tracks).
    iou_gate : float, default 0.3, keyword-only
        Minimum IoU of a stage-1 match.
    extend_iou_gate : float, default 0.5, keyword-only
        Minimum IoU of a stage-2 match (ByteTrack's second association: IoU >= 0.5).

    Returns
    -------
    Assignment
        The matches of both stages (sorted by track), the tracks matched in neither, and the
        unmatched detections scoring at least ``start_score``.
    """
    tracks = as_array(track_boxes_xyxy, name="track_boxes_xyxy", shape=(None, 4))
    dets = as_array(detection_boxes_xyxy, name="detection_boxes_xyxy", shape=(None, 4))
    scores = as_array(detection_scores, name="detection_scores", shape=(dets.shape[0],))
    n = tracks.shape[0]
    ext = np.ones(n, bool) if extendable is None else np.asarray(extendable, dtype=bool).reshape(-1)
    if ext.shape[0] != n:
        raise ShapeError(f"extendable: expected {n} flags (one per track), got {ext.shape[0]}")
    if not 0.0 <= extend_iou_gate <= 1.0:
        raise ShapeError(f"extend_iou_gate: expected a value in [0, 1], got {extend_iou_gate!r}")
    high = np.flatnonzero(scores >= start_score)
    low = np.flatnonzero(scores < start_score)
    first = associate_iou(tracks, dets[high], iou_gate=iou_gate)
    left = first.unmatched_tracks[ext[first.unmatched_tracks]]
    second = associate_iou(tracks[left], dets[low], iou_gate=extend_iou_gate)
    rows = np.concatenate([first.matches[:, 0], left[second.matches[:, 0]]]).astype(np.int64)
    cols = np.concatenate([high[first.matches[:, 1]], low[second.matches[:, 1]]]).astype(np.int64)
    order = np.argsort(rows, kind="stable")
    return Assignment(
        matches=np.stack([rows[order], cols[order]], axis=1).reshape(-1, 2),
        unmatched_tracks=np.setdiff1d(np.arange(n), rows).astype(np.int64),
        unmatched_detections=high[first.unmatched_detections].astype(np.int64),
    )
