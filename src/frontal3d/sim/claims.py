"""The paper's claims about its simulation study, checked against our summaries.

Each claim of §IV (and of Remarks 9-10 about switching) is turned into a test on the metrics of
:mod:`frontal3d.sim.summary`, evaluated honestly: PASS or FAIL with the numbers, whatever they are.
The paper compares three estimators (UIO, common SDRE, switched SDRE); the claims are checked
among those three, and where our EKF baseline would change the verdict it is said in the notes.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from frontal3d.sim.study import FILTER_LABELS

__all__ = ["PAPER_FILTERS", "Claim", "evaluate_claims", "claims_markdown"]

#: The estimators the paper compares.
PAPER_FILTERS = ("uio", "sdre", "switched_sdre")
_STATES = ("s1", "s2", "s3")


@dataclass(frozen=True)
class Claim:
    """One claim and what our run found.

    Attributes
    ----------
    key : str
        Short identifier (``"C1"``...).
    source : str
        Where the paper makes it (figure, remark).
    statement : str
        The claim, in our words.
    test : str
        How it is checked (metric, scenario, states).
    verdict : {"PASS", "FAIL", "NOT RUN"}
    evidence : str
        Markdown with the numbers.
    """

    key: str
    source: str
    statement: str
    test: str
    verdict: str
    evidence: str


def _fmt(v: float | None) -> str:
    return "n/a" if v is None else f"{v:.3e}"


def _metric_table(summary: Mapping[str, Any], metric: str, names: Sequence[str]) -> str:
    f = summary["filters"]
    lines = ["| estimator | " + " | ".join(_STATES) + " |", "|---|" + "---|" * len(_STATES)]
    for n in names:
        vals = f[n][metric]
        lines.append(f"| {FILTER_LABELS[n]} | " + " | ".join(_fmt(v) for v in vals) + " |")
    return "\n".join(lines)


def _best(summary: Mapping[str, Any], metric: str, state: int, names: Sequence[str]) -> str | None:
    vals = {n: summary["filters"][n][metric][state] for n in names}
    vals = {n: v for n, v in vals.items() if v is not None}
    return min(vals, key=lambda n: vals[n]) if vals else None


def _lowest_claim(
    key: str,
    source: str,
    statement: str,
    summary: Mapping[str, Any],
    *,
    who: str,
    metric: str,
    states: Sequence[int],
    scenario_note: str,
) -> Claim:
    winners = {i: _best(summary, metric, i, PAPER_FILTERS) for i in states}
    ok = all(w == who for w in winners.values())
    overall = {i: _best(summary, metric, i, (*PAPER_FILTERS, "ekf")) for i in states}
    per_state = ", ".join(
        f"{_STATES[i]}: lowest is {FILTER_LABELS[w] if w else 'n/a'}" for i, w in winners.items()
    )
    ekf_note = ""
    if any(overall[i] == "ekf" for i in states):
        beaten = [_STATES[i] for i in states if overall[i] == "ekf"]
        ekf_note = f" Our EKF baseline is lower still on {', '.join(beaten)}."
    div = {n: summary["filters"][n]["diverged_runs"] for n in (*PAPER_FILTERS, "ekf")}
    div_note = ""
    if any(div.values()):
        div_note = (
            " Diverged runs (excluded): " + ", ".join(f"{FILTER_LABELS[n]} {v}" for n, v in div.items()) + "."
        )
    evidence = (
        f"{scenario_note}: {per_state}.{ekf_note}{div_note}\n\n"
        f"`{metric}` (after t = {summary['transient_s']:g} s):\n\n"
        + _metric_table(summary, metric, (*PAPER_FILTERS, "ekf"))
    )
    test = (
        f"`{metric}` of {FILTER_LABELS[who]} lowest of {', '.join(FILTER_LABELS[n] for n in PAPER_FILTERS)} "
        f"on {', '.join(_STATES[i] for i in states)}"
    )
    return Claim(key, source, statement, test, "PASS" if ok else "FAIL", evidence)


def _scn(summary: Mapping[str, Any]) -> str:
    runs = summary["runs"]
    return f"`{summary['scenario']}` ({runs} run{'s' if runs != 1 else ''}, seed {summary['seed']})"


def evaluate_claims(
    *,
    nominal: Mapping[str, Any],
    montecarlo: Mapping[str, Any],
    uncertain: Mapping[str, Any] | None = None,
) -> list[Claim]:
    """Check the paper's claims on the summaries of the nominal, uncertain and Monte Carlo studies.

    Parameters
    ----------
    nominal : mapping
        ``summary.json`` of the nominal scenario (Fig. 4).
    montecarlo : mapping
        ``summary.json`` of the Monte Carlo study (Figs 6-7); its ``switching_sweep`` (if any)
        and ``p_condition`` serve Remarks 9 and 10.
    uncertain : mapping, optional
        ``summary.json`` of the uncertain scenario (Fig. 5).

    Returns
    -------
    list of Claim
        C1 (Fig. 4, UIO best), C2 (Fig. 4, switching helps s1, s2), C3 (Fig. 5), C4 (Fig. 6),
        C5 (Fig. 7), C6 (Remark 10), C7 (Remark 9).
    """
    claims = [
        _lowest_claim(
            "C1",
            "§IV, Fig. 4",
            "Without model uncertainty the UIO estimates best (lowest error on every state).",
            nominal,
            who="uio",
            metric="mean_abs_err",
            states=(0, 1, 2),
            scenario_note=_scn(nominal),
        ),
    ]
    f = nominal["filters"]
    better = [
        i
        for i in (0, 1)
        if None not in (f["switched_sdre"]["mean_abs_err"][i], f["sdre"]["mean_abs_err"][i])
        and f["switched_sdre"]["mean_abs_err"][i] < f["sdre"]["mean_abs_err"][i]
    ]
    ratio = [
        None
        if None in (f["switched_sdre"]["mean_abs_err"][i], f["sdre"]["mean_abs_err"][i])
        or not f["sdre"]["mean_abs_err"][i]
        else f["switched_sdre"]["mean_abs_err"][i] / f["sdre"]["mean_abs_err"][i]
        for i in range(3)
    ]
    claims.append(
        Claim(
            "C2",
            "§IV, Fig. 4",
            "Without model uncertainty, switching improves on the common SDRE filter, "
            "especially on s1 and s2.",
            "`mean_abs_err` of switched SDRE < common SDRE on s1 and s2 (nominal)",
            "PASS" if better == [0, 1] else "FAIL",
            f"{_scn(nominal)}: switched / common SDRE `mean_abs_err` ratio "
            + ", ".join(f"{_STATES[i]} {'n/a' if r is None else f'{r:.3g}'}" for i, r in enumerate(ratio))
            + " (< 1 means switching helps).",
        )
    )
    if uncertain is not None:
        c_mean = _lowest_claim(
            "C3",
            "§IV, Fig. 5",
            "",
            uncertain,
            who="switched_sdre",
            metric="mean_abs_err",
            states=(0, 1, 2),
            scenario_note=_scn(uncertain),
        )
        c_var = _lowest_claim(
            "C3",
            "§IV, Fig. 5",
            "",
            uncertain,
            who="switched_sdre",
            metric="err_var",
            states=(0, 1, 2),
            scenario_note=_scn(uncertain),
        )
        claims.append(
            Claim(
                "C3",
                "§IV, Fig. 5",
                "With 0.8 v_c and noise, the switched SDRE filter has both the lowest mean and the lowest "
                "variance of the error.",
                "`mean_abs_err` and `err_var` (variance over time, one run) of switched SDRE "
                "lowest on every state",
                "PASS" if c_mean.verdict == c_var.verdict == "PASS" else "FAIL",
                "Mean: " + c_mean.evidence + "\n\nVariance: " + c_var.evidence,
            )
        )
    else:
        claims.append(
            Claim(
                "C3",
                "§IV, Fig. 5",
                "Switched SDRE best with 0.8 v_c and noise.",
                "-",
                "NOT RUN",
                "the uncertain scenario was not run",
            )
        )
    claims.append(
        _lowest_claim(
            "C4",
            "§IV, Fig. 6",
            "Under velocity uncertainty (Monte Carlo) the switched SDRE filter has the lowest "
            "mean error on all three states.",
            montecarlo,
            who="switched_sdre",
            metric="mean_abs_err",
            states=(0, 1, 2),
            scenario_note=_scn(montecarlo),
        )
    )
    c4_bias = _metric_table(montecarlo, "abs_mean_err", (*PAPER_FILTERS, "ekf"))
    claims[-1] = Claim(
        claims[-1].key,
        claims[-1].source,
        claims[-1].statement,
        claims[-1].test,
        claims[-1].verdict,
        claims[-1].evidence
        + "\n\nFor reference, `abs_mean_err` (|mean over runs of e(t)|, the curve of Fig. 6):\n\n"
        + c4_bias,
    )
    claims.append(
        _lowest_claim(
            "C5",
            "§IV, Fig. 7",
            "Under velocity uncertainty (Monte Carlo) the switched SDRE filter has the lowest "
            "error variance on s1 and s2.",
            montecarlo,
            who="switched_sdre",
            metric="err_var",
            states=(0, 1),
            scenario_note=_scn(montecarlo),
        )
    )
    pc = montecarlo.get("p_condition", {})
    sw, sd = pc.get("switched_sdre"), pc.get("sdre")
    if sw is None or sd is None:
        claims.append(
            Claim(
                "C6",
                "Remark 10",
                "Switching keeps λmax(P)/λmin(P) small.",
                "-",
                "NOT RUN",
                "no covariance ratio recorded",
            )
        )
    else:
        claims.append(
            Claim(
                "C6",
                "Remark 10",
                "Switching keeps the ratio of the largest to the smallest eigenvalue of P small "
                "(smaller than without switching), which lowers the ultimate error bound.",
                "time average (after the transient) of the mean over runs of λmax(P)/λmin(P): "
                "switched < common SDRE",
                "PASS" if sw < sd else "FAIL",
                f"{_scn(montecarlo)}: switched SDRE {sw:.4g}, common SDRE {sd:.4g}"
                + (f", EKF {pc['ekf']:.4g}" if pc.get("ekf") is not None else "")
                + ".",
            )
        )
    sweep = montecarlo.get("switching_sweep")
    if not sweep:
        claims.append(
            Claim(
                "C7",
                "Remark 9",
                "The switching period is a trade-off.",
                "-",
                "NOT RUN",
                "no sweep (run with --sweep-switching)",
            )
        )
    else:
        rows = sorted(sweep, key=lambda r: r["period_steps"])
        ref = montecarlo["filters"]["sdre"]["mean_abs_err"]
        # overall score: mean over states of mean_abs_err relative to the common SDRE
        score = []
        for r in rows:
            rel = [
                r["mean_abs_err"][i] / ref[i] for i in range(3) if r["mean_abs_err"][i] is not None and ref[i]
            ]
            score.append(float(np.mean(rel)) if len(rel) == 3 else float("inf"))
        best = int(np.argmin(score))
        interior = 0 < best < len(rows) - 1
        helps = score[best] < 1.0
        best_state = []
        for i in range(3):
            vals = [np.inf if r["mean_abs_err"][i] is None else r["mean_abs_err"][i] for r in rows]
            best_state.append(rows[int(np.argmin(vals))]["period_steps"])
        lines = [
            "| N_s (steps) | period (s) | "
            + " | ".join(f"mean abs err {s}" for s in _STATES)
            + " | score vs SDRE | λmax/λmin | diverged |",
            "|---|---|---|---|---|---|---|---|",
        ]
        for r, sc in zip(rows, score, strict=True):
            pcond = r.get("p_condition")
            lines.append(
                f"| {r['period_steps']} | {r['period_s']:g} | "
                + " | ".join(_fmt(v) for v in r["mean_abs_err"])
                + f" | {sc:.3f} | {'n/a' if pcond is None else f'{pcond:.3g}'} | {r['diverged_runs']} |"
            )
        claims.append(
            Claim(
                "C7",
                "Remark 9",
                "The switching frequency is a trade-off: switching more often helps up to a point, "
                "beyond which it hurts, "
                "so the best period lies inside an interval.",
                "score = mean over states of `mean_abs_err` / common-SDRE `mean_abs_err`: lowest at an "
                "interior period of the sweep, and below 1 there (switching at that period beats no "
                "switching)",
                "PASS" if interior and helps else "FAIL",
                f"{_scn(montecarlo)}: best overall period {rows[best]['period_steps']} steps "
                f"({'inside' if interior else 'at an end of'} the swept range), score {score[best]:.3f} "
                f"({'beats' if helps else 'does not beat'} the common SDRE); best per state "
                + ", ".join(f"{_STATES[i]} {best_state[i]}" for i in range(3))
                + ".\n\n"
                + "\n".join(lines),
            )
        )
    return claims


def claims_markdown(claims: Sequence[Claim], *, context: str = "") -> str:
    """Render the claims as the ``claims.md`` report.

    Parameters
    ----------
    claims : sequence of Claim
    context : str, optional
        A paragraph on the run (scenario, runs, seeds, design) put under the title.

    Returns
    -------
    str
        Markdown.
    """
    n_pass = sum(c.verdict == "PASS" for c in claims)
    n_fail = sum(c.verdict == "FAIL" for c in claims)
    out = ["# The paper's simulation claims, checked", ""]
    if context:
        out += [context, ""]
    out += [
        f"**{n_pass} PASS, {n_fail} FAIL** of {len(claims)} claims "
        "(checked among the paper's three estimators: UIO, common SDRE, switched SDRE; the EKF is ours).",
        "",
        "| claim | source | verdict | test |",
        "|---|---|---|---|",
    ]
    out += [f"| {c.key} | {c.source} | **{c.verdict}** | {c.test} |" for c in claims]
    out.append("")
    for c in claims:
        out += [f"## {c.key} ({c.source}): {c.verdict}", "", f"*{c.statement}*", "", c.evidence, ""]
    return "\n".join(out)
