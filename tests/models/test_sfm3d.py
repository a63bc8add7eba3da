"""Tests of models/sfm3d.py: the 3-D SFM model, its SDC factorisation and its Jacobians."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from frontal3d.errors import ShapeError
from frontal3d.models.protocol import SDCModel
from frontal3d.models.sfm3d import (
    SFM3DModel,
    point_from_state,
    sfm_input,
    sfm_rhs,
    state_from_point,
    unknown_input_rhs,
)


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(61)


ratio = st.floats(-2.0, 2.0, allow_nan=False)
inv_depth = st.floats(1e-3, 10.0, allow_nan=False)
speed = st.floats(-30.0, 30.0, allow_nan=False)
rate = st.floats(-3.0, 3.0, allow_nan=False)
period = st.floats(1e-4, 0.1, allow_nan=False)
states = st.tuples(ratio, ratio, inv_depth).map(np.array)
inputs = st.tuples(speed, speed, speed, rate, rate, rate).map(lambda t: sfm_input(t[:3], t[3:]))


def rhs_term_magnitudes(s, u):
    """Sum of |term| of each row of eq. 61-62: the scale rounding errors are relative to."""
    s1, s2, s3 = s
    v1, v2, v3, w1, w2, w3 = u[:6]
    t1 = [w3 * s2, w2, w2 * s1**2, w1 * s1 * s2, v3 * s1 * s3, v1 * s3]
    t2 = [w3 * s1, w1, w2 * s1 * s2, w1 * s2**2, v3 * s2 * s3, v2 * s3]
    t3 = [v3 * s3**2, w2 * s1 * s3, w1 * s2 * s3]
    return np.array([np.abs(t).sum() for t in (t1, t2, t3)])


@settings(max_examples=300, deadline=None)
@given(s=states, u=inputs, dt=period)
def test_sdc_form_is_the_euler_step(s, u, dt):
    model = SFM3DModel(dt_s=dt)
    sdc = model.A(s, u) @ s + model.B(s, u) @ u
    euler = s + dt * sfm_rhs(s, u)
    scale = np.abs(s) + dt * rhs_term_magnitudes(s, u)
    # relative to the size of the terms; the 1e-300 floor only admits subnormal rounding (absolute)
    assert np.all(np.abs(sdc - euler) <= 1e-15 * scale + 1e-300)
    np.testing.assert_array_equal(model.step(s, u), euler)


def test_known_values_of_the_rhs():
    # camera moving forward at 1 m/s towards a static point 2 m ahead on the axis: d(1/Z)/dt = 1/Z^2
    np.testing.assert_allclose(sfm_rhs(np.array([0.0, 0.0, 0.5]), sfm_input([0, 0, 1.0], [0, 0, 0])),
                               [0.0, 0.0, 0.25], atol=1e-17)
    # camera moving right at 1 m/s, point at X = 1, Z = 2: dX/dt = -1, so d(X/Z)/dt = -0.5
    np.testing.assert_allclose(sfm_rhs(np.array([0.5, 0.0, 0.5]), sfm_input([1.0, 0, 0], [0, 0, 0])),
                               [-0.5, 0.0, 0.0], atol=1e-17)
    # yaw about the camera's y (down) axis at w2 rad/s, point on the optical axis: d(X/Z)/dt = -w2
    np.testing.assert_allclose(sfm_rhs(np.array([0.0, 0.0, 0.25]), sfm_input([0, 0, 0], [0, 0.2, 0])),
                               [-0.2, 0.0, 0.0], atol=1e-17)
    # object moving away at q3 = 1 m/s from a static camera, Z = 2: d(1/Z)/dt = -1/Z^2
    np.testing.assert_allclose(unknown_input_rhs(np.array([0.0, 0.0, 0.5]), np.array([0.0, 0.0, 1.0])),
                               [0.0, 0.0, -0.25], atol=1e-17)


@pytest.mark.parametrize(("s_batch", "u_batch"), [((), ()), ((5,), ()), ((), (5,)), ((2, 3), (3,))])
def test_rhs_broadcast_batch_and_values(rng, s_batch, u_batch):
    # one preallocated output of the broadcast batch; each element equals the unbatched evaluation
    s = np.concatenate([rng.normal(size=s_batch + (2,)), rng.uniform(0.1, 1.0, s_batch + (1,))], axis=-1)
    u = sfm_input(rng.normal(size=u_batch + (3,)), rng.normal(size=u_batch + (3,)))
    q = rng.normal(size=u_batch + (3,))
    batch = np.broadcast_shapes(s_batch, u_batch)
    f, g = sfm_rhs(s, u), unknown_input_rhs(s, q)
    assert f.shape == g.shape == batch + (3,) and f.dtype == g.dtype == np.float64
    s_b, u_b, q_b = (np.broadcast_to(a, batch + a.shape[-1:]) for a in (s, u, q))
    for idx in np.ndindex(*batch):
        np.testing.assert_array_equal(f[idx], sfm_rhs(s_b[idx], u_b[idx]))
        np.testing.assert_array_equal(g[idx], unknown_input_rhs(s_b[idx], q_b[idx]))


def _trajectory(t):
    """A point r(t) (m), its derivative, and the camera twist; v_q then follows from eq. 60."""
    r = np.array([0.5 + 0.3 * np.sin(0.7 * t), -0.2 + 0.1 * np.cos(1.3 * t), 4.0 - 0.5 * t + 0.2 * np.sin(t)])
    dr = np.array([0.21 * np.cos(0.7 * t), -0.13 * np.sin(1.3 * t), -0.5 + 0.2 * np.cos(t)])
    v_c = np.array([0.5 * np.sin(2 * t), 0.5 * np.cos(1.5 * t), 0.2 * np.sin(t)])
    omega = np.array([0.05 * np.sin(t), 0.1 * np.cos(0.5 * t), 0.03])
    v_q = dr + v_c + np.cross(omega, r)  # dr/dt = v_q - v_c - omega x r
    return r, v_c, omega, v_q


@pytest.mark.parametrize("t", [0.0, 0.4, 1.3, 2.9])
def test_model_with_unknown_input_matches_point_kinematics(t):
    h = 1e-5
    ds_numeric = (state_from_point(_trajectory(t + h)[0]) - state_from_point(_trajectory(t - h)[0])) / (2 * h)
    r, v_c, omega, v_q = _trajectory(t)
    s = state_from_point(r)
    ds_model = sfm_rhs(s, sfm_input(v_c, omega)) + unknown_input_rhs(s, v_q)
    np.testing.assert_allclose(ds_model, ds_numeric, rtol=1e-8, atol=1e-10)


def test_euler_integration_converges_to_the_point_trajectory():
    """Integrating step + dt * unknown_input_rhs over 1 s tracks s(r(t)) with first-order error."""
    errors = []
    for dt in (1e-3, 5e-4):
        model = SFM3DModel(dt_s=dt)
        s = state_from_point(_trajectory(0.0)[0])
        for k in range(round(1.0 / dt)):
            _, v_c, omega, v_q = _trajectory(k * dt)
            s = model.step(s, sfm_input(v_c, omega)) + dt * unknown_input_rhs(s, v_q)
        errors.append(np.max(np.abs(s - state_from_point(_trajectory(1.0)[0]))))
    assert errors[0] < 1e-4
    assert 1.8 < errors[0] / errors[1] < 2.2  # explicit Euler: halving dt halves the error


@settings(max_examples=200, deadline=None)
@given(s=states, u=inputs, dt=period)
def test_jacobians_match_central_differences(s, u, dt):
    model = SFM3DModel(dt_s=dt)
    h = 1e-6

    def central(f):
        return np.stack([(f(s + h * e, u) - f(s - h * e, u)) / (2 * h) for e in np.eye(3)], axis=-1)

    # step is quadratic in s, so central differences are exact up to rounding (~eps |step| / h)
    tol = 1e-9 * (1.0 + np.abs(model.step(s, u)).max())
    np.testing.assert_allclose(model.step_jacobian(s, u), central(model.step), rtol=0, atol=tol)
    np.testing.assert_allclose(model.measure_jacobian(s, u), central(model.measure), rtol=0, atol=1e-9)


def observability_matrix(model, s, u):
    A, C = model.A(s, u), model.C(s, u)
    return np.vstack([C, C @ A, C @ A @ A])


@pytest.mark.parametrize("v_c", [[0.5, 0.0, 0.0], [0.0, -0.3, 0.0], [0.5, 0.3, 0.2], [0.0, 0.0, 1.0]])
def test_observable_when_translating_across_the_line_of_sight(v_c):
    model = SFM3DModel(dt_s=0.01)
    s = np.array([0.1, -0.05, 0.3])
    O = observability_matrix(model, s, sfm_input(v_c, [0.02, -0.03, 0.01]))
    assert np.linalg.matrix_rank(O) == 3
    # a forward-only translation is still across the line of sight unless the point is on the axis
    assert np.linalg.svd(O, compute_uv=False)[-1] > 1e-4


@settings(max_examples=100, deadline=None)
@given(s=states, c=st.floats(-20.0, 20.0, allow_nan=False), w=st.tuples(rate, rate, rate))
def test_depth_unobservable_along_the_line_of_sight(s, c, w):
    """v_c = c [s1, s2, 1] (zero for c = 0): the SDC pair loses rank and s3 is the unobservable state."""
    model = SFM3DModel(dt_s=0.01)
    v_c = c * np.array([s[0], s[1], 1.0])
    O = observability_matrix(model, s, sfm_input(v_c, w))
    np.testing.assert_array_equal(O @ np.array([0.0, 0.0, 1.0]), 0.0)
    assert np.linalg.matrix_rank(O) == 2


def test_depth_unobservable_for_a_static_camera():
    model = SFM3DModel(dt_s=0.01)
    O = observability_matrix(model, np.array([0.2, 0.1, 0.5]), sfm_input([0, 0, 0], [0.1, 0.0, 0.0]))
    assert np.linalg.matrix_rank(O) == 2


def test_is_an_sdc_model():
    model = SFM3DModel(dt_s=1e-3)
    assert isinstance(model, SDCModel)
    assert (model.n_x, model.n_u, model.n_y, model.dt_s) == (3, 7, 2, 1e-3)


@pytest.mark.parametrize("dt", [0.0, -1e-3, float("nan"), float("inf")])
def test_bad_sample_period_raises(dt):
    with pytest.raises(ShapeError, match=r"dt_s: expected a positive finite sample period in s, got"):
        SFM3DModel(dt_s=dt)


@pytest.mark.parametrize("batch", [(), (1,), (5,), (2, 3)])
def test_shapes_and_batched_values(rng, batch):
    model = SFM3DModel(dt_s=0.01)
    s = np.concatenate([rng.normal(size=batch + (2,)), rng.uniform(0.1, 1.0, batch + (1,))], axis=-1)
    u = sfm_input(rng.normal(size=batch + (3,)), rng.normal(size=batch + (3,)))
    s_copy, u_copy = s.copy(), u.copy()
    shapes = {"A": (3, 3), "B": (3, 7), "C": (2, 3), "D": (2, 7), "step": (3,), "measure": (2,),
              "step_jacobian": (3, 3), "measure_jacobian": (2, 3)}
    out = {name: getattr(model, name)(s, u) for name in shapes}
    for name, tail in shapes.items():
        assert out[name].shape == batch + tail, name
    for idx in np.ndindex(*batch):
        for name in shapes:
            np.testing.assert_array_equal(out[name][idx], getattr(model, name)(s[idx], u[idx]))
        np.testing.assert_allclose(out["measure"][idx], out["C"][idx] @ s[idx] + out["D"][idx] @ u[idx])
    np.testing.assert_array_equal(s, s_copy)
    np.testing.assert_array_equal(u, u_copy)


def test_state_broadcasts_against_input(rng):
    model = SFM3DModel(dt_s=0.01)
    s = np.array([0.1, 0.2, 0.3])
    u = sfm_input(rng.normal(size=(4, 3)), np.zeros(3))
    for name in ("A", "B", "C", "D", "step", "measure", "step_jacobian", "measure_jacobian"):
        assert getattr(model, name)(s, u).shape[0] == 4, name
        assert getattr(model, name)(np.tile(s, (4, 1)), u[0]).shape[0] == 4, name


def test_sfm_input_layout_and_errors():
    u = sfm_input([[1.0, 2.0, 3.0]] * 2, [4.0, 5.0, 6.0])
    np.testing.assert_array_equal(u, [[1, 2, 3, 4, 5, 6, 1]] * 2)
    with pytest.raises(ShapeError, match=r"omega_cam_radps: expected shape \(\.\.\., 3\), got shape \(2,\)"):
        sfm_input([1.0, 2.0, 3.0], [4.0, 5.0])
    with pytest.raises(ShapeError, match=r"v_cam_mps: expected finite values"):
        sfm_input([np.nan, 0.0, 0.0], [0.0, 0.0, 0.0])


@settings(max_examples=100, deadline=None)
@given(x=st.floats(-50, 50), y=st.floats(-5, 5), z=st.floats(0.5, 200))
def test_point_state_round_trip(x, y, z):
    r = np.array([x, y, z])
    np.testing.assert_allclose(point_from_state(state_from_point(r)), r, rtol=1e-14, atol=1e-13)


def test_points_behind_the_camera_raise():
    with pytest.raises(ShapeError, match=r"r_cam_m: expected Z > 0 \(in front of the camera\), got Z min -1"):
        state_from_point([[0.0, 0.0, 2.0], [0.0, 0.0, -1.0]])
    with pytest.raises(ShapeError, match=r"s: expected inverse depth s3 > 0, got min 0"):
        point_from_state([0.1, 0.1, 0.0])
