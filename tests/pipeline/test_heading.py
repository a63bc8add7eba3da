"""Causal headings of tracked vehicles: from their motion, from a parked vehicle's parallax, or none."""

import numpy as np
import pytest

from frontal3d.errors import InputDataError
from frontal3d.models.cuboid import box_corners, lowest_corner, project_box_xyxy
from frontal3d.pipeline.heading import HEADING_SOURCES, HeadingConfig, HeadingEstimator

FX, CX = 720.0, 610.0
DT = 0.1


def _observe(est: HeadingEstimator, k: int, cam_z: float, cars: dict[int, tuple[float, float, float]],
             rng: np.random.Generator) -> None:
    """Record frame ``k`` of a camera at world ``(0, cam_z)`` looking along z.

    ``cars``: id -> world (x, z, heading).
    """
    ids, sl, sr, xs, zs = [], [], [], [], []
    for tid, (x, z, psi) in cars.items():
        c = box_corners([1.5, 1.8, 4.4], [x, 1.65, z - cam_z], psi - np.pi / 2)
        box = project_box_xyxy(c, FX, FX, CX, 180.0) + rng.normal(0, 0.5, 4)
        z_low = lowest_corner(c[:4])[2] * (1 + rng.normal(0, 0.01))
        s_l, s_r = (box[0] - CX) / FX, (box[2] - CX) / FX
        ids.append(tid), sl.append(s_l), sr.append(s_r)
        xs.append(0.5 * (s_l + s_r) * z_low), zs.append(z_low)
    est.record(ids, sl, sr, xs, zs)


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(4)


def test_a_parked_oblique_car_gets_its_heading_from_the_parallax(rng: np.random.Generator) -> None:
    est = HeadingEstimator(dt_s=DT)
    u = np.array([0.0, 0.0, 8.0, 0.0, 0.0, 0.0, 1.0])
    psi_true = np.deg2rad(30.0)
    got = []
    for k in range(25):
        est.advance(k, u)
        _observe(est, k, 8.0 * DT * k, {1: (-4.5, 32.0, psi_true)}, rng)
        got.append(est.headings([1], 1.8, 4.4))
    # too few views and too little change of view at first: no heading
    assert np.isnan(got[0][0][0]) and got[0][1][0] == 0
    psi, src = got[-1]
    assert HEADING_SOURCES[src[0]] == "parallax"
    err = np.abs(np.angle(np.exp(2j * (psi[0] - psi_true)))) / 2
    assert np.rad2deg(err) < 4.0


def test_a_moving_car_heads_along_its_ground_velocity(rng: np.random.Generator) -> None:
    est = HeadingEstimator(dt_s=DT)
    u = np.array([0.0, 0.0, 10.0, 0.0, 0.0, 0.0, 1.0])
    heading = np.deg2rad(10.0)
    for k in range(15):
        est.advance(k, u)
        t = k * DT
        x, z = -3.0 + 12.0 * np.sin(heading) * t, 25.0 + 12.0 * np.cos(heading) * t  # world
        _observe(est, k, 10.0 * t, {2: (x, z, heading)}, rng)
    psi, src = est.headings([2], 1.8, 4.4)
    assert HEADING_SOURCES[src[0]] == "motion"
    assert abs(np.rad2deg(np.angle(np.exp(2j * (psi[0] - heading))) / 2)) < 4.0


def test_without_ego_motion_no_heading_is_observable(rng: np.random.Generator) -> None:
    est = HeadingEstimator(dt_s=DT)
    for k in range(20):
        est.advance(k, np.r_[np.zeros(6), 1.0])
        _observe(est, k, 0.8 * k, {1: (-4.5, 32.0, 0.5)}, rng)  # the scene moves, the input says not
    psi, src = est.headings([1, 7], 1.8, 4.4)
    assert np.isnan(psi).all() and (src == 0).all()


def test_camera_pose_follows_the_twist() -> None:
    est = HeadingEstimator(dt_s=DT)
    u = np.array([0.0, 0.0, 10.0, 0.0, 0.05, 0.0, 1.0])  # forward, turning right (y down)
    for k in range(11):
        est.advance(k, u)
    np.testing.assert_allclose(est.pose[2], 0.05 * DT * 10)
    assert est.pose[0] > 0 and 9.9 < est.pose[1] < 10.0


def test_removed_tracks_are_forgotten(rng: np.random.Generator) -> None:
    est = HeadingEstimator(dt_s=DT)
    u = np.array([0.0, 0.0, 8.0, 0.0, 0.0, 0.0, 1.0])
    for k in range(25):
        est.advance(k, u)
        _observe(est, k, 8.0 * DT * k, {1: (-4.5, 32.0, 0.5)}, rng)
    est.remove([1])
    assert np.isnan(est.headings([1], 1.8, 4.4)[0][0])


def test_bad_thresholds_are_refused() -> None:
    with pytest.raises(InputDataError, match="min_views"):
        HeadingConfig(min_views=1)
    with pytest.raises(InputDataError, match="grid_deg"):
        HeadingConfig(grid_deg=0.0)
