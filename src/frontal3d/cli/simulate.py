"""``frontal3d simulate`` and ``frontal3d montecarlo``: the paper's simulation study (§IV).

Both only parse their options and call :mod:`frontal3d.sim.reports`.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console

from frontal3d.cli._options import Overwrite
from frontal3d.cli._text import lit
from frontal3d.errors import InputDataError
from frontal3d.pipeline.folder import claim_output_folder
from frontal3d.sim.montecarlo import BACKENDS, DEFAULT_CHUNK_SIZE
from frontal3d.sim.reports import montecarlo_report, simulation_report, summary_table
from frontal3d.sim.scenario import load_study

__all__ = ["register", "parse_periods"]


def parse_periods(text: str | None) -> tuple[int, ...]:
    """Parse ``"50,100,200"`` into switching periods (steps); empty or None gives ``()``.

    Raises
    ------
    InputDataError
        On an item that is not a positive integer.
    """
    if not text:
        return ()
    out = []
    for item in text.split(","):
        item = item.strip()
        if not item:
            continue
        if not item.isdigit() or int(item) < 1:
            raise InputDataError(
                f"--sweep-switching: expected positive integers (steps) like 50,100,200, got {item!r}"
            )
        out.append(int(item))
    return tuple(out)


_VERDICT_COLOUR = {"PASS": "green", "FAIL": "red"}


def _console() -> Console:
    return Console()


def simulate(
    out: Annotated[Path, typer.Option("--out", "-o", help="Output folder (summary.json and PNG plots).")],
    scenario: Annotated[
        str, typer.Option("--scenario", "-s", help="Scenario of the study file: nominal or uncertain.")
    ] = "nominal",
    scenario_file: Annotated[
        Path | None, typer.Option("--scenario-file", help="Study TOML (default: the packaged one).")
    ] = None,
    duration: Annotated[
        float | None, typer.Option("--duration", help="Override the simulated time (s).")
    ] = None,
    transient: Annotated[
        float | None, typer.Option("--transient", help="Override the metric transient (s).")
    ] = None,
    plots: Annotated[bool, typer.Option("--plots/--no-plots", help="Write the PNG plots.")] = True,
    overwrite: Overwrite = False,
) -> None:
    """Run one scenario with the UIO, SDRE, switched SDRE and EKF; write summary.json and plots (Figs 4-5)."""
    study = load_study(scenario_file)
    sc = study.scenario(scenario)
    if sc.runs != 1:
        raise InputDataError(
            f"scenario {scenario!r} has {sc.runs} runs; simulate runs one-run scenarios, "
            "use frontal3d montecarlo"
        )
    console = _console()
    with claim_output_folder(out, overwrite=overwrite):
        rep = simulation_report(sc, out, plots=plots, console=console, duration_s=duration,
                                transient_s=transient)
        console.print(summary_table(rep.summary))
        for role, path in rep.files.items():
            console.print(f"  [dim]{role:>12}[/] {lit(path)}")


def montecarlo(
    out: Annotated[Path, typer.Option("--out", "-o", help="Output folder (summary.json, plots, claims.md).")],
    runs: Annotated[
        int | None, typer.Option("--runs", "-n", help="Number of runs (default: the scenario's, 1000).")
    ] = None,
    seed: Annotated[int | None, typer.Option("--seed", help="Root seed (default: the scenario's).")] = None,
    workers: Annotated[
        int, typer.Option("--workers", "-k", help="Worker processes / Ray CPUs (the runs are cut into at "
                          "least this many tasks).")
    ] = os.cpu_count() or 1,
    backend: Annotated[str, typer.Option("--backend", help=f"One of {', '.join(BACKENDS)}.")] = "local",
    ray_address: Annotated[
        str | None, typer.Option("--ray-address", help="Connect to this Ray cluster.")
    ] = None,
    sweep_switching: Annotated[
        str | None,
        typer.Option(
            "--sweep-switching", help="Switching periods (steps) to sweep, e.g. 50,100,200,500,1000."
        ),
    ] = None,
    chunk_size: Annotated[
        int, typer.Option("--chunk-size", help="Runs per vectorised batch.")
    ] = DEFAULT_CHUNK_SIZE,
    scenario: Annotated[
        str, typer.Option("--scenario", "-s", help="Monte Carlo scenario of the study file.")
    ] = "montecarlo",
    scenario_file: Annotated[
        Path | None, typer.Option("--scenario-file", help="Study TOML (default: the packaged one).")
    ] = None,
    duration: Annotated[
        float | None, typer.Option("--duration", help="Override the simulated time (s).")
    ] = None,
    transient: Annotated[
        float | None, typer.Option("--transient", help="Override the metric transient (s).")
    ] = None,
    plots: Annotated[bool, typer.Option("--plots/--no-plots", help="Write the PNG plots.")] = True,
    overwrite: Overwrite = False,
) -> None:
    """Monte Carlo study (Figs 6-7): summary.json, plots of error mean and variance, claims.md."""
    if backend not in BACKENDS:
        raise InputDataError(f"--backend: expected one of {list(BACKENDS)}, got {backend!r}")
    periods = parse_periods(sweep_switching)
    study = load_study(scenario_file)
    console = _console()
    with claim_output_folder(out, overwrite=overwrite):
        rep = montecarlo_report(
            study,
            out,
            scenario=scenario,
            runs=runs,
            seed=seed,
            workers=workers,
            backend=backend,
            ray_address=ray_address,
            sweep_periods=periods,
            chunk_size=chunk_size,
            plots=plots,
            console=console,
            duration_s=duration,
            transient_s=transient,
        )
        console.print(summary_table(rep.summary))
        for name in ("nominal", "uncertain"):
            if name in rep.others:
                console.print(summary_table(rep.others[name]))
        if rep.claims:
            verdicts = "  ".join(
                f"{c.key} [{_VERDICT_COLOUR.get(c.verdict, 'yellow')}]{c.verdict}[/]" for c in rep.claims
            )
            console.print(f"[bold]paper claims:[/] {verdicts}  (details in claims.md)")
        for role, path in rep.files.items():
            console.print(f"  [dim]{role:>16}[/] {lit(path)}")


def register(app: typer.Typer) -> None:
    """Add the ``simulate`` and ``montecarlo`` commands to ``app``."""
    app.command("simulate")(simulate)
    app.command("montecarlo")(montecarlo)
