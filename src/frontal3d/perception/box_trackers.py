"""Single-object box trackers that carry a box from one frame to the next.

Two implementations of one small :class:`BoxTracker` protocol:

* :class:`MedianFlowBoxTracker` wraps OpenCV's ``cv2.legacy.TrackerMedianFlow`` (Kalal et al.,
  "Forward-backward error", ICPR 2010), the tracker of the paper;
* :class:`KltBoxTracker` is the same idea by hand with ``cv2.calcOpticalFlowPyrLK``: good features
  in the box, forward and backward flow, points kept whose forward-backward error is at most the
  median, the box moved by the median displacement and scaled by the median ratio of pairwise point
  distances. It is the fallback when ``cv2.legacy`` is absent (``opencv-python`` without contrib).

Boxes are ``xyxy`` in px of the frame; trackers may return boxes partly outside the image.
"""

from __future__ import annotations

from typing import Literal, Protocol

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray

from frontal3d.errors import DependencyError, InputDataError
from frontal3d.validation import as_array

__all__ = [
    "BoxTracker",
    "KltBoxTracker",
    "MedianFlowBoxTracker",
    "has_median_flow",
    "make_box_tracker",
]


class BoxTracker(Protocol):
    """A single-object tracker: initialised on a box, then moved frame by frame."""

    def init(self, frame_bgr: NDArray[np.uint8], box_xyxy: ArrayLike) -> None:
        """Start (or restart) tracking the box ``[x1, y1, x2, y2]`` px in ``frame_bgr``."""
        ...

    def update(self, frame_bgr: NDArray[np.uint8]) -> tuple[bool, NDArray[np.float64]]:
        """Track into the next frame; return ``(ok, box_xyxy)`` (box undefined when not ok)."""
        ...


def has_median_flow() -> bool:
    """Whether OpenCV's contrib Median-flow tracker (``cv2.legacy``) is available."""
    legacy = getattr(cv2, "legacy", None)
    return legacy is not None and hasattr(legacy, "TrackerMedianFlow_create")


def _check_box(box_xyxy: ArrayLike) -> NDArray[np.float64]:
    box = as_array(box_xyxy, name="box_xyxy", shape=(4,))
    if box[2] - box[0] < 1.0 or box[3] - box[1] < 1.0:
        raise InputDataError(f"box_xyxy: expected a box at least 1 px wide and high, got {box.tolist()}")
    return box


class MedianFlowBoxTracker:
    """OpenCV's Median-flow tracker (``cv2.legacy.TrackerMedianFlow_create``), boxes in xyxy px.

    Raises
    ------
    DependencyError
        When ``cv2.legacy`` is absent (install ``opencv-contrib-python-headless``).
    """

    def __init__(self) -> None:
        if not has_median_flow():
            raise DependencyError(
                "Median-flow needs OpenCV's contrib module cv2.legacy: install "
                "opencv-contrib-python-headless, or use the KLT fallback (flow='klt')"
            )
        self._tracker: cv2.legacy.Tracker | None = None

    def init(self, frame_bgr: NDArray[np.uint8], box_xyxy: ArrayLike) -> None:
        """Start tracking ``box_xyxy`` (px) in ``frame_bgr``."""
        x1, y1, x2, y2 = (float(v) for v in _check_box(box_xyxy))
        self._tracker = cv2.legacy.TrackerMedianFlow_create()
        self._tracker.init(frame_bgr, (x1, y1, x2 - x1, y2 - y1))

    def update(self, frame_bgr: NDArray[np.uint8]) -> tuple[bool, NDArray[np.float64]]:
        """Track into ``frame_bgr``; ``(ok, box_xyxy)`` px."""
        if self._tracker is None:
            raise InputDataError("MedianFlowBoxTracker.update called before init")
        ok, (x, y, w, h) = self._tracker.update(frame_bgr)
        box = np.array([x, y, x + w, y + h], dtype=np.float64)
        return bool(ok) and bool(np.all(np.isfinite(box))) and w > 0 and h > 0, box


def _gray(frame: NDArray[np.uint8]) -> NDArray[np.uint8]:
    return frame if frame.ndim == 2 else cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY)


