"""Tests of filters/ekf.py: the EKF baseline in predictor form."""

from __future__ import annotations

import numpy as np
import pytest

from frontal3d.errors import NumericalError
from frontal3d.filters.ekf import ExtendedKalmanFilter, ekf_step
from frontal3d.filters.sdre import sdre_step
from frontal3d.models.linear import LinearModel
from frontal3d.models.sfm3d import SFM3DModel, sfm_input, sfm_rhs


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(99)


def sfm_sequence(rng, n_steps=30, dt=0.02):
    u = sfm_input(rng.normal(size=(n_steps, 3)), 0.1 * rng.normal(size=(n_steps, 3)))
    y = np.array([0.1, -0.05]) + 0.01 * rng.normal(size=(n_steps, 2))
    return SFM3DModel(dt_s=dt), np.array([0.12, -0.04, 0.2]), y, u


def numeric_jacobian(f, x, h=1e-4):
    cols = [(f(x + h * e) - f(x - h * e)) / (2 * h) for e in np.eye(x.size)]
    return np.stack(cols, axis=-1)


def reference_ekf(dt, x0, P0, Q, R, ys, us):
    """Predictor-form EKF from the equations, with numerical Jacobians and explicit inverses."""
    x, P = x0.copy(), P0.copy()
    H = np.eye(2, 3)
    out = []
    for y, u in zip(ys, us, strict=True):
        F = numeric_jacobian(lambda s, u=u: s + dt * sfm_rhs(s, u), x)
        S_inv = np.linalg.inv(H @ P @ H.T + R)
        x_next = x + dt * sfm_rhs(x, u) + F @ P @ H.T @ S_inv @ (y - x[:2])
        P = F @ P @ F.T + Q - F @ P @ H.T @ S_inv @ H @ P @ F.T
        x = x_next
        out.append((x, P))
    return out


