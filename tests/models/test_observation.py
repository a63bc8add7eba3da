"""Tests of the contact-row observation models: exact pinhole geometry, inverses, slopes, the fit."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from frontal3d.errors import CalibrationError
from frontal3d.models.observation import DoubleExponential, GroundPlane, fit_double_exponential

FY, CY = 362.0, 86.0
DE = DoubleExponential(a1=120.0, b1=0.12, a2=60.0, b2=0.01, c0=90.0)


def _ground_point_in_camera(forward_m, lateral_m, height_m, pitch_rad):  # noqa: ANN001, ANN202
    """A road point ``forward_m`` ahead (level frame) seen by a camera pitched down by ``pitch``."""
    c, s = np.cos(pitch_rad), np.sin(pitch_rad)
    return np.stack([lateral_m + 0 * forward_m, height_m * c - forward_m * s,
                     height_m * s + forward_m * c], axis=-1)


@settings(max_examples=60, deadline=None)
@given(st.floats(-0.2, 0.2), st.floats(0.5, 3.0), st.floats(3.0, 150.0), st.floats(-10, 10))
def test_ground_plane_row_is_the_exact_projection_for_any_pitch(pitch, height, forward, lateral):
    gp = GroundPlane(fy_px=FY, cy_px=CY, camera_height_m=height, pitch_rad=pitch)
    p = _ground_point_in_camera(forward, lateral, height, pitch)
    if p[2] <= 0.1:
        return
    v = FY * p[1] / p[2] + CY
    assert gp.row(1.0 / p[2]) == pytest.approx(v, rel=1e-12, abs=1e-9)
    assert gp.inverse_depth(v) == pytest.approx(1.0 / p[2], rel=1e-9)


def test_ground_plane_derived_values_and_horizon():
    gp = GroundPlane(fy_px=FY, cy_px=CY, camera_height_m=1.65, pitch_rad=0.02)
    assert gp.gain_px_m == pytest.approx(FY * 1.65 / np.cos(0.02))
    assert gp.horizon_row_px == pytest.approx(CY - FY * np.tan(0.02))
    # a point infinitely far away is on the horizon
    assert gp.row(0.0) == pytest.approx(gp.horizon_row_px)
    rows = np.array([gp.horizon_row_px - 5, gp.horizon_row_px, gp.horizon_row_px + 20])
    s3 = gp.inverse_depth(rows)
    assert np.isnan(s3[0]) and np.isnan(s3[1]) and s3[2] == pytest.approx(20 / gp.gain_px_m)
    # an explicit horizon (the filter's estimate) replaces the calibrated one
    assert gp.inverse_depth(100.0, horizon_row_px=90.0) == pytest.approx(10 / gp.gain_px_m)
    np.testing.assert_allclose(gp.row_slope(np.array([0.01, 0.1])), gp.gain_px_m)
    assert gp.row(np.zeros((2, 3))).shape == (2, 3)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        (dict(camera_height_m=0.0), "camera_height_m"),
        (dict(camera_height_m=np.nan), "camera_height_m"),
        (dict(fy_px=0.0), "fy_px"),
        (dict(pitch_rad=0.6), "pitch_rad"),
    ],
)
def test_ground_plane_rejects_bad_parameters(kwargs, match):
    base = dict(fy_px=FY, cy_px=CY, camera_height_m=1.65)
    with pytest.raises(CalibrationError, match=match):
        GroundPlane(**{**base, **kwargs})


def test_double_exponential_row_and_slope():
    z = np.array([2.0, 10.0, 40.0, 120.0])
    np.testing.assert_allclose(DE.row(1.0 / z), DE.row_at_depth(z))
    assert DE.row_at_depth(10.0) == pytest.approx(90 + 120 * np.exp(-1.2) + 60 * np.exp(-0.1))
    assert DE.row(0.0) == pytest.approx(90.0)  # infinitely far: c0
    s3 = 1.0 / z
    eps = 1e-7 * s3
    fd = (DE.row(s3 + eps) - DE.row(s3 - eps)) / (2 * eps)
    np.testing.assert_allclose(DE.row_slope(s3), fd, rtol=1e-5)
    assert np.all(DE.row_slope(s3) > 0)  # nearer (larger s3) is lower in the image


@settings(max_examples=60, deadline=None)
@given(st.floats(0.6, 290.0))
def test_double_exponential_inverse_round_trip(z):
    s3 = DE.inverse_depth(DE.row_at_depth(z))
    assert 1.0 / s3 == pytest.approx(z, rel=1e-9)


def test_double_exponential_inverse_outside_its_range_is_nan():
    rows = np.array([DE.row_at_depth(0.3), DE.row_at_depth(400.0), np.nan, DE.row_at_depth(5.0)])
    s3 = DE.inverse_depth(rows)
    assert np.isnan(s3[:3]).all()
    assert s3[3] == pytest.approx(0.2)


def test_fit_double_exponential_recovers_the_curve():
    rng = np.random.default_rng(7)
    z = rng.uniform(5, 60, 300)
    v = DE.row_at_depth(z) + rng.normal(0, 0.3, z.size)
    rep = fit_double_exponential(v, z)
    zz = np.linspace(5, 60, 100)
    assert np.abs(rep.model.row_at_depth(zz) - DE.row_at_depth(zz)).max() < 0.3
    assert rep.rmse_px == pytest.approx(0.3, rel=0.15)
    assert rep.n_points == 300 and rep.residuals_px.shape == (300,)


def test_fit_double_exponential_ignores_non_finite_pairs_and_checks_inputs():
    z = np.linspace(5, 50, 20)
    v = DE.row_at_depth(z)
    v[3] = np.nan
    assert fit_double_exponential(v, z).n_points == 19
    with pytest.raises(CalibrationError, match="at least 8"):
        fit_double_exponential(v[:7], z[:7])
    with pytest.raises(CalibrationError, match="pair up"):
        fit_double_exponential(v, z[:5])
