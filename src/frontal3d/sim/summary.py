"""``summary.json``: the metrics of a study, their schema and its validation.

Schema (both ``frontal3d simulate`` and ``frontal3d montecarlo`` write it)::

    {"scenario": str, "runs": int, "seed": int, "dt_s": float, "transient_s": float,
     "filters": {"uio" | "sdre" | "switched_sdre" | "ekf": {
         "mean_abs_err": [e1, e2, e3], "err_var": [v1, v2, v3],
         "final_abs_err": [f1, f2, f3], "diverged_runs": int, ...}},
     "wall_s": float, ...}

Definitions (also written into the file under ``"definitions"``), with ``e = s − ŝ`` per state
(``s1, s2`` dimensionless, ``s3`` in 1/m), over the runs that did not diverge and the samples with
``t >= transient_s``:

* ``mean_abs_err``: time average of the mean over runs of ``|e(t)|``.
* ``err_var``: with more than one run, time average of the variance over runs of ``e(t)``
  (``ddof = 0``; paper Fig. 7); with one run, the variance over time of ``e(t)``.
* ``final_abs_err``: mean over runs of ``|e|`` at the last sample.
* ``abs_mean_err`` (extra): time average of ``|mean over runs of e(t)|`` (paper Fig. 6).
* ``rmse`` (extra): square root of the time average of the mean over runs of ``e(t)²``.
* ``diverged_runs``: runs excluded from the averages (see :mod:`frontal3d.sim.study`);
  ``diverged_at_s`` (extra): the time of the first divergence of each, sorted.

A value is ``null`` when every run of that estimator diverged.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from frontal3d.errors import InputDataError
from frontal3d.io.files import write_atomic
from frontal3d.sim.scenario import Scenario
from frontal3d.sim.study import FILTER_NAMES, RunningStats, sweep_column

__all__ = ["DEFINITIONS", "SCHEMA_KEYS", "filter_metrics", "summarize", "validate_summary", "write_summary"]

#: Human-readable definitions of the metrics, written into every summary.
DEFINITIONS: dict[str, str] = {
    "error": "e = s - s_hat per state [s1, s2, s3] = [X/Z, Y/Z, 1/Z]; s3 in 1/m",
    "averages": "over the runs that did not diverge and the samples with t >= transient_s",
    "mean_abs_err": "time average of the mean over runs of |e(t)|",
    "err_var": "runs > 1: time average of the variance over runs of e(t) (ddof 0); "
    "runs == 1: variance over time",
    "final_abs_err": "mean over runs of |e| at the last sample",
    "abs_mean_err": "time average of |mean over runs of e(t)| (paper Fig. 6)",
    "rmse": "sqrt of the time average of the mean over runs of e(t)^2",
    "diverged_runs": "runs with a non-finite estimate, s3 <= 0, beyond the divergence bounds "
    "or a failed step; "
    "excluded from the averages",
    "p_condition": "time average (t >= transient_s) of the mean over runs of lambda_max(P) / lambda_min(P)",
}

#: Required top-level keys and their types.
SCHEMA_KEYS: dict[str, type | tuple[type, ...]] = {
    "scenario": str,
    "runs": int,
    "seed": int,
    "dt_s": float,
    "filters": dict,
    "wall_s": float,
}
_FILTER_VECTORS = ("mean_abs_err", "err_var", "final_abs_err")


def _clean(values: np.ndarray) -> list[float | None]:
    return [float(v) if math.isfinite(float(v)) else None for v in np.asarray(values, dtype=float).ravel()]


def filter_metrics(
    stats: RunningStats,
    column: str,
    *,
    transient_s: float,
    diverged: int,
    diverged_at_s: Sequence[float] = (),
) -> dict[str, Any]:
    """Metrics of one estimator column (see the module docstring for the definitions).

    Parameters
    ----------
    stats : RunningStats
        The running sums of the study.
    column : str
        Estimator column (e.g. ``"switched_sdre"`` or ``"switched_sdre@200"``).
    transient_s : float
        Averages use ``t >= transient_s`` (s).
    diverged : int
        Number of diverged runs of that column.
    diverged_at_s : sequence of float, optional
        Times (s) of their first divergence (reported sorted).

    Returns
    -------
    dict
        ``mean_abs_err``, ``err_var``, ``final_abs_err``, ``abs_mean_err``, ``rmse`` (lists of 3),
        ``diverged_runs``, ``diverged_at_s``, ``valid_runs``.
    """
    at = sorted(float(t) for t in diverged_at_s)
    c = stats.column(column)
    after = stats.t_s >= transient_s - 1e-9 * stats.dt_s
    n = int(stats.n_valid[c])
    if n == 0:
        nan3 = [None, None, None]
        return {
            "mean_abs_err": nan3,
            "err_var": nan3,
            "final_abs_err": nan3,
            "abs_mean_err": nan3,
            "rmse": nan3,
            "diverged_runs": int(diverged),
            "diverged_at_s": at,
            "valid_runs": 0,
        }
    mean_e = stats.sum_err[:, c] / n
    mean_abs = stats.sum_abs_err[:, c] / n
    mean_sq = stats.sum_sq_err[:, c] / n
    if stats.n_runs > 1:
        err_var = np.maximum(mean_sq[after] - mean_e[after] ** 2, 0.0).mean(axis=0)
    else:
        err_var = np.maximum(mean_sq[after].mean(axis=0) - mean_e[after].mean(axis=0) ** 2, 0.0)
    return {
        "mean_abs_err": _clean(mean_abs[after].mean(axis=0)),
        "err_var": _clean(err_var),
        "final_abs_err": _clean(mean_abs[-1]),
        "abs_mean_err": _clean(np.abs(mean_e[after]).mean(axis=0)),
        "rmse": _clean(np.sqrt(mean_sq[after].mean(axis=0))),
        "diverged_runs": int(diverged),
        "diverged_at_s": at,
        "valid_runs": n,
    }


def summarize(
    stats: RunningStats,
    *,
    scenario: Scenario,
    seed: int,
    diverged: Mapping[str, int],
    wall_s: float,
    diverged_at_s: Mapping[str, Sequence[float]] | None = None,
    sweep_periods: Sequence[int] = (),
    extra: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """Build the ``summary.json`` document of a study.

    Parameters
    ----------
    stats : RunningStats
        Sums over all runs.
    scenario : Scenario
        The scenario simulated (its name, dt, transient, design and bounds are recorded).
    seed : int
        The root seed.
    diverged : mapping of str to int
        Diverged runs per column.
    diverged_at_s : mapping of str to sequence of float, optional
        Times (s) of the first divergence of the diverged runs, per column.
    wall_s : float
        Wall time of the study (s).
    sweep_periods : sequence of int, optional
        Switching periods of a sweep (their columns must be in ``stats``).
    extra : mapping, optional
        More top-level keys (e.g. backend, workers).

    Returns
    -------
    dict
        The document; :func:`validate_summary` accepts it.
    """
    ts = scenario.transient_s
    at = diverged_at_s or {}
    after_c = stats.cond_t_s >= ts - 1e-9 * stats.dt_s
    mean_cond = stats.mean_cond()
    p_cond = {
        col: (float(np.mean(mean_cond[after_c, i])) if np.isfinite(mean_cond[after_c, i]).all() else None)
        for i, col in enumerate(stats.cond_columns)
    }
    d = scenario.design
    doc: dict[str, Any] = {
        "scenario": scenario.name,
        "runs": int(stats.n_runs),
        "seed": int(seed),
        "dt_s": float(scenario.dt_s),
        "duration_s": float(scenario.duration_s),
        "transient_s": float(ts),
        "filters": {
            name: filter_metrics(
                stats,
                name,
                transient_s=ts,
                diverged=int(diverged.get(name, 0)),
                diverged_at_s=at.get(name, ()),
            )
            for name in FILTER_NAMES
        },
        "p_condition": {k: v for k, v in p_cond.items() if "@" not in k},
        "wall_s": float(wall_s),
        "design": {
            "Q_diag": np.diag(d.Q).tolist(),
            "R_diag": np.diag(d.R).tolist(),
            "P0_diag": np.diag(d.P0).tolist(),
            "switching_period_steps": int(d.switching_period_steps),
            "uio_poles_ct": list(d.uio_poles_ct),
            "uio_unknown_input_direction": d.uio_unknown_input_direction.tolist(),
        },
        "divergence": {
            "max_abs_image_ratio": scenario.divergence.max_abs_image_ratio,
            "max_inverse_depth_per_m": scenario.divergence.max_inverse_depth_per_m,
            "rule": DEFINITIONS["diverged_runs"],
        },
        "definitions": DEFINITIONS,
    }
    if sweep_periods:
        rows = []
        for p in sweep_periods:
            col = sweep_column(p)
            m = filter_metrics(
                stats, col, transient_s=ts, diverged=int(diverged.get(col, 0)), diverged_at_s=at.get(col, ())
            )
            rows.append(
                {
                    "period_steps": int(p),
                    "period_s": float(p * scenario.dt_s),
                    **m,
                    "p_condition": p_cond.get(col),
                }
            )
        doc["switching_sweep"] = rows
    if extra:
        doc.update(extra)
    return doc


def validate_summary(doc: Mapping[str, Any]) -> None:
    """Check a summary document against the schema of the module docstring.

    Raises
    ------
    InputDataError
        Naming the first key that is missing or has the wrong type or length.
    """
    if not isinstance(doc, Mapping):
        raise InputDataError(f"summary: expected a JSON object, got {type(doc).__name__}")
    for key, typ in SCHEMA_KEYS.items():
        if key not in doc:
            raise InputDataError(f"summary: missing key {key!r}")
        val = doc[key]
        ok = isinstance(val, typ) and not isinstance(val, bool)
        if typ is float:
            ok = isinstance(val, int | float) and not isinstance(val, bool)
        if not ok:
            raise InputDataError(f"summary: {key!r} expected {typ.__name__}, got {val!r:.80}")
    filters = doc["filters"]
    missing = [f for f in FILTER_NAMES if f not in filters]
    if missing:
        raise InputDataError(f"summary: filters misses {missing}; expected {list(FILTER_NAMES)}")
    for name, m in filters.items():
        if name not in FILTER_NAMES:
            raise InputDataError(f"summary: unknown filter {name!r}; expected {list(FILTER_NAMES)}")
        if not isinstance(m, Mapping):
            raise InputDataError(f"summary: filters.{name} expected an object, got {m!r:.80}")
        for key in _FILTER_VECTORS:
            v = m.get(key)
            if (
                not isinstance(v, list)
                or len(v) != 3
                or not all(x is None or (isinstance(x, int | float) and not isinstance(x, bool)) for x in v)
            ):
                raise InputDataError(
                    f"summary: filters.{name}.{key} expected a list of 3 numbers, got {v!r:.80}"
                )
        dr = m.get("diverged_runs")
        if not isinstance(dr, int) or isinstance(dr, bool) or not 0 <= dr <= doc["runs"]:
            raise InputDataError(
                f"summary: filters.{name}.diverged_runs expected an int in [0, runs], got {dr!r:.80}"
            )


def write_summary(path: str | Path, doc: Mapping[str, Any]) -> Path:
    """Validate ``doc`` and write it as indented JSON; return the path."""
    validate_summary(doc)
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    write_atomic(p, json.dumps(doc, indent=2, allow_nan=False) + "\n")
    return p
