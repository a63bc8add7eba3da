"""Golden regression of the nominal scenario (paper Fig. 4).

``golden_nominal.json`` holds the metrics of the nominal scenario (10 s, seed of the study file).
The test fails when a metric gets WORSE than the golden value by more than ``REL_TOL`` (relative)
plus ``ABS_TOL``, or when a run diverges that did not. An improvement passes: update the golden file
then (``python tests/sim/test_golden.py`` rewrites it) and say why in the commit.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

from frontal3d.sim.scenario import load_study
from frontal3d.sim.study import FILTER_NAMES, run_scenario
from frontal3d.sim.summary import summarize

#: Every test here uses the module fixture ``current`` (the nominal scenario, about 10 s).
pytestmark = pytest.mark.slow

GOLDEN = Path(__file__).with_name("golden_nominal.json")
#: A metric may be this much worse (relative) than its golden value before the test fails.
REL_TOL = 0.05
#: ... plus this (absolute, state units): keeps exact zeros (the UIO's s1) from failing on rounding.
ABS_TOL = 1e-12
METRICS = ("mean_abs_err", "err_var", "final_abs_err")


def nominal_metrics() -> dict:
    sc = load_study().scenario("nominal")
    res = run_scenario(sc, record_trajectories=False)
    div = dict(zip(res.stats.columns, res.diverged.sum(axis=1).tolist(), strict=True))
    doc = summarize(res.stats, scenario=sc, seed=sc.seed, diverged=div, wall_s=0.0)
    keep = ("scenario", "runs", "seed", "dt_s", "duration_s", "transient_s")
    return {
        **{k: doc[k] for k in keep},
        "filters": {n: {k: doc["filters"][n][k] for k in (*METRICS, "diverged_runs")} for n in FILTER_NAMES},
    }


@pytest.fixture(scope="module")
def current() -> dict:
    return nominal_metrics()


def test_golden_file_matches_the_settings(current):
    golden = json.loads(GOLDEN.read_text())
    for k in ("scenario", "runs", "seed", "dt_s", "duration_s", "transient_s"):
        assert current[k] == golden[k], k


@pytest.mark.parametrize("name", FILTER_NAMES)
def test_no_metric_got_worse(current, name):
    golden = json.loads(GOLDEN.read_text())["filters"][name]
    now = current["filters"][name]
    assert now["diverged_runs"] <= golden["diverged_runs"]
    worse = []
    for metric in METRICS:
        for i, (g, c) in enumerate(zip(golden[metric], now[metric], strict=True)):
            if c > g * (1 + REL_TOL) + ABS_TOL:
                worse.append(f"{metric}[s{i + 1}]: {c:.6e} > golden {g:.6e} (+{REL_TOL:.0%})")
    assert not worse, f"{name} got worse: " + "; ".join(worse)


if __name__ == "__main__":  # rewrite the golden file
    GOLDEN.write_text(json.dumps(nominal_metrics(), indent=2) + "\n")
    print(f"wrote {GOLDEN}", file=sys.stderr)
