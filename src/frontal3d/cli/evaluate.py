"""``frontal3d evaluate``: the ``run`` pipeline on a source with its truth attached, then scoring."""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console

from frontal3d.cli._options import (
    TENTATIVE_SCORE,
    BackendOption,
    CameraHeightM,
    Cx,
    Cy,
    DetectorOption,
    DrivesOption,
    EnhanceOption,
    ExtendScoreOption,
    FormatOption,
    Fx,
    Fy,
    HfovDeg,
    HorizonOption,
    LateralOption,
    Overwrite,
    PitchDeg,
    RayAddressOption,
    RerunOption,
    ScheduleOption,
    ScoreOption,
    TentativeOption,
    TilesOption,
    Timestamps,
    WorkersOption,
    camera_argument,
    check_one_drive,
    check_schedule,
    checked_formats,
    cli_detector,
    horizon_settings,
    lateral_settings,
    pitch_rad,
    tentative_min_score,
)
from frontal3d.cli._runinfo import RunRecord, recorded
from frontal3d.cli._text import lit
from frontal3d.pipeline.estimation import FILTERS
from frontal3d.pipeline.folder import claim_output_folder

__all__ = ["register", "evaluate"]


def evaluate(
    source: Annotated[Path | None, typer.Argument(
        help="What `frontal3d run` takes: a KITTI sequence folder (its labels are the truth), a video "
        "file or an image folder (then --truth FILE).")] = None,
    out: Annotated[Path, typer.Option("--out", help="Output folder (metrics.json, metrics.md, plots).")] =
        Path("runs/eval"),
    truth: Annotated[Path | None, typer.Option(
        "--truth", help="Truth CSV: frame,object_id,class,z_m,x_m[,x1_px,y1_px,x2_px,y2_px] "
        "(docs/evaluation.md); default for a KITTI folder: its label_02 labels.")] = None,
    kitti: Annotated[Path | None, typer.Option(
        "--kitti", help="Same as SOURCE for a KITTI sequence folder (kept for older scripts).")] = None,
    boxes: Annotated[str, typer.Option(
        "--boxes", help="detector: the run's detector + Median-flow tracks; truth: the truth's boxes fed "
        "as 2-D tracks (an oracle detector; 'oracle' is the same).")] = "detector",
    filter_name: Annotated[list[str] | None, typer.Option(
        "--filter", help="Filter to run (repeatable): switched_sdre, sdre, ekf, geometry; the first one "
        "runs the pipeline, the others on its observations.")] = None,
    all_filters: Annotated[bool, typer.Option(
        "--all-filters", help="Run every filter (the default when no --filter is given).")] = False,
    calib: Annotated[Path | None, typer.Option(
        "--calib", help="Camera file, as for `frontal3d run` (docs/camera_files.md; a video or images need "
        "it, or --fx.. / --hfov-deg).")] = None,
    fx: Fx = None,
    fy: Fy = None,
    cx: Cx = None,
    cy: Cy = None,
    hfov_deg: HfovDeg = None,
    vertical: Annotated[str, typer.Option(
        "--vertical", help="Contact-row model: fitted (needs a `frontal3d calibrate` --calib) or "
        "ground_plane. Default: fitted with such a file, else the ground plane.")] = "auto",
    cues: Annotated[str, typer.Option(
        "--cues", help="Cues fused with the box-centre column: contact, height, width (comma-separated); "
        "which enter each box is decided per box (border, occlusion).")] = "contact,height,width",
    camera_height: CameraHeightM = None,
    pitch_deg: PitchDeg = None,
    camera: Annotated[int | None, typer.Option(
        "--camera", min=0, max=3, help="KITTI camera: of a KITTI folder (default 3), or of a KITTI calib "
        "--calib (default: an image_0N folder's N).")] = None,
    fps: Annotated[float | None, typer.Option("--fps", help="Frame rate of a video or image folder.")] = None,
    timestamps: Timestamps = None,
    ego: Annotated[Path | None, typer.Option(
        "--ego", help="Twist CSV: t_s, vx_mps..wz_radps in the camera frame.")] = None,
    ego_kitti_poses: Annotated[Path | None, typer.Option(
        "--ego-kitti-poses", help="Pose file (KITTI odometry format), one per frame.")] = None,
    no_ego: Annotated[bool, typer.Option(
        "--no-ego", help="No ego-motion: the object-velocity states carry the relative motion.")] = False,
    horizon: HorizonOption = None,
    no_horizon_state: Annotated[bool, typer.Option(
        "--no-horizon-state", help="Same as --horizon fixed.")] = False,
    lateral: LateralOption = "bottom-centre",
    ablation: Annotated[bool, typer.Option(
        "--ablation/--no-ablation", help="Also run contact alone, height alone and both.")] = True,
    detect_every: Annotated[int, typer.Option("--detect-every", min=1, help="Detector every N frames.")] = 5,
    schedule: ScheduleOption = "adaptive",
    detector: DetectorOption = None,
    classes: Annotated[str | None, typer.Option(
        "--classes", help="COCO class names, comma-separated (default car,bus,truck): detected, and the "
        "truth scored: on KITTI the vehicles score Car/Van, person Pedestrian, bicycle Cyclist (e.g. "
        "--classes person,bicycle); a truth CSV's rows of those classes.")] = None,
    score: ScoreOption = None,
    tiles: TilesOption = None,
    enhance: EnhanceOption = None,
    extend_score: ExtendScoreOption = None,
    tentative_score: TentativeOption = TENTATIVE_SCORE,
    max_frames: Annotated[int | None, typer.Option("--max-frames", min=1, help="Stop after N frames.")] =
        None,
    video: Annotated[bool, typer.Option("--video/--no-video", help="Write the run's annotated.mp4.")] = False,
    plots: Annotated[bool, typer.Option("--plots/--no-plots", help="Write the figures.")] = True,
    formats: FormatOption = None,
    rerun: RerunOption = None,
    overwrite: Overwrite = False,
    drives: DrivesOption = None,
    backend: BackendOption = "local",
    workers: WorkersOption = 1,
    ray_address: RayAddressOption = None,
) -> None:
    """Score every filter per range bin: the `run` pipeline with the truth attached.

    Runs exactly what `frontal3d run` runs on SOURCE (and writes its tracks.csv/parquet into OUT),
    the other filters and cue sets on the same observations, matches the tracks to the truth and
    writes OUT/metrics.json, metrics.md (with the tracking quality: MOTA, IDF1...), estimates.csv, the
    figures and run.json (versions, options, the camera and mounting used, warnings). --classes
    person,bicycle scores KITTI's Pedestrian and Cyclist labels. --format and --rerun as for `run`.
    With --drives (a .txt list or a folder of drives, each with its truth: a KITTI sequence folder's
    labels, NAME.truth.csv beside a video NAME.mp4, truth.csv in an image folder) each drive is such
    an evaluation into OUT/NAME/, in parallel (--workers, --backend), with the combined
    OUT/drives.csv and drives.md (the overall abs-rel error per filter).
    """
    with recorded("evaluate", locals()) as rec:
        if drives is not None:
            from frontal3d.cli._drives import run_drives
            from frontal3d.errors import InputDataError

            given = [o for o, v in (("SOURCE", source), ("--kitti", kitti), ("--truth", truth))
                     if v is not None]  # fmt: skip
            if given:
                raise InputDataError(f"{', '.join(given)}: not with --drives (each drive is a SOURCE; its "
                                     "truth: a KITTI sequence folder's labels, NAME.truth.csv beside a "
                                     "video NAME.mp4, truth.csv in an image folder)")  # fmt: skip
            run_drives(rec, "evaluate", drives=drives, out=out, backend=backend, workers=workers,
                       ray_address=ray_address, overwrite=overwrite)  # fmt: skip
            return
        check_one_drive(backend=backend, workers=workers, ray_address=ray_address)
        _evaluate(rec, source=source, out=out, truth=truth, kitti=kitti, boxes=boxes, filter_name=filter_name,
                  all_filters=all_filters, calib=camera_argument(calib, fx=fx, fy=fy, cx=cx, cy=cy,
                  hfov_deg=hfov_deg), vertical=vertical, cues=cues, camera_height=camera_height,
                  pitch_deg=pitch_deg, camera=camera, fps=fps, timestamps=timestamps, ego=ego,
                  ego_kitti_poses=ego_kitti_poses, no_ego=no_ego, horizon=horizon,
                  no_horizon_state=no_horizon_state, lateral=lateral,
                  ablation=ablation, detect_every=detect_every, detector=detector, classes=classes,
                  score=score, tiles=tiles, enhance=enhance, extend_score=extend_score,
                  tentative_score=tentative_score, schedule=schedule, max_frames=max_frames, video=video,
                  plots=plots, formats=tuple(formats or ()), rerun=rerun, overwrite=overwrite)  # fmt: skip


