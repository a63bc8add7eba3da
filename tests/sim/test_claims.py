"""Tests of sim/claims.py: the PASS/FAIL logic on hand-made summaries."""

from __future__ import annotations

import copy

from frontal3d.sim.claims import claims_markdown, evaluate_claims


def _summary(errs: dict[str, list[float]], var: dict[str, list[float]] | None = None, **extra) -> dict:
    var = var or errs
    return {
        "scenario": "x",
        "runs": 10,
        "seed": 1,
        "dt_s": 1e-3,
        "transient_s": 2.0,
        "wall_s": 1.0,
        "filters": {
            n: {
                "mean_abs_err": errs[n],
                "err_var": var[n],
                "final_abs_err": errs[n],
                "abs_mean_err": errs[n],
                "diverged_runs": 0,
            }
            for n in errs
        },
        **extra,
    }


GOOD = {"uio": [1, 1, 1], "sdre": [3, 3, 3], "switched_sdre": [2, 2, 2], "ekf": [4, 4, 4]}
BEST_SWITCHED = {"uio": [3, 3, 3], "sdre": [2, 2, 2], "switched_sdre": [1, 1, 1], "ekf": [4, 4, 4]}


def _sweep(scores):
    return [
        {
            "period_steps": p,
            "period_s": p * 1e-3,
            "mean_abs_err": [s * 2, s * 2, s * 2],
            "diverged_runs": 0,
            "p_condition": 10.0,
        }
        for p, s in scores
    ]


def test_all_claims_pass_on_a_summary_that_agrees_with_the_paper():
    mc = _summary(
        BEST_SWITCHED,
        p_condition={"sdre": 100.0, "switched_sdre": 10.0},
        switching_sweep=_sweep([(50, 2.0), (200, 0.5), (1000, 0.9)]),
    )
    claims = evaluate_claims(nominal=_summary(GOOD), uncertain=_summary(BEST_SWITCHED), montecarlo=mc)
    assert [c.key for c in claims] == ["C1", "C2", "C3", "C4", "C5", "C6", "C7"]
    assert all(c.verdict == "PASS" for c in claims), [(c.key, c.verdict) for c in claims]
    md = claims_markdown(claims, context="ctx")
    assert "**7 PASS, 0 FAIL**" in md and "ctx" in md


def test_claims_fail_honestly():
    nominal = copy.deepcopy(GOOD)
    nominal["sdre"] = [0.5, 3, 3]  # SDRE beats the UIO on s1
    mc_err = copy.deepcopy(BEST_SWITCHED)
    mc_err["uio"] = [3, 3, 0.5]  # UIO best on s3
    mc = _summary(
        mc_err,
        p_condition={"sdre": 10.0, "switched_sdre": 100.0},
        switching_sweep=_sweep([(50, 0.5), (200, 0.7), (1000, 0.9)]),
    )
    claims = {c.key: c for c in evaluate_claims(nominal=_summary(nominal), montecarlo=mc)}
    assert claims["C1"].verdict == "FAIL" and "s1: lowest is SDRE" in claims["C1"].evidence
    assert claims["C3"].verdict == "NOT RUN"
    assert claims["C4"].verdict == "FAIL" and "s3: lowest is UIO" in claims["C4"].evidence
    assert claims["C5"].verdict == "PASS"  # variance claim is on s1, s2 only
    assert claims["C6"].verdict == "FAIL"
    assert claims["C7"].verdict == "FAIL"  # best at the shortest period: no interior optimum


def test_trade_off_needs_switching_to_help_somewhere():
    mc = _summary(BEST_SWITCHED, switching_sweep=_sweep([(50, 2.0), (200, 1.2), (1000, 1.5)]))
    c7 = evaluate_claims(nominal=_summary(GOOD), montecarlo=mc)[-1]
    assert c7.verdict == "FAIL" and "does not beat" in c7.evidence


def test_ekf_is_mentioned_but_does_not_change_the_verdict():
    errs = copy.deepcopy(GOOD)
    errs["ekf"] = [0.1, 0.1, 0.1]
    c1 = evaluate_claims(nominal=_summary(errs), montecarlo=_summary(BEST_SWITCHED))[0]
    assert c1.verdict == "PASS" and "EKF baseline is lower still" in c1.evidence
