"""The vertical cues of a drive's observations, per box: contact point and box height.

What :mod:`frontal3d.models.self_calibration` fits: for every observed box of every track, its
ground-contact point ``(u, v)`` (px, the bottom centre) and its height ``b`` (px), both as the
estimator sees them (:func:`frontal3d.pipeline.observations.observation_batch`: the border rule
applied, undistorted when the camera has lens distortion). :func:`cue_samples` takes them from
observation batches; :func:`drive_cue_samples` from a source, through the very run path
``frontal3d run`` takes (:func:`frontal3d.pipeline.run.run_source`: the detector and Median-flow
tracker, or 2-D tracks made elsewhere).

A box cut by the top, left or right border of the image is observed by a run (its contact is
visible) but its height is not the vehicle's: such boxes are left out here
(:data:`FULL_BOX_MARGIN_PX`); the bottom border is the run's own rule.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence

import numpy as np

from frontal3d.egomotion import none_egomotion
from frontal3d.errors import InputDataError
from frontal3d.models.self_calibration import CueSamples
from frontal3d.perception.tracked_boxes import TrackedBoxes
from frontal3d.pipeline.estimation import EstimatorConfig
from frontal3d.pipeline.outputs import ResultRecorder
from frontal3d.pipeline.run import run_source
from frontal3d.pipeline.sources import OpenedSource
from frontal3d.pipeline.types import FrameResult, ObservationBatch

__all__ = ["FULL_BOX_MARGIN_PX", "cue_samples", "drive_cue_samples"]

#: A box whose top, left or right edge is this close (px) to the image border may be cut: its
#: height is not used.
FULL_BOX_MARGIN_PX = 2.0


def cue_samples(
    batches: Iterable[ObservationBatch],
    *,
    image_size: tuple[int, int],
    margin_px: float = FULL_BOX_MARGIN_PX,
    source: str = "",
) -> CueSamples:
    """The contact points and box heights of observation batches, boxes cut by a border left out.

    Tentative rows (``confirmed`` false: reported before their track's confirmation) are left out
    too.

    Parameters
    ----------
    batches : iterable of ObservationBatch
        A run's observations (their ``box_xyxy`` are needed for the border test).
    image_size : (int, int), keyword-only
        ``(width, height)`` of the frames (px).
    margin_px : float, keyword-only
        A box whose top edge is above ``margin_px`` or whose left or right edge is within
        ``margin_px`` of the side is left out (its height may be cut).
    source : str, keyword-only
        Stored in the result.

    Returns
    -------
    CueSamples

    Raises
    ------
    InputDataError
        A batch with boxes but no ``box_xyxy``.
    """
    w = float(image_size[0])
    frames, ids, names, u, v, b = [], [], [], [], [], []
    seen = 0
    for batch in batches:
        n = len(batch)
        if not n:
            continue
        seen += n
        if batch.box_xyxy is None:
            raise InputDataError(f"frame {batch.frame_index}: observations without their boxes (box_xyxy)")
        box = batch.box_xyxy
        keep = ((box[:, 1] >= margin_px) & (box[:, 0] >= margin_px) & (box[:, 2] <= w - 1.0 - margin_px)
                & np.isfinite(batch.box_height_px) & (batch.box_height_px > 0))  # fmt: skip
        if batch.confirmed is not None:
            keep &= np.asarray(batch.confirmed, dtype=bool)
        frames.append(np.full(int(keep.sum()), batch.frame_index, np.int64))
        ids.append(batch.track_ids[keep])
        names.extend(c for c, k in zip(batch.class_names, keep, strict=True) if k)
        u.append(batch.contact_uv_px[keep, 0])
        v.append(batch.contact_uv_px[keep, 1])
        b.append(batch.box_height_px[keep])
    cat = (lambda parts, dt: np.concatenate(parts).astype(dt) if parts else np.zeros(0, dt))  # noqa: E731
    return CueSamples(cat(frames, np.int64), cat(ids, np.int64), tuple(names), cat(u, np.float64),
                      cat(v, np.float64), cat(b, np.float64), source, seen)  # fmt: skip


def drive_cue_samples(
    source: OpenedSource,
    *,
    tracks: TrackedBoxes | None = None,
    detector: object = None,
    classes: Sequence[str] | None = None,
    score_threshold: float | None = None,
    tiles: int | None = None,
    detect_every: int = 5,
    max_frames: int | None = None,
    progress: Callable[[FrameResult], None] | None = None,
    handle_sigint: bool = True,
) -> CueSamples:
    """The cue samples of a drive: the observations ``frontal3d run`` makes on ``source``.

    Runs :func:`~frontal3d.pipeline.run.run_source` (no output files, the per-frame ``geometry``
    estimator, no ego-motion: neither shapes the observations) and keeps its observation batches.

    Parameters
    ----------
    source : OpenedSource
        Any source of ``frontal3d run`` (:func:`~frontal3d.pipeline.sources.open_source`).
    tracks : TrackedBoxes, optional, keyword-only
        2-D tracks made elsewhere (``--boxes``) instead of the detector and tracker.
    detector, classes, score_threshold, tiles, detect_every, max_frames : keyword-only
        As :func:`~frontal3d.pipeline.run.run_source`.
    progress, handle_sigint : keyword-only
        As :func:`~frontal3d.pipeline.run.run_source`.

    Returns
    -------
    CueSamples

    Raises
    ------
    PipelineError
        When decoding, detection or tracking failed.
    """
    recorder = ResultRecorder(keep_batches=True)
    t0 = float(source.t_s[0]) if source.n_frames else 0.0
    run_source(source, ego=none_egomotion([t0]), out_dir=None, config=EstimatorConfig(filter="geometry"),
               detect_every=detect_every, max_frames=max_frames, tracks=tracks, detector=detector,  # type: ignore[arg-type]
               classes=classes, score_threshold=score_threshold, tiles=tiles, sinks=[recorder],
               progress=progress, handle_sigint=handle_sigint)  # fmt: skip
    what = f"tracks of {tracks.source}" if tracks is not None else (
        f"detector every {detect_every} frames, Median-flow in between")  # fmt: skip
    intr = source.intrinsics
    return cue_samples(recorder.batches, image_size=(intr.width_px, intr.height_px), source=what)
