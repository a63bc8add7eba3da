"""Tests of sim/summary.py: the summary validates against its schema; bad documents do not."""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest

from frontal3d.errors import InputDataError
from frontal3d.sim.study import FILTER_NAMES, run_scenario
from frontal3d.sim.summary import summarize, validate_summary, write_summary


@pytest.fixture(scope="module")
def doc(study):
    sc = study.scenario("uncertain").replace(duration_s=0.5, transient_s=0.2)
    res = run_scenario(sc, record_trajectories=False, sweep_periods=(50,))
    div = dict(zip(res.stats.columns, res.diverged.sum(axis=1).tolist(), strict=True))
    return summarize(res.stats, scenario=sc, seed=sc.seed, diverged=div, wall_s=1.5, sweep_periods=(50,))


def test_summary_has_the_schema(doc, tmp_path):
    validate_summary(doc)
    assert doc["scenario"] == "uncertain" and doc["runs"] == 1 and doc["dt_s"] == 1e-3
    assert doc["transient_s"] == 0.2 and "definitions" in doc
    assert set(doc["filters"]) == set(FILTER_NAMES)
    for m in doc["filters"].values():
        assert len(m["mean_abs_err"]) == len(m["err_var"]) == len(m["final_abs_err"]) == 3
        assert all(v >= 0 for v in m["mean_abs_err"] + m["err_var"])
    p = write_summary(tmp_path / "out" / "summary.json", doc)
    back = json.loads(p.read_text())
    validate_summary(back)
    assert back["filters"] == doc["filters"]


def test_single_run_variance_is_over_time(study, doc):
    # with one run err_var is the variance over time of e(t) after the transient
    sc = study.scenario("uncertain").replace(duration_s=0.5, transient_s=0.2)
    res = run_scenario(sc)
    tr = res.trajectories
    after = tr.t_s >= 0.2
    e = (tr.truth - tr.estimate("ekf"))[after, 0]
    np.testing.assert_allclose(doc["filters"]["ekf"]["err_var"], e.var(axis=0), rtol=1e-9)
    np.testing.assert_allclose(doc["filters"]["ekf"]["mean_abs_err"], np.abs(e).mean(axis=0), rtol=1e-12)
    np.testing.assert_allclose(
        doc["filters"]["ekf"]["final_abs_err"], np.abs(tr.truth - tr.estimate("ekf"))[-1, 0]
    )


def _broken(doc, edit):
    d = copy.deepcopy(doc)
    edit(d)
    return d


@pytest.mark.parametrize(
    ("edit", "match"),
    [
        (lambda d: d.pop("wall_s"), "missing key 'wall_s'"),
        (lambda d: d.update(runs="1"), "'runs' expected int"),
        (lambda d: d.update(runs=True), "'runs' expected int"),
        (lambda d: d["filters"].pop("uio"), "filters misses"),
        (lambda d: d["filters"].update(kalman={}), "unknown filter 'kalman'"),
        (lambda d: d["filters"]["sdre"].update(err_var=[1.0, 2.0]), "err_var expected a list of 3"),
        (lambda d: d["filters"]["sdre"].update(mean_abs_err=[1.0, "a", 2.0]), "mean_abs_err expected"),
        (
            lambda d: d["filters"]["ekf"].update(diverged_runs=5),
            r"diverged_runs expected an int in \[0, runs\]",
        ),
    ],
)
def test_bad_summaries_are_rejected(doc, edit, match):
    with pytest.raises(InputDataError, match=match):
        validate_summary(_broken(doc, edit))


def test_not_an_object():
    with pytest.raises(InputDataError, match="JSON object"):
        validate_summary([1, 2])
