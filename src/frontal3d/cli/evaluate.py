"""``frontal3d evaluate``: score the distance estimators on a KITTI sequence."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console

from frontal3d.camera import DEFAULT_CAMERA_HEIGHT_M

__all__ = ["register"]


def evaluate(
    kitti: Annotated[Path, typer.Option("--kitti", help="KITTI tracking sequence folder.",
                                        exists=True, file_okay=False)],
    out: Annotated[Path, typer.Option("--out", help="Output folder (metrics.json, plots).")],
    camera: Annotated[int, typer.Option("--camera", min=0, max=3, help="Camera index.")] = 3,
    boxes: Annotated[str, typer.Option(
        "--boxes", help="oracle: label boxes; detector: SSD-MobileNet + box-tracker tracks.")] = "oracle",
    filter_name: Annotated[list[str] | None, typer.Option(
        "--filter", help="Filter to run (repeatable): switched_sdre, sdre, ekf, geometry.")] = None,
    all_filters: Annotated[bool, typer.Option(
        "--all-filters", help="Run every filter (the default when no --filter is given).")] = False,
    calib: Annotated[Path | None, typer.Option(
        "--calib", help="Calibration JSON from `frontal3d calibrate`.", exists=True, dir_okay=False)] = None,
    vertical: Annotated[str, typer.Option(
        "--vertical", help="Contact-row model: fitted (needs --calib) or ground_plane. "
        "Default: fitted with --calib, else the level ground plane.")] = "auto",
    cues: Annotated[str, typer.Option(
        "--cues", help="Vertical cues fused with the contact column: contact, height or both.")] =
        "contact,height",
    camera_height_m: Annotated[float | None, typer.Option(
        "--camera-height", help="Camera height above the road, m, without --calib "
        "(default: KITTI's documented 1.65 m).")] = None,
    no_ego: Annotated[bool, typer.Option(
        "--no-ego", help="No ego-motion: the object-velocity states carry the relative motion.")] = False,
    no_horizon_state: Annotated[bool, typer.Option(
        "--no-horizon-state", help="Keep the ground plane's horizon fixed instead of estimating it.")] =
        False,
    ablation: Annotated[bool, typer.Option(
        "--ablation/--no-ablation", help="Also run contact alone, height alone and both.")] = True,
    plots: Annotated[bool, typer.Option("--plots/--no-plots", help="Write the figures.")] = True,
) -> None:
    """Drive the estimators with label or detector boxes and score them per range bin."""
    from dataclasses import replace

    from frontal3d.errors import CalibrationError, InputDataError
    from frontal3d.eval.kitti_eval import evaluate_kitti, write_outputs
    from frontal3d.eval.metrics import metrics_table
    from frontal3d.io.camera_file import load_calibration
    from frontal3d.io.kitti import KittiSequence
    from frontal3d.models.observation import GroundPlane
    from frontal3d.pipeline.estimation import FILTERS, EstimatorConfig

    console = Console()
    if filter_name and all_filters:
        raise InputDataError("give either --filter NAME (repeatable) or --all-filters, not both")
    filters = tuple(filter_name) if filter_name else FILTERS
    cue_list = tuple(c.strip() for c in cues.split(",") if c.strip())
    if boxes not in ("oracle", "detector"):
        raise InputDataError(f"--boxes: expected 'oracle' or 'detector', got {boxes!r}")
    if vertical not in ("auto", "fitted", "ground_plane"):
        raise InputDataError(f"--vertical: expected auto, fitted or ground_plane, got {vertical!r}")
    seq = KittiSequence.open(kitti, camera=camera)
    intr = seq.intrinsics
    if calib is not None:
        cal = load_calibration(calib)
        if camera_height_m is not None and abs(camera_height_m - cal.camera_height_m) > 1e-9:
            raise CalibrationError(
                f"--camera-height {camera_height_m} m disagrees with the calibration's "
                f"{cal.camera_height_m} m ({calib}); leave it out to use the calibration's"
            )
        kind = "fitted" if vertical == "auto" else vertical
        vmodel = cal.vertical_model(kind)  # type: ignore[arg-type]
        intr = cal.intrinsics
        source = f"{calib} ({kind})"
    else:
        if vertical == "fitted":
            raise CalibrationError("--vertical fitted needs --calib FILE (run `frontal3d calibrate`)")
        h = DEFAULT_CAMERA_HEIGHT_M if camera_height_m is None else camera_height_m
        vmodel = GroundPlane(fy_px=intr.fy, cy_px=intr.cy, camera_height_m=h)
        source = f"level pinhole ground plane, H = {h} m, horizon = cy"
    config = replace(EstimatorConfig(), estimate_horizon=not no_horizon_state)
    if boxes == "detector":
        console.print("running the detector and box tracker over the images...")
    ev = evaluate_kitti(
        seq, vertical=vmodel, intrinsics=intr, boxes=boxes,  # type: ignore[arg-type]
        filters=filters, cues=cue_list, ablation=ablation, use_ego=not no_ego, config=config,
        vertical_source=source,
    )  # fmt: skip
    written = write_outputs(ev, out, plots=plots)
    console.print(f"[bold]{ev.sequence}[/] camera {ev.camera}, {ev.boxes} boxes, cues {ev.cues}; "
                  f"vertical model: {source}; ego-motion: {ev.ego_source}")
    console.print(f"scored objects: {ev.to_json()['selection']}; matching: {ev.matching}")
    for f in ev.filters:
        r = ev.main(f)
        console.print(metrics_table([(f, r.near)], title=f"{f} vs near-edge midpoint "
                                    f"({r.n_reinit} re-initialisations)"))
    console.print(metrics_table([(f, ev.main(f).center) for f in ev.filters], by="label",
                                title="overall vs box centre"))
    console.print(metrics_table([(f, ev.main(f).low) for f in ev.filters], by="label",
                                title="overall vs lowest footprint corner (what the box bottom shows)"))
    if len(ev.ablation_cues()) > 1:
        for f in ev.filters:
            console.print(metrics_table([(c, ev.runs[(f, c)].near) for c in ev.ablation_cues()],
                                        by="label", title=f"cue ablation: {f} (overall)"))
    console.print(f"wrote {written['metrics']} and {len(written) - 1} more files in {out}")


def register(app: typer.Typer) -> None:
    """Add the ``evaluate`` command to ``app``."""
    app.command("evaluate")(evaluate)
