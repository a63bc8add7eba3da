"""Run a study and write its outputs: ``summary.json``, PNG plots, ``claims.md`` and a rich table.

These are the library behind ``frontal3d simulate`` and ``frontal3d montecarlo`` (the CLI only
parses its options and calls :func:`simulation_report` or :func:`montecarlo_report`).

Files written by :func:`simulation_report` into ``out_dir``: ``summary.json``, ``states.png``
(true vs estimated states, Figs 4-5), ``errors.png`` (their errors) and ``p_condition.png``
(``λmax(P)/λmin(P)``). By :func:`montecarlo_report`: ``summary.json`` (the Monte Carlo study),
``summary_nominal.json`` and ``summary_uncertain.json`` (the single-run scenarios the claims also
need), ``mc_mean_error.png`` (Fig. 6), ``mc_error_variance.png`` (Fig. 7), ``p_condition.png``
(Remark 10), ``switching_sweep.png`` (Remark 9, with a sweep) and ``claims.md``.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from rich import box
from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from frontal3d.io.files import write_atomic
from frontal3d.sim.claims import Claim, claims_markdown, evaluate_claims
from frontal3d.sim.montecarlo import DEFAULT_CHUNK_SIZE, run_montecarlo
from frontal3d.sim.scenario import Scenario, Study
from frontal3d.sim.study import FILTER_LABELS, FILTER_NAMES, diverged_times, run_scenario
from frontal3d.sim.summary import summarize, write_summary

__all__ = ["Report", "summary_table", "simulation_report", "montecarlo_report"]


@dataclass
class Report:
    """What a report run produced.

    Attributes
    ----------
    summary : dict
        The main ``summary.json`` document.
    files : dict of str to Path
        Every file written, by role (``"summary"``, ``"states"``, ``"claims"``...).
    claims : list of Claim
        Only for :func:`montecarlo_report`.
    others : dict of str to dict
        The other summaries (``"nominal"``, ``"uncertain"``) of :func:`montecarlo_report`.
    """

    summary: dict[str, Any]
    files: dict[str, Path] = field(default_factory=dict)
    claims: list[Claim] = field(default_factory=list)
    others: dict[str, dict[str, Any]] = field(default_factory=dict)


def _sci(v: float | None) -> str:
    return "-" if v is None else f"{v:.2e}"


def summary_table(summary: Mapping[str, Any], *, title: str | None = None) -> Table:
    """A rich table of a summary: one row per estimator, the lowest value of each column in bold.

    Parameters
    ----------
    summary : mapping
        A ``summary.json`` document.
    title : str, optional
        Table title (default: scenario, runs, transient).

    Returns
    -------
    rich.table.Table
    """
    f = summary["filters"]
    if title is None:
        title = (
            f"{summary['scenario']}: {summary['runs']} run(s), {summary.get('duration_s', 0):g} s at "
            f"dt {summary['dt_s']:g} s, averages after t = {summary['transient_s']:g} s"
        )
    t = Table(
        title=title,
        title_style="bold",
        header_style="bold cyan",
        box=box.SIMPLE_HEAD,
        padding=(0, 1),
        collapse_padding=True,
        pad_edge=False,
    )
    t.add_column("estimator", style="bold", no_wrap=True)
    cols = [("mean_abs_err", i, f"mean|e|\n{s}") for i, s in enumerate(("s1", "s2", "s3"))]
    cols += [("err_var", i, f"var e\n{s}") for i, s in enumerate(("s1", "s2", "s3"))]
    for _, _, head in cols:
        t.add_column(head, justify="right", no_wrap=True)
    t.add_column("div.", justify="right", no_wrap=True, min_width=4)
    best = {}
    for key, i, _ in cols:
        vals = {n: f[n][key][i] for n in FILTER_NAMES if f[n][key][i] is not None}
        best[(key, i)] = min(vals, key=lambda n: vals[n]) if vals else None
    for n in FILTER_NAMES:
        cells = []
        for key, i, _ in cols:
            s = _sci(f[n][key][i])
            cells.append(f"[bold green]{s}[/]" if best[(key, i)] == n else s)
        d = f[n]["diverged_runs"]
        cells.append(f"[red]{d}[/]" if d else "0")
        t.add_row(FILTER_LABELS[n], *cells)
    t.caption = (
        f"e = s - s_hat (s3 in 1/m); lowest in green; div. = diverged runs; wall {summary['wall_s']:.1f} s"
    )
    return t


def _describe_inputs(scenario: Scenario) -> str:
    """E.g. ``"filters given 0.8 v_c, with noise"`` for a plot title."""
    if scenario.vc_scale is not None:
        sc = np.unique(scenario.vc_scale)
        scale = f"{sc[0]:g}" if sc.size == 1 else "[" + ", ".join(f"{v:g}" for v in scenario.vc_scale) + "]"
        known = "v_c known exactly" if np.all(scenario.vc_scale == 1) else f"filters given {scale} v_c"
    else:
        lo, hi = scenario.vc_scale_range or (1.0, 1.0)
        known = f"v_c factors U({lo:g}, {hi:g})"
    return f"{known}, {'with' if scenario.has_noise else 'no'} noise"


def _overrides(scenario: Scenario, duration_s: float | None, transient_s: float | None) -> Scenario:
    changes: dict[str, Any] = {}
    if duration_s is not None:
        changes["duration_s"] = float(duration_s)
    if transient_s is not None:
        changes["transient_s"] = float(transient_s)
    return scenario.replace(**changes) if changes else scenario


def _single_run(scenario: Scenario, console: Console, show_progress: bool) -> tuple[dict[str, Any], Any]:
    progress = Progress(
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        TextColumn("{task.percentage:>3.0f}%"),
        TimeElapsedColumn(),
        console=console,
        disable=not show_progress,
    )
    t0 = time.perf_counter()
    with progress:
        task = progress.add_task(
            f"{scenario.name}: 4 estimators, {scenario.n_steps} samples", total=scenario.n_steps
        )
        res = run_scenario(scenario, progress=lambda n: progress.advance(task, n))
    wall = time.perf_counter() - t0
    diverged = {c: int(n) for c, n in zip(res.stats.columns, res.diverged.sum(axis=1), strict=True)}
    diverged_at = diverged_times(res)
    doc = summarize(
        res.stats,
        scenario=scenario,
        seed=scenario.seed,
        diverged=diverged,
        diverged_at_s=diverged_at,
        wall_s=wall,
        extra={
            "vc_scale": None if scenario.vc_scale is None else scenario.vc_scale.tolist(),
            "process_noise_std": scenario.process_noise_std.tolist(),
            "measurement_noise_std": scenario.measurement_noise_std.tolist(),
            "initial_point_m": scenario.initial_point_m.tolist(),
        },
    )
    return doc, res


def simulation_report(
    scenario: Scenario,
    out_dir: str | Path,
    *,
    plots: bool = True,
    console: Console | None = None,
    show_progress: bool = True,
    duration_s: float | None = None,
    transient_s: float | None = None,
) -> Report:
    """Run one (single-run) scenario with the four estimators and write its outputs.

    Parameters
    ----------
    scenario : Scenario
        E.g. ``nominal`` or ``uncertain``.
    out_dir : str or Path
        Output folder (created).
    plots : bool, default True
        Write the PNG plots.
    console : rich.console.Console, optional
        For the progress bar (default: stderr).
    show_progress : bool, default True
    duration_s, transient_s : float, optional
        Override the scenario's duration and metric transient (s).

    Returns
    -------
    Report
    """
    from frontal3d.sim.plots import plot_errors, plot_p_condition, plot_states

    console = console or Console(stderr=True)
    scenario = _overrides(scenario, duration_s, transient_s)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    doc, res = _single_run(scenario, console, show_progress)
    rep = Report(summary=doc)
    rep.files["summary"] = write_summary(out / "summary.json", doc)
    if plots:
        traj = res.trajectories
        what = _describe_inputs(scenario)
        head = f"{scenario.name} ({what})"
        rep.files["states"] = plot_states(
            traj,
            out / "states.png",
            title=f"True and estimated states: {head}",
            transient_s=scenario.transient_s,
        )
        rep.files["errors"] = plot_errors(
            traj,
            out / "errors.png",
            title=f"Estimation errors e = s - ŝ: {head}",
            transient_s=scenario.transient_s,
        )
        rep.files["p_condition"] = plot_p_condition(
            res.stats, out / "p_condition.png", title=f"Eigenvalue ratio of P: {head}"
        )
    return rep


def montecarlo_report(
    study: Study,
    out_dir: str | Path,
    *,
    scenario: str = "montecarlo",
    runs: int | None = None,
    seed: int | None = None,
    workers: int = 1,
    backend: str = "local",
    ray_address: str | None = None,
    sweep_periods: Sequence[int] = (),
    chunk_size: int = DEFAULT_CHUNK_SIZE,
    plots: bool = True,
    with_reference_scenarios: bool = True,
    console: Console | None = None,
    show_progress: bool = True,
    duration_s: float | None = None,
    transient_s: float | None = None,
) -> Report:
    """Run the Monte Carlo study (and the nominal and uncertain runs the claims need); write the outputs.

    Parameters
    ----------
    study : Study
        The study file (its ``montecarlo``, ``nominal`` and ``uncertain`` scenarios are used).
    out_dir : str or Path
        Output folder (created).
    scenario : str, default "montecarlo"
        The Monte Carlo scenario's name.
    runs, seed : int, optional
        Override the scenario's runs and root seed.
    workers : int, default 1
    backend : {"local", "ray"}, default "local"
    ray_address : str, optional
    sweep_periods : sequence of int, optional
        Switching periods (steps) of the sweep (Remark 9).
    chunk_size : int, default :data:`~frontal3d.sim.montecarlo.DEFAULT_CHUNK_SIZE`
    plots : bool, default True
    with_reference_scenarios : bool, default True
        Also run ``nominal`` and ``uncertain`` (claims C1-C3 need them).
    console : rich.console.Console, optional
    show_progress : bool, default True
    duration_s, transient_s : float, optional
        Override every scenario's duration and metric transient (s).

    Returns
    -------
    Report
    """
    from frontal3d.sim.plots import (
        plot_mc_mean,
        plot_mc_variance,
        plot_p_condition,
        plot_switching_sweep,
    )

    console = console or Console(stderr=True)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    mc_scn = _overrides(study.scenario(scenario), duration_s, transient_s)
    mc = run_montecarlo(
        mc_scn,
        runs=runs,
        seed=seed,
        chunk_size=chunk_size,
        workers=workers,
        backend=backend,
        ray_address=ray_address,
        sweep_periods=sweep_periods,
        console=console,
        show_progress=show_progress,
    )
    doc = mc.summary()
    rep = Report(summary=doc)
    rep.files["summary"] = write_summary(out / "summary.json", doc)
    if with_reference_scenarios:
        for name in ("nominal", "uncertain"):
            sc = _overrides(study.scenario(name), duration_s, transient_s)
            other, _ = _single_run(sc, console, show_progress)
            rep.others[name] = other
            rep.files[f"summary_{name}"] = write_summary(out / f"summary_{name}.json", other)
    if plots:
        lo, hi = mc.scenario.vc_scale_range or (1.0, 1.0)
        head = f"Monte Carlo, {mc.scenario.runs} runs, v_c factors U({lo:g}, {hi:g})"
        ts = mc.scenario.transient_s
        rep.files["mc_mean"] = plot_mc_mean(
            mc.stats,
            out / "mc_mean_error.png",
            title=f"Mean of the estimation error over runs: {head}",
            transient_s=ts,
        )
        rep.files["mc_var"] = plot_mc_variance(
            mc.stats,
            out / "mc_error_variance.png",
            title=f"Variance of the estimation error over runs: {head}",
            transient_s=ts,
        )
        rep.files["p_condition"] = plot_p_condition(
            mc.stats, out / "p_condition.png", title=f"Mean eigenvalue ratio of P over runs: {head}"
        )
        if sweep_periods:
            rep.files["sweep"] = plot_switching_sweep(
                doc,
                out / "switching_sweep.png",
                title=f"Switching period trade-off (Remark 9): {head}",
            )
    if "nominal" in rep.others:
        rep.claims = evaluate_claims(
            nominal=rep.others["nominal"], uncertain=rep.others.get("uncertain"), montecarlo=doc
        )
        s = mc.scenario
        context = (
            f"Monte Carlo: {s.runs} runs, seed {s.seed}, {s.duration_s:g} s at dt {s.dt_s:g} s, "
            f"averages after t = {s.transient_s:g} s; backend {mc.backend}, {mc.workers} worker(s), "
            f"chunks of {mc.chunk_size}; wall {mc.wall_s:.1f} s. Design (shared by every scenario): "
            f"Q = diag{tuple(doc['design']['Q_diag'])}, R = diag{tuple(doc['design']['R_diag'])}, "
            f"P0 = diag{tuple(doc['design']['P0_diag'])}, "
            f"N_s = {doc['design']['switching_period_steps']} steps, "
            f"UIO poles {tuple(doc['design']['uio_poles_ct'])} 1/s. Generated by `frontal3d montecarlo`."
        )
        p = out / "claims.md"
        write_atomic(p, claims_markdown(rep.claims, context=context))
        rep.files["claims"] = p
    return rep
