"""Tests of filters/uio.py: the closed-form SFM UIO (gain, step, class); design_uio in test_uio_design.py."""

from __future__ import annotations

import subprocess
import sys
from dataclasses import dataclass

import numpy as np
import pytest
from numpy.typing import NDArray

from frontal3d.errors import DesignError, NumericalError, ShapeError
from frontal3d.filters.uio import (
    D_Q1,
    D_Q1Q2,
    D_Q2,
    DEFAULT_POLES_CT_RADPS,
    UnknownInputObserver,
    design_uio,
    discrete_poles,
    sfm_uio_design,
    sfm_uio_gain,
    uio_step,
    uio_update,
)
from frontal3d.models.linear import LinearModel
from frontal3d.models.sfm3d import SFM3DModel, sfm_input, state_from_point, unknown_input_rhs

C_SFM = np.eye(2, 3)
E1, E2, E3 = np.eye(3)


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20240612)


def sorted_eig(N: NDArray) -> NDArray:
    return np.sort_complex(np.linalg.eigvals(N).astype(complex))


def random_sfm_like_A(rng: np.random.Generator, *batch: int, coupling: float = 0.3) -> NDArray:
    """Random near-identity 3x3 matrices ``batch + (3, 3)`` with |A[0, 2]|, |A[1, 2]| >= ``coupling``."""
    A = np.eye(3) + 0.2 * rng.normal(size=batch + (3, 3))
    A[..., :2, 2] += np.copysign(coupling, A[..., :2, 2])
    return A


def random_poles(rng: np.random.Generator, n: int) -> NDArray:
    """Distinct real discrete poles in (-0.9, 0.9), well separated."""
    while True:
        p = rng.uniform(-0.9, 0.9, size=n)
        if np.min(np.diff(np.sort(p))) > 0.05:
            return p


# -------------------------------------------------------------------------------------------------
# the closed-form step on an LTI model
# -------------------------------------------------------------------------------------------------
def test_uio_step_error_identity_lti(rng) -> None:
    """The closed-form step on a 3-state LTI model with C = [I2 0]: e(k+1) = N e(k) regardless of d."""
    for D_dir in (D_Q1, D_Q2, D_Q1Q2):
        A = random_sfm_like_A(rng)
        A *= 0.97 / np.max(np.abs(np.linalg.eigvals(A)))
        model = LinearModel(A, rng.normal(size=(3, 2)), C_SFM, np.zeros((2, 2)))
        poles = [-0.3, 0.4] if D_dir is D_Q1Q2 else [-0.3, 0.4, 0.6]
        des = sfm_uio_design(A, D_dir=D_dir, dt_s=1.0, poles=poles)
        x, z = rng.normal(size=3), rng.normal(size=3)
        dev = 0.0
        for _ in range(60):
            u, d = rng.normal(size=2), 5.0 * rng.normal(size=D_dir.shape[1])
            res = uio_step(model, z, x[:2], u, D_dir=D_dir, poles=poles)
            e = des.M @ x - z
            np.testing.assert_allclose(x - res.x_hat, e, atol=1e-12)
            x = A @ x + model.B_ @ u + D_dir @ d
            dev = max(dev, np.max(np.abs((des.M @ x - res.z) - des.N @ e)))
            z = res.z
        assert dev < 1e-12


