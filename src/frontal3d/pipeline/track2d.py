"""The 2-D tracking job behind ``frontal3d track``: frames -> tracks -> CSV and annotated MP4.

Outputs are written as the frames stream (the CSV is flushed every frame, the video writer is
released on any exit), so an interrupted run leaves files complete up to the last frame.
"""

from __future__ import annotations

import csv
import time
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from frontal3d.errors import InputDataError
from frontal3d.io.video import Frame, FrameSource, open_frames
from frontal3d.perception.detectors.base import Detector
from frontal3d.perception.lookahead import detections_ahead
from frontal3d.perception.tracking import MultiObjectTracker, TrackStates
from frontal3d.pipeline.annotate import AnnotatedVideoWriter
from frontal3d.pipeline.diagnostics import log_warnings, perception_warnings

__all__ = ["CSV_COLUMNS", "TrackingRunResult", "run_tracking", "track_frames", "track_rows"]

#: Columns of ``tracks_2d.csv`` (px, s; ``truncated`` 0/1; ``source`` detector/tracker).
CSV_COLUMNS: tuple[str, ...] = (
    "frame", "t_s", "track_id", "class", "x1", "y1", "x2", "y2", "u_px", "v_px", "score", "truncated",
    "source",
)  # fmt: skip


@dataclass(frozen=True)
class TrackingRunResult:
    """What a tracking run wrote.

    Attributes
    ----------
    csv_path : pathlib.Path
    video_path : pathlib.Path or None
    n_frames : int
        Frames processed.
    n_skipped : int
        Undecodable frames skipped by the reader.
    n_tracks : int
        Distinct confirmed track ids written.
    n_rows : int
        CSV rows written.
    elapsed_s : float
        Wall time of the loop, s.
    n_detector_frames : int
        Frames the detector ran on.
    n_frames_with_detections : int
        Of those, the frames with at least one detection.
    warnings : tuple of str
        No track, or detections in under 5 % of the detector frames
        (:func:`~frontal3d.pipeline.diagnostics.perception_warnings`; also logged).
    """

    csv_path: Path
    video_path: Path | None
    n_frames: int
    n_skipped: int
    n_tracks: int
    n_rows: int
    elapsed_s: float
    n_detector_frames: int = 0
    n_frames_with_detections: int = 0
    warnings: tuple[str, ...] = ()

    @property
    def fps(self) -> float:
        """Frames per second of the whole loop (decode, detect, track, write)."""
        return self.n_frames / self.elapsed_s if self.elapsed_s > 0 else float("nan")


def track_frames(
    frames: Iterable[Frame], tracker: MultiObjectTracker, *, detect_ahead: bool = False
) -> Iterator[tuple[Frame, TrackStates]]:
    """Run ``tracker`` over ``frames``, yielding each frame with its track states.

    With ``detect_ahead`` the tracker's detector runs in a worker thread on the detector frames
    ahead (:func:`~frontal3d.perception.lookahead.detections_ahead`) and the tracker gets each
    frame's detections with it: the same states, the detector overlapping the tracking.
    """
    if not detect_ahead:
        for fr in frames:
            yield fr, tracker.update(fr.image_bgr, fr.index, fr.t_s)
        return
    if tracker.detector is None:
        raise InputDataError("detect_ahead: the tracker has no detector to run ahead")
    feed = detections_ahead(frames, tracker.detector, detect_every=tracker.detect_every,
                            due=tracker.is_detector_frame)  # fmt: skip
    try:
        for fr, dets in feed:
            yield fr, tracker.update(fr.image_bgr, fr.index, fr.t_s, detections=dets)
    finally:
        feed.close()


def track_rows(states: TrackStates, *, confirmed_only: bool = True) -> list[list[object]]:
    """CSV rows (:data:`CSV_COLUMNS`) of one frame's tracks."""
    rows: list[list[object]] = []
    for st in states:
        if confirmed_only and not st.confirmed:
            continue
        x1, y1, x2, y2 = (float(v) for v in st.box_xyxy)
        u, v = (float(c) for c in st.contact_uv_px)
        rows.append([
            st.frame_index, f"{st.t_s:.6f}", st.track_id,
            states.class_names.get(st.class_id, str(st.class_id)),
            f"{x1:.2f}", f"{y1:.2f}", f"{x2:.2f}", f"{y2:.2f}", f"{u:.2f}", f"{v:.2f}",
            f"{st.score:.4f}", int(st.truncated), st.source,
        ])  # fmt: skip
    return rows


