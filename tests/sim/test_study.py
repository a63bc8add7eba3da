"""Tests of sim/study.py: the batched study equals the per-run loop, shapes, divergence exclusion."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from frontal3d.errors import InputDataError
from frontal3d.sim.montecarlo import run_montecarlo
from frontal3d.sim.reference import simulate_unbatched
from frontal3d.sim.study import (
    FILTER_NAMES,
    diverged_estimates,
    diverged_times,
    run_scenario,
    simulate_batch,
    simulate_chunk,
    sweep_column,
)
from frontal3d.sim.summary import summarize


@pytest.fixture
def short_mc(study):
    """Monte Carlo scenario, 0.3 s, switching every 100 samples (three resets)."""
    sc = study.scenario("montecarlo").replace(duration_s=0.3, transient_s=0.1)
    return sc.replace(design=dataclasses.replace(sc.design, switching_period_steps=100))


def test_batched_study_equals_the_per_run_loop_of_the_filter_classes(short_mc):
    seed = np.random.SeedSequence(5)
    res = simulate_batch(short_mc, 3, seed, record_trajectories=True)
    truth, est = simulate_unbatched(short_mc, 3, seed)
    tr = res.trajectories
    np.testing.assert_allclose(tr.truth, truth, rtol=0, atol=1e-15)
    for name in FILTER_NAMES:
        np.testing.assert_allclose(tr.estimate(name), est[name], rtol=1e-10, atol=1e-12, err_msg=name)
    # the velocity factors are per run and per element, in [0.5, 1.5]
    assert res.vc_scale.shape == (3, 3) and np.all((res.vc_scale >= 0.5) & (res.vc_scale <= 1.5))
    assert len(np.unique(res.vc_scale)) == 9


@pytest.mark.parametrize("B", [1, 5])
def test_shapes(short_mc, B):
    res = simulate_batch(short_mc, B, 1, sweep_periods=(50,), record_trajectories=True, cond_every=10)
    st = res.stats
    C = len(st.columns)
    assert set(FILTER_NAMES) | {sweep_column(50)} == set(st.columns) and C == 5
    assert st.sum_err.shape == st.sum_sq_err.shape == st.sum_abs_err.shape == (301, C, 3)
    assert st.sum_cond.shape == (31, len(st.cond_columns)) and "uio" not in st.cond_columns
    assert st.n_runs == B and np.all(st.n_valid == B)
    assert res.diverged.shape == res.diverged_at.shape == (C, B)
    assert res.trajectories.estimates.shape == (301, C, B, 3)
    assert res.trajectories.cond.shape == (31, len(st.cond_columns), B)
    np.testing.assert_allclose(st.t_s[[0, -1]], [0.0, 0.3])
    assert np.all(st.mean_cond() >= 1.0)


def test_sums_are_the_sums_of_the_trajectories(short_mc):
    res = simulate_batch(short_mc, 4, 2, record_trajectories=True)
    tr, st = res.trajectories, res.stats
    e = tr.truth[:, None] - tr.estimates  # (T+1, C, B, 3)
    np.testing.assert_allclose(st.sum_err, e.sum(axis=2), atol=1e-13)
    np.testing.assert_allclose(st.sum_sq_err, (e**2).sum(axis=2), atol=1e-15)
    np.testing.assert_allclose(st.sum_abs_err, np.abs(e).sum(axis=2), atol=1e-13)
    np.testing.assert_allclose(st.sum_cond, tr.cond.sum(axis=2)[: st.sum_cond.shape[0]], rtol=1e-12)


def test_excluded_runs_are_weighted_out(short_mc):
    full = simulate_batch(short_mc, 4, 2, record_trajectories=True)
    exclude = np.zeros_like(full.diverged)
    exclude[1, 2] = exclude[3, 0] = True
    part = simulate_batch(short_mc, 4, 2, exclude=exclude)
    e = full.trajectories.truth[:, None] - full.trajectories.estimates
    w = (~exclude).astype(float)
    np.testing.assert_allclose(part.stats.sum_err, np.einsum("cb,tcbs->tcs", w, e), atol=1e-13)
    np.testing.assert_array_equal(part.stats.n_valid, [4, 3, 4, 3, 4][: len(w)])


def test_identical_runs_in_a_batch_give_identical_estimates(study):
    sc = study.scenario("nominal").replace(duration_s=0.2, transient_s=0.05)
    one = simulate_batch(sc, 1, 0, record_trajectories=True).trajectories
    three = simulate_batch(sc, 3, 0, record_trajectories=True).trajectories
    for b in range(3):
        np.testing.assert_allclose(three.estimates[:, :, b], one.estimates[:, :, 0], rtol=1e-12, atol=1e-15)


def test_sweep_column_at_the_design_period_equals_the_switched_filter(short_mc):
    res = simulate_batch(short_mc, 2, 3, sweep_periods=(100, 30))
    st = res.stats
    np.testing.assert_array_equal(
        st.sum_err[:, st.column(sweep_column(100))], st.sum_err[:, st.column("switched_sdre")]
    )
    assert not np.array_equal(
        st.sum_err[:, st.column(sweep_column(30))], st.sum_err[:, st.column("switched_sdre")]
    )


def test_selected_runs_have_the_draws_they_have_in_the_whole_batch(short_mc):
    full = simulate_batch(short_mc, 6, 4, record_trajectories=True).trajectories
    part = simulate_batch(short_mc, 6, 4, select=[1, 4], n_steps=200, record_trajectories=True).trajectories
    np.testing.assert_array_equal(part.estimates, full.estimates[:201, :, [1, 4]])
    np.testing.assert_array_equal(part.truth, full.truth[:201, [1, 4]])


def test_diverged_runs_are_removed_from_every_sample(study):
    # a tight bound on s3 makes the runs given small velocity factors diverge, at different times
    sc = study.scenario("montecarlo").replace(duration_s=1.0, transient_s=0.2)
    sc = sc.replace(divergence=dataclasses.replace(sc.divergence, max_inverse_depth_per_m=0.4))
    ref = simulate_batch(sc, 8, 4, record_trajectories=True)
    div = ref.diverged
    assert 0 < div.sum() and not div.all(axis=1).any()
    assert len(np.unique(ref.diverged_at[div])) > 1
    res = simulate_chunk(sc, 8, 4)
    np.testing.assert_array_equal(res.diverged, div)
    np.testing.assert_array_equal(res.stats.n_valid, 8 - div.sum(axis=1))
    tr = ref.trajectories
    e = tr.truth[:, None] - tr.estimates  # (T+1, C, B, 3)
    keep = (~div).astype(float)
    np.testing.assert_allclose(res.stats.sum_err, np.einsum("cb,tcbs->tcs", keep, e), atol=1e-12)
    np.testing.assert_allclose(res.stats.sum_sq_err, np.einsum("cb,tcbs->tcs", keep, e * e), atol=1e-12)
    np.testing.assert_allclose(res.stats.sum_abs_err, np.einsum("cb,tcbs->tcs", keep, np.abs(e)), atol=1e-12)
    cond = np.einsum("cb,tcb->tc", keep[: tr.cond.shape[1]], tr.cond)
    np.testing.assert_allclose(res.stats.sum_cond, cond, rtol=1e-9)


def test_every_run_diverging_is_counted_and_excluded(study):
    # s3 starts at 0.167 1/m and converges to the truth (0.33-0.38): a bound of 0.2 makes every
    # estimator "diverge" on its way
    sc = study.scenario("nominal").replace(duration_s=1.0, transient_s=0.1)
    sc = sc.replace(divergence=dataclasses.replace(sc.divergence, max_inverse_depth_per_m=0.2))
    res = simulate_chunk(sc, 2, 0)
    assert res.diverged.all()
    assert np.all(res.diverged_at > 0)
    assert np.all(res.stats.n_valid == 0)
    doc = summarize(
        res.stats,
        scenario=sc,
        seed=0,
        diverged=dict(zip(res.stats.columns, res.diverged.sum(1), strict=True)),
        diverged_at_s=diverged_times(res),
        wall_s=0.0,
    )
    for name in FILTER_NAMES:
        assert doc["filters"][name]["diverged_runs"] == 2
        assert doc["filters"][name]["mean_abs_err"] == [None, None, None]
        at = doc["filters"][name]["diverged_at_s"]
        assert len(at) == 2 and all(0 < t < 1.0 for t in at)


def test_divergence_rule(study):
    bound = study.scenario("nominal").divergence
    x = np.array(
        [
            [0.1, 0.1, 0.3],  # fine
            [0.1, 0.1, 0.0],  # s3 <= 0
            [0.1, 0.1, -0.2],
            [0.1, 0.1, 11.0],  # closer than 0.1 m
            [6.0, 0.1, 0.3],  # |s1| beyond the bound
            [0.1, -6.0, 0.3],
            [np.nan, 0.1, 0.3],
            [0.1, 0.1, np.inf],
        ]
    )
    np.testing.assert_array_equal(diverged_estimates(x, bound), [False] + [True] * 7)
    assert diverged_estimates(x.reshape(2, 4, 3), bound).shape == (2, 4)


def test_run_scenario_is_a_one_chunk_monte_carlo(study):
    sc = study.scenario("uncertain").replace(duration_s=0.3, transient_s=0.1)
    a = run_scenario(sc, record_trajectories=False)
    b = run_montecarlo(sc, runs=1, chunk_size=1, show_progress=False)
    np.testing.assert_array_equal(a.stats.sum_err, b.stats.sum_err)


def test_bad_arguments(short_mc):
    with pytest.raises(InputDataError, match="n_runs"):
        simulate_batch(short_mc, 0, 1)
    with pytest.raises(InputDataError, match="sweep period"):
        simulate_batch(short_mc, 1, 1, sweep_periods=(0,))
    with pytest.raises(InputDataError, match="exclude: expected shape"):
        simulate_batch(short_mc, 2, 1, exclude=np.zeros((4, 3), dtype=bool))
