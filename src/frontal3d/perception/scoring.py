"""Scoring 2-D detections and tracks against ground truth (KITTI-style ignore rules).

Pure functions of arrays, one frame at a time; the callers sum the counts over frames.

Detection matching follows the KITTI object devkit: detections are matched greedily by decreasing
score to *eligible* ground truth at IoU >= ``iou_threshold``; an unmatched detection is not a false
positive when it matches an *ignored* ground-truth object (occluded, truncated, too small, a
neighbouring class) at the same IoU, when at least half of it lies in a ``DontCare`` region, or
when it is itself no taller than ``min_height_px``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from frontal3d.perception.association import associate_iou, iou_matrix
from frontal3d.validation import as_array

__all__ = ["FrameMatch", "IdSummary", "match_detections", "match_tracks", "summarize_ids"]


@dataclass(frozen=True)
class FrameMatch:
    """Detection counts of one frame.

    Attributes
    ----------
    tp, fp, fn : int
        True positives, false positives, missed eligible objects.
    ignored : int
        Detections neither true nor false positives (matched an ignore region).
    matched_gt : numpy.ndarray of int, shape (D,)
        For each detection (input order), the index of the eligible ground truth it matched, or -1.
    """

    tp: int
    fp: int
    fn: int
    ignored: int
    matched_gt: NDArray[np.int64]


def match_detections(
    det_boxes_xyxy: ArrayLike,
    det_scores: ArrayLike,
    gt_boxes_xyxy: ArrayLike,
    gt_eligible: ArrayLike,
    *,
    dontcare_xyxy: ArrayLike | None = None,
    iou_threshold: float = 0.5,
    min_height_px: float = 20.0,
) -> FrameMatch:
    """Match one frame's detections to its ground truth.

    Parameters
    ----------
    det_boxes_xyxy : array_like, shape (D, 4)
        Detections, px.
    det_scores : array_like, shape (D,)
        Their confidences (matching order: highest first).
    gt_boxes_xyxy : array_like, shape (G, 4)
        Ground-truth boxes of the scored classes and of the neighbouring ones, px.
    gt_eligible : array_like of bool, shape (G,)
        Which ground-truth objects count (the others are ignore regions).
    dontcare_xyxy : array_like, shape (C, 4), optional
        ``DontCare`` regions, px.
    iou_threshold : float, default 0.5
    min_height_px : float, default 20.0
        Detections no taller than this are ignored (the eligible ground truth should use the same
        limit).

    Returns
    -------
    FrameMatch
    """
    det = as_array(det_boxes_xyxy, name="det_boxes_xyxy", shape=("D", 4))
    scores = as_array(det_scores, name="det_scores", shape=(det.shape[0],))
    gt = as_array(gt_boxes_xyxy, name="gt_boxes_xyxy", shape=("G", 4))
    elig = np.asarray(gt_eligible, dtype=bool).reshape(-1)
    if elig.shape[0] != gt.shape[0]:
        raise ValueError(f"gt_eligible: expected {gt.shape[0]} flags, got {elig.shape[0]}")
    dc = np.zeros((0, 4)) if dontcare_xyxy is None else as_array(
        dontcare_xyxy, name="dontcare_xyxy", shape=("C", 4)
    )
    eligible_idx = np.flatnonzero(elig)
    iou_e = iou_matrix(det, gt[elig])
    iou_i = iou_matrix(det, gt[~elig])
    used = np.zeros(eligible_idx.size, bool)
    matched = np.full(det.shape[0], -1, np.int64)
    tp = fp = ignored = 0
    for i in np.argsort(-scores, kind="stable"):
        if used.size:
            cand = np.where(used, -1.0, iou_e[i])
            j = int(np.argmax(cand))
            if cand[j] >= iou_threshold:
                used[j] = True
                matched[i] = eligible_idx[j]
                tp += 1
                continue
        b = det[i]
        if b[3] - b[1] <= min_height_px or (iou_i.shape[1] and iou_i[i].max() >= iou_threshold):
            ignored += 1
            continue
        if dc.shape[0]:
            ix = np.clip(np.minimum(b[2], dc[:, 2]) - np.maximum(b[0], dc[:, 0]), 0.0, None)
            iy = np.clip(np.minimum(b[3], dc[:, 3]) - np.maximum(b[1], dc[:, 1]), 0.0, None)
            area = max((b[2] - b[0]) * (b[3] - b[1]), 1e-9)
            if np.max(ix * iy) / area >= 0.5:
                ignored += 1
                continue
        fp += 1
    return FrameMatch(tp=tp, fp=fp, fn=int((~used).sum()), ignored=ignored, matched_gt=matched)


def match_tracks(
    track_boxes_xyxy: ArrayLike, gt_boxes_xyxy: ArrayLike, *, iou_threshold: float = 0.5
) -> NDArray[np.int64]:
    """Assign tracks to ground-truth objects in one frame (Hungarian on IoU, gated).

    Returns
    -------
    numpy.ndarray of int, shape (G,)
        For each ground-truth object, the index of its track or -1.
    """
    gt = as_array(gt_boxes_xyxy, name="gt_boxes_xyxy", shape=("G", 4))
    a = associate_iou(gt, track_boxes_xyxy, iou_gate=iou_threshold)
    out = np.full(gt.shape[0], -1, np.int64)
    out[a.matches[:, 0]] = a.matches[:, 1]
    return out


@dataclass(frozen=True)
class IdSummary:
    """How one ground-truth object was tracked over the frames it is present in.

    Attributes
    ----------
    n_frames : int
        Frames where the object is present.
    n_matched : int
        Frames where a track was assigned to it.
    id_switches : int
        Changes of the assigned track id between consecutive matched frames (gaps are skipped,
        as in CLEAR-MOT).
    main_id : int
        The most frequent id (-1 if never matched).
    main_id_fraction : float
        Fraction of the ``n_frames`` frames covered by ``main_id``.
    """

    n_frames: int
    n_matched: int
    id_switches: int
    main_id: int
    main_id_fraction: float


def summarize_ids(ids_per_frame: Sequence[int]) -> IdSummary:
    """Summarise the track ids assigned to one object, frame by frame (``-1``: none)."""
    ids = np.asarray(list(ids_per_frame), dtype=np.int64)
    m = ids[ids >= 0]
    switches = int(np.count_nonzero(np.diff(m))) if m.size else 0
    if m.size:
        vals, counts = np.unique(m, return_counts=True)
        main, n_main = int(vals[np.argmax(counts)]), int(counts.max())
    else:
        main, n_main = -1, 0
    return IdSummary(
        n_frames=int(ids.size),
        n_matched=int(m.size),
        id_switches=switches,
        main_id=main,
        main_id_fraction=n_main / ids.size if ids.size else 0.0,
    )
