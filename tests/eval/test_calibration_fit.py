"""Tests of frontal3d.eval.calibration: fits recover known models; the fit on KITTI and its CLI."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from frontal3d.camera import CameraIntrinsics
from frontal3d.errors import CalibrationError, InputDataError
from frontal3d.eval.calibration import ContactPairs, calibrate_from_pairs, contact_pairs, fit_ground_plane
from frontal3d.io.camera_file import load_calibration
from frontal3d.models.observation import DoubleExponential, GroundPlane

INTR = CameraIntrinsics(fx=360.0, fy=362.0, cx=310.0, cy=90.0, width_px=621, height_px=187)
TRUE_DE = DoubleExponential(a1=120.0, b1=0.12, a2=60.0, b2=0.01, c0=95.0)


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20240511)


def _pairs(z: np.ndarray, v: np.ndarray, rng: np.random.Generator) -> ContactPairs:
    x = rng.uniform(-6, 6, z.size)
    u = INTR.fx * x / z + INTR.cx
    n = z.size
    return ContactPairs(u_px=u, v_px=v, z_m=z, x_m=x, frame=np.arange(n), track_id=np.zeros(n, np.int64))


def test_ground_plane_fit_recovers_a_known_pitch(rng):
    truth = GroundPlane(fy_px=INTR.fy, cy_px=INTR.cy, camera_height_m=1.4, pitch_rad=0.031)
    z = rng.uniform(5, 60, 300)
    v = truth.row(1.0 / z) + rng.normal(0, 0.3, z.size)
    fit = fit_ground_plane(v, z, fy_px=INTR.fy, cy_px=INTR.cy, camera_height_m=1.4)
    assert fit.model.pitch_rad == pytest.approx(0.031, abs=2e-4)
    assert fit.model.horizon_row_px == pytest.approx(truth.horizon_row_px, abs=0.1)
    assert fit.rmse_px == pytest.approx(0.3, rel=0.15)
    assert fit.implied_camera_height_m == pytest.approx(1.4, rel=0.01)
    assert fit.free_horizon_row_px == pytest.approx(truth.horizon_row_px, abs=0.2)
    assert fit.n_points == 300


def test_ground_plane_fit_is_exact_without_noise():
    truth = GroundPlane(fy_px=INTR.fy, cy_px=INTR.cy, camera_height_m=1.65, pitch_rad=-0.012)
    z = np.linspace(4, 80, 40)
    fit = fit_ground_plane(truth.row(1 / z), z, fy_px=INTR.fy, cy_px=INTR.cy, camera_height_m=1.65)
    assert fit.model.pitch_rad == pytest.approx(-0.012, abs=1e-7)
    assert fit.rmse_px < 1e-4


def test_ground_plane_fit_errors():
    with pytest.raises(CalibrationError, match="at least 2"):
        fit_ground_plane([100.0], [10.0], fy_px=300, cy_px=90, camera_height_m=1.5)
    with pytest.raises(CalibrationError, match="at least 2"):
        fit_ground_plane([100.0, 101.0], [10.0, 10.0], fy_px=300, cy_px=90, camera_height_m=1.5)
    with pytest.raises(CalibrationError, match="camera_height_m"):
        fit_ground_plane([100.0, 120.0], [10.0, 5.0], fy_px=300, cy_px=90, camera_height_m=0.0)
    with pytest.raises(CalibrationError, match="pair up"):
        fit_ground_plane([100.0, 120.0], [10.0], fy_px=300, cy_px=90, camera_height_m=1.5)


def test_calibration_round_trip_recovers_both_models(rng):
    """Rows synthesised from a known double exponential; the fit reproduces its rows and depths."""
    z = rng.uniform(6, 45, 250)
    v = TRUE_DE.row_at_depth(z) + rng.normal(0, 0.2, z.size)
    res = calibrate_from_pairs(_pairs(z, v, rng), INTR, camera_height_m=1.65, source="synthetic")
    de = res.calibration.double_exponential
    assert de is not None
    zz = np.linspace(6, 45, 50)
    # The five parameters trade off against each other; the curve is what is identifiable.
    assert np.max(np.abs(de.row_at_depth(zz) - TRUE_DE.row_at_depth(zz))) < 0.15
    s3 = de.inverse_depth(TRUE_DE.row_at_depth(zz))
    np.testing.assert_allclose(1.0 / s3, zz, rtol=0.01)
    assert res.fitted.rmse_px == pytest.approx(0.2, rel=0.15)
    assert res.calibration.depth_range_m == pytest.approx((z.min(), z.max()))
    # depth implied by the fitted model: about 0.2 px / (dv/dZ) -> well below 1 % everywhere here
    assert res.depth_metrics["fitted"].overall.long_abs_rel < 0.01
    assert res.n_invalid["fitted"] == 0
    assert res.report()["n_pairs"] == 250


def test_calibration_round_trip_with_a_pitched_ground_plane(rng):
    truth = GroundPlane(fy_px=INTR.fy, cy_px=INTR.cy, camera_height_m=1.2, pitch_rad=0.02)
    z = rng.uniform(5, 50, 200)
    v = truth.row(1.0 / z) + rng.normal(0, 0.25, z.size)
    res = calibrate_from_pairs(_pairs(z, v, rng), INTR, camera_height_m=1.2)
    assert res.calibration.pitch_rad == pytest.approx(0.02, abs=3e-4)
    gp = res.calibration.ground_plane
    assert gp.horizon_row_px == pytest.approx(truth.horizon_row_px, abs=0.1)
    # the pitched plane implies far smaller depth errors than the level one
    fit_err = res.depth_metrics["ground_plane"].overall.long_abs_rel
    level_err = res.depth_metrics["level"].overall.long_abs_rel
    assert fit_err < 0.02  # 0.25 px of row noise is 1.4 m at 50 m
    assert level_err > 5 * fit_err
    # lateral positions follow from the depth and the column
    assert res.depth_metrics["ground_plane"].overall.lat_mae_m < 0.05
    # the double exponential also fits a ground plane well inside the data range
    assert res.fitted.rmse_px < 0.35


def test_too_few_pairs_is_a_calibration_error(rng):
    z = np.array([10.0, 20.0, 30.0])
    with pytest.raises(CalibrationError, match="at least 8"):
        calibrate_from_pairs(_pairs(z, TRUE_DE.row_at_depth(z), rng), INTR, camera_height_m=1.6)


def test_contact_pairs_selects_unoccluded_untruncated_unclipped_rows():
    gt = pd.DataFrame({
        "frame": [0, 0, 1, 1, 2], "track_id": [1, 2, 1, 3, 4], "occluded": [0, 1, 0, 0, 0],
        "truncated": [0.0, 0.0, 0.3, 0.0, 0.0], "box2d_clipped": [False, False, False, True, False],
        "box2d_x1_px": [10.0, 20, 30, 40, 50], "box2d_x2_px": [20.0, 30, 40, 50, 60],
        "box2d_y2_px": [150.0, 140, 130, 120, np.nan], "z_near_m": [10.0, 12, 14, 16, 18],
        "x_near_m": [1.0, 2, 3, 4, 5],
    })  # fmt: skip
    p = contact_pairs(gt)
    assert len(p) == 1
    assert p.u_px[0] == 15.0 and p.v_px[0] == 150.0 and p.z_m[0] == 10.0 and p.x_m[0] == 1.0
    assert len(contact_pairs(gt, max_occluded=1)) == 2
    with pytest.raises(InputDataError, match="missing columns"):
        contact_pairs(gt.drop(columns=["z_near_m"]))

def test_calibrate_on_kitti_and_the_cli(kitti_dir, tmp_path):
    """The real sequence: fit figures within floors just beyond the measured ones."""
    from typer.testing import CliRunner

    from frontal3d.cli import app

    out = tmp_path / "calib.json"
    r = CliRunner().invoke(app, ["calibrate", "--kitti", str(kitti_dir), "--out", str(out)])
    assert r.exit_code == 0, r.output
    assert out.is_file() and out.with_suffix(".png").is_file()
    cal = load_calibration(out)
    rep = json.loads(out.read_text())["report"]
    assert cal.camera_height_m == 1.65
    assert cal.intrinsics.width_px == 621
    # measured on sequence 0000 camera 3: 150 pairs, RMSE 3.06 px (fitted) / 3.37 px (pitch),
    # pitch -0.40 deg (horizon 88.9 px), implied depth abs-rel 6.1 % (fitted), 7.2 % (pitch)
    assert rep["n_pairs"] == 150
    assert rep["fitted_rmse_px"] < 3.2
    assert rep["ground_plane_rmse_px"] < 3.5
    assert rep["fitted_rmse_px"] < rep["ground_plane_rmse_px"] < rep["level_rmse_px"]
    assert -0.012 < cal.pitch_rad < -0.002
    assert rep["implied_depth_errors"]["fitted"]["overall"]["long_abs_rel"] < 0.065
    assert rep["implied_depth_errors"]["ground_plane"]["overall"]["long_abs_rel"] < 0.077
