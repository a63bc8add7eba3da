"""The run of a source: one bank, one observation source, the standard outputs.

:func:`make_bank` builds the estimator bank of a camera (the only place a bank is built for a
run, a demo or an evaluation); :func:`run_source` is the run path ``frontal3d run`` and
``frontal3d evaluate`` share.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Literal

import numpy as np

from frontal3d.camera import DEFAULT_CAMERA_HEIGHT_M, CameraIntrinsics
from frontal3d.egomotion import EgoMotion
from frontal3d.errors import InputDataError
from frontal3d.models.observation import GroundPlane, VerticalModel
from frontal3d.perception.tracked_boxes import TrackedBoxes
from frontal3d.pipeline.diagnostics import log_warnings, perception_warnings
from frontal3d.pipeline.estimation import EstimatorConfig, TrackEstimatorBank
from frontal3d.pipeline.observations import perception_observations, tracked_box_observations
from frontal3d.pipeline.outputs import OutputPaths, make_output_sinks
from frontal3d.pipeline.runtime import run_pipeline
from frontal3d.pipeline.sources import OpenedSource
from frontal3d.pipeline.types import FrameResult, ObservationBatch, PipelineError, ResultSink, RunSummary

if TYPE_CHECKING:
    from frontal3d.perception.detectors.base import Detector
    from frontal3d.perception.tracking import MultiObjectTracker

__all__ = ["make_bank", "source_bank", "run_source"]


def make_bank(
    intrinsics: CameraIntrinsics,
    *,
    dt_s: float,
    camera_height_m: float = DEFAULT_CAMERA_HEIGHT_M,
    pitch_rad: float = 0.0,
    config: EstimatorConfig | None = None,
    vertical: VerticalModel | None = None,
) -> TrackEstimatorBank:
    """An estimator bank on the pinhole ground plane of a camera (or another contact-row model).

    Parameters
    ----------
    intrinsics : CameraIntrinsics
        Of the image the observations come from (px).
    dt_s : float, keyword-only
        Nominal frame interval (s).
    camera_height_m : float, default :data:`~frontal3d.camera.DEFAULT_CAMERA_HEIGHT_M`, keyword-only
        Height of the optical centre above the road (m).
    pitch_rad : float, default 0, keyword-only
        Camera pitch, positive looking down (rad).
    config : EstimatorConfig, optional, keyword-only
        Filter and noise settings (default :class:`EstimatorConfig`).
    vertical : VerticalModel, optional, keyword-only
        The contact-row model (e.g. :meth:`OpenedSource.vertical_model`); when given,
        ``camera_height_m`` and ``pitch_rad`` are not used.

    Returns
    -------
    TrackEstimatorBank
    """
    if not (math.isfinite(dt_s) and dt_s > 0):
        raise InputDataError(f"dt_s: expected a positive frame interval in s, got {dt_s!r}")
    if vertical is None:
        vertical = GroundPlane(
            fy_px=intrinsics.fy, cy_px=intrinsics.cy, camera_height_m=camera_height_m, pitch_rad=pitch_rad
        )
    return TrackEstimatorBank(
        fx_px=intrinsics.fx, fy_px=intrinsics.fy, cx_px=intrinsics.cx, vertical=vertical,
        dt_s=dt_s, config=config,
    )  # fmt: skip




def source_bank(
    source: OpenedSource,
    *,
    config: EstimatorConfig | None = None,
    vertical: Literal["ground_plane", "fitted"] = "ground_plane",
    camera_height_m: float | None = None,
) -> TrackEstimatorBank:
    """The estimator bank of a run on ``source``: its intrinsics, frame interval and contact-row model.

    Parameters
    ----------
    source : OpenedSource
    config : EstimatorConfig, optional, keyword-only
    vertical, camera_height_m : keyword-only
        As :meth:`OpenedSource.vertical_model`.
    """
    model = source.vertical_model(vertical, camera_height_m=camera_height_m)
    return make_bank(source.intrinsics, dt_s=source.dt_s, config=config, vertical=model)


def run_source(
    source: OpenedSource,
    *,
    ego: EgoMotion,
    out_dir: str | Path | None,
    config: EstimatorConfig | None = None,
    detect_every: int = 5,
    schedule: Literal["adaptive", "fixed"] = "adaptive",
    detect_mode: Literal["sync", "ahead", "async"] = "ahead",
    detect_latency_frames: int | None = None,
    camera_height_m: float | None = None,
    vertical: Literal["ground_plane", "fitted"] = "ground_plane",
    max_frames: int | None = None,
    video: bool = True,
    plots: bool = True,
    parquet: bool = True,
    queue_size: int = 8,
    detector: Detector | str | None = None,
    classes: Sequence[str] | None = None,
    score_threshold: float | None = None,
    extend_score: float | None = None,
    start_score: float | None = None,
    tiles: int | None = None,
    enhance: str | None = None,
    tentative_min_score: float | None = None,
    tracks: TrackedBoxes | None = None,
    sinks: Sequence[ResultSink] = (),
    formats: Sequence[str] = (),
    rerun: str | Path | None = None,
    stop_event: threading.Event | None = None,
    progress: Callable[[FrameResult], None] | None = None,
    handle_sigint: bool = True,
) -> tuple[RunSummary, OutputPaths | None]:
    """The run: observations of a source, batched estimation and the standard outputs.

    The one run path: ``frontal3d run`` and ``frontal3d evaluate`` (which attaches a truth source
    and scores, :mod:`frontal3d.eval.evaluate`) both call it. The observations come from the
    detector + Median-flow front end (:func:`~frontal3d.pipeline.observations.perception_observations`)
    or, with ``tracks``, from 2-D tracks made elsewhere
    (:func:`~frontal3d.pipeline.observations.tracked_box_observations`); either way through the one
    observation builder and border rule, into one bank (:func:`make_bank`) driven by
    :func:`~frontal3d.pipeline.runtime.run_pipeline`.

    Parameters
    ----------
    source : OpenedSource
        From :func:`open_source`.
    ego : EgoMotion, keyword-only
        From :func:`resolve_ego`.
    out_dir : path or None, keyword-only
        Output folder (:func:`frontal3d.pipeline.outputs.make_output_sinks`); None writes no files
        (the results then reach only ``sinks`` and ``progress``).
    config : EstimatorConfig, optional, keyword-only
        Estimator (default switched SDRE).
    detect_every : int, default 5, keyword-only
        The detector runs every ``detect_every`` frames; Median-flow in between.
    schedule : {"adaptive", "fixed"}, default "adaptive", keyword-only
        ``"adaptive"`` (``--schedule``): the detector also runs on every frame while no track is
        confirmed, while a track is tentative, and for a few frames after a track is lost
        (:meth:`~frontal3d.perception.tracking.MultiObjectTracker.detection_due`); ``"fixed"``:
        every ``detect_every`` frames only.
    detect_mode : {"ahead", "async", "sync"}, default "ahead", keyword-only
        ``"ahead"``: the detector runs in its own thread on the detector frames ahead of the
        tracking and its detections are applied on their own frame (:func:`perception_observations`
        ``detect_ahead``): the results of ``"sync"``, faster. ``"async"``: it runs in its own
        thread and its detections are applied a few frames later
        (:class:`~frontal3d.perception.tracking.MultiObjectTracker` ``detect_mode="async"``; what a
        live camera would need; less accurate). ``"sync"``: inside the producer, on its frame.
    detect_latency_frames : int, optional, keyword-only
        ``"async"`` only: apply each call's detections exactly this many frames after its frame
        (reproducible); default as soon as they are ready.
    camera_height_m : float, optional, keyword-only
        Default: the camera file's, else 1.65 m.
    vertical : {"ground_plane", "fitted"}, default "ground_plane", keyword-only
        Contact-row model (:meth:`OpenedSource.vertical_model`): the pinhole ground plane with the
        camera file's pitch (level without one), or the double exponential of a
        ``frontal3d calibrate`` file.
    max_frames : int, optional, keyword-only
    video, plots, parquet : bool, keyword-only
        Which outputs besides ``tracks.csv``.
    queue_size : int, default 8, keyword-only
    detector : Detector or str, optional, keyword-only
        A detector, or a spec (``"ssd"``, ``"onnx:PATH"``, ``"darknet:CFG,WEIGHTS"``,
        ``"ultralytics:PATH"``: :func:`~frontal3d.perception.detectors.build_detector`, what
        ``--detector`` takes); default the shipped
        :class:`~frontal3d.perception.detectors.ssd_mobilenet.SsdMobilenetDetector`.
    classes : sequence of str, optional, keyword-only
        With a spec (or none): the COCO class names detected (``--classes``), default
        ``("car", "bus", "truck")``; ``person``, ``bicycle`` and ``motorcycle`` have their own size
        priors (:mod:`frontal3d.models.priors`).
    score_threshold : float, optional, keyword-only
        With a spec (or none): the minimum confidence of a detection that starts a track
        (``--score``; default :data:`~frontal3d.perception.detectors.DEFAULT_SCORES`, 0.4 for
        ``ssd``).
    extend_score : float, optional, keyword-only
        With a spec (or none): detections scoring from this up to ``score_threshold`` only extend
        confirmed tracks (``--extend-score``; ByteTrack's two thresholds); the detector is built
        with this threshold. Default
        :data:`~frontal3d.perception.detectors.DEFAULT_EXTEND_SCORES` (0.2 for ``ssd``; one
        threshold for the others).
    start_score : float, optional, keyword-only
        With a built ``detector``: its detections under this only extend tracks (default 0: every
        detection may start one).
    tiles : int, optional, keyword-only
        With the ``ssd`` spec (or none): detector windows across the frame (``--tiles``; default
        2 for a KITTI frame, 1 for 16:9).
    enhance : str, optional, keyword-only
        With a spec (or none): the detector's input conditioning (``--enhance``: ``none``,
        ``auto`` (default), ``clahe``, ``gamma``, ``stretch``, ``dehaze``;
        :mod:`frontal3d.perception.detectors.conditioned`, docs/adverse.md).
    tentative_min_score : float, optional, keyword-only
        Also report the tentative tracks (one detector hit so far) whose detection scored at least
        this, from their first frame, with ``confirmed = False`` (``--tentative-score``); default
        confirmed tracks only. On KITTI 0000 with the SSD, tentative boxes scoring >= 0.7 had a
        precision of 0.62 against 0.71 for the confirmed ones, those under 0.7 none (docs/framework.md).
    tracks : TrackedBoxes, optional, keyword-only
        Use these 2-D tracks (frame indices of the source) instead of the detector and tracker.
    sinks : sequence of ResultSink, keyword-only
        More sinks beside the standard outputs (e.g. a recorder of the results).
    formats : sequence of str, keyword-only
        Also write these result formats into ``out_dir`` (``--format``: ``"kitti"``,
        ``"mot"``; :mod:`frontal3d.pipeline.formats`); a KITTI sequence's KITTI results carry
        their locations in KITTI's reference frame.
    rerun : path, optional, keyword-only
        Also write a Rerun recording ``FILE.rrd`` (``--rerun``; ``rerun-sdk``, the
        ``frontal3d[viz]`` extra; :mod:`frontal3d.pipeline.formats.rerun_recording`); the frames
        are kept for it. Needs ``out_dir``.
    stop_event, progress, handle_sigint : keyword-only
        As :func:`run_pipeline`.

    Returns
    -------
    (RunSummary, frontal3d.pipeline.outputs.OutputPaths or None)
        None without ``out_dir``. A completed run with no track, or with detections in under 5 %
        of its detector frames, carries a warning in :attr:`RunSummary.warnings` (also logged:
        :mod:`frontal3d.pipeline.diagnostics`) and the counts it is based on.

    Raises
    ------
    PipelineError
        When decoding, detection or tracking failed (outputs hold the frames estimated before).
    InputDataError
        A detector or its options (``classes``, ``score_threshold``, ``tiles``, ``enhance``) with ``tracks``,
        those options with a built detector, or an invalid spec or option.
    """
    if max_frames is not None and (int(max_frames) != max_frames or max_frames < 1):
        raise InputDataError(f"max_frames: expected an integer >= 1, got {max_frames!r}")
    if detect_mode not in ("sync", "ahead", "async"):
        raise InputDataError(f"detect_mode: expected 'ahead', 'async' or 'sync', got {detect_mode!r}")
    if tracks is not None and detector is not None:
        raise InputDataError("detector: not used with tracks (the 2-D tracks replace the detector); give one")
    if (formats or rerun is not None) and out_dir is None:
        raise InputDataError("formats, rerun: written beside the run's outputs; give out_dir")
    if tentative_min_score is not None:
        if tracks is not None:
            raise InputDataError("tentative_min_score: the tracker's option, not used with tracks")
        if isinstance(tentative_min_score, bool) or not 0.0 <= float(tentative_min_score) <= 1.0:
            raise InputDataError(
                f"tentative_min_score: expected a score in [0, 1], got {tentative_min_score!r}"
            )
    if schedule not in ("adaptive", "fixed"):
        raise InputDataError(f"schedule: expected 'adaptive' or 'fixed', got {schedule!r}")
    if start_score is not None and (tracks is not None or detector is None or isinstance(detector, str)):
        raise InputDataError("start_score: for a built detector; with a detector spec give score_threshold")
    options = {"classes": classes, "score_threshold": score_threshold, "extend_score": extend_score,
               "tiles": tiles, "enhance": enhance}  # fmt: skip
    given = [k for k, v in options.items() if v is not None]
    if given and (tracks is not None or not (detector is None or isinstance(detector, str))):
        what = "tracks (the 2-D tracks replace the detector)" if tracks is not None else "a built detector"
        raise InputDataError(f"{', '.join(given)}: options of a detector spec, not used with {what}; "
                             "give them to the detector's constructor instead")  # fmt: skip
    bank = source_bank(source, config=config, vertical=vertical, camera_height_m=camera_height_m)
    tracker = None
    if tracks is None:
        from frontal3d.perception.detectors import build_detector, parse_detector_spec, score_thresholds
        from frontal3d.perception.detectors.base import VEHICLE_CLASSES
        from frontal3d.perception.tracking import MultiObjectTracker

        start = 0.0 if start_score is None else float(start_score)
        if detector is None or isinstance(detector, str):
            wanted = VEHICLE_CLASSES if classes is None else classes
            spec = parse_detector_spec(detector or "ssd")
            start, floor = score_thresholds(spec.kind, score=score_threshold, extend_score=extend_score)
            detector = build_detector(spec, classes=wanted, score_threshold=floor, tiles=tiles,
                                      enhance=enhance)  # fmt: skip
        tracker = MultiObjectTracker(detector, detect_every=detect_every, schedule=schedule,
                                     start_score=start,
                                     detect_mode="async" if detect_mode == "async" else "sync",
                                     detect_latency_frames=detect_latency_frames)  # fmt: skip
    std_sinks: list[ResultSink] = []
    paths: OutputPaths | None = None
    if out_dir is not None:
        kitti_t = source.kitti.calib.translation_m(source.camera) if source.kitti is not None else None
        std_sinks, paths = make_output_sinks(out_dir, video_fps=1.0 / source.dt_s if video else None,
                                             parquet=parquet, plots=plots,
                                             lane_half_width_m=bank.config.lane_half_width_m, formats=formats,
                                             camera=source.intrinsics, kitti_t_cam_m=kitti_t,
                                             rerun=rerun)  # fmt: skip
    all_sinks = [*std_sinks, *sinks]
    try:
        obs = _observations(source, tracker, tracks, max_frames=max_frames,
                            keep_images=(video or rerun is not None) and out_dir is not None,
                            detect_ahead=detect_mode == "ahead",
                            tentative_min_score=tentative_min_score)  # fmt: skip
    except BaseException:
        for s in all_sinks:
            s.close()
        if tracker is not None:
            tracker.close()
        raise
    try:
        summary = run_pipeline(obs, bank=bank, ego=ego, sinks=all_sinks, queue_size=queue_size,
                               stop_event=stop_event, progress=progress,
                               handle_sigint=handle_sigint)  # fmt: skip
    except PipelineError as exc:
        exc.summary = _with_latency(exc.summary, tracker)
        raise
    finally:
        if tracker is not None:
            tracker.close()
    return _finished(summary, tracker), paths


def _observations(
    source: OpenedSource,
    tracker: MultiObjectTracker | None,
    tracks: TrackedBoxes | None,
    *,
    max_frames: int | None,
    keep_images: bool,
    detect_ahead: bool,
    tentative_min_score: float | None = None,
) -> Iterator[ObservationBatch]:
    """The observation source of a run: the tracker over the frames, or the given tracks."""
    if tracker is not None:
        return perception_observations(source.frames(max_frames=max_frames), tracker, keep_images=keep_images,
                                       detect_ahead=detect_ahead, camera=source.intrinsics,
                                       tentative_min_score=tentative_min_score)  # fmt: skip
    assert tracks is not None
    n = source.n_frames if max_frames is None else min(source.n_frames, int(max_frames))
    intr = source.intrinsics
    return tracked_box_observations(
        tracks.select(tracks.frame < n), t_s=source.t_s[:n], image_size=(intr.width_px, intr.height_px),
        frames=source.frames(max_frames=n) if keep_images else None, camera=intr,
    )  # fmt: skip


def _with_latency(summary: RunSummary, tracker: MultiObjectTracker | None) -> RunSummary:
    lat = tracker.detection_latencies_frames if tracker is not None else None
    return replace(summary, detection_latency_frames=float(np.median(lat)) if lat else None)


def _finished(summary: RunSummary, tracker: MultiObjectTracker | None) -> RunSummary:
    """The summary of a run that ended without error: latency, detection counts and warnings."""
    s = _with_latency(summary, tracker)
    n_det = tracker.n_detector_frames if tracker is not None else None
    n_hit = tracker.n_frames_with_detections if tracker is not None else None
    warnings: tuple[str, ...] = ()
    if s.status == "completed":
        detector = tracker.detector if tracker is not None else None
        names = getattr(detector, "class_names", None)
        start = tracker.start_score if tracker is not None else 0.0  # the count is of detections above it
        warnings = perception_warnings(
            n_frames=s.n_frames, n_tracks=s.n_tracks, n_detector_frames=n_det, n_frames_with_detections=n_hit,
            detect_every=tracker.detect_every if tracker is not None else None,
            confirm_hits=tracker.confirm_hits if tracker is not None else 2,
            classes=tuple(dict.fromkeys(names.values())) if isinstance(names, Mapping) else None,
            score_threshold=start or getattr(detector, "score_threshold", None),
        )  # fmt: skip
        log_warnings(warnings)
    return replace(s, n_detector_frames=n_det, n_frames_with_detections=n_hit, warnings=warnings)
