"""``frontal3d run``: detect, track and estimate distances on a KITTI sequence, a video or images."""

from __future__ import annotations

import logging
import math
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.table import Table

from frontal3d.cli._options import (
    TENTATIVE_SCORE,
    BackendOption,
    CameraHeightM,
    ClassesOption,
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
from frontal3d.cli._progress import frame_progress
from frontal3d.cli._runinfo import RunRecord, recorded
from frontal3d.cli._text import lit
from frontal3d.pipeline.estimation import FILTERS, EstimatorConfig
from frontal3d.pipeline.folder import claim_output_folder

__all__ = ["register", "run"]


def _summary_table(
    summary: object, paths: object, *, ego_source: str, filter_name: str, vertical: str, detector: str,
    setup: list[tuple[str, str]] = (),  # type: ignore[assignment]
) -> Table:
    s = summary
    t = Table(title="frontal3d run", show_header=False, title_justify="left")
    t.add_column("item", style="bold")
    t.add_column("value")
    t.add_row("status", s.status)  # type: ignore[attr-defined]
    t.add_row("frames", str(s.n_frames))  # type: ignore[attr-defined]
    t.add_row("tracks", str(s.n_tracks))  # type: ignore[attr-defined]
    t.add_row("rows", str(s.n_rows))  # type: ignore[attr-defined]
    fps = s.fps  # type: ignore[attr-defined]
    t.add_row("FPS (pipeline)", "-" if not math.isfinite(fps) else f"{fps:.1f}")
    us = s.estimator_us_per_object_step  # type: ignore[attr-defined]
    t.add_row("estimator / object-step", "-" if not math.isfinite(us) else f"{us:.0f} µs")
    t.add_row("wall time", f"{s.wall_s:.2f} s (+ {s.close_s:.2f} s writing)")  # type: ignore[attr-defined]
    lat = getattr(summary, "detection_latency_frames", None)
    t.add_row("detector", lit(detector) + ("" if lat is None else f" ({lat:g} frames late, median)"))
    n_det = getattr(summary, "n_detector_frames", None)
    if n_det is not None:
        t.add_row("detections", f"in {s.n_frames_with_detections} of {n_det} detector frames")  # type: ignore[attr-defined]
    for w in getattr(summary, "warnings", ()):
        t.add_row("[yellow]warning[/]", lit(w.split(". Likely causes")[0]) + " (causes and options: stderr)")
    t.add_row("filter", lit(filter_name))
    t.add_row("contact row", lit(vertical))
    for item, value in setup:
        t.add_row(item, lit(value))
    t.add_row("ego-motion", lit(ego_source))
    for name in ("csv", "parquet", "video", "plots_dir", "rerun"):
        p = getattr(paths, name, None)
        if p is not None:
            t.add_row(name, lit(p))
    for name, p in getattr(paths, "formats", {}).items():
        t.add_row(f"format {name}", lit(p))
    return t


def run(
    out: Annotated[Path, typer.Option("--out", help="Output folder (created); with --drives, the folder of "
                                      "the drives' folders and of drives.csv.")],
    source: Annotated[Path | None, typer.Argument(
        help="KITTI sequence folder, video file or image folder (or --drives for many).")] = None,
    calib: Annotated[
        Path | None,
        typer.Option("--calib", help="Camera file (docs/camera_files.md): the JSON of `frontal3d calibrate`, "
                     "an intrinsics JSON (fx, fy, cx, cy), a KITTI calib .txt (with --camera), an OpenCV or "
                     "ROS camera YAML; a video or images need it, or --fx.. / --hfov-deg."),
    ] = None,
    fx: Fx = None,
    fy: Fy = None,
    cx: Cx = None,
    cy: Cy = None,
    hfov_deg: HfovDeg = None,
    vertical: Annotated[
        str,
        typer.Option("--vertical", help="Contact-row model: ground_plane (with the --calib pitch, level "
                     "without) or fitted (the double exponential of a `frontal3d calibrate` file)."),
    ] = "ground_plane",
    ego: Annotated[
        Path | None, typer.Option("--ego", help="Twist CSV: t_s, vx_mps..wz_radps in the camera frame.")
    ] = None,
    ego_kitti_poses: Annotated[
        Path | None,
        typer.Option("--ego-kitti-poses", help="Pose file (KITTI odometry format), one per frame."),
    ] = None,
    no_ego: Annotated[bool, typer.Option("--no-ego", help="Run without ego-motion.")] = False,
    boxes: Annotated[
        Path | None,
        typer.Option("--boxes", help="2-D tracks made elsewhere, instead of the detector and tracker: a CSV "
                     "frame,track_id,class,x1_px,y1_px,x2_px,y2_px[,score] (px of the frames)."),
    ] = None,
    filter_name: Annotated[
        str, typer.Option("--filter", help=f"Estimator: {', '.join(FILTERS)}.")
    ] = "switched_sdre",
    horizon: HorizonOption = None,
    lateral: LateralOption = "bottom-centre",
    detector: DetectorOption = None,
    classes: ClassesOption = None,
    score: ScoreOption = None,
    tiles: TilesOption = None,
    enhance: EnhanceOption = None,
    extend_score: ExtendScoreOption = None,
    tentative_score: TentativeOption = TENTATIVE_SCORE,
    detect_every: Annotated[int, typer.Option("--detect-every", min=1, help="Detector every N frames.")] = 5,
    schedule: ScheduleOption = "adaptive",
    detect_mode: Annotated[
        str,
        typer.Option("--detect-mode", help="ahead: the detector in its own thread on the frames ahead, "
                     "applied on their own frame (the sync results, faster); async: in its own thread, "
                     "applied a few frames late (as a live camera needs; less accurate); sync: in the "
                     "perception thread."),
    ] = "ahead",
    sync_detect: Annotated[
        bool, typer.Option("--sync-detect", help="Same as --detect-mode sync.")
    ] = False,
    detect_latency: Annotated[
        int | None,
        typer.Option("--detect-latency", min=1, help="--detect-mode async: apply each call's detections "
                     "exactly N frames after its frame (1..--detect-every; reproducible runs)."),
    ] = None,
    camera_height: CameraHeightM = None,
    pitch_deg: PitchDeg = None,
    max_frames: Annotated[
        int | None, typer.Option("--max-frames", min=1, help="Stop after N frames.")
    ] = None,
    fps: Annotated[
        float | None, typer.Option("--fps", help="Frame rate of a video or image folder (default: its own).")
    ] = None,
    timestamps: Timestamps = None,
    camera: Annotated[
        int | None, typer.Option("--camera", min=0, max=3, help="KITTI camera: of a KITTI folder (default "
                                 "3), or of a KITTI calib --calib (default: an image_0N folder's N).")
    ] = None,
    video: Annotated[bool, typer.Option("--video/--no-video", help="Write annotated.mp4.")] = True,
    threads: Annotated[
        int | None,
        typer.Option("--threads", min=1, help="OpenCV threads (the detector's inference); default all CPUs."),
    ] = None,
    plots: Annotated[bool, typer.Option("--plots/--no-plots", help="Write per-track plots.")] = True,
    formats: FormatOption = None,
    rerun: RerunOption = None,
    overwrite: Overwrite = False,
    drives: DrivesOption = None,
    backend: BackendOption = "local",
    workers: WorkersOption = 1,
    ray_address: RayAddressOption = None,
) -> None:
    """Estimate the longitudinal and lateral distance of the vehicles (or --classes) ahead.

    Writes OUT/tracks.csv (incrementally), OUT/tracks.parquet, OUT/annotated.mp4,
    OUT/plots/track_NNNN.png and OUT/run.json (versions, options, the camera and mounting used, warnings);
    with --format, OUT/tracks_kitti.txt and OUT/tracks_mot.txt; with --rerun, a Rerun recording.
    Ctrl-C stops cleanly: the outputs hold every frame estimated so far. A run without tracks, or
    whose detector finds objects in under 5 % of its frames, warns (exit 0). With --drives (a .txt list
    or a folder of drives) each drive is such a run into OUT/NAME/, in parallel (--workers, --backend),
    with the combined OUT/drives.csv and drives.md.
    """
    with recorded("run", locals()) as rec:
        _many_or_one(source, drives, backend=backend, workers=workers, ray_address=ray_address)
        if drives is not None:
            from frontal3d.cli._drives import run_drives

            run_drives(rec, "run", drives=drives, out=out, backend=backend, workers=workers,
                       ray_address=ray_address, overwrite=overwrite)  # fmt: skip
            return
        assert source is not None
        _run(rec, source=source, out=out, calib=camera_argument(calib, fx=fx, fy=fy, cx=cx, cy=cy,
             hfov_deg=hfov_deg), vertical=vertical, ego=ego, ego_kitti_poses=ego_kitti_poses, no_ego=no_ego,
             boxes=boxes, filter_name=filter_name, horizon=horizon, detector=detector, classes=classes,
             score=score, lateral=lateral,
             tiles=tiles, enhance=enhance, extend_score=extend_score, tentative_score=tentative_score,
             detect_every=detect_every, schedule=schedule, detect_mode=detect_mode,
             sync_detect=sync_detect, detect_latency=detect_latency, camera_height=camera_height,
             pitch_deg=pitch_deg, max_frames=max_frames, fps=fps, timestamps=timestamps, camera=camera,
             video=video, threads=threads, plots=plots, formats=tuple(formats or ()), rerun=rerun,
             overwrite=overwrite)  # fmt: skip


def _pipeline_doc(summary: object) -> dict[str, object]:
    """What the run did, for run.json (the ``pipeline`` block of evaluate's metrics.json)."""
    def num(v: float) -> float | None:
        return float(v) if math.isfinite(v) else None

    s = summary
    return {"status": s.status, "n_frames": s.n_frames, "n_tracks": s.n_tracks,  # type: ignore[attr-defined]
            "n_rows": s.n_rows, "fps": num(s.fps),  # type: ignore[attr-defined]
            "estimator_us_per_object_step": num(s.estimator_us_per_object_step),  # type: ignore[attr-defined]
            "wall_s": num(s.wall_s)}  # type: ignore[attr-defined]  # fmt: skip


def _many_or_one(source: Path | None, drives: Path | None, *, backend: str, workers: int,
                 ray_address: str | None) -> None:
    """Check SOURCE against --drives, and the options of many drives against one SOURCE."""
    from frontal3d.errors import InputDataError

    if source is None and drives is None:
        raise typer.BadParameter("missing: give SOURCE (one drive) or --drives LIST.txt|FOLDER (many)",
                                 param_hint="'source'")  # fmt: skip
    if source is not None and drives is not None:
        raise InputDataError(f"give SOURCE or --drives, not both (got {str(source)!r} and --drives "
                             f"{str(drives)!r})")  # fmt: skip
    if drives is None:
        check_one_drive(backend=backend, workers=workers, ray_address=ray_address)


def _run(
    rec: RunRecord, *, source: Path, out: Path, calib: object, vertical: str, ego: Path | None,
    ego_kitti_poses: Path | None, no_ego: bool, boxes: Path | None, filter_name: str, horizon: str | None,
    lateral: str, detector: str | None,
    classes: str | None, score: float | None, tiles: int | None, enhance: str | None,
    extend_score: float | None, tentative_score: float, detect_every: int, schedule: str,
    detect_mode: str, sync_detect: bool, detect_latency: int | None, camera_height: float | None,
    pitch_deg: float | None, max_frames: int | None, fps: float | None, timestamps: Path | None,
    camera: int | None, video: bool, threads: int | None, plots: bool, formats: tuple[str, ...],
    rerun: Path | None, overwrite: bool,
) -> None:
    """The body of :func:`run` (its options, the camera resolved)."""
    from frontal3d.errors import InputDataError
    from frontal3d.perception.tracked_boxes import TrackedBoxes
    from frontal3d.pipeline import PipelineError, describe_vertical, open_source, resolve_ego, run_source
    from frontal3d.pipeline.runinfo import describe_setup, setup_rows

    err = Console(stderr=True)
    if filter_name not in FILTERS:
        raise InputDataError(f"--filter: expected one of {', '.join(FILTERS)}, got {filter_name!r}")
    if camera_height is not None and not (math.isfinite(camera_height) and camera_height > 0):
        raise InputDataError(f"--camera-height-m: expected a positive height in m, got {camera_height}")
    if detect_mode not in ("ahead", "async", "sync"):
        raise InputDataError(f"--detect-mode: expected ahead, async or sync, got {detect_mode!r}")
    if sync_detect and detect_mode not in ("ahead", "sync"):
        raise InputDataError(f"--sync-detect contradicts --detect-mode {detect_mode}")
    mode = "sync" if sync_detect else detect_mode
    if detect_latency is not None and mode != "async":
        raise InputDataError(f"--detect-latency is for --detect-mode async, not {mode}")
    if vertical not in ("ground_plane", "fitted"):
        raise InputDataError(f"--vertical: expected ground_plane or fitted, got {vertical!r}")
    formats = checked_formats(formats, rerun)
    from frontal3d.perception.detectors.base import set_opencv_threads

    set_opencv_threads(threads)
    given = [o for o, v in (("--detector", detector), ("--classes", classes), ("--score", score),
                            ("--tiles", tiles), ("--enhance", enhance), ("--extend-score", extend_score),
                            ("--tentative-score", None if tentative_score == TENTATIVE_SCORE
                             else tentative_score))
             if v is not None]  # fmt: skip
    if boxes is not None and given:
        raise InputDataError(f"{', '.join(given)}: detector options, not used with --boxes (the 2-D tracks "
                             "replace the detector)")  # fmt: skip
    tracks = TrackedBoxes.read_csv(boxes) if boxes is not None else None
    src = open_source(source, calib=calib, fps=fps, camera=camera, camera_height_m=camera_height,  # type: ignore[arg-type]
                      pitch_rad=pitch_rad(pitch_deg), timestamps=timestamps)  # fmt: skip
    model = src.vertical_model(vertical)  # type: ignore[arg-type]
    check_schedule(schedule)
    det, start = None, None
    if tracks is None:
        det, det_text, start = cli_detector(detector, classes, score, tiles, enhance=enhance,
                                            extend_score=extend_score)  # fmt: skip
        detector_text = f"{det_text}, every {detect_every} frames ({schedule}), {mode}"
    else:
        detector_text = f"none (tracks: {boxes})"
    config = EstimatorConfig(filter=filter_name, **horizon_settings(horizon), **lateral_settings(lateral))
    rec.setup = describe_setup(src, model, config=config)
    rows = setup_rows(rec.setup)
    vertical_text = describe_vertical(model)
    ego_motion, note = resolve_ego(src, twist_csv=ego, kitti_poses=ego_kitti_poses, no_ego=no_ego)
    rec.extra["ego_motion"] = ego_motion.source
    total = src.n_frames if max_frames is None else min(src.n_frames or max_frames, max_frames)
    summary = paths = None
    with claim_output_folder(out, overwrite=overwrite), rec.writing(out):
        if note:  # after the folder is claimed: a refused --out is the only line
            logging.getLogger("frontal3d.cli").warning("%s", note)  # -q hides it
        with frame_progress("run", total, err) as progress:
            try:
                summary, paths = run_source(
                    src, ego=ego_motion, out_dir=out, config=config, detect_every=detect_every,
                    vertical=vertical, max_frames=max_frames,  # type: ignore[arg-type]
                    video=video, plots=plots, progress=progress, detect_mode=mode,  # type: ignore[arg-type]
                    detect_latency_frames=detect_latency, tracks=tracks, detector=det,  # type: ignore[arg-type]
                    tentative_min_score=tentative_min_score(tentative_score) if tracks is None else None,
                    schedule=schedule,  # type: ignore[arg-type]
                    start_score=start, formats=formats, rerun=rerun,
                )  # fmt: skip
            except PipelineError as exc:
                rec.extra["pipeline"] = _pipeline_doc(exc.summary)
                table = _summary_table(exc.summary, None, ego_source=ego_motion.source,
                                       filter_name=filter_name, vertical=vertical_text,
                                       detector=detector_text, setup=rows)  # fmt: skip
                err.print(table)
                raise
        rec.extra["pipeline"] = _pipeline_doc(summary)
        console = Console()
        console.print(_summary_table(summary, paths, ego_source=ego_motion.source, filter_name=filter_name,
                                     vertical=vertical_text, detector=detector_text, setup=rows))  # fmt: skip
        rec.status = summary.status if summary is not None else "completed"
        if summary is not None and summary.status == "interrupted":
            err.print("[yellow]interrupted[/]: outputs written so far are complete up to the last frame")
            # not typer.Exit / KeyboardInterrupt: with standalone_mode=False typer returns their exit
            # code from app() instead of exiting, and frontal3d.cli.main drops it
            raise SystemExit(130)


def register(app: typer.Typer) -> None:
    """Add the ``run`` command to the app."""
    app.command("run")(run)
