"""A bird's-eye view of the tracked objects, drawn with OpenCV.

The view shows the road plane from above in the camera frame: lateral ``x`` (m, positive to the
right) across, longitudinal ``z`` (m, forward) up, the ego camera at the bottom centre. Tracks are
dots with the trail of their last few seconds, over a metric grid; optionally the 95 % depth
interval of each as a bar along ``z``, a note beside its id (the MP4 gives its time to collision),
and the host's lane as two dashed lines.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray

from frontal3d.errors import InputDataError
from frontal3d.pipeline.annotate import track_colour_bgr

__all__ = ["BirdseyeView", "TrailBuffer"]


@dataclass
class TrailBuffer:
    """The recent positions ``(t_s, x_lat_m, z_long_m)`` of each track.

    Parameters
    ----------
    window_s : float, default 3.0
        Positions older than this (s) before the newest time are dropped.
    """

    window_s: float = 3.0
    _trails: dict[int, deque] = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        if not (np.isfinite(self.window_s) and self.window_s > 0):
            raise InputDataError(f"window_s: expected a positive duration in s, got {self.window_s!r}")

    def push(self, t_s: float, track_ids: ArrayLike, x_lat_m: ArrayLike, z_long_m: ArrayLike) -> None:
        """Add one frame's positions (camera frame, m) and forget what left the window."""
        ids = np.asarray(track_ids, dtype=np.int64).reshape(-1)
        xs = np.asarray(x_lat_m, dtype=float).reshape(-1)
        zs = np.asarray(z_long_m, dtype=float).reshape(-1)
        for t, x, z in zip(ids, xs, zs, strict=True):
            self._trails.setdefault(int(t), deque()).append((float(t_s), float(x), float(z)))
        old = float(t_s) - self.window_s
        for tid in list(self._trails):
            d = self._trails[tid]
            while d and d[0][0] < old:
                d.popleft()
            if not d:
                del self._trails[tid]

    def drop(self, track_ids: Iterable[int]) -> None:
        """Forget ended tracks."""
        for t in track_ids:
            self._trails.pop(int(t), None)

    def trails(self) -> dict[int, NDArray[np.float64]]:
        """``{track_id: (n, 3) array of (t_s, x_lat_m, z_long_m)}``, oldest first."""
        return {t: np.array(d, dtype=float) for t, d in self._trails.items()}


