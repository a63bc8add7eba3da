"""Self-calibration of the mounting (models/self_calibration.py): the pencil fit and the estimate."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import least_squares

from frontal3d.errors import CalibrationError
from frontal3d.models.observation import GroundPlane
from frontal3d.models.self_calibration import (
    CueSamples,
    SelfCalibrationOptions,
    fit_horizon_pencil,
    self_calibrate,
)

FX = FY = 720.0
CX, CY = 610.0, 173.0


def _drive(
    rng: np.random.Generator, *, n_tracks: int = 12, height_m: float = 1.4, pitch_rad: float = 0.02,
    roll_slope: float = 0.0, noise_px: float = 0.5, per_track: int = 30, constant_depth: bool = False,
) -> CueSamples:
    """Tracks of cars (heights drawn from the car prior) on a flat road seen by a pitched camera."""
    gp = GroundPlane(fy_px=FY, cy_px=CY, camera_height_m=height_m, pitch_rad=pitch_rad)
    frames, ids, u, v, b = [], [], [], [], []
    for t in range(n_tracks):
        h = rng.normal(1.52, 0.12)
        z0 = rng.uniform(8.0, 25.0)
        z1 = z0 if constant_depth else z0 + rng.uniform(10.0, 30.0)
        z = np.linspace(z0, z1, per_track)
        x = rng.uniform(-6.0, 6.0)
        uu = CX + FX * x / z
        vv = gp.gain_px_m / z + gp.horizon_row_px + roll_slope * (uu - CX)
        frames.append(np.arange(per_track))
        ids.append(np.full(per_track, t))
        u.append(uu + rng.normal(0, noise_px, per_track))
        v.append(vv + rng.normal(0, noise_px, per_track))
        b.append(FY * h / z + rng.normal(0, noise_px, per_track))
    n = n_tracks * per_track
    return CueSamples(np.concatenate(frames), np.concatenate(ids), ("car",) * n, np.concatenate(u),
                      np.concatenate(v), np.concatenate(b), "synthetic", n)  # fmt: skip


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(15)


# ------------------------------------------------------------------ the pencil fit
@pytest.mark.parametrize("fit_roll", [False, True])
def test_pencil_recovers_an_exact_pencil(rng, fit_roll):
    n_t, per = 5, 20
    idx = np.repeat(np.arange(n_t), per)
    k = rng.uniform(0.7, 1.3, n_t)
    b = rng.uniform(5.0, 80.0, idx.size)
    u = rng.uniform(0.0, 1200.0, idx.size)
    r = -0.03 if fit_roll else 0.0
    v = 90.0 + r * (u - CX) + k[idx] * b
    fit = fit_horizon_pencil(idx, u, v, b, cx_px=CX, fit_roll=fit_roll)
    assert fit.horizon_row_px == pytest.approx(90.0, abs=1e-8)
    assert fit.horizon_slope == pytest.approx(r, abs=1e-10)
    np.testing.assert_allclose(fit.slopes, k, atol=1e-10)
    assert np.max(np.abs(fit.residuals_px)) < 1e-8


def test_pencil_equals_scipy_huber_least_squares(rng):
    """The IRLS solution is the minimiser of the Huber loss that SciPy's least_squares finds."""
    n_t, per = 6, 25
    idx = np.repeat(np.arange(n_t), per)
    k = rng.uniform(0.7, 1.3, n_t)
    b = rng.uniform(5.0, 80.0, idx.size)
    u = rng.uniform(0.0, 1200.0, idx.size)
    v = 88.0 - 0.02 * (u - CX) + k[idx] * b + rng.normal(0, 1.0, idx.size)
    v[::17] += 25.0  # outliers: occluded boxes
    fit = fit_horizon_pencil(idx, u, v, b, cx_px=CX, huber_px=2.0)

    def res(p):
        return v - p[0] - p[1] * (u - CX) - p[2 + idx] * b

    ref = least_squares(res, np.r_[80.0, 0.0, np.ones(n_t)], loss="huber", f_scale=2.0, xtol=1e-14,
                        ftol=1e-14, gtol=1e-14)  # fmt: skip
    assert fit.horizon_row_px == pytest.approx(ref.x[0], abs=1e-5)
    assert fit.horizon_slope == pytest.approx(ref.x[1], abs=1e-7)
    np.testing.assert_allclose(fit.slopes, ref.x[2:], atol=1e-6)


def test_pencil_refuses_tracks_at_constant_distance(rng):
    idx = np.repeat(np.arange(4), 10)
    b = np.repeat(rng.uniform(10.0, 40.0, 4), 10)
    with pytest.raises(CalibrationError, match="does not constrain the horizon"):
        fit_horizon_pencil(idx, np.full(40, CX), 90.0 + b, b, cx_px=CX, fit_roll=False)


