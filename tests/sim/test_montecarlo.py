"""Tests of sim/montecarlo.py: results do not depend on the workers or the backend."""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys

import numpy as np
import pytest

import frontal3d.sim as sim
from frontal3d.errors import DependencyError, InputDataError
from frontal3d.sim.montecarlo import plan_chunks, run_chunk, run_montecarlo

RUNS, SEED, CHUNK = 16, 11, 8


@pytest.fixture(scope="module")
def small(study):
    """The Monte Carlo scenario cut to 2 s (16 runs of it take a few seconds)."""
    return study.scenario("montecarlo").replace(duration_s=2.0, transient_s=0.5)


@pytest.fixture(scope="module")
def one_worker(small):
    return run_montecarlo(
        small, runs=RUNS, seed=SEED, chunk_size=CHUNK, workers=1, sweep_periods=(100,), show_progress=False
    )


def _same(a, b):
    assert a.summary()["filters"] == b.summary()["filters"]
    assert a.summary().get("switching_sweep") == b.summary().get("switching_sweep")
    assert a.diverged == b.diverged
    for name in ("sum_err", "sum_sq_err", "sum_abs_err", "sum_cond", "n_valid"):
        np.testing.assert_array_equal(getattr(a.stats, name), getattr(b.stats, name), err_msg=name)


@pytest.mark.slow  # about 12 s
def test_two_workers_give_the_same_summary_as_one(small, one_worker):
    two = run_montecarlo(
        small, runs=RUNS, seed=SEED, chunk_size=CHUNK, workers=2, sweep_periods=(100,), show_progress=False
    )
    assert two.workers == 2 and two.n_chunks == 2
    _same(one_worker, two)


@pytest.mark.slow  # about 28 s: a Ray cluster starts
@pytest.mark.skipif(
    importlib.util.find_spec("ray") is None, reason='ray is not installed (pip install "frontal3d[ray]")'
)
def test_ray_backend_gives_the_same_summary(small, one_worker):
    res = run_montecarlo(
        small,
        runs=RUNS,
        seed=SEED,
        chunk_size=CHUNK,
        workers=2,
        backend="ray",
        sweep_periods=(100,),
        show_progress=False,
    )
    assert res.backend == "ray"
    _same(one_worker, res)


def test_summary_of_a_monte_carlo_study(one_worker):
    doc = one_worker.summary()
    assert doc["runs"] == RUNS and doc["seed"] == SEED and doc["n_chunks"] == 2
    assert doc["vc_scale_range"] == [0.5, 1.5]
    for m in doc["filters"].values():
        assert m["valid_runs"] + m["diverged_runs"] == RUNS
        assert len(m["diverged_at_s"]) == m["diverged_runs"]
    assert [r["period_steps"] for r in doc["switching_sweep"]] == [100]


def test_the_seed_changes_the_numbers(small):
    sc = small.replace(duration_s=0.4, transient_s=0.1)
    a, b = (run_montecarlo(sc, runs=2, seed=s, chunk_size=2, show_progress=False).summary() for s in (1, 2))
    assert a["filters"]["sdre"]["mean_abs_err"] != b["filters"]["sdre"]["mean_abs_err"]


def test_plan_chunks():
    chunks = plan_chunks(10, 3, 4)
    assert [c.n_runs for c in chunks] == [4, 4, 2]
    assert [c.first_run for c in chunks] == [0, 4, 8]
    again = plan_chunks(10, 3, 4)
    assert [c.seed.generate_state(2).tolist() for c in chunks] == [
        c.seed.generate_state(2).tolist() for c in again
    ]
    assert len({tuple(c.seed.generate_state(2)) for c in chunks}) == 3
    assert [c.n_runs for c in plan_chunks(3, 0, 100)] == [3]
    with pytest.raises(InputDataError, match="runs"):
        plan_chunks(0, 0, 4)
    with pytest.raises(InputDataError, match="chunk_size"):
        plan_chunks(4, 0, 0)


def test_chunks_fold_in_index_order(small):
    sc = small.replace(duration_s=0.6, transient_s=0.1)
    chunks = plan_chunks(4, 1, 2)
    a, b = (run_chunk(sc, c) for c in chunks)
    whole = run_montecarlo(sc, runs=4, seed=1, chunk_size=2, show_progress=False)
    np.testing.assert_array_equal(whole.stats.sum_err, a.stats.merged(b.stats).sum_err)
    assert whole.stats.n_runs == 4


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"backend": "dask"}, "backend"),
        ({"workers": 0}, "workers"),
        ({"ray_address": "auto"}, "backend is 'local'"),
        ({"sweep_periods": (10, -1)}, "sweep period"),
        ({"seed": -3}, "seed"),
    ],
)
def test_bad_options(small, kwargs, match):
    with pytest.raises(InputDataError, match=match):
        run_montecarlo(small, runs=2, show_progress=False, **kwargs)


