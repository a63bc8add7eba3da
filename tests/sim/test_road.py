"""The synthetic drive's road and motions (sim/road.py): smooth primitives and the centreline, exact."""

from __future__ import annotations

import numpy as np
import pytest

from frontal3d.sim.road import Ramp, Road, Weave


def test_ramp_integral_and_rate_are_consistent():
    r = Ramp(2.0, 3.0, 4.0)
    t = np.linspace(-1, 8, 9001)
    v = r.value(t)
    assert v[0] == 0.0 and v[-1] == pytest.approx(4.0)
    np.testing.assert_allclose(np.gradient(v, t), r.rate(t), atol=2e-3)
    integ = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(t))])
    i0 = np.searchsorted(t, 0.0)
    np.testing.assert_allclose(r.integral(t) - r.integral(np.array(0.0)), integ - integ[i0], atol=1e-5)


def test_weave_rate_is_the_derivative_and_vanishes_outside():
    w = Weave(t0_s=1.0, t1_s=6.0, amplitude_m=1.6, period_s=2.6, ramp_s=1.2)
    t = np.linspace(0, 7, 14001)
    np.testing.assert_allclose(np.gradient(w.value(t), t), w.rate(t), atol=1e-3)
    assert w.value(np.array([0.5, 6.5])).tolist() == [0.0, 0.0]


def test_road_centre_is_the_integral_of_its_heading():
    road = Road(knots_s_m=(0.0, 50.0, 100.0, 170.0, 220.0), curvature_per_m=(0, 0, 1 / 220, 1 / 220, 0))
    s = np.linspace(-100, 500, 6001)
    c = road.centre(s)
    ph = road.heading(s)
    np.testing.assert_allclose(np.gradient(c[:, 0], s), np.cos(ph), atol=1e-6)
    np.testing.assert_allclose(np.gradient(c[:, 1], s), np.sin(ph), atol=1e-6)
    np.testing.assert_allclose(np.gradient(ph, s), road.curvature(s), atol=3e-6)  # kinks at the knots
    np.testing.assert_allclose(road.centre(np.array([0.0, 30.0])), [[0, 0], [30, 0]], atol=1e-12)
    # an arc of 70 m at R = 220 m turns by 70 / 220 rad, each clothoid adds half its length / R
    assert ph[-1] == pytest.approx((70 + 50) / 220, rel=1e-12)
