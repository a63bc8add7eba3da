"""A synthetic drive with exact ground truth: a host car with a forward camera, vehicles ahead.

Everything is closed form, so every number of the ground truth is exact (to float rounding and a
Gauss-Legendre quadrature of the road centreline that is exact to ~1e-13 m). The drive is defined
in two modules, re-exported here:

* :mod:`frontal3d.sim.road`: the road (a piecewise-linear curvature profile ``kappa(s)``, lanes as
  offsets ``d`` from the centreline) and the motions of the vehicles in road coordinates
  ``(s(t), d(t))`` (:class:`Ramp`, :class:`Weave`, :class:`Motion`, :class:`Road`);
* :mod:`frontal3d.sim.drive_scenario`: the camera rig, the vehicles and the scenario
  (:class:`CameraRig`, :class:`VehicleSpec`, :class:`DriveScenario`, :func:`default_scenario`,
  :data:`CURLY_VEHICLE_ID`, :func:`box_corners_local`).

This module simulates a scenario (:func:`simulate_drive`): each vehicle (the host included) sits at
``c(s) + d n(s)`` with heading ``phi(s) + atan2(d', s' (1 - kappa d))`` (an oncoming vehicle has
``s' < 0``); the camera is rigidly mounted on the host.

World frame: x east, y north, z up (m). Vehicle frame: x forward, y left, z up; the reference point
of a vehicle is the centre of its footprint (the host: the point on its path the camera is mounted
``forward_offset_m`` ahead of). Camera frame (DESIGN.md §1): x right, y down, z forward.

Ground truth per frame and vehicle (:class:`Drive`): the contact point a camera sees -- the
midpoint of the footprint edge nearest the camera (``near``; for a car ahead its rear face, for an
oncoming one its front), its depth ``z`` and lateral offset ``x`` -- the footprint centre, the 3-D
box corners and their projection. Ego-motion: the camera twist in the camera frame, exact.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from frontal3d.camera import CameraIntrinsics
from frontal3d.egomotion import EgoMotion
from frontal3d.errors import InputDataError
from frontal3d.models.cuboid import lowest_corner, near_edge_midpoint, nearest_footprint_point
from frontal3d.sim.drive_scenario import (
    CURLY_VEHICLE_ID,
    VEHICLE_KINDS,
    CameraRig,
    DriveScenario,
    VehicleSpec,
    box_corners_local,
    default_intrinsics,
    default_scenario,
    with_vehicles,
)
from frontal3d.sim.road import LANE_WIDTH_M, Motion, Ramp, Road, Weave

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
    "default_intrinsics",
    "with_vehicles",
]

#: Points closer than this to the camera plane (m) are cut off (projection, drawing).
NEAR_PLANE_M = 0.3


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
        smallest depth, which the box's bottom row shows), ``x_nearest_m, y_nearest_m, z_nearest_m``
        (the footprint point nearest the camera in the ground plane,
        :func:`~frontal3d.models.cuboid.nearest_footprint_point`), ``near_u_px, near_v_px``, the projected box
        ``box_x1_px, box_y1_px, box_x2_px, box_y2_px`` clipped to the image and ``box_clipped``
        (it touched the border or reached behind the near plane).
        """
        clipped, flag = self.clipped_box_xyxy_px()
        F, V = self.in_front.shape
        vis = np.isfinite(clipped).all(axis=-1)
        fr, vi = np.nonzero(vis)
        near = self.near_cam_m[fr, vi]
        cen = self.center_cam_m[fr, vi]
        foot = self.corners_cam_m[fr, vi, :4]
        low = lowest_corner(foot)
        nearest = nearest_footprint_point(foot)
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
            "x_low_m": low[:, 0], "z_low_m": low[:, 2],
            "x_nearest_m": nearest[:, 0], "y_nearest_m": nearest[:, 1], "z_nearest_m": nearest[:, 2],
            "near_u_px": uv[:, 0], "near_v_px": uv[:, 1],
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
