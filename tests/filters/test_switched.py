"""Tests of filters/switched.py: covariance resets on a period or an explicit schedule."""

from __future__ import annotations

import numpy as np
import pytest

from frontal3d.errors import NumericalError, ShapeError
from frontal3d.filters.sdre import SDREFilter, sdre_step
from frontal3d.filters.switched import SwitchedSDREFilter, reset_due, switched_sdre_step
from frontal3d.models.sfm3d import SFM3DModel, sfm_input

P0 = np.diag([1e-3, 2e-3, 1e-1])
Q = 1e-6 * np.eye(3)
R = 1e-4 * np.eye(2)


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(7)


@pytest.fixture
def data(rng):
    """A 23-step SFM measurement/input sequence."""
    n = 23
    u = sfm_input(rng.normal(size=(n, 3)), 0.1 * rng.normal(size=(n, 3)))
    y = np.array([0.1, -0.05]) + 0.01 * rng.normal(size=(n, 2))
    return SFM3DModel(dt_s=0.02), np.array([0.1, -0.05, 0.25]), y, u


def test_resets_exactly_every_period(data):
    model, x0, y, u = data
    filt = SwitchedSDREFilter(model, x0, P0, Q, R, period=5)
    reset_steps = []
    for k in range(len(y)):
        filt.step(y[k], u[k])
        if np.array_equal(filt.P, P0):
            reset_steps.append(filt.k)
    assert reset_steps == [5, 10, 15, 20]
    assert filt.n_resets == 4


def test_explicit_schedule(data):
    model, x0, y, u = data
    filt = SwitchedSDREFilter(model, x0, P0, Q, R, period=None, schedule=[3, 7, 100])
    reset_steps = []
    for k in range(len(y)):
        filt.step(y[k], u[k])
        if np.array_equal(filt.P, P0):
            reset_steps.append(filt.k)
    assert reset_steps == [3, 7]
    assert filt.n_resets == 2


def test_period_and_schedule_combine(data):
    model, x0, y, u = data
    filt = SwitchedSDREFilter(model, x0, P0, Q, R, period=10, schedule=[4])
    for k in range(len(y)):
        filt.step(y[k], u[k])
    assert filt.n_resets == 3  # steps 4, 10, 20


def test_between_resets_it_is_the_sdre_filter(data):
    model, x0, y, u = data
    switched = SwitchedSDREFilter(model, x0, P0, Q, R, period=8)
    plain = SDREFilter(model, x0, P0, Q, R)
    for k in range(len(y)):
        xs = switched.step(y[k], u[k])
        xp = plain.step(y[k], u[k])
        np.testing.assert_array_equal(xs, xp)  # the reset changes P(k+1), not x(k+1)
        if switched.k % 8 == 0:
            np.testing.assert_array_equal(switched.P, P0)
            plain.P = P0.copy()  # the switched filter is the SDRE filter restarted from P0
        else:
            np.testing.assert_array_equal(switched.P, plain.P)


@pytest.mark.parametrize("period", [0, -1, 2.5])
def test_bad_period_raises(data, period):
    model, x0, _, _ = data
    msg = rf"period: expected a positive integer number of steps, got {period}$"
    with pytest.raises(ShapeError, match=msg):
        SwitchedSDREFilter(model, x0, P0, Q, R, period=period)


@pytest.mark.parametrize("period", [0, -1])
def test_bad_period_raises_in_pure_functions(period):
    msg = rf"period: expected a positive integer number of steps, got {period}$"
    with pytest.raises(ShapeError, match=msg):
        reset_due(np.arange(5), period=period)


def test_neither_period_nor_schedule_raises(data):
    model, x0, _, _ = data
    with pytest.raises(ShapeError, match="needs a reset period or a schedule, got neither"):
        SwitchedSDREFilter(model, x0, P0, Q, R, period=None)


def test_reset_due_values():
    k = np.arange(0, 13)
    np.testing.assert_array_equal(np.flatnonzero(reset_due(k, period=4)), [4, 8, 12])
    scheduled = reset_due(k, period=None, schedule=np.array([0, 5]))
    np.testing.assert_array_equal(np.flatnonzero(scheduled), [0, 5])
    assert reset_due(4, period=4).shape == ()