def test_pencil_refuses_mismatched_shapes():
    with pytest.raises(CalibrationError, match="one shape"):
        fit_horizon_pencil(np.zeros(3, int), np.zeros(3), np.zeros(2), np.ones(3), cx_px=CX)


# ------------------------------------------------------------------ self-calibration
@pytest.mark.parametrize(("height_m", "pitch_rad", "roll_slope"), [(1.65, -0.007, 0.0), (1.2, 0.04, -0.03)])
def test_self_calibration_recovers_the_mounting(rng, height_m, pitch_rad, roll_slope):
    """Known synthetic mounting: the horizon within 1 px and the height within 3 standard errors.

    A rolled horizon (``roll_slope``) does not bias the horizon row at the principal column: for
    tracks parallel to the lane it only changes their slopes.
    """
    s = _drive(rng, n_tracks=20, height_m=height_m, pitch_rad=pitch_rad, roll_slope=roll_slope)
    res = self_calibrate(s, fy_px=FY, cy_px=CY, cx_px=CX, options=SelfCalibrationOptions(n_bootstrap=100))
    true_vh = CY - FY * math.tan(pitch_rad)
    assert abs(res.horizon_row_px - true_vh) < 1.0
    assert res.horizon_ci95_px[0] <= true_vh <= res.horizon_ci95_px[1]
    assert abs(res.pitch_rad - pitch_rad) < math.radians(0.1)
    assert res.roll_rad == 0.0  # not fitted by default
    assert abs(math.log(res.camera_height_m / height_m)) < 3 * res.camera_height_se_m / res.camera_height_m
    assert res.camera_height_ci95_m[0] < height_m < res.camera_height_ci95_m[1]
    # the standard error is at least the prior floor: 0.12 / 1.52 over sqrt(20 tracks)
    assert res.camera_height_se_m / res.camera_height_m >= 0.079 / math.sqrt(20) - 1e-9
    gp = res.ground_plane
    assert gp.horizon_row_px == pytest.approx(res.horizon_row_px, abs=1e-9)


def test_self_calibration_interval_narrows_with_more_tracks(rng):
    few = self_calibrate(_drive(rng, n_tracks=6), fy_px=FY, cy_px=CY, cx_px=CX,
                         options=SelfCalibrationOptions(n_bootstrap=100))  # fmt: skip
    many = self_calibrate(_drive(rng, n_tracks=40), fy_px=FY, cy_px=CY, cx_px=CX,
                          options=SelfCalibrationOptions(n_bootstrap=100))  # fmt: skip
    assert many.camera_height_se_m < few.camera_height_se_m
    assert any("only 6 tracks" in n for n in few.notes)


def test_self_calibration_is_reproducible_with_its_seed(rng):
    s = _drive(rng)
    opt = SelfCalibrationOptions(n_bootstrap=30, seed=3)
    a = self_calibrate(s, fy_px=FY, cy_px=CY, cx_px=CX, options=opt)
    b = self_calibrate(s, fy_px=FY, cy_px=CY, cx_px=CX, options=opt)
    assert a.horizon_ci95_px == b.horizon_ci95_px and a.camera_height_se_m == b.camera_height_se_m
    doc = a.report()
    assert doc["n_tracks"] == 12 and len(doc["tracks"]) == 12 and doc["horizon_row_px"] == a.horizon_row_px


def test_self_calibration_needs_enough_tracks(rng):
    s = _drive(rng, n_tracks=2)
    with pytest.raises(CalibrationError, match="at least 3 tracks"):
        self_calibrate(s, fy_px=FY, cy_px=CY, cx_px=CX)


def test_self_calibration_refuses_a_drive_at_constant_distances(rng):
    s = _drive(rng, constant_depth=True, noise_px=0.0)
    with pytest.raises(CalibrationError, match="does not constrain the horizon"):
        self_calibrate(s, fy_px=FY, cy_px=CY, cx_px=CX, options=SelfCalibrationOptions(fit_roll=False))


def test_cue_samples_refuse_bad_arrays():
    with pytest.raises(CalibrationError, match="box_height_px: expected shape"):
        CueSamples(np.zeros(2, int), np.zeros(2, int), ("car", "car"), np.zeros(2), np.zeros(2), np.ones(3))
    with pytest.raises(CalibrationError, match="box heights > 0"):
        CueSamples(np.zeros(2, int), np.zeros(2, int), ("car", "car"), np.zeros(2), np.zeros(2), np.zeros(2))


def test_options_refuse_bad_values():
    with pytest.raises(CalibrationError, match="huber_px"):
        SelfCalibrationOptions(huber_px=0.0)
    with pytest.raises(CalibrationError, match="n_bootstrap"):
        SelfCalibrationOptions(n_bootstrap=-1)