def run_tracking(
    source: str | Path | FrameSource,
    out_dir: str | Path,
    *,
    detector: Detector | str | None = None,
    classes: Sequence[str] | None = None,
    score_threshold: float | None = None,
    extend_score: float | None = None,
    start_score: float | None = None,
    tiles: int | None = None,
    enhance: str | None = None,
    detect_every: int = 5,
    schedule: Literal["adaptive", "fixed"] = "adaptive",
    max_frames: int | None = None,
    fps: float | None = None,
    flow: Literal["auto", "medianflow", "klt"] = "auto",
    detect_mode: Literal["ahead", "async", "sync"] = "ahead",
    write_video: bool = True,
    progress: Callable[[int, int | None], None] | None = None,
) -> TrackingRunResult:
    """Detect and track vehicles in a video, image folder or KITTI sequence.

    Writes ``out_dir/tracks_2d.csv`` (:data:`CSV_COLUMNS`, confirmed tracks only) and
    ``out_dir/tracks_2d.mp4`` (annotated frames).

    Parameters
    ----------
    source : path or FrameSource
        A video file, an image folder, a KITTI sequence folder (:func:`frontal3d.io.video.open_frames`)
        or an already opened frame source.
    out_dir : path
        Output folder (created).
    detector : Detector or str, optional
        A detector or a spec (``"ssd"``, ``"onnx:PATH"``, ``"darknet:CFG,WEIGHTS"``,
        ``"ultralytics:PATH"``, :func:`~frontal3d.perception.detectors.build_detector`); default the
        shipped :class:`~frontal3d.perception.detectors.ssd_mobilenet.SsdMobilenetDetector`.
    classes, score_threshold, tiles, enhance : optional
        With a spec (or none): the classes detected (default ``("car", "bus", "truck")``), the
        minimum confidence to start a track, the SSD's windows and the detector's input
        conditioning, as :func:`~frontal3d.pipeline.run.run_source`.
    extend_score, start_score : float, optional
        The floor of the two-threshold association (with a spec), or the start score of a built
        detector, as :func:`~frontal3d.pipeline.run.run_source`.
    detect_every : int, default 5
        Detector period in frames; Median-flow in between.
    schedule : {"adaptive", "fixed"}, default "adaptive"
        Also detect on every frame while searching, as :func:`~frontal3d.pipeline.run.run_source`.
    max_frames : int, optional
        Process at most this many frames.
    fps : float, optional
        Frame rate of an image folder without timestamps.
    flow : {"auto", "medianflow", "klt"}, default "auto"
        Box tracker between detector frames.
    detect_mode : {"ahead", "async", "sync"}, default "ahead"
        Where the detector runs: in a worker thread on the frames ahead, its detections applied on
        their own frame (the results of ``"sync"``); in a worker thread, applied a few frames late
        (:class:`~frontal3d.perception.tracking.MultiObjectTracker` ``detect_mode="async"``); or in
        the tracking loop.
    write_video : bool, default True
        Write the annotated MP4.
    progress : callable, optional
        Called as ``progress(frames_done, frames_total_or_None)`` after each frame.

    Returns
    -------
    TrackingRunResult
        With a warning when no track was written or the detector found objects in under 5 % of
        its frames.
    """
    if max_frames is not None and (int(max_frames) != max_frames or max_frames < 1):
        raise InputDataError(f"max_frames: expected an integer >= 1, got {max_frames!r}")
    frames = (
        open_frames(source, fps=fps, max_frames=max_frames) if isinstance(source, str | Path) else source
    )
    start = 0.0 if start_score is None else float(start_score)
    if detector is None or isinstance(detector, str):
        from frontal3d.perception.detectors import build_detector, parse_detector_spec, score_thresholds
        from frontal3d.perception.detectors.base import VEHICLE_CLASSES

        if start_score is not None:
            raise InputDataError("start_score: for a built detector; with a detector spec give "
                                 "score_threshold")
        spec = parse_detector_spec(detector or "ssd")
        start, floor = score_thresholds(spec.kind, score=score_threshold, extend_score=extend_score)
        detector = build_detector(spec, classes=VEHICLE_CLASSES if classes is None else classes,
                                  score_threshold=floor, tiles=tiles, enhance=enhance)  # fmt: skip
    elif (classes is not None or score_threshold is not None or tiles is not None or extend_score is not None
          or enhance is not None):
        raise InputDataError("classes, score_threshold, extend_score, tiles, enhance: options of a detector "
                             "spec, not used with a built detector; give them to its constructor instead")
    if detect_mode not in ("ahead", "async", "sync"):
        raise InputDataError(f"detect_mode: expected 'ahead', 'async' or 'sync', got {detect_mode!r}")
    tracker = MultiObjectTracker(detector, detect_every=detect_every, flow=flow, schedule=schedule,
                                 start_score=start,
                                 detect_mode="async" if detect_mode == "async" else "sync")  # fmt: skip
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    csv_path, video_path = out / "tracks_2d.csv", out / "tracks_2d.mp4"
    total = frames.n_frames
    if total is not None and max_frames is not None:
        total = min(total, int(max_frames))
    ids: set[int] = set()
    n_frames = n_rows = 0
    t0 = time.perf_counter()
    writer = AnnotatedVideoWriter(video_path, fps=frames.fps or 10.0) if write_video else None
    try:
        with csv_path.open("w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(CSV_COLUMNS)
            for fr, states in track_frames(frames, tracker, detect_ahead=detect_mode == "ahead"):
                rows = track_rows(states)
                w.writerows(rows)
                fh.flush()
                n_rows += len(rows)
                ids.update(int(r[2]) for r in rows)  # type: ignore[call-overload]
                if writer is not None:
                    writer.write(fr.image_bgr, states)
                n_frames += 1
                if progress is not None:
                    progress(n_frames, total)
                if max_frames is not None and n_frames >= max_frames:
                    break
    finally:
        tracker.close()
        if writer is not None:
            writer.close()
    if n_frames == 0:
        raise InputDataError(f"{source}: no frame could be decoded")
    names = getattr(detector, "class_names", None)
    warnings = perception_warnings(
        n_frames=n_frames, n_tracks=len(ids), n_detector_frames=tracker.n_detector_frames,
        n_frames_with_detections=tracker.n_frames_with_detections, detect_every=tracker.detect_every,
        confirm_hits=tracker.confirm_hits,
        classes=tuple(dict.fromkeys(names.values())) if isinstance(names, Mapping) else None,
        score_threshold=getattr(detector, "score_threshold", None),
    )  # fmt: skip
    log_warnings(warnings)
    return TrackingRunResult(
        csv_path=csv_path,
        video_path=video_path if writer is not None else None,
        n_frames=n_frames,
        n_skipped=int(getattr(frames, "n_skipped", 0)),
        n_tracks=len(ids),
        n_rows=n_rows,
        elapsed_s=time.perf_counter() - t0,
        n_detector_frames=tracker.n_detector_frames,
        n_frames_with_detections=tracker.n_frames_with_detections,
        warnings=warnings,
    )