@pytest.mark.parametrize("batch", [(), (1,), (5,)])
def test_batched_step_equals_loop_with_per_element_k(rng, batch):
    model = SFM3DModel(dt_s=0.02)
    x = np.concatenate([0.2 * rng.normal(size=batch + (2,)), rng.uniform(0.1, 0.5, batch + (1,))], -1)
    P = np.broadcast_to(0.5 * P0, batch + (3, 3)).copy()
    y = x[..., :2] + 0.01 * rng.normal(size=batch + (2,))
    u = sfm_input(rng.normal(size=batch + (3,)), 0.1 * rng.normal(size=batch + (3,)))
    k = np.arange(int(np.prod(batch))).reshape(batch) + 1  # tracks born at different times
    copies = [a.copy() for a in (x, P, y, u, k)]

    res, due = switched_sdre_step(model, x, P, y, u, Q, R, P0=P0, k=k, period=3)

    assert res.x.shape == batch + (3,) and res.P.shape == batch + (3, 3)
    assert res.ok.shape == batch and due.shape == batch
    for original, kept in zip((x, P, y, u, k), copies, strict=True):
        np.testing.assert_array_equal(original, kept)
    for idx in np.ndindex(*batch):
        single, due_1 = switched_sdre_step(model, x[idx], P[idx], y[idx], u[idx], Q, R, P0=P0, k=int(k[idx]),
                                           period=3)
        assert bool(due[idx]) == bool(due_1) == ((int(k[idx]) + 1) % 3 == 0)
        np.testing.assert_allclose(res.x[idx], single.x, rtol=1e-15, atol=1e-17)
        np.testing.assert_allclose(res.P[idx], single.P, rtol=1e-15, atol=1e-17)
        if due_1:
            np.testing.assert_array_equal(res.P[idx], P0)
        else:
            plain = sdre_step(model, x[idx], P[idx], y[idx], u[idx], Q, R)
            np.testing.assert_array_equal(single.P, plain.P)


def test_failed_step_does_not_count_a_reset(data):
    model, x0, y, u = data
    filt = SwitchedSDREFilter(model, x0, np.zeros((3, 3)), Q, np.zeros((2, 2)), period=1)
    with pytest.raises(NumericalError, match="step 0"):
        filt.step(y[0], u[0])
    assert filt.k == 0
    assert filt.n_resets == 0


def test_hold_keeps_singular_element_and_still_resets_on_schedule(rng):
    model = SFM3DModel(dt_s=0.02)
    x = np.tile([0.1, -0.05, 0.25], (3, 1))
    P_init = np.broadcast_to(P0, (3, 3, 3)).copy()
    R_b = np.broadcast_to(R, (3, 2, 2)).copy()
    P_init[1] = 0.0
    R_b[1] = 0.0
    filt = SwitchedSDREFilter(model, x, P_init, Q, R_b, period=2, on_singular="hold")
    u = sfm_input([0.5, 0.0, 0.0], [0.0, 0.0, 0.0])
    filt.step(x[:, :2], u)
    np.testing.assert_array_equal(filt.last_ok, [True, False, True])
    np.testing.assert_array_equal(filt.x[1], x[1])
    np.testing.assert_array_equal(filt.P[1], 0.0)
    filt.step(x[:, :2], u)
    np.testing.assert_array_equal(filt.P, P_init)  # the reset restores each element's own P0
    assert filt.n_resets == 1


def test_nominal_sfm_run_recovers_depth(nominal_run, run_filter):
    run = nominal_run
    filt = SwitchedSDREFilter(run.model, run.x0, run.P0, run.Q, run.R, period=500)
    xs, Ps = run_filter(filt, run)
    e3 = np.abs(xs[:, 2] - run.s_true[:, 2])
    # measured: e3(0)/e3(1 s) = 1.2e7 (vs 4.7e4 without resets); max e3(last second) = 0: the filter
    # predicts with model.step, the very Euler step that made the truth (multiplied out: no 0/0)
    assert e3[0] / e3[1000] > 1e7
    assert e3[0] > 1e12 * e3[-1000:].max()
    assert filt.n_resets == 20  # P(500), P(1000), ..., P(10000)
    np.testing.assert_array_equal(Ps[500::500], np.broadcast_to(run.P0, (20, 3, 3)))
    np.testing.assert_array_equal(Ps, np.swapaxes(Ps, -1, -2))
    assert np.linalg.eigvalsh(Ps).min() > 0