# -------------------------------------------------------------------------------------------------
# closed-form SFM gain
# -------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("D_dir", [D_Q1, D_Q2])
def test_closed_form_matches_place_poles(rng, D_dir) -> None:
    n_inst = 40
    A = random_sfm_like_A(rng, n_inst)
    poles = [random_poles(rng, 3) for _ in range(n_inst)]
    for k in range(n_inst):
        ref = design_uio(A[k], C_SFM, D_dir, poles[k])
        got = sfm_uio_design(A[k], D_dir=D_dir, dt_s=1.0, poles=poles[k])
        np.testing.assert_array_equal(got.E, ref.E)
        np.testing.assert_allclose(got.M, ref.M, atol=1e-15)
        np.testing.assert_allclose(sorted_eig(got.N), sorted_eig(ref.N), atol=1e-9)
        np.testing.assert_allclose(sorted_eig(got.N), np.sort(poles[k]), atol=1e-9)
    # one batched call equals the element-wise calls (same poles for the whole batch)
    batched = sfm_uio_gain(A, D_dir=D_dir, dt_s=1.0, poles=poles[0])
    single = [sfm_uio_gain(A[k], D_dir=D_dir, dt_s=1.0, poles=poles[0]).K for k in range(n_inst)]
    np.testing.assert_allclose(batched.K, np.stack(single), rtol=0, atol=0)
    assert batched.K.shape == (n_inst, 3, 2) and not batched.clamped.any()


def test_closed_form_complex_depth_pair(rng) -> None:
    A = random_sfm_like_A(rng)
    poles = np.array([0.3, 0.8 + 0.1j, 0.8 - 0.1j])
    got = sfm_uio_design(A, D_dir=D_Q1, dt_s=1.0, poles=poles)
    ref = design_uio(A, C_SFM, D_Q1, poles)
    np.testing.assert_allclose(sorted_eig(got.N), sorted_eig(ref.N), atol=1e-9)


def test_closed_form_both_lateral_directions_leaves_a33(rng) -> None:
    A = random_sfm_like_A(rng)
    des = sfm_uio_design(A, D_dir=D_Q1Q2, dt_s=1.0, poles=[0.2, -0.4])
    np.testing.assert_allclose(des.M @ D_Q1Q2, 0.0, atol=0)
    want = np.sort_complex(np.array([0.2, -0.4, A[2, 2]], complex))
    np.testing.assert_allclose(sorted_eig(des.N), want, atol=1e-12)


def test_closed_form_direction_scale_and_mixing_invariant(rng) -> None:
    A = random_sfm_like_A(rng, 4)
    ref = sfm_uio_gain(A, D_dir=D_Q1, dt_s=1.0, poles=[0.1, 0.5, 0.6]).K
    np.testing.assert_array_equal(sfm_uio_gain(A, D_dir=[-3.0, 0, 0], dt_s=1.0, poles=[0.1, 0.5, 0.6]).K, ref)
    T = np.array([[2.0, 1.0], [0.5, -1.0]])
    ref2 = sfm_uio_gain(A, D_dir=D_Q1Q2, dt_s=1.0, poles=[0.1, 0.5]).K
    np.testing.assert_array_equal(sfm_uio_gain(A, D_dir=D_Q1Q2 @ T, dt_s=1.0, poles=[0.1, 0.5]).K, ref2)


