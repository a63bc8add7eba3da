"""``frontal3d demo``: the embedded default -- a synthetic drive with exact truth, end to end."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from frontal3d.cli._options import HorizonOption, LateralOption, Overwrite, horizon_settings, lateral_settings
from frontal3d.cli._runinfo import recorded
from frontal3d.cli._text import lit
from frontal3d.pipeline.estimation import FILTERS
from frontal3d.pipeline.folder import claim_output_folder

__all__ = ["register", "demo"]


def demo(
    out: Annotated[Path, typer.Option("--out", help="Output folder (created).")] = Path("runs/demo"),
    scenario: Annotated[str, typer.Option(
        "--scenario", help="The drive: 'drive' (default; a curve, the swerving oncoming car) or 'queue' "
        "(stop-and-go behind a lead car from 25 m to 3 m, cars seen over its roof, a truck, a cut-in).")]
    = "drive",
    frames: Annotated[int | None, typer.Option(
        "--frames", min=2, help="Only the first N frames of the 300-frame (30 s, 10 Hz) drive.")] = None,
    seed: Annotated[int, typer.Option(
        "--seed", help="Seed of the scenario's variations and the detector faults.")] = 0,
    filter_name: Annotated[list[str] | None, typer.Option(
        "--filter", help="Filter (repeatable): switched_sdre, sdre, ekf, geometry. The first one runs the "
        "full framework with the video; the others estimation only on the same observations.")] = None,
    all_filters: Annotated[bool, typer.Option(
        "--all-filters", help="Run every filter (the default when no --filter is given).")] = False,
    detector: Annotated[bool, typer.Option(
        "--detector", help="Run the SSD detector on the rendered frames, not the simulated one.")] = False,
    detect_every: Annotated[int | None, typer.Option(
        "--detect-every", min=1, help="Detector period, frames (default 1; 5 with --detector).")] = None,
    horizon: HorizonOption = None,
    no_horizon_state: Annotated[bool, typer.Option(
        "--no-horizon-state", help="Same as --horizon fixed: keep the ground plane's horizon fixed (it is "
        "exact in the simulation) instead of estimating it; not the default.")] = False,
    lateral: LateralOption = "bottom-centre",
    video: Annotated[bool, typer.Option("--video/--no-video", help="Write annotated.mp4.")] = True,
    plots: Annotated[bool, typer.Option("--plots/--no-plots", help="Write the figures.")] = True,
    overwrite: Overwrite = False,
) -> None:
    """Simulate a drive with exact ground truth and run the whole framework on it.

    A host car with a forward camera drives 30 s on a three-lane road with a curve, behind, beside
    and towards six vehicles, among them the paper's case: an oncoming car swerving towards the
    host's lane from about 70 m to about 10 m. The frames are rendered, detections simulated from
    the projected truth (or the SSD detector run with --detector), tracked, and every filter is
    scored per range bin and per visibility class (clear / hidden bottom / truncated, from the
    renderer's geometry). --scenario queue drives in stop-and-go traffic instead, with visible-part
    boxes. Writes OUT/tracks.csv, tracks.parquet, annotated.mp4, plots/,
    metrics.json, estimates.csv, truth.csv, error_vs_range.png, vs_truth/vehicle_NN.png and run.json.
    No data files and no network are needed.
    """
    with recorded("demo", locals()) as rec:
        import time
        from dataclasses import replace

        from frontal3d.errors import InputDataError
        from frontal3d.eval.demo import DemoOptions, run_demo
        from frontal3d.eval.demo_report import (
            coverage,
            coverage_table,
            demo_table,
            per_vehicle,
            per_visibility,
            visibility_table,
        )
        from frontal3d.eval.demo_scenarios import demo_scenario
        from frontal3d.eval.metrics import REFERENCE_LABELS, metrics_table
        from frontal3d.pipeline.estimation import EstimatorConfig

        t0 = time.perf_counter()
        err = Console(stderr=True)
        if filter_name and all_filters:
            raise InputDataError("give either --filter NAME (repeatable) or --all-filters, not both")
        bad = [f for f in (filter_name or []) if f not in FILTERS]
        if bad:
            raise InputDataError(f"--filter: expected names from {', '.join(FILTERS)}, got {bad}")
        filters = tuple(dict.fromkeys(filter_name)) if filter_name else FILTERS
        spec = demo_scenario(scenario)
        total = spec.build(seed=seed).n_frames
        if frames is not None and frames > total:
            raise InputDataError(f"--frames: the drive has {total} frames, got {frames}")
        opts = DemoOptions(out_dir=out, scenario=spec.name, n_frames=frames, seed=seed, filters=filters,
                           detector=detector, detect_every=detect_every, video=video, plots=plots,
                           config=replace(EstimatorConfig(),
                                          **horizon_settings(horizon, no_horizon_state),
                                          **lateral_settings(lateral)))  # fmt: skip
        with claim_output_folder(out, overwrite=overwrite), rec.writing(out):
            with Progress(
                TextColumn("[bold]demo[/]"), BarColumn(), MofNCompleteColumn(),
                TextColumn("{task.fields[info]}"),
                TimeElapsedColumn(), console=err, transient=True,
            ) as bar:  # fmt: skip
                task = bar.add_task("demo", total=frames or total,
                                    info=f"{filters[0]}: render, track, estimate")

                def progress(result: object) -> None:
                    bar.update(task, advance=1, info=f"{filters[0]}  frame {result.frame_index}  "  # type: ignore[attr-defined]
                               f"tracks {len(result)}")  # type: ignore[arg-type]

                res = run_demo(opts, progress=progress)
            console = Console()
            doc = res.doc
            d = doc["demo"]
            cam = d["camera"]
            rec.setup = {"camera": cam, "source": "the synthetic drive's camera (exact, no distortion)",
                         "contact_row": doc["vertical_model"], "frame_times": {"fps": d["fps"]}}
            horizon = "estimated online" if doc["vertical_model"]["horizon_estimated_online"] else "fixed"
            console.print(f"[bold]synthetic drive[/] ({spec.name}), seed {seed}: {d['n_frames']} frames at "
                          f"{d['fps']:g} Hz, "
                          f"{cam['width_px']}x{cam['height_px']} px, camera {cam['height_m']} m high, pitch "
                          f"{cam['pitch_rad']} rad; {doc['boxes']} boxes; ego-motion exact; horizon "
                          f"{horizon}",
                          highlight=False)
            console.print(f"scored: {lit(doc['selection'])}; matching: {lit(doc['matching'])}",
                          highlight=False)
            ev = res.evaluation
            head, *others = ev.references
            console.print(demo_table({f: ev.main(f).headline for f in ev.filters},
                                     title=f"errors by range bin (truth: {REFERENCE_LABELS[head]})"))
            console.print(metrics_table([(f, ev.main(f).headline) for f in ev.filters], by="label",
                                        title="overall, every filter"))
            for ref in others:
                console.print(metrics_table([(f, ev.main(f).metrics[ref]) for f in ev.filters], by="label",
                                            title=f"overall vs the {REFERENCE_LABELS[ref]}"))
            truth = ev.truth.table
            by_class = {f: per_visibility(ev.main(f).scored, truth) for f in ev.filters}
            console.print(visibility_table(by_class, title="errors by visibility class "
                                           f"(truth: {REFERENCE_LABELS[head]})"))
            key = spec.key_vehicle_id
            rows = []
            for f in ev.filters:
                pv = per_vehicle(ev.main(f)).get(key)
                if pv is not None:
                    rows.append((f, pv))
            if rows:
                console.print(metrics_table(rows, by="label", title=spec.key_vehicle_label))
            names = {v["id"]: v["kind"] for v in d["vehicles"]}
            console.print(coverage_table(coverage(ev.main(filters[0]).scored, truth), names,
                                         title="scored frames with an estimate, per vehicle"))
            main = filters[0]
            s = ev.summary
            t = Table(title="frontal3d demo", show_header=False, title_justify="left")
            t.add_column("item", style="bold")
            t.add_column("value")
            t.add_row("status", s.status)
            t.add_row("framework", f"{main}: {s.n_frames} frames, {s.n_tracks} tracks, {s.n_rows} rows, "
                      f"{s.fps:.1f} FPS, estimator {s.estimator_us_per_object_step:.0f} µs per object-step")
            t.add_row("wall time", f"{time.perf_counter() - t0:.1f} s")
            keys = ("metrics", "csv", "parquet", "video", "plots_dir", "truth", "estimates", "error_vs_range")
            for key in keys:
                if key in res.paths:
                    t.add_row(key, lit(res.paths[key]))
            console.print(t)
            rec.status = s.status
            if s.status == "interrupted":
                err.print("[yellow]interrupted[/]: outputs written so far are complete up to the last frame")
                raise SystemExit(130)


def register(app: typer.Typer) -> None:
    """Add the ``demo`` command to the app."""
    app.command("demo")(demo)