@dataclass(frozen=True)
class BirdseyeView:
    """Geometry and drawing of a bird's-eye panel.

    Parameters
    ----------
    width_px, height_px : int
        Panel size (px).
    x_range_m : (float, float), default (-20, 20)
        Lateral extent shown (m, camera x, right positive).
    z_max_m : float, default 60
        Longitudinal extent shown ahead of the camera (m).
    grid_m : float, default 10
        Spacing of the grid lines (m), labelled along the left edge.
    """

    width_px: int = 200
    height_px: int = 240
    x_range_m: tuple[float, float] = (-20.0, 20.0)
    z_max_m: float = 60.0
    grid_m: float = 10.0

    def __post_init__(self) -> None:
        if self.width_px < 40 or self.height_px < 40:
            raise InputDataError(f"BirdseyeView: panel of {self.width_px}x{self.height_px} px is too small")
        if not self.x_range_m[0] < self.x_range_m[1] or not self.z_max_m > 0 or not self.grid_m > 0:
            raise InputDataError(
                f"BirdseyeView: expected x_range_m increasing, z_max_m > 0, grid_m > 0, got "
                f"{self.x_range_m}, {self.z_max_m}, {self.grid_m}"
            )

    @property
    def _margin(self) -> int:
        return 12

    @property
    def scale_px_per_m(self) -> float:
        """Pixels per metre (the same along both axes)."""
        m = self._margin
        sx = (self.width_px - 1) / (self.x_range_m[1] - self.x_range_m[0])
        sz = (self.height_px - 1 - m) / self.z_max_m
        return float(min(sx, sz))

    def to_px(self, x_lat_m: ArrayLike, z_long_m: ArrayLike) -> NDArray[np.float64]:
        """Panel pixels ``(col, row)`` of road points; ego at the bottom centre.

        Parameters
        ----------
        x_lat_m, z_long_m : array_like, shape (...)
            Lateral and longitudinal position (m, camera frame).

        Returns
        -------
        numpy.ndarray, shape (..., 2)
        """
        s = self.scale_px_per_m
        x = np.asarray(x_lat_m, dtype=float)
        z = np.asarray(z_long_m, dtype=float)
        x0 = 0.5 * (self.x_range_m[0] + self.x_range_m[1])
        col = 0.5 * (self.width_px - 1) + (x - x0) * s
        row = (self.height_px - 1 - self._margin) - z * s
        return np.stack(np.broadcast_arrays(col, row), axis=-1)

    def background(self) -> NDArray[np.uint8]:
        """The empty panel: dark background, metric grid with labels, ego marker (BGR)."""
        img = np.full((self.height_px, self.width_px, 3), 28, np.uint8)
        grid = (70, 70, 70)
        lo, hi = self.x_range_m
        xs = np.arange(np.ceil(lo / self.grid_m), np.floor(hi / self.grid_m) + 1)
        for gx in xs * self.grid_m:
            c = self.to_px(gx, 0.0)[0]
            top = self.to_px(gx, self.z_max_m)[1]
            cv2.line(img, (round(c), round(top)), (round(c), self.height_px - 1), grid, 1)
        for gz in np.arange(self.grid_m, self.z_max_m + 1e-9, self.grid_m):
            r = self.to_px(0.0, gz)[1]
            cv2.line(img, (0, round(r)), (self.width_px - 1, round(r)), grid, 1)
            cv2.putText(img, f"{gz:g} m", (2, round(r) - 2), cv2.FONT_HERSHEY_SIMPLEX, 0.3,
                        (150, 150, 150), 1, cv2.LINE_AA)  # fmt: skip
        ego = self.to_px(0.0, 0.0)
        ex, ey = round(ego[0]), round(ego[1])
        tri = np.array([[ex, ey - 7], [ex - 5, ey + 4], [ex + 5, ey + 4]], np.int32)
        cv2.fillPoly(img, [tri], (255, 255, 255), cv2.LINE_AA)
        return img

    def draw_lane(self, img: NDArray[np.uint8], half_width_m: float) -> NDArray[np.uint8]:
        """Dashed lines at ``x = ±half_width_m`` (m): the host's lane, in place on ``img``."""
        for x in (-half_width_m, half_width_m):
            for z0 in np.arange(0.0, self.z_max_m, 4.0):
                a, b = self.to_px(x, z0), self.to_px(x, min(z0 + 2.0, self.z_max_m))
                cv2.line(img, (round(a[0]), round(a[1])), (round(b[0]), round(b[1])), (110, 110, 110), 1)
        return img

    def render(
        self,
        trails: Mapping[int, NDArray[np.float64]],
        *,
        current: Mapping[int, tuple[float, float]] | None = None,
        background: NDArray[np.uint8] | None = None,
        z_intervals: Mapping[int, tuple[float, float]] | None = None,
        notes: Mapping[int, str] | None = None,
    ) -> NDArray[np.uint8]:
        """Draw trails and current positions on a copy of the background.

        Parameters
        ----------
        trails : mapping of int to numpy.ndarray, shape (n, 3)
            ``(t_s, x_lat_m, z_long_m)`` per track, oldest first (:meth:`TrailBuffer.trails`).
        current : mapping of int to (float, float), optional, keyword-only
            ``(x_lat_m, z_long_m)`` of the tracks estimated in this frame (drawn as dots with
            their id); default the last trail point of every track.
        background : numpy.ndarray, optional, keyword-only
            A cached :meth:`background`.
        z_intervals : mapping of int to (float, float), optional, keyword-only
            ``(z_lo_m, z_hi_m)`` per current track: drawn as a bar along ``z`` through its dot
            (clipped to the panel; an infinite upper end runs to the top).
        notes : mapping of int to str, optional, keyword-only
            Text drawn after a current track's id (e.g. ``"3.1 s"``).

        Returns
        -------
        numpy.ndarray of uint8, shape (height_px, width_px, 3)
        """
        img = (self.background() if background is None else background).copy()
        for tid, tr in trails.items():
            if tr.shape[0] >= 2:
                pts = np.round(self.to_px(tr[:, 1], tr[:, 2])).astype(np.int32)
                cv2.polylines(img, [pts], False, track_colour_bgr(tid), 1, cv2.LINE_AA)
        if current is None:
            current = {t: (float(tr[-1, 1]), float(tr[-1, 2])) for t, tr in trails.items() if tr.size}
        for tid, (x, z) in current.items():
            c, r = self.to_px(x, z)
            if not (np.isfinite(c) and np.isfinite(r)):
                continue
            if 0 <= c < self.width_px and 0 <= r < self.height_px:
                p = (round(c), round(r))
                if z_intervals is not None and tid in z_intervals:
                    lo, hi = z_intervals[tid]
                    if np.isfinite(lo) and not np.isnan(hi):
                        r_lo = self.to_px(x, max(lo, 0.0))[1]
                        r_hi = self.to_px(x, min(hi, self.z_max_m))[1]
                        cv2.line(img, (p[0], round(r_lo)), (p[0], round(r_hi)), track_colour_bgr(tid), 1)
                cv2.circle(img, p, 3, track_colour_bgr(tid), -1, cv2.LINE_AA)
                text = f"{tid} {notes[tid]}" if notes is not None and tid in notes else str(tid)
                cv2.putText(img, text, (p[0] + 4, p[1] - 3), cv2.FONT_HERSHEY_SIMPLEX, 0.3,
                            (230, 230, 230), 1, cv2.LINE_AA)  # fmt: skip
        return img