@pytest.mark.parametrize("D_dir", [D_Q1, D_Q2])
def test_closed_form_clamps_small_coupling_keeping_sign(rng, D_dir) -> None:
    i = 1 if D_dir is D_Q1 else 0  # the measured channel left to carry depth
    dt, floor_mps = 1e-3, 0.05
    poles = discrete_poles(DEFAULT_POLES_CT_RADPS, dt)
    A = np.stack([random_sfm_like_A(rng) for _ in range(4)])
    A[:, i, 2] = [0.0, -1e-9, 1e-9, -dt * floor_mps]
    g = sfm_uio_gain(A, D_dir=D_dir, dt_s=dt, poles=poles, parallax_floor_mps=floor_mps)
    assert g.clamped.tolist() == [True, True, True, False]
    assert np.all(np.isfinite(g.K))
    # a clamped element gets exactly the gain of the coupling set to copysign(floor, a_i3)
    A_ref = A.copy()
    A_ref[:, i, 2] = [dt * floor_mps, -dt * floor_mps, dt * floor_mps, -dt * floor_mps]
    g_ref = sfm_uio_gain(A_ref, D_dir=D_dir, dt_s=dt, poles=poles, parallax_floor_mps=floor_mps)
    np.testing.assert_allclose(g.K, g_ref.K, rtol=1e-15)
    # with no coupling at all the depth block falls back to {n_ii, a33}: bounded, open-loop depth
    N0 = sfm_uio_design(A[0], D_dir=D_dir, dt_s=dt, poles=poles, parallax_floor_mps=floor_mps).N
    n_ii = poles[1] + poles[2] - A[0, 2, 2]
    want = np.sort_complex(np.array([poles[0], n_ii, A[0, 2, 2]], complex))
    np.testing.assert_allclose(sorted_eig(N0), want, rtol=1e-12)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"D_dir": E3}, "spanning e1"),
        ({"D_dir": [1.0, 1.0, 0.0]}, "spanning e1"),  # one direction mixing q1 and q2
        ({"D_dir": np.eye(3)}, "spanning e1"),
        ({"D_dir": [np.nan, 0, 0]}, "finite"),
        ({"poles": [0.1, 0.2, 0.3], "poles_ct": [-1.0, -2.0, -3.0]}, "not both"),
        ({"poles": [0.1, 0.2]}, "expected 3 poles"),
        ({"D_dir": D_Q1Q2, "poles": [0.1, 0.2, 0.3]}, "expected 2 poles.*unobservable"),
        ({"poles": [0.1, 0.2, 1.0]}, "inside the unit circle"),
        ({"poles_ct": [-1.0, -2.0, 3.0]}, "negative real parts"),
        ({"poles": [0.1 + 0.1j, 0.2, 0.3]}, r"poles\[0\].*must be real"),
        ({"poles": [0.1, 0.2 + 0.1j, 0.3 - 0.1j]}, "conjugate pair"),
        ({"parallax_floor_mps": 0.0}, "positive floor"),
    ],
)
def test_sfm_uio_gain_errors(kwargs, match) -> None:
    with pytest.raises(DesignError, match=match):
        sfm_uio_gain(np.eye(3), dt_s=1e-3, **kwargs)


# -------------------------------------------------------------------------------------------------
# uio_step: pure batched step
# -------------------------------------------------------------------------------------------------
def random_sfm_batch(rng: np.random.Generator, batch: tuple[int, ...]):
    z = rng.normal(size=batch + (3,)) * 0.1 + [0.1, 0.1, 0.3]
    y = z[..., :2] + 0.01 * rng.normal(size=batch + (2,))
    u = sfm_input(rng.normal(size=batch + (3,)) * 0.5, rng.normal(size=batch + (3,)) * 0.1)
    return z, y, u


@pytest.mark.parametrize("batch", [(), (1,), (5,), (2, 3)])
def test_uio_step_batched_equals_loop(rng, batch) -> None:
    model = SFM3DModel(1e-3)
    z, y, u = random_sfm_batch(rng, batch)
    res = uio_step(model, z, y, u)
    assert res.z.shape == batch + (3,) and res.x_hat.shape == batch + (3,) and res.ok.shape == batch
    for idx in np.ndindex(*batch):
        one = uio_step(model, z[idx], y[idx], u[idx])
        np.testing.assert_allclose(res.z[idx], one.z, rtol=1e-15, atol=1e-15)
        np.testing.assert_allclose(res.x_hat[idx], one.x_hat, rtol=1e-15, atol=1e-15)
        assert bool(one.ok)


def test_uio_step_broadcasts_a_shared_input(rng) -> None:
    model = SFM3DModel(1e-3)
    z, y, u = random_sfm_batch(rng, (5,))
    res = uio_step(model, z, y, u[0])
    np.testing.assert_allclose(res.z, uio_step(model, z, y, np.broadcast_to(u[0], u.shape)).z, rtol=0, atol=0)
    # one observer state and measurement, a batch of inputs (e.g. Monte Carlo over v_c scalings)
    shared = uio_step(model, z[0], y[0], u)
    assert shared.z.shape == (5, 3) and shared.x_hat.shape == (5, 3) and shared.ok.shape == (5,)
    for k in range(5):
        np.testing.assert_array_equal(shared.z[k], uio_step(model, z[0], y[0], u[k]).z)


