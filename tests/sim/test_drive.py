"""The synthetic drive: exact geometry, exact ego-motion, the scenario the demo promises."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from frontal3d.camera import CameraIntrinsics
from frontal3d.egomotion import from_poses
from frontal3d.errors import InputDataError
from frontal3d.models.observation import GroundPlane
from frontal3d.sim.drive import (
    CURLY_VEHICLE_ID,
    LANE_WIDTH_M,
    CameraRig,
    Motion,
    Ramp,
    VehicleSpec,
    default_scenario,
    simulate_drive,
    with_vehicles,
)


@pytest.fixture(scope="module")
def drive():
    return simulate_drive(default_scenario(seed=0))


def _ground_plane(drive) -> GroundPlane:
    intr = drive.intrinsics
    return GroundPlane(fy_px=intr.fy, cy_px=intr.cy, camera_height_m=drive.camera_height_m,
                       pitch_rad=drive.pitch_rad)


def _round_trip(intr: CameraIntrinsics, gp: GroundPlane, p_cam: np.ndarray) -> np.ndarray:
    uv = intr.project(p_cam)
    s3 = gp.inverse_depth(uv[..., 1])
    z = 1.0 / s3
    return np.stack([(uv[..., 0] - intr.cx) / intr.fx * z, z], axis=-1)


# ---------------------------------------------------------------------------------------------- geometry
def test_contact_point_projects_and_back_projects_exactly_on_the_flat_road(drive):
    gp = _ground_plane(drive)
    ok = drive.near_cam_m[..., 2] > 1.0
    near = drive.near_cam_m[ok]
    xz = _round_trip(drive.intrinsics, gp, near)
    assert near.shape[0] > 1000
    np.testing.assert_allclose(xz[:, 0], near[:, 0], rtol=0, atol=1e-9)
    np.testing.assert_allclose(xz[:, 1], near[:, 2], rtol=1e-12, atol=1e-9)


def test_every_footprint_corner_lies_on_the_road_plane(drive):
    th, H = drive.pitch_rad, drive.camera_height_m
    n = np.array([0.0, math.cos(th), math.sin(th)])
    foot = drive.corners_cam_m[:, :, :4]
    np.testing.assert_allclose(foot @ n, H, atol=1e-9)
    np.testing.assert_allclose(drive.near_cam_m @ n, H, atol=1e-9)
    np.testing.assert_allclose(drive.center_cam_m @ n, H, atol=1e-9)
    roof = drive.corners_cam_m[:, :, 4:]
    heights = np.array([v.height_m for v in drive.vehicles])
    expected = np.broadcast_to(heights[None, :, None], roof.shape[:-1])
    np.testing.assert_allclose(H - roof @ n, expected, atol=1e-9)


@settings(max_examples=60, deadline=None)
@given(height=st.floats(1.2, 1.8), pitch=st.floats(-0.05, 0.08), x=st.floats(-15, 15),
       z=st.floats(2.0, 150.0))
def test_ground_point_round_trip_any_mount(height, pitch, x, z):
    intr = CameraIntrinsics(fx=768.0, fy=768.0, cx=479.5, cy=269.5, width_px=960, height_px=540)
    rig = CameraRig(intr, height_m=height, pitch_rad=pitch)
    # a road point (vehicle frame x forward, y left, z up at the road) seen by the rig
    R = rig.R_vehicle_cam
    cam_v = np.array([0.0, 0.0, height])
    p_v = np.array([z, -x, 0.0])
    p_cam = R.T @ (p_v - cam_v)
    if p_cam[2] <= 0.5:
        return
    gp = GroundPlane(fy_px=intr.fy, cy_px=intr.cy, camera_height_m=height, pitch_rad=pitch)
    xz = _round_trip(intr, gp, p_cam)
    assert xz[0] == pytest.approx(p_cam[0], abs=1e-9)
    assert xz[1] == pytest.approx(p_cam[2], rel=1e-12, abs=1e-9)


def test_contact_point_is_the_midpoint_of_the_nearest_footprint_edge(drive):
    k, j = 120, 2
    foot = drive.corners_cam_m[k, j, :4]
    mids = 0.5 * (foot + np.roll(foot, -1, axis=0))
    best = mids[np.argmin(np.hypot(mids[:, 0], mids[:, 2]))]
    np.testing.assert_array_equal(drive.near_cam_m[k, j], best)
    # a car ahead driving our way shows its rear, an oncoming one its front
    lead_rear = 0.5 * (foot[2] + foot[3])
    np.testing.assert_allclose(drive.near_cam_m[k, j], lead_rear)


def test_projected_box_bounds_the_projected_corners(drive):
    intr = drive.intrinsics
    sel = drive.in_front
    uv = intr.project(drive.corners_cam_m[sel])
    b = drive.box_xyxy_px[sel]
    np.testing.assert_allclose(b[:, 0], uv[..., 0].min(axis=1))
    np.testing.assert_allclose(b[:, 3], uv[..., 1].max(axis=1))


# ---------------------------------------------------------------------------------------------- ego-motion
def test_ego_motion_matches_the_camera_poses():
    scn = default_scenario(seed=0, duration_s=30.0, fps=200.0)
    d = simulate_drive(scn)
    ego = from_poses(d.T_world_cam, d.t_s, method="se3")
    n = len(ego)
    # sample k of the drive is the twist at the middle of [t_k, t_k+1): second-order agreement
    # (first order, 1e-5 m/s, in the steps where the curvature's slope jumps at a clothoid end)
    np.testing.assert_allclose(ego.v_cam_mps, d.ego.v_cam_mps[:n], atol=1.5e-5)
    np.testing.assert_allclose(ego.omega_cam_radps, d.ego.omega_cam_radps[:n], atol=1e-5)
    assert np.median(np.abs(ego.omega_cam_radps - d.ego.omega_cam_radps[:n])) < 1e-10
    assert np.median(np.abs(ego.v_cam_mps - d.ego.v_cam_mps[:n])) < 1e-9
    # the curve is in there: a yaw rate kappa(s) ds/dt about the camera's down axis (pitched)
    w = d.ego.omega_cam_radps
    tm = d.t_s + 0.5 * scn.dt_s
    yaw = scn.road.curvature(scn.host.s(tm)) * scn.host.s_rate(tm)
    np.testing.assert_allclose(-w[:, 1], yaw * math.cos(scn.camera.pitch_rad), rtol=1e-12, atol=1e-15)
    assert yaw.max() > 0.045 and np.abs(w[:, 0]).max() < 1e-12


def test_camera_moves_sideways_on_the_curve_by_yaw_rate_times_mount_offset(drive):
    v, w = drive.ego.v_cam_mps, drive.ego.omega_cam_radps
    yaw = -w[:, 1] / math.cos(drive.pitch_rad)
    np.testing.assert_allclose(v[:, 0], -yaw * drive.scenario.camera.forward_offset_m, atol=1e-12)
    speed = v[:, 2] / math.cos(drive.pitch_rad)
    assert speed.max() == pytest.approx(15.0) and speed.min() == pytest.approx(10.0, abs=1e-9)


# ---------------------------------------------------------------------------------------------- scenario
def test_the_paper_case_swerves_towards_the_host_lane_from_70_to_10_m(drive):
    j = [v.vehicle_id for v in drive.vehicles].index(CURLY_VEHICLE_ID)
    z = drive.near_cam_m[:, j, 2]
    x = drive.near_cam_m[:, j, 0]
    seen = drive.in_front[:, j] & np.isfinite(drive.box_xyxy_px[:, j]).all(axis=1)
    band = seen & (z > 10) & (z < 70)
    assert band.sum() >= 30  # >= 3 s at 10 Hz, the paper's sequence had 34 frames
    # swerving: the lateral offset changes direction at least twice inside the band, by metres
    xs = x[band]
    turns = np.flatnonzero(np.diff(np.sign(np.diff(xs))) != 0)
    assert turns.size >= 2 and np.ptp(xs) > 2.5
    # coming towards us: closing speed > 10 m/s, and it is oncoming (we see its front face)
    assert np.all(np.diff(z[band]) < -1.0)
    m = drive.vehicles[j].motion
    t = drive.t_s[band]
    d_lane = m.d(t)
    assert d_lane.min() - 0.5 * drive.vehicles[j].width_m < 1.8  # reaches into the host's lane
    assert m.speed0_mps < 0


def test_scenario_has_the_promised_cast(drive):
    kinds = {v.kind for v in drive.vehicles}
    assert kinds == {"car", "van", "truck"}
    lane_changer = [v for v in drive.vehicles if v.motion.lateral_moves]
    assert len(lane_changer) == 1
    intr = drive.intrinsics
    assert intr.fx == pytest.approx(0.8 * intr.width_px) and 1.4 <= drive.camera_height_m <= 1.65
    assert 0 < drive.pitch_rad < 0.05 and drive.n_frames == 300 and drive.dt_s == pytest.approx(0.1)


def test_seeded_and_reproducible():
    a = simulate_drive(default_scenario(seed=3))
    b = simulate_drive(default_scenario(seed=3))
    c = simulate_drive(default_scenario(seed=4))
    np.testing.assert_array_equal(a.near_cam_m, b.near_cam_m)
    assert not np.allclose(a.near_cam_m, c.near_cam_m, equal_nan=True)


def test_truth_table_rows_are_the_vehicles_in_the_image(drive):
    t = drive.truth_table()
    assert {"frame", "t_s", "track_id", "type", "z_near_m", "x_near_m", "z_center_m", "box_x1_px",
            "box_clipped"} <= set(t.columns)
    W, H = drive.intrinsics.image_size
    assert (t.box_x1_px >= 0).all() and (t.box_x2_px <= W - 1).all() and (t.box_y2_px <= H - 1).all()
    inside = t[~t.box_clipped]
    near_u = inside.near_u_px.to_numpy()
    assert np.all((near_u >= inside.box_x1_px - 1e-6) & (near_u <= inside.box_x2_px + 1e-6))


def test_truth_nearest_point_is_never_farther_than_the_other_references(drive):
    t = drive.truth_table()
    ground = {k: np.hypot(t[f"x_{k}_m"], t[f"z_{k}_m"]).to_numpy() for k in ("nearest", "near", "low")}
    assert len(t) > 1000
    assert np.all(ground["nearest"] <= ground["near"] + 1e-12)
    assert np.all(ground["nearest"] <= ground["low"] + 1e-12)
    assert np.any(ground["nearest"] < ground["near"] - 0.1)  # oblique and offset vehicles: it differs


def test_truth_nearest_point_of_square_on_vehicles_is_on_their_near_edge():
    # on the straight (0-50 m of road, 2 s): one car centred in the host's lane, one in the right lane
    def square_on(i: int, s0_m: float, d0_m: float) -> VehicleSpec:
        return VehicleSpec(i, "car", 4.4, 1.8, 1.5, (0, 0, 200), Motion(s0_m, 15.0, d0_m=d0_m))

    cast = [square_on(1, 14.0, 0.0), square_on(2, 18.0, -LANE_WIDTH_M)]
    scn = with_vehicles(default_scenario(seed=0), cast)
    t = simulate_drive(scn, n_frames=20).truth_table()
    assert sorted(t.groupby("track_id").size().tolist()) == [20, 20]
    centred = t[t.track_id == 1]
    for c in ("x", "y", "z"):
        np.testing.assert_allclose(centred[f"{c}_nearest_m"], centred[f"{c}_near_m"], rtol=0, atol=1e-9)
    x_c, w = t.x_center_m.to_numpy(), t.width_m.to_numpy()
    want = np.sign(x_c) * np.maximum(np.abs(x_c) - 0.5 * w, 0.0)
    np.testing.assert_allclose(t.x_nearest_m, want, rtol=0, atol=1e-9)
    np.testing.assert_allclose(t.z_nearest_m, t.z_near_m, rtol=0, atol=1e-9)
    assert t[t.track_id == 2].x_nearest_m.min() > 2.6  # the right-lane car's inner near corner


def test_truncated_drive_and_errors():
    scn = default_scenario(seed=0)
    assert simulate_drive(scn, n_frames=12).n_frames == 12
    with pytest.raises(InputDataError, match="n_frames"):
        simulate_drive(scn, n_frames=301)
    with pytest.raises(InputDataError, match="kind"):
        VehicleSpec(1, "bicycle", 1.8, 0.6, 1.7, (0, 0, 0), Motion(10.0, 5.0))
    with pytest.raises(InputDataError, match="unique"):
        with_vehicles(scn, [scn.vehicles[0], scn.vehicles[0]])
    with pytest.raises(InputDataError, match="keeps its lane"):
        type(scn)(road=scn.road, host=Motion(0.0, 10.0, lateral_moves=(Ramp(1, 1, 3.6),)), camera=scn.camera,
                  vehicles=())
    with pytest.raises(InputDataError, match="duration"):
        Ramp(0.0, 0.0, 1.0)
