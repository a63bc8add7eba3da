"""``frontal3d track``: 2-D vehicle tracking (detector every N frames, Median-flow in between).

Only parses options and calls :func:`frontal3d.pipeline.track2d.run_tracking`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

from frontal3d.cli._options import (
    ClassesOption,
    DetectorOption,
    EnhanceOption,
    ExtendScoreOption,
    Overwrite,
    ScheduleOption,
    ScoreOption,
    TilesOption,
    Timestamps,
    check_schedule,
    cli_detector,
)
from frontal3d.cli._runinfo import recorded
from frontal3d.cli._text import lit
from frontal3d.errors import InputDataError
from frontal3d.pipeline.folder import claim_output_folder

__all__ = ["register", "track"]

_FLOWS = ("auto", "medianflow", "klt")
_DETECT_MODES = ("ahead", "async", "sync")


def track(
    source: Annotated[Path, typer.Argument(help="Video file, image folder or KITTI sequence folder.")],
    out: Annotated[Path, typer.Option("--out", "-o", help="Output folder (tracks_2d.csv, tracks_2d.mp4).")],
    detect_every: Annotated[int, typer.Option("--detect-every", min=1, help="Detector every N frames.")] = 5,
    schedule: ScheduleOption = "adaptive",
    detector: DetectorOption = None,
    classes: ClassesOption = None,
    score: ScoreOption = None,
    extend_score: ExtendScoreOption = None,
    tiles: TilesOption = None,
    enhance: EnhanceOption = None,
    weights: Annotated[
        Path | None, typer.Option("--weights", hidden=True, help="Older form of --detector KIND:PATH.")
    ] = None,
    config: Annotated[
        Path | None, typer.Option("--config", hidden=True, help="Older form of darknet:CFG,WEIGHTS.")
    ] = None,
    score_threshold: Annotated[
        float | None, typer.Option("--score-threshold", min=0.0, max=1.0, hidden=True, help="--score.")
    ] = None,
    max_frames: Annotated[
        int | None, typer.Option("--max-frames", min=1, help="Stop after N frames.")
    ] = None,
    fps: Annotated[
        float | None, typer.Option("--fps", help="Frame rate of an image folder without timestamps.")
    ] = None,
    timestamps: Timestamps = None,
    flow: Annotated[str, typer.Option("--flow", help=f"Box tracker: {', '.join(_FLOWS)}.")] = "auto",
    detect_mode: Annotated[
        str,
        typer.Option("--detect-mode", help="ahead (detector thread on the frames ahead; the sync "
                     "results), async (detector thread, applied late) or sync."),
    ] = "ahead",
    sync_detect: Annotated[bool, typer.Option("--sync-detect", help="Same as --detect-mode sync.")] = False,
    video: Annotated[bool, typer.Option("--video/--no-video", help="Write the annotated MP4.")] = True,
    threads: Annotated[
        int | None,
        typer.Option("--threads", min=1, help="OpenCV threads (the detector's inference); default all CPUs."),
    ] = None,
    overwrite: Overwrite = False,
) -> None:
    """Detect and track vehicles (or --classes); write tracks_2d.csv, an annotated tracks_2d.mp4, run.json."""
    with recorded("track", locals()) as rec:
        from frontal3d.io.video import open_frames
        from frontal3d.pipeline.track2d import run_tracking

        if score is not None and score_threshold is not None:
            raise InputDataError("give --score once (--score-threshold is its older name)")
        spec = _older_spec(detector, weights, config)
        if flow not in _FLOWS:
            raise InputDataError(f"--flow: expected one of {', '.join(_FLOWS)}, got {flow!r}")
        if detect_mode not in _DETECT_MODES:
            raise InputDataError(
                f"--detect-mode: expected one of {', '.join(_DETECT_MODES)}, got {detect_mode!r}"
            )
        if sync_detect and detect_mode not in ("ahead", "sync"):
            raise InputDataError(f"--sync-detect contradicts --detect-mode {detect_mode}")
        from frontal3d.perception.detectors.base import set_opencv_threads

        set_opencv_threads(threads)
        check_schedule(schedule)
        det, _, start = cli_detector(spec, classes, score if score is not None else score_threshold, tiles,
                                     enhance=enhance, extend_score=extend_score)  # fmt: skip
        frames = open_frames(source, fps=fps, max_frames=max_frames, timestamps=timestamps)
        rec.setup = {"source": {"path": str(source), "frames": frames.n_frames},
                     "frame_times": {"source": getattr(frames, "timing", ""), "fps": frames.fps}}
        console = Console()
        columns = (TextColumn("tracking"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn())
        with claim_output_folder(out, overwrite=overwrite), rec.writing(out):
            with Progress(*columns, console=console, transient=False) as bar:
                task = bar.add_task("frames", total=None)

                def progress(done: int, total: int | None) -> None:
                    bar.update(task, completed=done, total=total)

                result = run_tracking(
                    frames, out, detector=det, detect_every=detect_every, max_frames=max_frames,
                    schedule=schedule, start_score=start,  # type: ignore[arg-type]
                    flow=flow, write_video=video, progress=progress,  # type: ignore[arg-type]
                    detect_mode="sync" if sync_detect else detect_mode,  # type: ignore[arg-type]
                )  # fmt: skip
            for w in result.warnings:
                short = w.split(". Likely causes")[0]
                console.print(f"[yellow]warning:[/] {lit(short)} (causes and options: stderr)",
                              highlight=False)  # fmt: skip
            console.print(
                f"{result.n_frames} frames ({result.n_skipped} skipped), {result.n_tracks} tracks, "
                f"{result.n_rows} rows, {result.fps:.1f} FPS"
            )
            also = f" and {lit(result.video_path)}" if result.video_path else ""
            console.print(f"wrote {lit(result.csv_path)}{also}")


def _older_spec(detector: str | None, weights: Path | None, config: Path | None) -> str | None:
    """``--detector KIND --weights W [--config C]`` (the older form) as a spec ``KIND:...``."""
    if weights is None and config is None:
        return detector
    kind = (detector or "ssd").strip().lower()
    if ":" in kind:
        raise InputDataError(
            f"--detector {detector}: already names its files; --weights/--config are its older form"
        )
    if kind == "darknet":
        if weights is None:
            raise InputDataError(
                "--config: the darknet detector also needs its weights: --detector darknet:CFG,WEIGHTS"
            )
        return f"darknet:{config or weights.with_suffix('.cfg')},{weights}"
    if config is not None:
        raise InputDataError(f"--config is the Darknet cfg, not an option of the {kind!r} detector")
    return f"{kind}:{weights}"


def register(app: typer.Typer) -> None:
    """Add the ``track`` command to ``app``."""
    app.command("track")(track)