@pytest.mark.parametrize("D_dir", [D_Q1, D_Q2, D_Q1Q2])
def test_uio_step_compact_form_equals_literal_recursion(rng, D_dir) -> None:
    """M (A x̂ + f) + K (y − C x̂) equals N z + L y + M f with N, L of sfm_uio_design at x̂."""
    model = SFM3DModel(1e-3)
    z, y, u = random_sfm_batch(rng, (50,))
    poles_ct = [-20.0, -4.0] if D_dir is D_Q1Q2 else [-20.0, -4.0, -5.0]
    res = uio_step(model, z, y, u, D_dir=D_dir, poles_ct=poles_ct)
    x_hat = res.x_hat
    des = sfm_uio_design(model.A(x_hat, u), D_dir=D_dir, dt_s=1e-3, poles_ct=poles_ct)
    f = np.einsum("...ij,...j->...i", model.B(x_hat, u), u)
    lit = uio_update(des, z, y, f)
    np.testing.assert_allclose(lit.x_hat, x_hat, rtol=0, atol=1e-15)
    np.testing.assert_allclose(res.z, lit.z, rtol=0, atol=1e-12)


def test_uio_step_flags_non_finite_elements(rng) -> None:
    model = SFM3DModel(1e-3)
    z, y, u = random_sfm_batch(rng, (5,))
    y_bad, u_bad = y.copy(), u.copy()
    y_bad[1, 0] = np.nan
    u_bad[3, 2] = np.inf
    res = uio_step(model, z, y_bad, u_bad)
    clean = uio_step(model, z, y, u)
    assert res.ok.tolist() == [True, False, True, False, True]
    np.testing.assert_array_equal(res.z[[1, 3]], z[[1, 3]])  # held
    np.testing.assert_array_equal(res.z[[0, 2, 4]], clean.z[[0, 2, 4]])  # others untouched


def test_uio_step_memoised_design_follows_the_values(rng) -> None:
    # the direction and poles are resolved once per value: equal values in other containers share
    # it, changed values (even in the same list object) get their own, errors quote the caller's value
    model = SFM3DModel(1e-3)
    z, y, u = random_sfm_batch(rng, (4,))
    poles_ct = [-20.0, -4.0, -5.0]
    first = uio_step(model, z, y, u, poles_ct=poles_ct)
    np.testing.assert_array_equal(first.z, uio_step(model, z, y, u, poles_ct=np.array(poles_ct)).z)
    np.testing.assert_array_equal(first.z, uio_step(model, z, y, u).z)  # the defaults
    poles_ct[2] = -9.0
    moved = uio_step(model, z, y, u, poles_ct=poles_ct)
    fresh = sfm_uio_design(model.A(moved.x_hat, u), dt_s=1e-3, poles_ct=[-20.0, -4.0, -9.0])
    lit = uio_update(fresh, z, y, np.einsum("...ij,...j->...i", model.B(moved.x_hat, u), u))
    np.testing.assert_allclose(moved.z, lit.z, rtol=0, atol=1e-12)
    assert not np.allclose(moved.z, first.z, rtol=0, atol=1e-12)
    for _ in range(2):  # a failure is not memoised, and says the same thing each time
        with pytest.raises(DesignError, match=r"negative real parts \(rad/s\), got \[-1.0, 2.0, -3.0\]"):
            uio_step(model, z, y, u, poles_ct=[-1.0, 2.0, -3.0])
    with pytest.raises(DesignError, match="spanning e1"):
        uio_step(model, z, y, u, D_dir=E3)