def test_ekf_equals_reference_on_sfm(rng):
    model, x0, y, u = sfm_sequence(rng)
    P0, Q, R = np.diag([1e-3, 1e-3, 1e-1]), 1e-6 * np.eye(3), 1e-4 * np.eye(2)
    ref = reference_ekf(model.dt_s, x0, P0, Q, R, y, u)
    x, P = x0, P0
    for k in range(len(y)):
        x, P, ok = ekf_step(model, x, P, y[k], u[k], Q, R)
        assert ok
        np.testing.assert_allclose(x, ref[k][0], rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(P, ref[k][1], rtol=1e-8, atol=1e-12)


def test_ekf_differs_from_sdre_on_sfm_but_not_on_lti(rng):
    model, x0, y, u = sfm_sequence(rng)
    P0, Q, R = np.diag([1e-3, 1e-3, 1e-1]), 1e-6 * np.eye(3), 1e-4 * np.eye(2)
    e = ekf_step(model, x0, P0, y[0], u[0], Q, R)
    s = sdre_step(model, x0, P0, y[0], u[0], Q, R)
    # same open-loop prediction (A(s) s + B u is the Euler step) and same C, but the gain and the
    # covariance use the Jacobian F instead of the SDC matrix A(s)
    np.testing.assert_allclose(model.step(x0, u[0]), np.einsum("ij,j->i", model.A(x0, u[0]), x0)
                               + model.B(x0, u[0]) @ u[0], rtol=1e-14)
    assert np.max(np.abs(e.x - s.x)) > 1e-7
    assert np.max(np.abs(e.P - s.P)) > 1e-7

    lti = LinearModel(0.9 * np.eye(3) + 0.05 * rng.normal(size=(3, 3)), rng.normal(size=(3, 2)),
                      rng.normal(size=(2, 3)), rng.normal(size=(2, 2)))
    x, P = np.zeros(3), np.eye(3)
    xs, Ps = x, P
    for _ in range(50):
        yk, uk = rng.normal(size=2), rng.normal(size=2)
        x, P, _ = ekf_step(lti, x, P, yk, uk, np.eye(3), np.eye(2))
        xs, Ps, _ = sdre_step(lti, xs, Ps, yk, uk, np.eye(3), np.eye(2))
        np.testing.assert_allclose(x, xs, rtol=0, atol=1e-12 * (1 + np.abs(xs).max()))
        np.testing.assert_allclose(P, Ps, rtol=0, atol=1e-12 * np.abs(Ps).max())


def test_class_equals_pure_function(rng):
    model, x0, y, u = sfm_sequence(rng)
    P0, Q, R = np.diag([1e-3, 1e-3, 1e-1]), 1e-6 * np.eye(3), 1e-4 * np.eye(2)
    filt = ExtendedKalmanFilter(model, x0, P0, Q, R)
    x, P = x0, P0
    for k in range(len(y)):
        x, P, _ = ekf_step(model, x, P, y[k], u[k], Q, R)
        np.testing.assert_array_equal(filt.step(y[k], u[k]), x)
        np.testing.assert_array_equal(filt.P, P)
    assert filt.k == len(y)


@pytest.mark.parametrize("batch", [(), (1,), (5,)])
def test_batched_step_equals_loop(rng, batch):
    model = SFM3DModel(dt_s=0.05)
    x = np.concatenate([0.2 * rng.normal(size=batch + (2,)), rng.uniform(0.1, 0.5, batch + (1,))], -1)
    P = np.broadcast_to(np.diag([1e-3, 1e-3, 1e-1]), batch + (3, 3)).copy()
    y = x[..., :2] + 0.01 * rng.normal(size=batch + (2,))
    u = sfm_input(rng.normal(size=batch + (3,)), 0.1 * rng.normal(size=batch + (3,)))
    Q, R = 1e-6 * np.eye(3), 1e-4 * np.eye(2)
    copies = [a.copy() for a in (x, P, y, u)]
    res = ekf_step(model, x, P, y, u, Q, R)
    assert res.x.shape == batch + (3,) and res.P.shape == batch + (3, 3) and res.ok.shape == batch
    for original, kept in zip((x, P, y, u), copies, strict=True):
        np.testing.assert_array_equal(original, kept)
    for idx in np.ndindex(*batch):
        one = ekf_step(model, x[idx], P[idx], y[idx], u[idx], Q, R)
        np.testing.assert_allclose(res.x[idx], one.x, rtol=1e-15, atol=1e-17)
        np.testing.assert_allclose(res.P[idx], one.P, rtol=1e-15, atol=1e-17)


def _singular_batch(rng):
    model = SFM3DModel(dt_s=0.05)
    x = np.tile([0.1, -0.05, 0.25], (4, 1)) + 0.01 * rng.normal(size=(4, 3))
    P = np.broadcast_to(np.diag([1e-3, 1e-3, 1e-1]), (4, 3, 3)).copy()
    R = np.broadcast_to(1e-4 * np.eye(2), (4, 2, 2)).copy()
    P[0] = 0.0
    R[0] = 0.0
    u = sfm_input(rng.normal(size=(4, 3)), np.zeros((4, 3)))
    return model, x, P, x[:, :2] + 0.01, u, 1e-6 * np.eye(3), R


def test_singular_element_flagged_alone(rng):
    model, x, P, y, u, Q, R = _singular_batch(rng)
    res = ekf_step(model, x, P, y, u, Q, R)
    np.testing.assert_array_equal(res.ok, [False, True, True, True])
    np.testing.assert_array_equal(res.x[0], x[0])
    for i in (1, 2, 3):
        one = ekf_step(model, x[i], P[i], y[i], u[i], Q, R[i])
        np.testing.assert_allclose(res.x[i], one.x, rtol=1e-15, atol=1e-17)


def test_class_raise_and_hold(rng):
    model, x, P, y, u, Q, R = _singular_batch(rng)
    with pytest.raises(NumericalError, match=r"batch elements \[\[0\]\]"):
        ExtendedKalmanFilter(model, x, P, Q, R).step(y, u)
    held = ExtendedKalmanFilter(model, x, P, Q, R, on_singular="hold")
    held.step(y, u)
    np.testing.assert_array_equal(held.last_ok, [False, True, True, True])
    np.testing.assert_array_equal(held.x[0], x[0])
    np.testing.assert_array_equal(held.P[0], 0.0)


def test_nominal_sfm_run_recovers_depth(nominal_run, run_filter):
    run = nominal_run
    xs, Ps = run_filter(ExtendedKalmanFilter(run.model, run.x0, run.P0, run.Q, run.R), run)
    e3 = np.abs(xs[:, 2] - run.s_true[:, 2])
    # measured: e3(0)/e3(1 s) = 4.8e4, e3(0)/max e3(last second) = 2.9e13 (rounding level)
    assert e3[0] / e3[1000] > 4e4
    assert e3[0] / e3[-1000:].max() > 1e12
    np.testing.assert_array_equal(Ps, np.swapaxes(Ps, -1, -2))
    assert np.linalg.eigvalsh(Ps).min() > 0