def _evaluate(
    rec: RunRecord, *, source: Path | None, out: Path, truth: Path | None, kitti: Path | None, boxes: str,
    filter_name: list[str] | None, all_filters: bool, calib: object, vertical: str, cues: str,
    camera_height: float | None, pitch_deg: float | None, camera: int | None, fps: float | None,
    timestamps: Path | None, ego: Path | None, ego_kitti_poses: Path | None, no_ego: bool,
    horizon: str | None, no_horizon_state: bool, lateral: str,
    ablation: bool, detect_every: int, detector: str | None,
    classes: str | None,
    score: float | None, tiles: int | None, enhance: str | None, extend_score: float | None,
    tentative_score: float, schedule: str, max_frames: int | None,
    video: bool, plots: bool, formats: tuple[str, ...], rerun: Path | None, overwrite: bool,
) -> None:
    """The body of :func:`evaluate` (its options, the camera resolved)."""
    from dataclasses import replace

    from frontal3d.cli._progress import frame_progress
    from frontal3d.errors import InputDataError
    from frontal3d.eval.evaluate import evaluate as run_evaluation
    from frontal3d.eval.metrics import REFERENCE_LABELS, metrics_table
    from frontal3d.eval.report import tracking_line, write_outputs
    from frontal3d.eval.truth import kitti_truth, read_truth_csv
    from frontal3d.perception.detectors import parse_classes
    from frontal3d.pipeline.ego import resolve_ego
    from frontal3d.pipeline.estimation import EstimatorConfig
    from frontal3d.pipeline.runinfo import describe_setup, setup_rows
    from frontal3d.pipeline.sources import describe_vertical, open_source

    console = Console()
    err = Console(stderr=True)
    if (source is None) == (kitti is None):
        raise InputDataError("give the source once: SOURCE, or --kitti DIR for a KITTI sequence folder")
    path = source if source is not None else kitti
    if filter_name and all_filters:
        raise InputDataError("give either --filter NAME (repeatable) or --all-filters, not both")
    filters = tuple(filter_name) if filter_name else FILTERS
    bad = [f for f in filters if f not in FILTERS]
    if bad:
        raise InputDataError(f"--filter: expected names from {', '.join(FILTERS)}, got {bad[0]!r}")
    box_source = "truth" if boxes == "oracle" else boxes
    if box_source not in ("detector", "truth"):
        raise InputDataError(f"--boxes: expected detector or truth, got {boxes!r}")
    if vertical not in ("auto", "fitted", "ground_plane"):
        raise InputDataError(f"--vertical: expected auto, fitted or ground_plane, got {vertical!r}")
    cue_list = tuple(c.strip() for c in cues.split(",") if c.strip())
    formats = checked_formats(formats, rerun)
    check_schedule(schedule)
    tentative = None if tentative_score == TENTATIVE_SCORE else tentative_score  # given, or the default
    given = [o for o, v in (("--detector", detector), ("--score", score), ("--tiles", tiles),
                            ("--enhance", enhance), ("--extend-score", extend_score),
                            ("--tentative-score", tentative))
             if v is not None]  # fmt: skip
    if box_source == "truth" and given:
        raise InputDataError(f"{', '.join(given)}: detector options, not used with --boxes truth (the "
                             "truth's boxes replace the detector; --classes chooses the classes "
                             "scored)")  # fmt: skip
    wanted = parse_classes(classes) if classes is not None else None
    src = open_source(path, calib=calib, fps=fps, camera=camera, camera_height_m=camera_height,  # type: ignore[arg-type]
                      pitch_rad=pitch_rad(pitch_deg), timestamps=timestamps)  # fmt: skip
    if truth is not None:
        gt = read_truth_csv(truth, classes=wanted)
    elif src.kitti is not None:
        gt = kitti_truth(src.kitti, classes=wanted)
    else:
        raise InputDataError(f"{str(path)!r} is not a KITTI sequence: pass --truth FILE (a truth CSV)")
    cam = src.camera_file
    kind = vertical if vertical != "auto" else (
        "fitted" if cam is not None and cam.calibration is not None
        and cam.calibration.double_exponential is not None else "ground_plane")  # fmt: skip
    ego_motion, note = resolve_ego(src, twist_csv=ego, kitti_poses=ego_kitti_poses, no_ego=no_ego)
    config = replace(EstimatorConfig(), **horizon_settings(horizon, no_horizon_state),
                     **lateral_settings(lateral))
    model = src.vertical_model(kind)  # type: ignore[arg-type]
    rec.setup = describe_setup(src, model, config=config)
    rec.extra.update(ego_motion=ego_motion.source, truth=gt.source)
    total = src.n_frames if max_frames is None else min(src.n_frames or max_frames, max_frames)
    det, start = None, None
    if box_source == "detector":
        det, det_text, start = cli_detector(detector, classes, score, tiles, enhance=enhance,
                                            extend_score=extend_score)  # fmt: skip
    with claim_output_folder(out, overwrite=overwrite), rec.writing(out):
        if note:  # after the folder is claimed: a refused --out is the only line
            logging.getLogger("frontal3d.cli").warning("%s", note)  # -q hides it
        with frame_progress("evaluate", total, err) as progress:
            ev = run_evaluation(
                src, gt, ego=ego_motion, boxes=box_source, filters=filters, cues=cue_list,  # type: ignore[arg-type]
                ablation=ablation, config=config, vertical=kind,  # type: ignore[arg-type]
                out_dir=out, video=video, plots=plots, detect_every=detect_every, max_frames=max_frames,
                progress=progress, detector=det, start_score=start,
                tentative_min_score=tentative_min_score(tentative_score) if det is not None else None,
                schedule=schedule,  # type: ignore[arg-type]
                formats=formats, rerun=rerun,
            )  # fmt: skip
        written = write_outputs(ev, out, plots=plots)
        boxes_text = ev.boxes if det is None else f"{ev.boxes} ({det_text})"
        console.print(f"[bold]{lit(ev.name)}[/], {lit(boxes_text)} boxes, cues {ev.cues}; truth: "
                      f"{lit(gt.source)}; contact row: {lit(describe_vertical(model))}; ego-motion: "
                      f"{lit(ev.ego_source)}", highlight=False)
        console.print(f"scored objects: {lit(gt.selection)}; matching: {lit(ev.matching)}", highlight=False)
        m = ev.matching
        if m.get("n_scored_labels"):
            n_obs, n_lab = m["n_matched_scored"], m["n_scored_labels"]
            console.print(f"scored labels observed: {n_obs} of {n_lab} (recall {n_obs / n_lab:.2f})",
                          highlight=False)  # fmt: skip
        track_text = tracking_line(ev)
        if track_text is not None:
            console.print(f"tracking: {lit(track_text)}", highlight=False)
        for item, value in setup_rows(rec.setup):
            console.print(f"{item}: {lit(value)}", highlight=False)
        head, *others = ev.references
        for f in ev.filters:
            r = ev.main(f)
            console.print(metrics_table([(f, r.headline)], title=f"{f} vs {REFERENCE_LABELS.get(head, head)} "
                                        f"({r.n_reinit} re-initialisations, {r.n_dropped} dropped)"))
        for ref in others:
            console.print(metrics_table([(f, ev.main(f).metrics[ref]) for f in ev.filters], by="label",
                                        title=f"overall vs {REFERENCE_LABELS.get(ref, ref)}"))
        if len(ev.ablation_cues()) > 1:
            for f in ev.filters:
                console.print(metrics_table([(c, ev.runs[(f, c)].headline) for c in ev.ablation_cues()],
                                            by="label", title=f"cue ablation: {f} (overall)"))
        console.print(f"wrote {lit(written['metrics'])} and {len(written) - 1} more files in {lit(out)}",
                      highlight=False)


def register(app: typer.Typer) -> None:
    """Add the ``evaluate`` command to ``app``."""
    app.command("evaluate")(evaluate)
