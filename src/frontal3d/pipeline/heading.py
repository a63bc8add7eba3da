"""Causal heading of each tracked vehicle, for placing its nearest footprint point.

The estimator's lateral output is the box's bottom-centre column at the estimated depth; for an
oblique vehicle the footprint point nearest the camera is a corner up to half a width away from it.
With the vehicle's heading (the axis of its length, in the camera frame) the footprint is placed
from the box's side columns and the estimated depth (:mod:`frontal3d.models.footprint`). The
heading is not in one box; :class:`HeadingEstimator` takes it from the frames seen so far:

1. **moving**: the track's estimated positions, moved into one world frame by the camera poses
   integrated from the ego-motion input ``u``, fitted by a straight line over the last
   :attr:`HeadingConfig.window_frames`; a vehicle whose ground speed is at least
   :attr:`HeadingConfig.min_speed_mps` and :attr:`HeadingConfig.min_speed_sigmas` times its
   standard error heads along its velocity;
2. **parked**: one rigid footprint in the world seen from many camera poses. For each candidate
   world heading (a grid over ``[0, π)``) the footprint is placed in every frame so far (class size,
   the estimated depth) and moved into the world; at the true heading the placed centres coincide.
   The heading of least spread is taken when it is *converged*: at least
   :attr:`HeadingConfig.min_views` frames, world bearings to the vehicle spanning at least
   :attr:`HeadingConfig.min_span_rad`, the centres' RMS spread, in units of their expected error, at most
   :attr:`HeadingConfig.max_spread` (a parked vehicle) and every heading farther than
   :attr:`HeadingConfig.separation_rad` from the best one worse by at least
   :attr:`HeadingConfig.min_contrast` in normalised cost (one clear minimum);
3. otherwise (too few views, too small a change of view, no ego-motion: the velocity is then
   relative and a parked car would look like one driving along the camera axis) the heading is not
   observable and the caller keeps the bottom centre.

Everything is causal: a row uses the frames up to its own. Frames: the world is the camera frame
of the first frame the estimator saw, x right, z forward (m), headings from the z axis towards x.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from frontal3d.errors import InputDataError
from frontal3d.models.footprint import footprint_corners_xz

__all__ = ["HEADING_SOURCES", "HeadingConfig", "HeadingEstimator"]

#: Codes of :meth:`HeadingEstimator.headings` (index -> name), as written in ``tracks.csv``.
HEADING_SOURCES = ("", "motion", "parallax")


@dataclass(frozen=True)
class HeadingConfig:
    """Thresholds of :class:`HeadingEstimator` (units in the names).

    Attributes
    ----------
    window_frames : int
        Frames of the straight-line fit of a moving vehicle's world positions; a track seen in fewer
        frames has no motion heading. Default 10.
    min_speed_mps : float
        Least ground speed of a moving vehicle (m/s). Default 2.5.
    min_speed_sigmas : float
        Least ratio of the speed to its standard error. Default 4.
    min_views : int
        Least frames of a parked vehicle's fit. Default 5.
    max_views : int
        The fit uses at most the last this many frames. Default 80.
    min_span_rad : float
        Least span of the world bearings to a parked vehicle over its frames (rad). Default 0.0175 (1°).
    max_spread : float
        Largest RMS spread of the placed world centres at the best heading, in units of their
        expected error (``depth_rel_std`` of the depth along the ray, 5 cm across). Default 2.
    separation_rad : float
        Headings this far from the best one (mod π) are its rivals (rad). Default 0.44 (25°).
    min_contrast : float
        Least excess of the rivals' normalised cost over the best one's. Default 2 (with the heading prior).
    depth_rel_std : float
        Relative std of the estimated depth, the scale of a placed centre's error along its ray.
        Default 0.03.
    size_std_m : float
        Error of the class size at a corner (m), added to each column's std in the parked fit.
        Default 0.15.
    road_prior_std_rad : float
        Prior std of a parked vehicle's heading around the camera's (rad): parked and moving
        vehicles mostly line up with the road the camera drives on. It breaks the mirror
        ambiguity about the line of sight (a box seen from one side fits two headings) early,
        before the parallax does. Default 0.5 (29°).
    grid_deg : float
        Step of the coarse heading grid (deg); the best heading is refined to a quarter of it.
        Default 6.
    fit_views : int
        The parked fit uses at most this many of the frames, spread over them. Default 20.
    refit_frames : int
        A converged parked heading is refitted every this many frames. Default 5.
    max_mismatch_m : float
        A box whose two columns place the footprint's centre farther apart than this (m) keeps its
        bottom centre (the class size does not fit the box at that heading). Default 0.5.
    end_on_rad : float
        A vehicle whose length axis is within this angle of its line of sight (rad) is seen end on:
        which corners make the box's columns then flips with a small heading error (at 40 m a van's
        placed point moves by 1 m for 1.5°), so the shift from the bottom centre is scaled by the
        angle over this one. Default 0.1 (6°).
    """

    window_frames: int = 10
    min_speed_mps: float = 2.5
    min_speed_sigmas: float = 4.0
    min_views: int = 5
    max_views: int = 80
    min_span_rad: float = 0.0175
    max_spread: float = 2.0
    separation_rad: float = 0.44
    min_contrast: float = 2.0
    depth_rel_std: float = 0.03
    size_std_m: float = 0.15
    road_prior_std_rad: float = 0.5
    grid_deg: float = 6.0
    fit_views: int = 20
    refit_frames: int = 5
    max_mismatch_m: float = 0.5
    end_on_rad: float = 0.1

    def __post_init__(self) -> None:
        if self.window_frames < 3 or self.min_views < 2 or self.max_views < self.min_views:
            raise InputDataError(
                f"heading: expected window_frames >= 3 and 2 <= min_views <= max_views, got "
                f"{self.window_frames}, {self.min_views}, {self.max_views}"
            )
        if not (0 < self.grid_deg <= 30):
            raise InputDataError(f"heading grid_deg: expected 0 < step <= 30 deg, got {self.grid_deg!r}")


def _camera_to_world(pose: NDArray, x: NDArray, z: NDArray) -> NDArray:
    """Camera-frame ground points ``(x, z)`` of poses ``(K, 3) = [px, pz, θ]`` into the world ``(K, 2)``."""
    c, s = np.cos(pose[:, 2]), np.sin(pose[:, 2])
    return np.stack([pose[:, 0] + x * c + z * s, pose[:, 1] - x * s + z * c], axis=-1)


def _axis_angle(a: NDArray) -> NDArray:
    """Angles between axes (mod π), in ``(−π/2, π/2]``."""
    return np.angle(np.exp(2j * np.asarray(a))) / 2


def _fit_centre(
    centre: NDArray, heading: NDArray, width_m: float, length_m: float, pose: NDArray, sl: NDArray,
    sr: NDArray, z: NDArray, *, column_std: float, size_std_m: float, depth_rel_std: float,
) -> tuple[NDArray, NDArray]:
    """One Gauss-Newton step of a static footprint's world centre per candidate heading.

    For each world ``heading`` (M,) the corners that make each frame's left and right columns and
    its bottom row are taken at ``centre`` (M, 2); with them every constraint is linear in the
    centre: each side column's ray passes through its corner (residual: the corner's distance from
    the ray, std ``column_std · z + size_std_m``), the lowest corner lies at the estimated depth
    ``z`` (std ``depth_rel_std · z``). Returns the least-squares centres (M, 2) and the normalised
    cost (M,) of the residuals at them, with the corners re-chosen there.
    """
    c, s = np.cos(pose[:, 2]), np.sin(pose[:, 2])  # (K,)
    off = footprint_corners_xz(heading, width_m, length_m)  # (M, 4, 2) world offsets

    def cam(cen: NDArray) -> tuple[NDArray, NDArray, NDArray]:
        d = cen[:, None, None, :] + off[:, None] - pose[None, :, None, :2]  # (M, K, 4, 2)
        x = c[:, None] * d[..., 0] - s[:, None] * d[..., 1]
        return d, x, s[:, None] * d[..., 0] + c[:, None] * d[..., 1]

    def rows(cen: NDArray) -> tuple[NDArray, NDArray, NDArray]:
        d, x, zz = cam(cen)
        ratio = x / np.where(zz > 1e-3, zz, 1e-3)
        pick = [np.argmin(ratio, axis=-1), np.argmax(ratio, axis=-1), np.argmin(zz, axis=-1)]  # (M, K)
        a_rows, b_rows, sd_rows = [], [], []
        for kind, j in enumerate(pick):
            dj = np.take_along_axis(d, j[..., None, None], axis=2)[:, :, 0]  # (M, K, 2): corner - camera
            zj = np.take_along_axis(zz, j[..., None], axis=2)[..., 0]
            oj = dj - cen[:, None, :]  # corner offset minus camera position
            if kind < 2:
                sk = sl if kind == 0 else sr
                n = np.sqrt(1.0 + sk**2)
                a = np.stack([(c - sk * s) / n, (-s - sk * c) / n], axis=-1)  # (K, 2)
                a = np.broadcast_to(a, oj.shape)
                b = -(a * oj).sum(axis=-1)
                sd = column_std * np.abs(zj) + size_std_m
            else:
                a = np.broadcast_to(np.stack([s, c], axis=-1), oj.shape)
                b = z[None, :] - (a * oj).sum(axis=-1)
                sd = np.broadcast_to(depth_rel_std * z, b.shape)
            a_rows.append(a), b_rows.append(b), sd_rows.append(sd)
        return np.concatenate(a_rows, axis=1), np.concatenate(b_rows, axis=1), np.concatenate(sd_rows, axis=1)

    a, b, sd = rows(centre)
    w = 1.0 / sd**2
    ata = np.einsum("mki,mk,mkj->mij", a, w, a) + 1e-9 * np.eye(2)
    atb = np.einsum("mki,mk,mk->mi", a, w, b)
    new = np.linalg.solve(ata, atb[..., None])[..., 0]
    a, b, sd = rows(new)
    cost = ((np.einsum("mki,mi->mk", a, new) - b) ** 2 / sd**2).sum(axis=1)
    return new, cost


class _History:
    """One track's frames: pose, side columns, estimated point (growing lists, trimmed)."""

    __slots__ = ("fit", "frame", "pose", "sl", "sr", "x", "z")

    def __init__(self) -> None:
        self.frame: list[int] = []
        self.pose: list[NDArray] = []
        self.sl: list[float] = []
        self.sr: list[float] = []
        self.x: list[float] = []
        self.z: list[float] = []
        self.fit: tuple[float, int] | None = None  # the last converged parked heading and its frame

    def add(self, frame: int, pose: NDArray, sl: float, sr: float, x: float, z: float, keep: int) -> None:
        for name, v in (("frame", frame), ("pose", pose), ("sl", sl), ("sr", sr), ("x", x), ("z", z)):
            lst = getattr(self, name)
            lst.append(v)
            del lst[:-keep]


