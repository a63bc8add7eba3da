"""Tests of filters/sdre.py: the SDRE predictor step and its stateful wrapper."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

from frontal3d.errors import NumericalError, ShapeError
from frontal3d.filters.sdre import SDREFilter, sdre_step
from frontal3d.models.linear import LinearModel
from frontal3d.models.observation import GroundPlane
from frontal3d.models.planar import PlanarCarModel
from frontal3d.models.sfm3d import SFM3DModel, sfm_input


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20240611)


def random_spd(rng: np.random.Generator, n: int, floor: float = 0.1) -> np.ndarray:
    G = rng.normal(size=(n, n))
    return G @ G.T / n + floor * np.eye(n)


def random_lti(rng: np.random.Generator, n: int, radius: float) -> LinearModel:
    """LTI model with p = m = 2 and A scaled to spectral radius ``radius``."""
    A = rng.normal(size=(n, n))
    A *= radius / np.max(np.abs(np.linalg.eigvals(A)))
    return LinearModel(A, rng.normal(size=(n, 2)), rng.normal(size=(2, n)), rng.normal(size=(2, 2)))


def reference_predictor_kf(model, x0, P0, Q, R, ys, us):
    """One-step-predictor Kalman filter written out with explicit inverses (the reference)."""
    A, B, C, D = model.A_, model.B_, model.C_, model.D_
    x, P = x0.copy(), P0.copy()
    xs, Ps = [], []
    for y, u in zip(ys, us, strict=True):
        S_inv = np.linalg.inv(C @ P @ C.T + R)
        L = A @ P @ C.T @ S_inv
        x = A @ x + B @ u + L @ (y - C @ x - D @ u)
        P = A @ P @ A.T + Q - A @ P @ C.T @ S_inv @ C @ P @ A.T
        xs.append(x)
        Ps.append(P)
    return np.array(xs), np.array(Ps)


def simulate_lti(rng, model, Q, R, x0, n_steps):
    """Noisy data ``y(k), u(k)`` of ``model`` with process and measurement noise Q, R."""
    us = rng.normal(size=(n_steps, model.n_u))
    x = x0.copy()
    ys = np.empty((n_steps, model.n_y))
    Lq, Lr = np.linalg.cholesky(Q), np.linalg.cholesky(R)
    for k in range(n_steps):
        ys[k] = model.C_ @ x + model.D_ @ us[k] + Lr @ rng.normal(size=model.n_y)
        x = model.A_ @ x + model.B_ @ us[k] + Lq @ rng.normal(size=model.n_x)
    return ys, us


@pytest.mark.parametrize("n", [3, 4])
@pytest.mark.parametrize("radius", [0.8, 1.05])
def test_sdre_equals_reference_kalman_on_lti(rng, n, radius):
    model = random_lti(rng, n, radius)
    Q, R, P0 = random_spd(rng, n), random_spd(rng, 2), 2.0 * np.eye(n)
    x0 = rng.normal(size=n)
    ys, us = simulate_lti(rng, model, Q, R, x0, 50)
    xs_ref, Ps_ref = reference_predictor_kf(model, np.zeros(n), P0, Q, R, ys, us)

    x, P = np.zeros(n), P0
    for k in range(50):
        x, P, ok = sdre_step(model, x, P, ys[k], us[k], Q, R)
        assert ok
        scale_x = 1.0 + np.max(np.abs(xs_ref[k]))
        scale_P = np.max(np.abs(Ps_ref[k]))
        np.testing.assert_allclose(x, xs_ref[k], rtol=0, atol=1e-12 * scale_x)
        np.testing.assert_allclose(P, Ps_ref[k], rtol=0, atol=1e-12 * scale_P)


@pytest.mark.parametrize("n", [3, 4])
@pytest.mark.parametrize("radius", [0.8, 1.2])
def test_sdre_covariance_converges_to_predictor_dare(rng, n, radius):
    model = random_lti(rng, n, radius)
    Q, R = random_spd(rng, n), random_spd(rng, 2)
    # Predictor form: P = A P Aᵀ + Q − A P Cᵀ (C P Cᵀ + R)⁻¹ C P Aᵀ is scipy's DARE with
    # a = Aᵀ, b = Cᵀ (the control/estimation duality).
    P_dare = scipy.linalg.solve_discrete_are(model.A_.T, model.C_.T, Q, R)
    x, P = np.zeros(n), np.eye(n)
    y, u = np.zeros(2), np.zeros(2)
    for _ in range(1000):
        x, P, ok = sdre_step(model, x, P, y, u, Q, R)
        assert ok
    np.testing.assert_allclose(P, P_dare, rtol=0, atol=1e-9 * np.max(np.abs(P_dare)))
    # the convention check: P_dare is a fixed point of the predictor recursion itself
    A, C = model.A_, model.C_
    S = C @ P_dare @ C.T + R
    fixed = A @ P_dare @ A.T + Q - A @ P_dare @ C.T @ np.linalg.solve(S, C @ P_dare @ A.T)
    np.testing.assert_allclose(fixed, P_dare, rtol=0, atol=1e-9 * np.max(np.abs(P_dare)))


def test_sdre_filter_class_equals_pure_function(rng):
    model = SFM3DModel(dt_s=0.01)
    x0 = np.array([0.1, -0.05, 0.3])
    P0, Q, R = np.diag([1e-3, 1e-3, 1e-1]), 1e-6 * np.eye(3), 1e-4 * np.eye(2)
    u = sfm_input(rng.normal(size=(20, 3)), 0.1 * rng.normal(size=(20, 3)))
    y = x0[:2] + 0.01 * rng.normal(size=(20, 2))
    filt = SDREFilter(model, x0, P0, Q, R)
    x, P = x0, P0
    for k in range(20):
        x, P, _ = sdre_step(model, x, P, y[k], u[k], Q, R)
        np.testing.assert_array_equal(filt.step(y[k], u[k]), x)
        np.testing.assert_array_equal(filt.P, P)
    assert filt.k == 20
    assert filt.last_ok.shape == () and bool(filt.last_ok)


@pytest.mark.parametrize("batch", [(), (1,), (5,), (2, 3)])
def test_batched_step_equals_loop_of_single_steps(rng, batch):
    model = SFM3DModel(dt_s=0.05)
    x = np.concatenate([0.2 * rng.normal(size=batch + (2,)), rng.uniform(0.1, 0.5, batch + (1,))], -1)
    P = np.broadcast_to(np.diag([1e-3, 1e-3, 1e-1]), batch + (3, 3)) + random_spd(rng, 3, 0.0) * 1e-4
    y = x[..., :2] + 0.01 * rng.normal(size=batch + (2,))
    u = sfm_input(rng.normal(size=batch + (3,)), 0.1 * rng.normal(size=batch + (3,)))
    Q, R = 1e-6 * np.eye(3), 1e-4 * np.eye(2)
    copies = [a.copy() for a in (x, P, y, u, Q, R)]

    res = sdre_step(model, x, P, y, u, Q, R)

    assert res.x.shape == batch + (3,)
    assert res.P.shape == batch + (3, 3)
    assert res.ok.shape == batch and res.ok.dtype == bool
    for original, kept in zip((x, P, y, u, Q, R), copies, strict=True):
        np.testing.assert_array_equal(original, kept)  # inputs are not mutated
    for idx in np.ndindex(*batch):
        single = sdre_step(model, x[idx], P[idx], y[idx], u[idx], Q, R)
        np.testing.assert_allclose(res.x[idx], single.x, rtol=1e-15, atol=1e-17)
        np.testing.assert_allclose(res.P[idx], single.P, rtol=1e-15, atol=1e-17)
        assert bool(res.ok[idx]) and bool(single.ok)


def test_shared_state_broadcasts_against_batched_input(rng):
    model = SFM3DModel(dt_s=0.05)
    x, P = np.array([0.1, 0.0, 0.25]), np.diag([1e-3, 1e-3, 1e-1])
    u = sfm_input(rng.normal(size=(4, 3)), np.zeros((4, 3)))
    res = sdre_step(model, x, P, x[:2], u, 1e-6 * np.eye(3), 1e-4 * np.eye(2))
    assert res.x.shape == (4, 3) and res.P.shape == (4, 3, 3) and res.ok.shape == (4,)
    for i in range(4):
        single = sdre_step(model, x, P, x[:2], u[i], 1e-6 * np.eye(3), 1e-4 * np.eye(2))
        np.testing.assert_allclose(res.x[i], single.x, rtol=1e-15)


def _batch_problem(rng, n_batch=5):
    model = SFM3DModel(dt_s=0.05)
    x = np.concatenate([0.2 * rng.normal(size=(n_batch, 2)), rng.uniform(0.1, 0.5, (n_batch, 1))], -1)
    P = np.broadcast_to(np.diag([1e-3, 1e-3, 1e-1]), (n_batch, 3, 3)).copy()
    y = x[:, :2] + 0.01 * rng.normal(size=(n_batch, 2))
    u = sfm_input(rng.normal(size=(n_batch, 3)), 0.1 * rng.normal(size=(n_batch, 3)))
    Q = np.broadcast_to(1e-6 * np.eye(3), (n_batch, 3, 3)).copy()
    R = np.broadcast_to(1e-4 * np.eye(2), (n_batch, 2, 2)).copy()
    return model, x, P, y, u, Q, R


@pytest.mark.parametrize("fault", ["nan_R", "zero_P_and_R"])
def test_singular_element_is_flagged_alone(rng, fault):
    model, x, P, y, u, Q, R = _batch_problem(rng)
    bad = 2
    if fault == "nan_R":
        R[bad, 0, 1] = R[bad, 1, 0] = np.nan
    else:
        P[bad] = 0.0
        R[bad] = 0.0
    res = sdre_step(model, x, P, y, u, Q, R)
    np.testing.assert_array_equal(res.ok, [True, True, False, True, True])
    np.testing.assert_array_equal(res.x[bad], x[bad])  # the failed element is returned unchanged
    np.testing.assert_array_equal(res.P[bad], P[bad])
    for i in (0, 1, 3, 4):
        single = sdre_step(model, x[i], P[i], y[i], u[i], Q[i], R[i])
        np.testing.assert_allclose(res.x[i], single.x, rtol=1e-15, atol=1e-17)
        np.testing.assert_allclose(res.P[i], single.P, rtol=1e-15, atol=1e-17)


def test_non_finite_measurement_is_flagged(rng):
    model, x, P, y, u, Q, R = _batch_problem(rng)
    y[4, 1] = np.inf
    res = sdre_step(model, x, P, y, u, Q, R)
    np.testing.assert_array_equal(res.ok, [True, True, True, True, False])
    np.testing.assert_array_equal(res.x[4], x[4])


def test_class_raise_names_the_singular_element(rng):
    model, x, P, y, u, Q, R = _batch_problem(rng)
    P[3] = 0.0
    R[3] = 0.0
    filt = SDREFilter(model, x, P, Q, R, on_singular="raise")
    with pytest.raises(NumericalError, match=r"step 0, batch elements \[\[3\]\]"):
        filt.step(y, u)
    assert filt.k == 0  # the failed step did not advance the filter
    np.testing.assert_array_equal(filt.x, x)


def test_class_hold_keeps_the_singular_element(rng):
    model, x, P, y, u, Q, R = _batch_problem(rng)
    P[3] = 0.0
    R[3] = 0.0
    filt = SDREFilter(model, x, P, Q, R, on_singular="hold")
    ref = sdre_step(model, x, P, y, u, Q, R)
    out = filt.step(y, u)
    np.testing.assert_array_equal(filt.last_ok, [True, True, True, False, True])
    np.testing.assert_array_equal(out[3], x[3])
    np.testing.assert_array_equal(filt.P[3], P[3])
    np.testing.assert_array_equal(out, ref.x)
    assert filt.k == 1


def test_class_rejects_bad_arguments():
    model = SFM3DModel(dt_s=0.01)
    good = dict(x0=np.array([0.0, 0.0, 0.3]), P0=np.eye(3), Q=np.eye(3), R=np.eye(2))
    with pytest.raises(ValueError, match="on_singular: expected 'raise' or 'hold', got 'ignore'"):
        SDREFilter(model, **good, on_singular="ignore")
    with pytest.raises(ShapeError, match=r"P0: expected shape \(\.\.\., 3, 3\)"):
        SDREFilter(model, **{**good, "P0": np.eye(2)})
    with pytest.raises(ShapeError, match=r"R: expected shape \(\.\.\., 2, 2\)"):
        SDREFilter(model, **{**good, "R": np.eye(3)})
    filt = SDREFilter(model, **good)
    with pytest.raises(ShapeError, match=r"u: expected shape \(\.\.\., 7\)"):
        filt.step(np.zeros(2), np.zeros(6))


def test_class_does_not_alias_caller_arrays():
    model = SFM3DModel(dt_s=0.01)
    x0, P0 = np.array([0.0, 0.0, 0.3]), np.eye(3)
    filt = SDREFilter(model, x0, P0, np.eye(3), np.eye(2))
    filt.step(np.array([0.1, 0.1]), sfm_input([1.0, 0.0, 0.0], [0.0, 0.0, 0.0]))
    np.testing.assert_array_equal(x0, [0.0, 0.0, 0.3])
    np.testing.assert_array_equal(P0, np.eye(3))


def test_nominal_sfm_run_recovers_depth(nominal_run, run_filter):
    run = nominal_run
    xs, Ps = run_filter(SDREFilter(run.model, run.x0, run.P0, run.Q, run.R), run)
    e3 = np.abs(xs[:, 2] - run.s_true[:, 2])
    # measured: e3(0)/e3(1 s) = 4.7e4, e3(0)/max e3(last second) = 3.7e13 (rounding level)
    assert e3[0] / e3[1000] > 4e4
    assert e3[0] > 1e12 * e3[-1000:].max()  # multiplied out: the last second may be exactly 0
    np.testing.assert_array_equal(Ps, np.swapaxes(Ps, -1, -2))
    assert np.linalg.eigvalsh(Ps).min() > 0


def _planar_models():
    gp = GroundPlane(fy_px=362.0, cy_px=86.0, camera_height_m=1.65, pitch_rad=0.01)
    return [
        PlanarCarModel(dt_s=0.1, fx_px=360.0, cx_px=305.0, fy_px=362.0, vertical=gp, cues=cues,
                       estimate_horizon=True)
        for cues in (("contact",), ("contact", "height"))  # two and three outputs
    ]


@pytest.mark.parametrize("which", ["sfm3d", "planar_2_outputs", "planar_3_outputs"])
def test_step_equals_the_sdc_formula_written_out(rng, which):
    # sdre_step predicts with model.step / model.measure; the SDC contract makes that A x + B u and
    # C x + D u, so the step equals the paper's eqs 5-7 written with all four matrices
    if which == "sfm3d":
        model = SFM3DModel(dt_s=0.01)
        x = np.column_stack([rng.normal(0, 0.3, (4, 2)), rng.uniform(0.05, 0.5, 4)])
        u = sfm_input(rng.normal(size=(4, 3)), 0.1 * rng.normal(size=(4, 3)))
    else:
        model = _planar_models()[0 if which == "planar_2_outputs" else 1]
        x = np.zeros((4, model.n_x))
        x[:, 0], x[:, 1] = rng.uniform(-0.5, 0.5, 4), 1.0 / rng.uniform(5.0, 60.0, 4)
        x[:, 2], x[:, 3] = rng.normal(0, 1, 4), rng.normal(0, 5, 4)
        x[:, 4:] = [1.5, 88.0][: model.n_x - 4]
        u = np.column_stack([rng.normal(0, 1, (4, 2)), rng.uniform(5, 20, 4), rng.normal(0, 0.1, (4, 3)),
                             np.ones(4)])
    n, p = model.n_x, model.n_y
    P = np.stack([random_spd(rng, n, floor=0.01) for _ in range(4)])
    Q, R = random_spd(rng, n, floor=0.01), random_spd(rng, p, floor=1.0)
    y = model.measure(x, u) + rng.normal(size=(4, p))
    res = sdre_step(model, x, P, y, u, Q, R)
    assert res.ok.all()
    for i in range(4):
        A, B, C, D = (getattr(model, name)(x[i], u[i]) for name in "ABCD")
        S = C @ P[i] @ C.T + R
        G = np.linalg.solve(S, C @ P[i] @ A.T)
        x_ref = A @ x[i] + B @ u[i] + G.T @ (y[i] - C @ x[i] - D @ u[i])
        P_ref = A @ P[i] @ A.T + Q - A @ P[i] @ C.T @ G
        np.testing.assert_allclose(res.x[i], x_ref, rtol=1e-12, atol=1e-12 * np.abs(x_ref).max())
        np.testing.assert_allclose(res.P[i], P_ref, rtol=1e-12, atol=1e-12 * np.abs(P_ref).max())
