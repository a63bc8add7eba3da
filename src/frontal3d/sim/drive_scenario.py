"""The synthetic drive's definition: camera rig, vehicles, the scenario, and the demo's default.

* **Camera** (:class:`CameraRig`). Rigidly mounted on the host, ``forward_offset_m`` ahead of its
  reference point on the lane, ``height_m`` above the flat road, pitched down by ``pitch_rad``;
  pinhole intrinsics.
* **Vehicles** (:class:`VehicleSpec`): kind, box size, colour and a
  :class:`~frontal3d.sim.road.Motion` of the footprint centre in road coordinates (an oncoming
  vehicle has ``s' < 0``); :func:`box_corners_local` gives the box in the vehicle's own frame.
* **Scenario** (:class:`DriveScenario`): road, host motion, camera, vehicles and frame times;
  :func:`default_scenario` is the demo's drive (with :data:`CURLY_VEHICLE_ID`, the paper's case),
  :func:`with_vehicles` swaps its cast.

Vehicle frame: x forward, y left, z up; the reference point of a vehicle is the centre of its
footprint (the host: the point on its path the camera is mounted ``forward_offset_m`` ahead of).
Camera frame (DESIGN.md §1): x right, y down, z forward. :func:`frontal3d.sim.drive.simulate_drive`
evaluates a scenario.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from frontal3d.camera import CameraIntrinsics
from frontal3d.errors import InputDataError
from frontal3d.sim.road import LANE_WIDTH_M, Motion, Ramp, Road, Weave

__all__ = [
    "VEHICLE_KINDS",
    "CURLY_VEHICLE_ID",
    "CameraRig",
    "VehicleSpec",
    "DriveScenario",
    "box_corners_local",
    "default_intrinsics",
    "default_scenario",
    "with_vehicles",
]

#: Vehicle kinds and their class names (the estimator's height priors are keyed by them).
VEHICLE_KINDS = ("car", "van", "truck")
#: Id of the paper's case in :func:`default_scenario`: the oncoming car with the swerving manoeuvre.
CURLY_VEHICLE_ID = 6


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
