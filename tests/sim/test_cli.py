"""Tests of cli/simulate.py: ``simulate`` and ``montecarlo`` on tiny settings write their files."""

from __future__ import annotations

import json

import pytest
from typer.testing import CliRunner

from frontal3d.cli import app
from frontal3d.cli.simulate import parse_periods
from frontal3d.errors import InputDataError
from frontal3d.sim.summary import validate_summary

TINY = ["--duration", "0.4", "--transient", "0.1"]


@pytest.fixture
def runner() -> CliRunner:
    return CliRunner()


def test_simulate_writes_summary_and_plots(runner, tmp_path):
    out = tmp_path / "nominal"
    res = runner.invoke(app, ["simulate", "--scenario", "nominal", "--out", str(out), *TINY])
    assert res.exit_code == 0, res.output
    doc = json.loads((out / "summary.json").read_text())
    validate_summary(doc)
    assert doc["scenario"] == "nominal" and doc["duration_s"] == 0.4
    for png in ("states.png", "errors.png", "p_condition.png"):
        assert (out / png).stat().st_size > 10_000
    assert "switched SDRE" in res.output and "mean|e|" in res.output


def test_simulate_refuses_the_monte_carlo_scenario(runner, tmp_path):
    res = runner.invoke(app, ["simulate", "--scenario", "montecarlo", "--out", str(tmp_path), *TINY])
    assert res.exit_code != 0
    assert isinstance(res.exception, InputDataError) and "frontal3d montecarlo" in str(res.exception)


def test_simulate_unknown_scenario(runner, tmp_path):
    res = runner.invoke(app, ["simulate", "--scenario", "foggy", "--out", str(tmp_path)])
    assert isinstance(res.exception, InputDataError) and "no scenario 'foggy'" in str(res.exception)


@pytest.mark.slow  # about 6.5 s
def test_montecarlo_writes_summary_plots_and_claims(runner, tmp_path):
    out = tmp_path / "mc"
    args = [
        "montecarlo",
        "--runs",
        "4",
        "--seed",
        "3",
        "--out",
        str(out),
        "--workers",
        "1",
        "--chunk-size",
        "2",
        "--sweep-switching",
        "50,100",
        *TINY,
    ]
    res = runner.invoke(app, args)
    assert res.exit_code == 0, res.output
    doc = json.loads((out / "summary.json").read_text())
    validate_summary(doc)
    assert doc["runs"] == 4 and doc["seed"] == 3 and doc["n_chunks"] == 2
    assert [r["period_steps"] for r in doc["switching_sweep"]] == [50, 100]
    for name in ("summary_nominal.json", "summary_uncertain.json"):
        validate_summary(json.loads((out / name).read_text()))
    for png in ("mc_mean_error.png", "mc_error_variance.png", "p_condition.png", "switching_sweep.png"):
        assert (out / png).stat().st_size > 10_000, png
    claims = (out / "claims.md").read_text()
    for key in ("C1", "C4", "C5", "C6", "C7"):
        assert f"## {key}" in claims
    assert "PASS" in claims or "FAIL" in claims
    assert "paper claims:" in res.output


def test_montecarlo_rejects_a_bad_sweep_and_backend(runner, tmp_path):
    res = runner.invoke(app, ["montecarlo", "--out", str(tmp_path), "--sweep-switching", "50,x", *TINY])
    assert isinstance(res.exception, InputDataError) and "'x'" in str(res.exception)
    res = runner.invoke(app, ["montecarlo", "--out", str(tmp_path), "--backend", "dask", *TINY])
    assert isinstance(res.exception, InputDataError) and "backend" in str(res.exception)


def test_parse_periods():
    assert parse_periods("50, 100,200,") == (50, 100, 200)
    assert parse_periods("") == () and parse_periods(None) == ()
    with pytest.raises(InputDataError, match="positive integers"):
        parse_periods("0")