class KltBoxTracker:
    """Median-flow by hand on pyramidal Lucas-Kanade flow (no contrib module needed).

    Parameters
    ----------
    max_points : int, default 60
        Good features (Shi-Tomasi) sought in the box; a 10x10 grid is used when fewer than
        ``min_points`` are found (flat texture).
    min_points : int, default 6
        Fewer surviving points than this is a failure.
    win_size_px : int, default 15
        Lucas-Kanade window, px.
    max_level : int, default 3
        Pyramid levels.
    max_fb_error_px : float, default 10.0
        A median forward-backward error above this is a failure (Median-flow's rule), px.
    """

    def __init__(
        self,
        *,
        max_points: int = 60,
        min_points: int = 6,
        win_size_px: int = 15,
        max_level: int = 3,
        max_fb_error_px: float = 10.0,
    ) -> None:
        self.max_points = int(max_points)
        self.min_points = int(min_points)
        self.max_fb_error_px = float(max_fb_error_px)
        self._lk = dict(
            winSize=(int(win_size_px), int(win_size_px)),
            maxLevel=int(max_level),
            criteria=(cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 20, 0.03),
        )
        self._prev: NDArray[np.uint8] | None = None
        self._box = np.zeros(4)

    def init(self, frame_bgr: NDArray[np.uint8], box_xyxy: ArrayLike) -> None:
        """Start tracking ``box_xyxy`` (px) in ``frame_bgr``."""
        self._box = _check_box(box_xyxy).copy()
        self._prev = _gray(frame_bgr)

    def _points(self, gray: NDArray[np.uint8]) -> NDArray[np.float32]:
        h, w = gray.shape
        x1, y1, x2, y2 = self._box
        ix1, iy1 = max(0, int(np.floor(x1))), max(0, int(np.floor(y1)))
        ix2, iy2 = min(w, int(np.ceil(x2))), min(h, int(np.ceil(y2)))
        if ix2 - ix1 < 2 or iy2 - iy1 < 2:
            return np.zeros((0, 1, 2), np.float32)
        mask = np.zeros_like(gray)
        mask[iy1:iy2, ix1:ix2] = 255
        pts = cv2.goodFeaturesToTrack(
            gray, maxCorners=self.max_points, qualityLevel=0.01, minDistance=3, mask=mask, blockSize=5
        )
        if pts is None or len(pts) < self.min_points:
            gx, gy = np.meshgrid(np.linspace(ix1, ix2 - 1, 10), np.linspace(iy1, iy2 - 1, 10))
            pts = np.stack([gx.ravel(), gy.ravel()], axis=1)[:, None, :]
        return np.asarray(pts, np.float32)

    def update(self, frame_bgr: NDArray[np.uint8]) -> tuple[bool, NDArray[np.float64]]:
        """Track into ``frame_bgr``; ``(ok, box_xyxy)`` px."""
        if self._prev is None:
            raise InputDataError("KltBoxTracker.update called before init")
        gray = _gray(frame_bgr)
        prev, self._prev = self._prev, gray
        p0 = self._points(prev)
        if len(p0) < self.min_points:
            return False, self._box.copy()
        p1, st1, _ = cv2.calcOpticalFlowPyrLK(prev, gray, p0, None, **self._lk)
        p0b, st2, _ = cv2.calcOpticalFlowPyrLK(gray, prev, p1, None, **self._lk)
        good = (st1.ravel() == 1) & (st2.ravel() == 1)
        fb = np.linalg.norm((p0 - p0b).reshape(-1, 2), axis=1)
        good &= np.isfinite(fb)
        if good.sum() < self.min_points:
            return False, self._box.copy()
        fb_med = float(np.median(fb[good]))
        good &= fb <= fb_med
        a, b = p0.reshape(-1, 2)[good].astype(np.float64), p1.reshape(-1, 2)[good].astype(np.float64)
        if len(a) < self.min_points or fb_med > self.max_fb_error_px:
            return False, self._box.copy()
        d = np.median(b - a, axis=0)
        i, j = np.triu_indices(len(a), k=1)
        d0 = np.linalg.norm(a[i] - a[j], axis=1)
        d1 = np.linalg.norm(b[i] - b[j], axis=1)
        ok = d0 > 1e-6
        scale = float(np.median(d1[ok] / d0[ok])) if ok.any() else 1.0
        x1, y1, x2, y2 = self._box
        cx, cy = 0.5 * (x1 + x2) + d[0], 0.5 * (y1 + y2) + d[1]
        hw, hh = 0.5 * (x2 - x1) * scale, 0.5 * (y2 - y1) * scale
        box = np.array([cx - hw, cy - hh, cx + hw, cy + hh])
        if not np.all(np.isfinite(box)) or hw < 0.5 or hh < 0.5:
            return False, self._box.copy()
        self._box = box
        return True, box.copy()


def make_box_tracker(flow: Literal["auto", "medianflow", "klt"] = "auto") -> BoxTracker:
    """Create a box tracker: ``"medianflow"`` (OpenCV contrib), ``"klt"`` or ``"auto"``.

    ``"auto"`` picks Median-flow when ``cv2.legacy`` is available and KLT otherwise.
    """
    if flow == "auto":
        flow = "medianflow" if has_median_flow() else "klt"
    if flow == "medianflow":
        return MedianFlowBoxTracker()
    if flow == "klt":
        return KltBoxTracker()
    raise InputDataError(f"flow: expected 'auto', 'medianflow' or 'klt', got {flow!r}")