class HeadingEstimator:
    """Per-track causal heading from motion or from the parallax of a parked vehicle (module docstring).

    Parameters
    ----------
    dt_s : float
        Frame interval (s), the ego-motion input's integration step.
    column_std : float
        Std of a box side's normalised column (``σ_px / fx``). Default 0.004 (1.5 px at 360 px).
    config : HeadingConfig, optional
    """

    def __init__(
        self, *, dt_s: float, column_std: float = 0.004, config: HeadingConfig | None = None
    ) -> None:
        self.dt_s = float(dt_s)
        self.column_std = float(column_std)
        self.config = config or HeadingConfig()
        self.pose = np.zeros(3)  # [px, pz, θ] of the current frame's camera in the world
        self._frame = -1
        self._u_prev: NDArray | None = None
        self._moved = False  # any non-zero ego-motion so far (else headings are relative)
        self._tracks: dict[int, _History] = {}
        #: Per track, why its parallax heading was not taken in its last frame ("" if it was).
        self.why_not: dict[int, str] = {}
        step = np.deg2rad(self.config.grid_deg)
        self._grid = np.arange(0.0, np.pi, step)

    def advance(self, frame_index: int, u: ArrayLike) -> None:
        """Move the camera pose to ``frame_index``: ``u`` is the motion from this frame to the next."""
        u = np.asarray(u, dtype=float).reshape(-1)
        if self._frame >= 0 and self._u_prev is not None:
            for _ in range(max(frame_index - self._frame, 0)):
                v, w_y = self._u_prev[[0, 2]], self._u_prev[4]
                c, s = np.cos(self.pose[2]), np.sin(self.pose[2])
                dx, dz = v * self.dt_s
                self.pose = self.pose + np.array([dx * c + dz * s, -dx * s + dz * c, w_y * self.dt_s])
        self._frame = frame_index
        self._u_prev = u
        self._moved |= bool(np.any(u[:6] != 0))

    def record(
        self, track_ids: ArrayLike, s_left: ArrayLike, s_right: ArrayLike, x_m: ArrayLike, z_m: ArrayLike
    ) -> None:
        """Record the current frame's observations: side columns (normalised) and estimated point (m)."""
        keep = self.config.max_views
        for t, sl, sr, x, z in zip(np.asarray(track_ids).reshape(-1), np.asarray(s_left).reshape(-1),
                                   np.asarray(s_right).reshape(-1), np.asarray(x_m).reshape(-1),
                                   np.asarray(z_m).reshape(-1), strict=True):  # fmt: skip
            if not (np.isfinite(x) and np.isfinite(z)):
                continue
            self._tracks.setdefault(int(t), _History()).add(self._frame, self.pose.copy(), float(sl),
                                                             float(sr), float(x), float(z), keep)  # fmt: skip

    def remove(self, track_ids: ArrayLike) -> None:
        """Forget ended tracks."""
        for t in np.asarray(track_ids).reshape(-1):
            self._tracks.pop(int(t), None)

    def headings(
        self, track_ids: ArrayLike, width_m: ArrayLike, length_m: ArrayLike
    ) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
        """Heading of each track in the current camera frame (rad, mod π) and its source.

        Returns
        -------
        heading_rad : numpy.ndarray, shape (N,)
            NaN where it is not observable.
        source : numpy.ndarray of int, shape (N,)
            Index into :data:`HEADING_SOURCES`: 0 none, 1 motion, 2 parallax.
        """
        ids = np.asarray(track_ids).reshape(-1)
        w = np.broadcast_to(np.asarray(width_m, dtype=float), ids.shape)
        l_ = np.broadcast_to(np.asarray(length_m, dtype=float), ids.shape)
        out = np.full(ids.size, np.nan)
        src = np.zeros(ids.size, dtype=np.int64)
        if not self._moved:
            return out, src
        for i, t in enumerate(ids):
            h = self._tracks.get(int(t))
            if h is None or not h.frame or h.frame[-1] != self._frame:
                continue
            phi = self._motion_heading(h)
            if np.isfinite(phi):
                src[i] = 1
                h.fit = None
            else:
                if h.fit is not None and self._frame - h.fit[1] < self.config.refit_frames:
                    phi = h.fit[0]  # a converged parked heading, refitted every refit_frames
                else:
                    phi, self.why_not[int(t)] = self._parallax_heading(h, float(w[i]), float(l_[i]))
                    h.fit = (phi, self._frame) if np.isfinite(phi) else None
                src[i] = 2 if np.isfinite(phi) else 0
            out[i] = np.mod(phi - self.pose[2], np.pi) if np.isfinite(phi) else np.nan
        return out, src

    def _motion_heading(self, h: _History) -> float:
        """World heading of a clearly moving vehicle (its velocity's), NaN otherwise."""
        c = self.config
        n = c.window_frames
        if len(h.frame) < n:
            return np.nan
        pose = np.array(h.pose[-n:])
        p = _camera_to_world(pose, np.array(h.x[-n:]), np.array(h.z[-n:]))
        t = (np.array(h.frame[-n:]) - h.frame[-1]) * self.dt_s
        tc = t - t.mean()
        stt = float(tc @ tc)
        if stt <= 0:
            return np.nan
        vel = (tc @ (p - p.mean(axis=0))) / stt
        res = p - p.mean(axis=0) - tc[:, None] * vel
        sigma2 = float((res**2).sum()) / max(2 * n - 4, 1)
        se = np.sqrt(sigma2 / stt)
        speed = float(np.hypot(*vel))
        if speed < c.min_speed_mps or speed < c.min_speed_sigmas * se:
            return np.nan
        return float(np.arctan2(vel[0], vel[1]))

    def _parallax_heading(self, h: _History, width_m: float, length_m: float) -> tuple[float, str]:
        """World heading of a parked vehicle from its footprint seen from many poses, NaN if not converged.

        Returns the heading and, when NaN, the test it failed.
        """
        c = self.config
        sl, sr = np.array(h.sl), np.array(h.sr)
        use = np.isfinite(sl) & np.isfinite(sr)
        if use.sum() < c.min_views:
            return np.nan, "views"
        pose = np.array(h.pose)[use]
        sl, sr, z = sl[use], sr[use], np.array(h.z)[use]
        # world bearings of the rays to the vehicle: their span is the change of view
        s_mid = 0.5 * (sl + sr)
        bearing = pose[:, 2] + np.arctan(s_mid)
        if np.ptp(np.unwrap(bearing)) < c.min_span_rad:
            return np.nan, "span"
        if z.size > c.fit_views:  # views spread over the history, the latest among them
            keep = np.unique(np.round(np.linspace(0, z.size - 1, c.fit_views)).astype(np.int64))
            pose, sl, sr, z = pose[keep], sl[keep], sr[keep], z[keep]
        k = z.size

        def profile(grid: NDArray) -> tuple[NDArray, NDArray]:
            """Cost of the data and with the heading prior, per world heading of ``grid``."""
            m = grid.size
            # a first centre per heading: the footprint placed in each frame at its depth, averaged
            psi = grid[None, :] - pose[:, 2, None]  # (K, M) camera-frame headings
            rel = footprint_corners_xz(psi.ravel(), width_m, length_m).reshape(k, m, 4, 2)
            dx, dz = rel[..., 0], rel[..., 1]
            zc = z[:, None] - dz.min(axis=-1)
            zk = zc[..., None] + dz
            xc = 0.5 * (np.max(sl[:, None, None] * zk - dx, axis=-1)
                        + np.min(sr[:, None, None] * zk - dx, axis=-1))  # fmt: skip
            cth, sth = np.cos(pose[:, 2])[:, None], np.sin(pose[:, 2])[:, None]
            centre = np.stack([(pose[:, 0, None] + xc * cth + zc * sth).mean(axis=0),
                               (pose[:, 1, None] - xc * sth + zc * cth).mean(axis=0)], axis=-1)  # (M, 2)
            data = np.zeros(m)
            for _ in range(2):  # which corners make the columns and the bottom row depends on the centre
                centre, data = _fit_centre(centre, grid, width_m, length_m, pose, sl, sr, z,
                                           column_std=self.column_std, size_std_m=c.size_std_m,
                                           depth_rel_std=c.depth_rel_std)  # fmt: skip
            # vehicles mostly line up with the road: a broad prior around the camera's own heading
            return data, data + (_axis_angle(grid - self.pose[2]) / c.road_prior_std_rad) ** 2

        data, cost = profile(self._grid)
        j = int(np.argmin(cost))
        rivals = np.abs(_axis_angle(self._grid - self._grid[j])) > c.separation_rad
        step = self._grid[1] - self._grid[0]
        fine = self._grid[j] + np.linspace(-step, step, 9)  # the best coarse heading refined
        data_f, cost_f = profile(fine)
        jf = int(np.argmin(cost_f))
        spread = float(np.sqrt(data_f[jf] / max(3 * k - 3, 1)))  # RMS normalised residual at the best
        if spread > c.max_spread or not rivals.any():
            return np.nan, "spread"
        if cost[rivals].min() - cost_f[jf] < c.min_contrast:
            return np.nan, "contrast"
        return float(np.mod(fine[jf], np.pi)), ""