def test_ray_backend_without_ray_says_how_to_install(small, monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray -> ImportError
    with pytest.raises(DependencyError, match=r"frontal3d\[ray\]"):
        run_montecarlo(small, runs=2, backend="ray", show_progress=False)


def test_a_worker_imports_no_heavy_dependency():
    # what a spawned worker imports to run a chunk: SciPy, pandas or OpenCV would cost every
    # worker ~0.8 s and ~100 MB at start-up (the drive and renderer exports are lazy)
    code = (
        "import json, sys, frontal3d.sim.montecarlo\n"
        "print(json.dumps(sorted({m.split('.')[0] for m in sys.modules} - set(sys.stdlib_module_names))))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    third_party = set(json.loads(out.stdout))
    assert not third_party & {"scipy", "pandas", "cv2", "matplotlib", "torch"}, sorted(third_party)


def test_the_lazy_exports_resolve():
    from frontal3d.sim.drive import default_scenario
    from frontal3d.sim.render import SceneRenderer

    assert sim.default_scenario is default_scenario and sim.SceneRenderer is SceneRenderer
    assert set(sim.__all__) <= set(dir(sim)) | {"default_scenario", "simulate_drive", "SceneRenderer"}
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        sim.nope  # noqa: B018


@pytest.mark.parametrize(("runs", "chunk_size", "workers"), [
    (50, 500, 2), (50, 500, 7), (16, 8, 2), (16, 8, 5), (501, 500, 4), (5, 500, 4), (3, 500, 8),
    (1000, 500, 2),
])  # fmt: skip
def test_plan_gives_at_least_one_task_per_worker_and_every_run_once(runs, chunk_size, workers):
    tasks = plan_chunks(runs, 7, chunk_size, min_tasks=workers)
    assert len(tasks) >= min(workers, runs)
    assert [t.index for t in tasks] == list(range(len(tasks)))
    ends = [t.first_run + t.n_runs for t in tasks]
    assert [t.first_run for t in tasks] == [0, *ends[:-1]]  # contiguous, in run order
    assert sum(t.n_runs for t in tasks) == runs and min(t.n_runs for t in tasks) >= 1
    # the seeds are those of the chunks: a part of chunk i has chunk i's seed and its runs in it
    chunks = plan_chunks(runs, 7, chunk_size)
    for t in tasks:
        c = chunks[t.first_run // chunk_size]
        assert t.seed.generate_state(2).tolist() == c.seed.generate_state(2).tolist()
        n = t.n_runs if t.chunk_runs is None else t.chunk_runs
        assert n == c.n_runs and c.first_run + t.offset == t.first_run
        assert t.offset + t.n_runs <= n
    if len(chunks) >= workers:  # enough chunks: the tasks are the chunks, unchanged
        def key(c):
            return (c.index, c.first_run, c.n_runs, c.chunk_runs, c.offset, tuple(c.seed.generate_state(2)))

        assert [key(t) for t in tasks] == [key(c) for c in chunks]


def test_the_parts_of_a_chunk_give_its_runs_as_the_whole_chunk(small):
    # the draws of a run are those it has in its chunk, whichever part simulates it
    sc = small.replace(duration_s=0.6, transient_s=0.1)
    (whole,) = plan_chunks(6, 4, 500)
    parts = plan_chunks(6, 4, 500, min_tasks=3)
    assert len(parts) == 3 and {p.chunk_runs for p in parts} == {6}
    one = run_chunk(sc, whole)
    res = [run_chunk(sc, p) for p in parts]
    folded = res[0].stats.merged(res[1].stats).merged(res[2].stats)
    assert folded.n_runs == one.stats.n_runs == 6
    np.testing.assert_array_equal(folded.n_valid, one.stats.n_valid)
    for name in ("sum_err", "sum_sq_err", "sum_abs_err", "sum_cond"):
        np.testing.assert_allclose(getattr(folded, name), getattr(one.stats, name), rtol=1e-12, atol=1e-15,
                                   err_msg=name)  # fmt: skip
    assert one.diverged == {c: sum(r.diverged[c] for r in res) for c in one.diverged}


@pytest.fixture(scope="module")
def fifty_local(small):
    """50 runs in one chunk of the default size, two workers: two tasks (before, one)."""
    return run_montecarlo(small.replace(duration_s=1.0), runs=50, seed=SEED, workers=2, show_progress=False)


@pytest.mark.slow  # about 10 s
def test_fewer_runs_than_a_chunk_are_still_spread_over_the_workers(small, fifty_local):
    assert fifty_local.n_chunks == 1 and fifty_local.n_tasks == 2
    assert fifty_local.summary()["n_tasks"] == 2
    one = run_montecarlo(small.replace(duration_s=1.0), runs=50, seed=SEED, workers=1, show_progress=False)
    assert one.n_tasks == 1
    # the same runs with the same draws: equal to rounding (the sums over runs are grouped otherwise)
    assert one.diverged == fifty_local.diverged
    np.testing.assert_array_equal(one.stats.n_valid, fifty_local.stats.n_valid)
    for name in ("sum_err", "sum_sq_err", "sum_abs_err"):
        np.testing.assert_allclose(getattr(one.stats, name), getattr(fifty_local.stats, name), rtol=1e-10,
                                   atol=1e-14, err_msg=name)  # fmt: skip


@pytest.mark.slow  # about 30 s: a Ray cluster starts
@pytest.mark.skipif(
    importlib.util.find_spec("ray") is None, reason='ray is not installed (pip install "frontal3d[ray]")'
)
def test_ray_spreads_fewer_runs_than_a_chunk_and_equals_the_local_backend(small, fifty_local):
    res = run_montecarlo(small.replace(duration_s=1.0), runs=50, seed=SEED, workers=2, backend="ray",
                         show_progress=False)  # fmt: skip
    assert res.backend == "ray" and res.n_tasks == 2
    _same(fifty_local, res)
