"""A synthetic drive with exact ground truth: a host car with a forward camera, vehicles ahead.

Everything is closed form, so every number of the ground truth is exact (to float rounding and a
Gauss-Legendre quadrature of the road centreline that is exact to ~1e-13 m):

* **Road.** A centreline (the centre of the host's lane) given by a piecewise-linear curvature
  profile ``kappa(s)`` over arc length ``s`` (straights, clothoid transitions, circular arcs), so the
  heading ``phi(s)`` is piecewise quadratic. Lanes are offsets ``d`` from it (positive to the left).
* **Vehicles** (the host included) move in road coordinates ``(s(t), d(t))``: a speed with smooth
  (raised-cosine) changes, lane changes as smooth lateral steps, swerves as a sine under a smooth
  envelope. Position ``c(s) + d n(s)``, heading ``phi(s) + atan2(d', s' (1 - kappa d))`` (an
  oncoming vehicle has ``s' < 0``).
* **Camera.** Rigidly mounted on the host, ``forward_offset_m`` ahead of its reference point on
  the lane, ``height_m`` above the flat road, pitched down by ``pitch_rad``; pinhole intrinsics.

World frame: x east, y north, z up (m). Vehicle frame: x forward, y left, z up; the reference point
of a vehicle is the centre of its footprint (the host: the point on its path the camera is mounted
``forward_offset_m`` ahead of). Camera frame (DESIGN.md §1): x right, y down, z forward.

Ground truth per frame and vehicle (:class:`Drive`): the contact point a camera sees -- the
midpoint of the footprint edge nearest the camera (``near``; for a car ahead its rear face, for an
oncoming one its front), its depth ``z`` and lateral offset ``x`` -- the footprint centre, the 3-D
box corners and their projection. Ego-motion: the camera twist in the camera frame, exact.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike, NDArray

from frontal3d.camera import CameraIntrinsics
from frontal3d.egomotion import EgoMotion
from frontal3d.errors import InputDataError
from frontal3d.models.cuboid import lowest_corner, near_edge_midpoint

__all__ = [
    "NEAR_PLANE_M",
    "LANE_WIDTH_M",
    "VEHICLE_KINDS",
    "Road",
    "Ramp",
    "Weave",
    "Motion",
    "CameraRig",
    "VehicleSpec",
    "DriveScenario",
    "Drive",
    "default_scenario",
    "simulate_drive",
    "box_corners_local",
    "CURLY_VEHICLE_ID",
]

#: Points closer than this to the camera plane (m) are cut off (projection, drawing).
NEAR_PLANE_M = 0.3
#: Lane width of the default road (m).
LANE_WIDTH_M = 3.6
#: Vehicle kinds and their class names (the estimator's height priors are keyed by them).
VEHICLE_KINDS = ("car", "van", "truck")
#: Id of the paper's case in :func:`default_scenario`: the oncoming car with the swerving manoeuvre.
CURLY_VEHICLE_ID = 6

# 16-point Gauss-Legendre rule on [0, 1] (exact for polynomials of degree 31).
_GL_X, _GL_W = np.polynomial.legendre.leggauss(16)
_GL_X = 0.5 * (_GL_X + 1.0)
_GL_W = 0.5 * _GL_W


# ====================================================================== smooth primitives
def _ramp(x: NDArray) -> NDArray:
    """Raised-cosine step: 0 for x <= 0, (1 - cos(pi x)) / 2 on [0, 1], 1 for x >= 1."""
    xc = np.clip(x, 0.0, 1.0)
    return 0.5 * (1.0 - np.cos(np.pi * xc))


def _ramp_rate(x: NDArray) -> NDArray:
    """d/dx of :func:`_ramp`."""
    return np.where((x > 0.0) & (x < 1.0), 0.5 * np.pi * np.sin(np.pi * np.clip(x, 0.0, 1.0)), 0.0)


def _ramp_integral(x: NDArray) -> NDArray:
    """Integral of :func:`_ramp` from -inf to x."""
    xc = np.clip(x, 0.0, 1.0)
    inner = 0.5 * (xc - np.sin(np.pi * xc) / np.pi)
    return inner + np.maximum(x - 1.0, 0.0)


@dataclass(frozen=True)
class Ramp:
    """A smooth (raised-cosine) change by ``delta`` over ``[t0_s, t0_s + duration_s]``.

    Parameters
    ----------
    t0_s : float
        Start of the change (s).
    duration_s : float
        Its duration (s), > 0.
    delta : float
        The total change (m/s for a speed, m for a lateral offset).
    """

    t0_s: float
    duration_s: float
    delta: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.duration_s) and self.duration_s > 0):
            raise InputDataError(f"Ramp.duration_s: expected a duration > 0 s, got {self.duration_s!r}")

    def value(self, t_s: NDArray) -> NDArray:
        """The change accumulated by time ``t_s``."""
        return self.delta * _ramp((np.asarray(t_s, float) - self.t0_s) / self.duration_s)

    def rate(self, t_s: NDArray) -> NDArray:
        """Its time derivative (per s)."""
        x = (np.asarray(t_s, float) - self.t0_s) / self.duration_s
        return self.delta / self.duration_s * _ramp_rate(x)

    def integral(self, t_s: NDArray) -> NDArray:
        """Integral of :meth:`value` from 0 to ``t_s`` (unit times s)."""
        x = (np.asarray(t_s, float) - self.t0_s) / self.duration_s
        x0 = -self.t0_s / self.duration_s
        return self.delta * self.duration_s * (_ramp_integral(x) - _ramp_integral(np.asarray(x0)))


@dataclass(frozen=True)
class Weave:
    """A lateral swerve ``A env(t) sin(2 pi (t - t0) / period)`` (m).

    The envelope rises smoothly from 0 to 1 over ``ramp_s`` after ``t0_s`` and falls back to 0
    over the ``ramp_s`` before ``t1_s``.

    Parameters
    ----------
    t0_s, t1_s : float
        Start and end of the swerve (s), ``t1_s - t0_s >= 2 ramp_s``.
    amplitude_m : float
        Lateral amplitude (m).
    period_s : float
        Period of one left-right cycle (s), > 0.
    ramp_s : float
        Rise and fall time of the envelope (s), > 0.
    """

    t0_s: float
    t1_s: float
    amplitude_m: float
    period_s: float
    ramp_s: float = 1.0

    def __post_init__(self) -> None:
        if not (self.period_s > 0 and self.ramp_s > 0 and self.t1_s - self.t0_s >= 2 * self.ramp_s):
            raise InputDataError(
                f"Weave: expected period_s > 0, ramp_s > 0 and t1_s - t0_s >= 2 ramp_s, got "
                f"period {self.period_s!r} s, ramp {self.ramp_s!r} s over [{self.t0_s}, {self.t1_s}] s"
            )

    def _env(self, t: NDArray) -> tuple[NDArray, NDArray]:
        a = (t - self.t0_s) / self.ramp_s
        b = (t - (self.t1_s - self.ramp_s)) / self.ramp_s
        env = _ramp(a) - _ramp(b)
        denv = (_ramp_rate(a) - _ramp_rate(b)) / self.ramp_s
        return env, denv

    def value(self, t_s: NDArray) -> NDArray:
        """Lateral offset (m)."""
        t = np.asarray(t_s, float)
        env, _ = self._env(t)
        return self.amplitude_m * env * np.sin(2 * np.pi * (t - self.t0_s) / self.period_s)

    def rate(self, t_s: NDArray) -> NDArray:
        """Lateral speed (m/s)."""
        t = np.asarray(t_s, float)
        env, denv = self._env(t)
        w = 2 * np.pi / self.period_s
        ph = w * (t - self.t0_s)
        return self.amplitude_m * (denv * np.sin(ph) + env * w * np.cos(ph))


@dataclass(frozen=True)
class Motion:
    """A trajectory in road coordinates: arc length ``s(t)`` and lateral offset ``d(t)`` (m).

    Parameters
    ----------
    s0_m : float
        Arc length at ``t = 0`` (m).
    speed0_mps : float
        Speed along the road at ``t = 0`` (m/s); negative for a vehicle driving towards ``s = 0``
        (oncoming).
    speed_changes : tuple of Ramp
        Smooth speed changes (``delta`` in m/s).
    d0_m : float
        Lateral offset at ``t = 0`` (m, positive left of the centreline).
    lateral_moves : tuple of Ramp
        Lane changes (``delta`` in m).
    weaves : tuple of Weave
        Swerves.
    """

    s0_m: float
    speed0_mps: float
    speed_changes: tuple[Ramp, ...] = ()
    d0_m: float = 0.0
    lateral_moves: tuple[Ramp, ...] = ()
    weaves: tuple[Weave, ...] = ()

    def s(self, t_s: ArrayLike) -> NDArray[np.float64]:
        """Arc length (m) at ``t_s``."""
        t = np.asarray(t_s, float)
        out = self.s0_m + self.speed0_mps * t
        for r in self.speed_changes:
            out = out + r.integral(t)
        return out

    def s_rate(self, t_s: ArrayLike) -> NDArray[np.float64]:
        """Speed along the road ``ds/dt`` (m/s)."""
        t = np.asarray(t_s, float)
        out = np.full(t.shape, float(self.speed0_mps))
        for r in self.speed_changes:
            out = out + r.value(t)
        return out

    def d(self, t_s: ArrayLike) -> NDArray[np.float64]:
        """Lateral offset (m, left positive)."""
        t = np.asarray(t_s, float)
        out = np.full(t.shape, float(self.d0_m))
        for r in self.lateral_moves:
            out = out + r.value(t)
        for w in self.weaves:
            out = out + w.value(t)
        return out

    def d_rate(self, t_s: ArrayLike) -> NDArray[np.float64]:
        """Lateral speed ``dd/dt`` (m/s)."""
        t = np.asarray(t_s, float)
        out = np.zeros(t.shape)
        for r in self.lateral_moves:
            out = out + r.rate(t)
        for w in self.weaves:
            out = out + w.rate(t)
        return out


# ====================================================================== road
@dataclass(frozen=True)
class Road:
    """A road centreline with a piecewise-linear curvature profile, and its lanes.

    Parameters
    ----------
    knots_s_m : tuple of float
        Increasing arc lengths (m) at which the curvature is given; it is linear in between and
        constant outside.
    curvature_per_m : tuple of float
        Curvature at the knots (1/m, positive turning left).
    lane_centres_m : tuple of float
        Lateral offsets of the lane centres (m, left positive); the centreline is the host lane.
    lane_directions : tuple of int
        +1 for lanes driven towards increasing ``s``, -1 for oncoming lanes.
    lane_width_m : float
    heading0_rad : float
        Heading of the centreline at ``s = 0`` (rad, from east, counter-clockwise).
    """

    knots_s_m: tuple[float, ...] = (0.0, 1.0)
    curvature_per_m: tuple[float, ...] = (0.0, 0.0)
    lane_centres_m: tuple[float, ...] = (-LANE_WIDTH_M, 0.0, LANE_WIDTH_M)
    lane_directions: tuple[int, ...] = (1, 1, -1)
    lane_width_m: float = LANE_WIDTH_M
    heading0_rad: float = 0.0
    s_range_m: tuple[float, float] = (-600.0, 2400.0)
    _cell_m: float = field(default=4.0, repr=False)

    def __post_init__(self) -> None:
        k = np.asarray(self.knots_s_m, float)
        if k.ndim != 1 or k.size < 2 or np.any(np.diff(k) <= 0) or len(self.curvature_per_m) != k.size:
            raise InputDataError(
                f"Road: expected >= 2 increasing knots and one curvature per knot, got knots "
                f"{list(self.knots_s_m)} and curvatures {list(self.curvature_per_m)}"
            )
        if len(self.lane_centres_m) != len(self.lane_directions):
            raise InputDataError("Road: one direction per lane expected")

    @property
    def edges_m(self) -> tuple[float, float]:
        """Lateral offsets of the right and left road edges (m)."""
        half = 0.5 * self.lane_width_m
        return (min(self.lane_centres_m) - half, max(self.lane_centres_m) + half)

    # -- heading and curvature (closed form) ---------------------------------------------------
    @cached_property
    def _phi_offset(self) -> float:
        # heading at s = 0 must be heading0: integral of kappa from knot 0 to 0
        return float(self._kappa_int(np.asarray(0.0), base=0.0))

    def _kappa_int(self, s: NDArray, base: float) -> NDArray:
        k = np.asarray(self.knots_s_m, float)
        c = np.asarray(self.curvature_per_m, float)
        seg = 0.5 * (c[:-1] + c[1:]) * np.diff(k)
        cum = np.concatenate([[0.0], np.cumsum(seg)])
        s = np.asarray(s, float)
        i = np.clip(np.searchsorted(k, s, side="right") - 1, 0, k.size - 2)
        ds = s - k[i]
        slope = (c[i + 1] - c[i]) / (k[i + 1] - k[i])
        inside = base + cum[i] + c[i] * ds + 0.5 * slope * ds**2
        before = base + c[0] * (s - k[0])
        after = base + cum[-1] + c[-1] * (s - k[-1])
        return np.where(s < k[0], before, np.where(s > k[-1], after, inside))

    def curvature(self, s_m: ArrayLike) -> NDArray[np.float64]:
        """Curvature ``kappa(s)`` (1/m)."""
        s = np.asarray(s_m, float)
        return np.interp(s, np.asarray(self.knots_s_m, float), np.asarray(self.curvature_per_m, float))

    def heading(self, s_m: ArrayLike) -> NDArray[np.float64]:
        """Heading ``phi(s)`` of the centreline (rad)."""
        return self._kappa_int(np.asarray(s_m, float), base=self.heading0_rad - self._phi_offset)

    # -- position (Gauss-Legendre over short cells) ---------------------------------------------
    def _cell_integral(self, a: NDArray, b: NDArray) -> NDArray:
        """Integral of (cos phi, sin phi) from a to b, shape (..., 2)."""
        a = np.asarray(a, float)
        b = np.asarray(b, float)
        s = a[..., None] + (b - a)[..., None] * _GL_X
        ph = self.heading(s)
        w = (b - a)[..., None] * _GL_W
        return np.stack([np.sum(w * np.cos(ph), axis=-1), np.sum(w * np.sin(ph), axis=-1)], axis=-1)

    @cached_property
    def _table(self) -> tuple[NDArray, NDArray]:
        lo, hi = self.s_range_m
        grid = np.arange(lo, hi + self._cell_m, self._cell_m)
        cells = self._cell_integral(grid[:-1], grid[1:])
        cum = np.concatenate([np.zeros((1, 2)), np.cumsum(cells, axis=0)])
        # reference: c(0) = (0, 0)
        j0 = int(np.floor((0.0 - lo) / self._cell_m))
        c0 = cum[j0] + self._cell_integral(np.asarray(grid[j0]), np.asarray(0.0))
        return grid, cum - c0

    def centre(self, s_m: ArrayLike) -> NDArray[np.float64]:
        """Centreline point ``c(s)`` in the world plane (m), shape ``(..., 2)``."""
        s = np.asarray(s_m, float)
        grid, cum = self._table
        lo, hi = self.s_range_m
        if np.any(s < lo) or np.any(s > hi):
            raise InputDataError(f"s_m: expected arc lengths in [{lo}, {hi}] m, got [{s.min()}, {s.max()}]")
        j = np.clip(np.floor((s - lo) / self._cell_m).astype(np.int64), 0, grid.size - 2)
        return cum[j] + self._cell_integral(grid[j], s)

    def point(self, s_m: ArrayLike, d_m: ArrayLike) -> NDArray[np.float64]:
        """World-plane point at arc length ``s`` and lateral offset ``d`` (m), shape ``(..., 2)``."""
        s, d = np.broadcast_arrays(np.asarray(s_m, float), np.asarray(d_m, float))
        ph = self.heading(s)
        n = np.stack([-np.sin(ph), np.cos(ph)], axis=-1)
        return self.centre(s) + d[..., None] * n


# ====================================================================== camera and vehicles
@dataclass(frozen=True)
class CameraRig:
    """A forward camera on the host.

    Parameters
    ----------
    intrinsics : CameraIntrinsics
        Pinhole intrinsics of the rendered images (px).
    height_m : float
        Height of the optical centre above the road (m).
    pitch_rad : float
        Pitch, positive looking down (rad).
    forward_offset_m : float
        Distance of the camera ahead of the host's reference point on its path (m): on a curve the
        camera then moves sideways at ``yaw_rate * forward_offset_m``.
    """

    intrinsics: CameraIntrinsics
    height_m: float = 1.5
    pitch_rad: float = 0.02
    forward_offset_m: float = 1.6

    @property
    def R_vehicle_cam(self) -> NDArray[np.float64]:
        """Rotation camera -> host vehicle frame (columns: camera x, y, z in vehicle axes)."""
        c, s = math.cos(self.pitch_rad), math.sin(self.pitch_rad)
        return np.array([[0.0, -s, c], [-1.0, 0.0, 0.0], [0.0, -c, -s]])


@dataclass(frozen=True)
class VehicleSpec:
    """One vehicle of the scene.

    Parameters
    ----------
    vehicle_id : int
        Unique id (>= 1; the ground truth's ``track_id``).
    kind : {"car", "van", "truck"}
    length_m, width_m, height_m : float
        Size of its 3-D box (m).
    colour_bgr : tuple of 3 int
        Body colour.
    motion : Motion
        Trajectory of its footprint centre.
    name : str
        What it does in the scenario (for the report).
    """

    vehicle_id: int
    kind: str
    length_m: float
    width_m: float
    height_m: float
    colour_bgr: tuple[int, int, int]
    motion: Motion
    name: str = ""

    def __post_init__(self) -> None:
        if self.kind not in VEHICLE_KINDS:
            raise InputDataError(f"VehicleSpec.kind: expected one of {VEHICLE_KINDS}, got {self.kind!r}")
        if min(self.length_m, self.width_m, self.height_m) <= 0:
            raise InputDataError(f"VehicleSpec {self.vehicle_id}: sizes must be positive (m)")


@dataclass(frozen=True)
class DriveScenario:
    """A complete drive: road, host motion, camera, vehicles, frame times.

    Parameters
    ----------
    road : Road
    host : Motion
        The host's reference point; it keeps its lateral offset ``d0_m`` (no lane changes).
    camera : CameraRig
    vehicles : tuple of VehicleSpec
    fps : float
        Frame rate (Hz).
    duration_s : float
        Length of the drive (s); frame ``k`` is at ``k / fps``.
    seed : int
        The seed the variations of :func:`default_scenario` were drawn with.
    """

    road: Road
    host: Motion
    camera: CameraRig
    vehicles: tuple[VehicleSpec, ...]
    fps: float = 10.0
    duration_s: float = 30.0
    seed: int = 0

    def __post_init__(self) -> None:
        if self.host.lateral_moves or self.host.weaves:
            raise InputDataError("DriveScenario.host: the host keeps its lane (no lateral_moves or weaves)")
        if self.host.speed0_mps < 0:
            raise InputDataError(f"DriveScenario.host: expected speed >= 0 m/s, got {self.host.speed0_mps!r}")
        ids = [v.vehicle_id for v in self.vehicles]
        if len(set(ids)) != len(ids) or any(i < 1 for i in ids):
            raise InputDataError(f"vehicle ids must be unique and >= 1, got {ids}")
        if not (self.fps > 0 and self.duration_s > 0):
            raise InputDataError(f"fps and duration_s must be > 0, got {self.fps!r}, {self.duration_s!r}")

    @property
    def n_frames(self) -> int:
        """Frames of the drive."""
        return int(math.floor(self.duration_s * self.fps + 1e-9))

    @property
    def dt_s(self) -> float:
        """Frame interval (s)."""
        return 1.0 / self.fps


def box_corners_local(length_m: float, width_m: float, height_m: float) -> NDArray[np.float64]:
    """Corners of a vehicle box in its own frame (x forward, y left, z up; m), shape (8, 3).

    Corners 0-3 are the footprint (front-left, front-right, rear-right, rear-left), 4-7 the roof
    above them in the same order.
    """
    l, w = 0.5 * length_m, 0.5 * width_m
    foot = np.array([[l, w], [l, -w], [-l, -w], [-l, w]])
    return np.concatenate([np.c_[foot, np.zeros(4)], np.c_[foot, np.full(4, height_m)]])


# ====================================================================== the drive
@dataclass(frozen=True, eq=False)
class Drive:
    """The simulated drive: camera poses, ego-motion and per-frame ground truth.

    Attributes (``F`` frames, ``V`` vehicles; camera frame x right, y down, z forward, m)
    ------------------------------------------------------------------------------------
    scenario : DriveScenario
    t_s : numpy.ndarray, shape (F,)
        Frame times (s).
    host_s_m, host_d_m : numpy.ndarray, shape (F,)
        Host reference point in road coordinates.
    T_world_cam : numpy.ndarray, shape (F, 4, 4)
        Camera poses (camera -> world).
    ego : EgoMotion
        Exact camera twist; sample ``k`` is the twist at the middle of ``[t_k, t_k+1)`` (the
        interval's mean to second order), camera frame of that instant.
    R_cam_vehicle : numpy.ndarray, shape (F, V, 3, 3)
        Rotation vehicle -> camera frame.
    center_cam_m : numpy.ndarray, shape (F, V, 3)
        Footprint centre of each vehicle (its reference point) in the camera frame.
    near_cam_m : numpy.ndarray, shape (F, V, 3)
        Contact point: midpoint of the footprint edge nearest the camera.
    corners_cam_m : numpy.ndarray, shape (F, V, 8, 3)
        3-D box corners (:func:`box_corners_local` order).
    box_xyxy_px : numpy.ndarray, shape (F, V, 4)
        Bounding box of the projected 3-D box, cut at :data:`NEAR_PLANE_M`, not clipped to the
        image (NaN when no part is beyond the near plane).
    in_front : numpy.ndarray of bool, shape (F, V)
        Every corner is beyond the near plane.
    """

    scenario: DriveScenario
    t_s: NDArray[np.float64]
    host_s_m: NDArray[np.float64]
    host_d_m: NDArray[np.float64]
    T_world_cam: NDArray[np.float64]
    ego: EgoMotion
    R_cam_vehicle: NDArray[np.float64]
    center_cam_m: NDArray[np.float64]
    near_cam_m: NDArray[np.float64]
    corners_cam_m: NDArray[np.float64]
    box_xyxy_px: NDArray[np.float64]
    in_front: NDArray[np.bool_]

    @property
    def n_frames(self) -> int:
        """Frames."""
        return int(self.t_s.size)

    @property
    def intrinsics(self) -> CameraIntrinsics:
        """Camera intrinsics (px)."""
        return self.scenario.camera.intrinsics

    @property
    def camera_height_m(self) -> float:
        """Camera height above the road (m)."""
        return self.scenario.camera.height_m

    @property
    def pitch_rad(self) -> float:
        """Camera pitch, positive down (rad)."""
        return self.scenario.camera.pitch_rad

    @property
    def dt_s(self) -> float:
        """Frame interval (s)."""
        return self.scenario.dt_s

    @property
    def vehicles(self) -> tuple[VehicleSpec, ...]:
        """The vehicles, in the order of the ``V`` axis."""
        return self.scenario.vehicles

    @property
    def vehicle_ids(self) -> NDArray[np.int64]:
        """Vehicle ids, shape (V,)."""
        return np.array([v.vehicle_id for v in self.vehicles], dtype=np.int64)

    def clipped_box_xyxy_px(self) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
        """Projected 3-D boxes clipped to the image, and whether clipping changed them.

        Returns
        -------
        (numpy.ndarray, shape (F, V, 4), numpy.ndarray of bool, shape (F, V))
            Boxes in px (NaN when the box is not in the image at all) and the clipped flag (also
            True when part of the box is behind the near plane).
        """
        W, H = self.intrinsics.image_size
        b = self.box_xyxy_px
        lim = np.array([0.0, 0.0, W - 1.0, H - 1.0])
        with np.errstate(invalid="ignore"):
            c = np.clip(b, lim[[0, 1, 0, 1]], lim[[2, 3, 2, 3]])
            visible = (b[..., 2] > 0) & (b[..., 0] < W - 1) & (b[..., 3] > 0) & (b[..., 1] < H - 1)
            clipped = np.any(np.abs(c - b) > 1e-9, axis=-1) | ~self.in_front
        c[~visible] = np.nan
        return c, clipped | ~visible

    def truth_table(self) -> pd.DataFrame:
        """One row per frame and vehicle with any part in the image.

        Columns ``frame, t_s, track_id, type, length_m, width_m, height_m, x_near_m, y_near_m,
        z_near_m, x_center_m, y_center_m, z_center_m, x_low_m, z_low_m`` (the footprint corner of
        smallest depth, which the box's bottom row shows), ``near_u_px, near_v_px``, the projected box
        ``box_x1_px, box_y1_px, box_x2_px, box_y2_px`` clipped to the image and ``box_clipped``
        (it touched the border or reached behind the near plane).
        """
        clipped, flag = self.clipped_box_xyxy_px()
        F, V = self.in_front.shape
        vis = np.isfinite(clipped).all(axis=-1)
        fr, vi = np.nonzero(vis)
        near = self.near_cam_m[fr, vi]
        cen = self.center_cam_m[fr, vi]
        low = lowest_corner(self.corners_cam_m[fr, vi, :4])
        with np.errstate(invalid="ignore", divide="ignore"):
            uv = self.intrinsics.project(np.where(near[:, 2:3] > 0, near, 1.0), behind="nan")
        uv[near[:, 2] <= 0] = np.nan
        specs = self.vehicles
        b = clipped[fr, vi]
        return pd.DataFrame({
            "frame": fr.astype(np.int64), "t_s": self.t_s[fr], "track_id": self.vehicle_ids[vi],
            "type": [specs[i].kind for i in vi],
            "length_m": [specs[i].length_m for i in vi], "width_m": [specs[i].width_m for i in vi],
            "height_m": [specs[i].height_m for i in vi],
            "x_near_m": near[:, 0], "y_near_m": near[:, 1], "z_near_m": near[:, 2],
            "x_center_m": cen[:, 0], "y_center_m": cen[:, 1], "z_center_m": cen[:, 2],
            "x_low_m": low[:, 0], "z_low_m": low[:, 2], "near_u_px": uv[:, 0], "near_v_px": uv[:, 1],
            "box_x1_px": b[:, 0], "box_y1_px": b[:, 1], "box_x2_px": b[:, 2], "box_y2_px": b[:, 3],
            "box_clipped": flag[fr, vi],
        })  # fmt: skip


def _rot_z(psi: NDArray) -> NDArray:
    c, s = np.cos(psi), np.sin(psi)
    z, o = np.zeros_like(psi), np.ones_like(psi)
    return np.stack([np.stack([c, -s, z], -1), np.stack([s, c, z], -1), np.stack([z, z, o], -1)], -2)


def _pose_on_road(road: Road, m: Motion, t: NDArray) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """World-plane position (..., 2), heading, yaw rate and speed of a Motion at times t."""
    s, sd = m.s(t), m.s_rate(t)
    d, dd = m.d(t), m.d_rate(t)
    p = road.point(s, d)
    k = road.curvature(s)
    along = sd * (1.0 - k * d)
    psi = road.heading(s) + np.arctan2(dd, along)
    return p, psi, s, d


def _host_state(scn: DriveScenario, t: NDArray) -> dict[str, NDArray]:
    """Host pose, camera pose and the exact camera twist at times t.

    The host keeps its lateral offset ``d0`` (checked by :class:`DriveScenario`), so its heading is
    the road's, ``phi(s)``, its yaw rate ``kappa(s) s'`` and its speed ``s' (1 - kappa d0)``, all
    closed form.
    """
    road, m, cam = scn.road, scn.host, scn.camera
    s, sd = m.s(t), m.s_rate(t)
    d = np.full(s.shape, float(m.d0_m))
    k = road.curvature(s)
    psi = road.heading(s)
    p = road.point(s, d)
    yaw_rate = k * sd
    speed = sd * (1.0 - k * d)
    R_w_v = _rot_z(psi)
    fwd = R_w_v[..., :, 0]
    cam_pos = np.concatenate([p, np.zeros(p.shape[:-1] + (1,))], axis=-1) + cam.forward_offset_m * fwd
    cam_pos[..., 2] = cam.height_m
    R_w_c = R_w_v @ cam.R_vehicle_cam
    # Camera velocity in the vehicle frame: the reference point's speed forward, plus omega x offset.
    zero = np.zeros_like(speed)
    v_vehicle = np.stack([speed, yaw_rate * cam.forward_offset_m, zero], axis=-1)
    w_vehicle = np.stack([zero, zero, yaw_rate], axis=-1)
    Rvc = cam.R_vehicle_cam
    v_cam = v_vehicle @ Rvc  # = Rvc.T @ v
    w_cam = w_vehicle @ Rvc
    return {"s": s, "d": d, "psi": psi, "cam_pos": cam_pos, "R_w_c": R_w_c, "v_cam": v_cam, "w_cam": w_cam}


def simulate_drive(scenario: DriveScenario, *, n_frames: int | None = None) -> Drive:
    """Evaluate a scenario at its frame times: camera poses, ego-motion, ground truth.

    Parameters
    ----------
    scenario : DriveScenario
    n_frames : int, optional, keyword-only
        Only the first frames (default: all of ``scenario.n_frames``).

    Returns
    -------
    Drive

    Raises
    ------
    InputDataError
        For ``n_frames`` < 2 or more than the scenario holds.
    """
    total = scenario.n_frames
    n = total if n_frames is None else int(n_frames)
    if n_frames is not None and (int(n_frames) != n_frames or not 2 <= n <= total):
        raise InputDataError(f"n_frames: expected an integer in [2, {total}], got {n_frames!r}")
    t = np.arange(n) / scenario.fps
    host = _host_state(scenario, t)
    mid = _host_state(scenario, t + 0.5 * scenario.dt_s)
    T = np.zeros((n, 4, 4))
    T[:, :3, :3] = host["R_w_c"]
    T[:, :3, 3] = host["cam_pos"]
    T[:, 3, 3] = 1.0
    ego = EgoMotion(t_s=t, v_cam_mps=mid["v_cam"], omega_cam_radps=mid["w_cam"],
                    source="simulated drive: exact camera twist at the middle of each frame interval")
    V = len(scenario.vehicles)
    R_cv = np.zeros((n, V, 3, 3))
    centre = np.zeros((n, V, 3))
    corners = np.zeros((n, V, 8, 3))
    R_c_w = np.swapaxes(host["R_w_c"], -1, -2)
    for j, veh in enumerate(scenario.vehicles):
        p, psi, _, _ = _pose_on_road(scenario.road, veh.motion, t)
        R_w_v = _rot_z(psi)
        pos = np.concatenate([p, np.zeros((n, 1))], axis=-1)
        R_cv[:, j] = R_c_w @ R_w_v
        centre[:, j] = np.einsum("nij,nj->ni", R_c_w, pos - host["cam_pos"])
        loc = box_corners_local(veh.length_m, veh.width_m, veh.height_m)
        corners[:, j] = centre[:, j, None, :] + np.einsum("nij,kj->nki", R_cv[:, j], loc)
    near = near_edge_midpoint(corners[:, :, :4])
    box, in_front = _project_boxes(scenario.camera.intrinsics, corners)
    return Drive(
        scenario=scenario, t_s=t, host_s_m=host["s"], host_d_m=host["d"], T_world_cam=T, ego=ego,
        R_cam_vehicle=R_cv, center_cam_m=centre, near_cam_m=near, corners_cam_m=corners,
        box_xyxy_px=box, in_front=in_front,
    )  # fmt: skip


_BOX_EDGES = np.array([[0, 1], [1, 2], [2, 3], [3, 0], [4, 5], [5, 6], [6, 7], [7, 4],
                       [0, 4], [1, 5], [2, 6], [3, 7]])  # fmt: skip


def _project_boxes(intr: CameraIntrinsics, corners: NDArray) -> tuple[NDArray, NDArray]:
    """Bounding boxes (px) of projected 3-D boxes cut at the near plane; all-corners-in-front flags."""
    a = corners[..., _BOX_EDGES[:, 0], :]
    b = corners[..., _BOX_EDGES[:, 1], :]
    za, zb = a[..., 2] - NEAR_PLANE_M, b[..., 2] - NEAR_PLANE_M
    crosses = za * zb < 0
    with np.errstate(divide="ignore", invalid="ignore"):
        f = np.where(crosses, za / (za - zb), 0.0)
    cut = a + f[..., None] * (b - a)
    pts = np.concatenate([corners, cut], axis=-2)
    ok = np.concatenate([corners[..., 2] >= NEAR_PLANE_M, crosses], axis=-1)
    safe = np.where(ok[..., None], pts, np.array([0.0, 0.0, 1.0]))
    uv = intr.project(safe)
    uv = np.where(ok[..., None], uv, np.nan)
    with np.errstate(invalid="ignore"):
        import warnings

        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            box = np.stack([np.nanmin(uv[..., 0], -1), np.nanmin(uv[..., 1], -1),
                            np.nanmax(uv[..., 0], -1), np.nanmax(uv[..., 1], -1)], axis=-1)  # fmt: skip
    return box, corners[..., 2].min(axis=-1) >= NEAR_PLANE_M


# ====================================================================== the default scenario
def default_intrinsics(width_px: int = 960, height_px: int = 540) -> CameraIntrinsics:
    """A 960x540 camera with ``fx = fy = 0.8 width`` (64 deg horizontal field of view)."""
    f = 0.8 * width_px
    return CameraIntrinsics(fx=f, fy=f, cx=(width_px - 1) / 2, cy=(height_px - 1) / 2,
                            width_px=width_px, height_px=height_px)  # fmt: skip


def default_scenario(*, seed: int = 0, duration_s: float = 30.0, fps: float = 10.0) -> DriveScenario:
    """The demo drive: 30 s on a three-lane road with a left curve, six vehicles.

    The host (camera 1.5 m high, pitched down 1.15 deg) drives in the middle lane at 15 m/s,
    slows to 10 m/s for the curve and speeds up again. Lanes: right (same direction), host's,
    left (oncoming). Vehicles (ids):

    1. a car ahead in the host's lane, following at 20-35 m, then pulling away;
    2. a truck in the right lane that the host slowly overtakes (passes it on its left);
    3. a van in the right lane that changes into the host's lane ahead;
    4. a car far ahead in the host's lane (70-100 m);
    5. an oncoming car in the left lane early in the drive;
    6. **the paper's case**: an oncoming car that comes towards the host's lane with an
       exaggerated swerving ("curly") manoeuvre from about 70 m to about 10 m, in the left lane
       and in front of the host, then passes it.

    The seed varies the vehicle sizes (a few %), colours, speeds (a few tenths of m/s) and a slow
    lateral wander of the lane followers (+-0.15 m); the layout stays the same.

    Parameters
    ----------
    seed : int, keyword-only
    duration_s : float, default 30, keyword-only
    fps : float, default 10, keyword-only

    Returns
    -------
    DriveScenario
    """
    rng = np.random.default_rng([int(seed), 6])
    L = LANE_WIDTH_M
    # straight 0-50 m, clothoid to R = 220 m left, arc, clothoid out, straight from 220 m on
    road = Road(knots_s_m=(0.0, 50.0, 100.0, 170.0, 220.0), curvature_per_m=(0.0, 0.0, 1 / 220, 1 / 220, 0.0))
    host = Motion(s0_m=0.0, speed0_mps=15.0,
                  speed_changes=(Ramp(4.0, 4.0, -5.0), Ramp(24.0, 4.0, 4.0)))  # fmt: skip

    def jit(scale: float) -> float:
        return float(rng.uniform(-scale, scale))

    def wander(period: float) -> tuple[Weave, ...]:
        return (Weave(t0_s=-5.0, t1_s=duration_s + 5.0, amplitude_m=0.15 * float(rng.uniform(0.5, 1.0)),
                      period_s=period * float(rng.uniform(0.8, 1.2)), ramp_s=1.0),)  # fmt: skip

    palette = [(40, 40, 180), (180, 130, 40), (200, 200, 200), (40, 120, 40), (30, 30, 30),
               (60, 160, 220), (150, 60, 110), (110, 110, 110)]  # fmt: skip
    order = rng.permutation(len(palette))
    colours = [palette[i] for i in order]

    def car(i: int, motion: Motion, name: str, kind: str = "car") -> VehicleSpec:
        base = {"car": (4.4, 1.8, 1.48), "van": (5.2, 2.0, 2.05), "truck": (8.5, 2.5, 3.2)}[kind]
        lwh = [b * (1.0 + jit(0.04)) for b in base]
        col = (235, 235, 235) if kind == "truck" else colours[i % len(colours)]
        return VehicleSpec(i, kind, *lwh, colour_bgr=col, motion=motion, name=name)

    vehicles = (
        car(1, Motion(17.0, 15.0 + jit(0.2),
                      (Ramp(3.0, 3.0, -5.0), Ramp(14.0, 4.0, 2.0), Ramp(21.0, 5.0, 3.0)),
                      d0_m=0.0, lateral_moves=(Ramp(9.0, 4.0, -L),), weaves=wander(9.0)),
            "lead car, changes from the host's lane into the right lane"),
        car(2, Motion(42.0, 7.5 + jit(0.2), d0_m=-L, weaves=wander(11.0)),
            "truck in the right lane, overtaken by the host", kind="truck"),
        car(3, Motion(48.0, 15.5 + jit(0.2),
                      (Ramp(6.0, 5.0, -4.5), Ramp(14.0, 4.0, -2.0), Ramp(21.0, 5.0, 5.0)),
                      d0_m=0.0, weaves=wander(13.0)), "van ahead in the host's lane", kind="van"),
        car(4, Motion(80.0, 15.0 + jit(0.2), (Ramp(6.5, 4.0, -5.5), Ramp(20.0, 5.0, 4.0)), d0_m=-L,
                      weaves=wander(10.0)), "car far ahead in the right lane"),
        car(5, Motion(160.0, -13.0 + jit(0.3), d0_m=L, weaves=wander(8.0)), "oncoming car, left lane"),
        car(CURLY_VEHICLE_ID,
            Motion(424.0, -6.0, d0_m=L,
                   weaves=(Weave(t0_s=18.5, t1_s=26.0, amplitude_m=1.6, period_s=2.6, ramp_s=1.2),)),
            "oncoming car with the paper's swerving ('curly') manoeuvre, ~70 m to ~10 m"),
    )
    cam = CameraRig(intrinsics=default_intrinsics(), height_m=1.5, pitch_rad=0.02, forward_offset_m=1.6)
    return DriveScenario(road=road, host=host, camera=cam, vehicles=vehicles, fps=fps,
                         duration_s=duration_s, seed=int(seed))  # fmt: skip


def with_vehicles(scenario: DriveScenario, vehicles: Sequence[VehicleSpec]) -> DriveScenario:
    """The scenario with another set of vehicles (e.g. one, for a test)."""
    return replace(scenario, vehicles=tuple(vehicles))
