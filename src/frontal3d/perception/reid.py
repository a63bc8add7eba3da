"""Re-identification of recently ended tracks, so an object keeps its id across an occlusion.

A confirmed track that ends is remembered for ``max_age_frames`` with its last box and an HSV
colour histogram of its last detections. A new detection nobody claimed revives a remembered id
when it passes three gates -- box height within ``max_scale_ratio`` of the old one, centre within
``max(w_old, w_new) * (1 + age / 10)`` px of the old centre (the allowance grows with the time
gone), Bhattacharyya distance of the histograms at most ``max_appearance_distance`` -- the pairs
being chosen by the Hungarian algorithm on the appearance distance.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import linear_sum_assignment

__all__ = ["ReidMemory", "appearance_hsv"]

_H_BINS, _S_BINS = 16, 8


def appearance_hsv(image_bgr: NDArray[np.uint8], box_xyxy: ArrayLike) -> NDArray[np.float32]:
    """Normalised hue-saturation histogram (16 x 8 bins) of the central 80 % of a box.

    Parameters
    ----------
    image_bgr : numpy.ndarray of uint8, shape (H, W, 3)
    box_xyxy : array_like, shape (4,)
        Box in px; clipped to the image.

    Returns
    -------
    numpy.ndarray of float32, shape (16, 8)
        Sums to 1 (all zeros for an empty crop).
    """
    b = np.asarray(box_xyxy, dtype=np.float64)
    h, w = image_bgr.shape[:2]
    mx, my = 0.1 * (b[2] - b[0]), 0.1 * (b[3] - b[1])
    x1, y1 = int(np.clip(b[0] + mx, 0, w)), int(np.clip(b[1] + my, 0, h))
    x2, y2 = int(np.clip(np.ceil(b[2] - mx), 0, w)), int(np.clip(np.ceil(b[3] - my), 0, h))
    if x2 - x1 < 2 or y2 - y1 < 2:
        return np.zeros((_H_BINS, _S_BINS), np.float32)
    hsv = cv2.cvtColor(image_bgr[y1:y2, x1:x2], cv2.COLOR_BGR2HSV)
    hist = cv2.calcHist([hsv], [0, 1], None, [_H_BINS, _S_BINS], [0, 180, 0, 256])
    total = float(hist.sum())
    return (hist / total).astype(np.float32) if total > 0 else hist.astype(np.float32)


@dataclass
class _Entry:
    box_xyxy: NDArray[np.float64]
    frame_index: int
    appearance: NDArray[np.float32]
    class_id: int
    score: float


class ReidMemory:
    """Ended tracks that may come back (owned by one tracker; no shared state).

    Parameters
    ----------
    max_age_frames : int, default 30
        Forget a track this many frames after it was last seen.
    max_appearance_distance : float, default 0.45
        Largest Bhattacharyya distance (0 identical .. 1 disjoint) of the colour histograms.
    max_scale_ratio : float, default 2.0
        Largest ratio of the box heights (either way).
    """

    def __init__(
        self,
        *,
        max_age_frames: int = 30,
        max_appearance_distance: float = 0.45,
        max_scale_ratio: float = 2.0,
    ) -> None:
        self.max_age_frames = int(max_age_frames)
        self.max_appearance_distance = float(max_appearance_distance)
        self.max_scale_ratio = float(max_scale_ratio)
        self._entries: dict[int, _Entry] = {}

    def __len__(self) -> int:
        return len(self._entries)

    def remember(
        self,
        track_id: int,
        box_xyxy: NDArray[np.float64],
        frame_index: int,
        appearance: NDArray[np.float32],
        class_id: int,
        score: float,
    ) -> None:
        """Store an ended track (its last box in px and the frame it was last seen in)."""
        self._entries[int(track_id)] = _Entry(
            np.asarray(box_xyxy, np.float64).copy(), int(frame_index), appearance, int(class_id), float(score)
        )

    def forget_older_than(self, frame_index: int) -> list[int]:
        """Drop the tracks last seen more than ``max_age_frames`` before ``frame_index``.

        Returns
        -------
        list of int
            The ids dropped now (sorted): they can no longer be revived.
        """
        old = sorted(k for k, e in self._entries.items() if frame_index - e.frame_index > self.max_age_frames)
        for k in old:
            del self._entries[k]
        return old

    def match(
        self, boxes_xyxy: NDArray[np.float64], appearances: list[NDArray[np.float32]], frame_index: int
    ) -> dict[int, int]:
        """Revive remembered ids for new detections.

        Parameters
        ----------
        boxes_xyxy : numpy.ndarray, shape (M, 4)
            Unclaimed detections of frame ``frame_index``, px.
        appearances : list of numpy.ndarray
            Their :func:`appearance_hsv`.
        frame_index : int

        Returns
        -------
        dict of int to int
            ``{detection_index: revived_track_id}``; the revived ids are removed from memory.
            Tracks last seen more than ``max_age_frames`` before ``frame_index`` are not revived
            (nor removed: :meth:`forget_older_than` does that and says which).
        """
        ids = [k for k, e in self._entries.items() if frame_index - e.frame_index <= self.max_age_frames]
        if not ids or len(boxes_xyxy) == 0:
            return {}
        cost = np.full((len(boxes_xyxy), len(ids)), np.inf)
        for j, tid in enumerate(ids):
            e = self._entries[tid]
            age = frame_index - e.frame_index
            ob = e.box_xyxy
            h_old, w_old = ob[3] - ob[1], ob[2] - ob[0]
            for i, nb in enumerate(boxes_xyxy):
                h_new, w_new = nb[3] - nb[1], nb[2] - nb[0]
                if min(h_old, h_new) <= 0 or max(h_old / h_new, h_new / h_old) > self.max_scale_ratio:
                    continue
                shift = np.hypot(0.5 * (nb[0] + nb[2] - ob[0] - ob[2]), 0.5 * (nb[1] + nb[3] - ob[1] - ob[3]))
                if shift > max(w_old, w_new) * (1.0 + age / 10.0):
                    continue
                if not appearances[i].any() or not e.appearance.any():
                    continue
                d = cv2.compareHist(appearances[i], e.appearance, cv2.HISTCMP_BHATTACHARYYA)
                if d <= self.max_appearance_distance:
                    cost[i, j] = d
        ok = np.isfinite(cost)
        if not ok.any():
            return {}
        rows, cols = linear_sum_assignment(np.where(ok, cost, 1e6))
        out: dict[int, int] = {}
        for i, j in zip(rows, cols, strict=True):
            if ok[i, j]:
                out[int(i)] = ids[j]
        for tid in out.values():
            del self._entries[tid]
        return out