def test_importing_the_uio_does_not_import_scipy_signal() -> None:
    # scipy.signal costs ~0.8 s of every Monte Carlo worker's start-up; only design_uio needs it
    code = "import sys, frontal3d.filters.uio; print('scipy.signal' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_uio_step_rejects_unsupported_models_and_shapes(rng) -> None:
    four = LinearModel(np.eye(4), np.zeros((4, 1)), np.eye(2, 4), np.zeros((2, 1)))
    with pytest.raises(DesignError, match="3 states and 2 outputs"):
        uio_step(four, np.zeros(4), np.zeros(2), np.zeros(1))
    other_c = LinearModel(np.eye(3), np.zeros((3, 1)), np.array([[1.0, 0, 0], [0, 0, 1.0]]), np.zeros((2, 1)))
    with pytest.raises(DesignError, match=r"C = \[I2 0\]"):
        uio_step(other_c, np.zeros(3), np.zeros(2), np.zeros(1))
    with pytest.raises(ShapeError, match="y: expected shape"):
        uio_step(SFM3DModel(1e-3), np.zeros(3), np.zeros(3), np.zeros(7))


# -------------------------------------------------------------------------------------------------
# UnknownInputObserver
# -------------------------------------------------------------------------------------------------
def test_class_initialisation_and_equality_with_pure_step(rng) -> None:
    model = SFM3DModel(1e-3)
    z_unused, y, u = random_sfm_batch(rng, (5,))
    x0 = np.concatenate([y, np.full((5, 1), 0.2)], axis=-1)
    obs = UnknownInputObserver(model, x0, D_dir=D_Q1)
    np.testing.assert_array_equal(obs.x, x0)
    np.testing.assert_allclose(obs.z, x0 + y @ obs.E.T)  # z(0) = x̂0 + E y0, y0 = C x̂0
    np.testing.assert_allclose(obs.estimate(y), x0, atol=1e-15)
    z = obs.z.copy()
    for k in range(20):
        u_k = u * (1.0 + 0.1 * k)
        ref = uio_step(model, z, y, u_k)
        got = obs.step(y, u_k)
        np.testing.assert_array_equal(got, ref.x_hat)
        np.testing.assert_array_equal(obs.z, ref.z)
        z = ref.z
    assert obs.k == 20 and obs.last_ok.all()


def test_class_with_explicit_y0() -> None:
    model = SFM3DModel(1e-3)
    x0, y0 = np.array([0.0, 0.0, 0.2]), np.array([0.1, -0.05])
    obs = UnknownInputObserver(model, x0, D_dir=D_Q2, y0=y0)
    np.testing.assert_allclose(obs.estimate(y0), x0, atol=1e-15)
    np.testing.assert_allclose(obs.step(y0, sfm_input([0.5, 0, 0], [0, 0, 0])), x0, atol=1e-15)


def test_class_non_finite_raise_and_hold(rng) -> None:
    model = SFM3DModel(1e-3)
    _, y, u = random_sfm_batch(rng, (3,))
    x0 = np.concatenate([y, np.full((3, 1), 0.2)], axis=-1)
    y_bad = y.copy()
    y_bad[2, 1] = np.nan
    with pytest.raises(NumericalError, match=r"non-finite UIO step at step 0, batch elements \[\[2\]\]"):
        UnknownInputObserver(model, x0).step(y_bad, u)
    obs = UnknownInputObserver(model, x0, on_nonfinite="hold")
    z0 = obs.z.copy()
    x = obs.step(y_bad, u)
    assert obs.last_ok.tolist() == [True, True, False]
    np.testing.assert_array_equal(x[2], x0[2])
    np.testing.assert_array_equal(obs.z[2], z0[2])
    with pytest.raises(ValueError, match="on_nonfinite"):
        UnknownInputObserver(model, x0, on_nonfinite="ignore")
    with pytest.raises(ShapeError, match="x0"):
        UnknownInputObserver(model, np.zeros(2))


# -------------------------------------------------------------------------------------------------
# the nominal 3-D SFM scenario (DESIGN.md §4), noiseless
# -------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ScenarioErrors:
    """Estimation errors x̂(k) − x(k), shape (K, 3), of the observers on the nominal runs."""

    static_q1: NDArray  # static point, UIO assuming D = e1
    moving_q1: NDArray  # q1 = 0.1 sin 0.5t, UIO assuming D = e1 (cancels it)
    moving_q2: NDArray  # q1 = 0.1 sin 0.5t, UIO assuming D = e2 (ignores q1: it is not cancelled)
    s3_0: float


