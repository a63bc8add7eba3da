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
    assert a.summary()["switching_sweep"] == b.summary()["switching_sweep"]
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