def run_nominal_scenario() -> ScenarioErrors:
    """dt = 1 ms, 10 s, v_c = [0.5 sin 2t, 0.5 cos 1.5t, 0.2 sin t] m/s, point at [0.5, 0.3, 3] m.

    A small camera rotation ``omega = [0.02 sin t, 0.03 cos 0.5t, 0.01]`` rad/s couples s1 into the
    s2 and s3 dynamics, so that the unknown input q1 (which enters ds1/dt only) also perturbs the
    states the observer estimates (without rotation the q1 run would equal the static one there).

    Truth: a batch of two runs, static point and q1 = 0.1 sin 0.5t. Observers (default poles) start
    at half the true inverse depth: one assuming D = e1 on both runs (a batch of 2), one assuming
    D = e2 on the moving run.
    """
    dt, n_steps = 1e-3, 10_000
    model = SFM3DModel(dt_s=dt)
    s0 = state_from_point([0.5, 0.3, 3.0])
    x = np.tile(s0, (2, 1))
    q1_amp = np.array([0.0, 0.1])
    x0 = s0 * [1.0, 1.0, 0.5]
    uio_q1 = UnknownInputObserver(model, np.tile(x0, (2, 1)), D_dir=D_Q1)
    uio_q2 = UnknownInputObserver(model, x0, D_dir=D_Q2)
    err = np.empty((3, n_steps, 3))
    zeros2 = np.zeros(2)
    for k in range(n_steps):
        t = k * dt
        u = sfm_input(
            [0.5 * np.sin(2 * t), 0.5 * np.cos(1.5 * t), 0.2 * np.sin(t)],
            [0.02 * np.sin(t), 0.03 * np.cos(0.5 * t), 0.01],
        )
        err[:2, k] = uio_q1.step(x[:, :2], u) - x
        err[2, k] = uio_q2.step(x[1, :2], u) - x[1]
        v_obj = np.stack([q1_amp * np.sin(0.5 * t), zeros2, zeros2], axis=-1)
        x = model.step(x, u) + dt * unknown_input_rhs(x, v_obj)
    return ScenarioErrors(err[0], err[1], err[2], float(s0[2]))


@pytest.fixture(scope="module")
def scenario() -> ScenarioErrors:
    return run_nominal_scenario()


def late_rms(e: NDArray) -> float:
    """RMS over t in [5, 10) s."""
    return float(np.sqrt(np.mean(e[5000:] ** 2)))


def test_nominal_static_point_inverse_depth_converges(scenario) -> None:
    e3 = scenario.static_q1[:, 2]
    assert abs(e3[0]) == pytest.approx(scenario.s3_0 / 2)
    factor = abs(e3[0]) / late_rms(e3)
    # measured: |e3(0)| = 0.167 1/m, late RMS 4.4e-9 1/m (below 1 % of |e3(0)| from t = 0.92 s),
    # factor 3.77e7
    assert factor > 3.5e7
    np.testing.assert_array_equal(scenario.static_q1[:, 0], 0.0)  # x̂1 = y1 exactly (D = e1)


def test_nominal_unknown_input_cancelled_only_by_the_right_direction(scenario) -> None:
    e3_uio = late_rms(scenario.moving_q1[:, 2])
    e3_ignoring = late_rms(scenario.moving_q2[:, 2])
    # q1 does perturb the estimated states (through omega): the runs differ in the transient
    assert np.max(np.abs(scenario.moving_q1[:, 2] - scenario.static_q1[:, 2])) > 1e-7
    # measured: UIO assuming D = e1: 4.4e-9 1/m, as for the static point; the observer assuming
    # D = e2 (q1 not cancelled, and q1 s3 corrupts the s1 parallax it uses for depth): 5.4e-2 1/m
    assert e3_uio < 5e-9
    assert e3_ignoring > 5e-2
    assert e3_ignoring > 1e7 * e3_uio
