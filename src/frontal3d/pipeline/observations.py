"""The one observation builder: 2-D track boxes -> :class:`~frontal3d.pipeline.types.ObservationBatch`.

Every source of observations goes through :func:`observation_batch`, so every run applies the same
observation model and the same border rule, whatever made the boxes:

* :func:`perception_observations`: the framework's own front end (detector every ``n`` frames,
  Median-flow in between; confirmed tracks);
* :func:`tracked_box_observations`: 2-D tracks made elsewhere
  (:class:`~frontal3d.perception.tracked_boxes.TrackedBoxes`: a user's tracker, or the
  ground-truth label boxes ``frontal3d evaluate --boxes truth`` feeds).

The observation of a box is its ground-contact point, the bottom centre
(:func:`~frontal3d.perception.detections.contact_points_uv`), its height (the box-height cue) and
its side columns (the width and edge cues), with the box's **visibility flags**
(:func:`~frontal3d.pipeline.visibility.box_visibility`), decided from the image border and the
frame's other boxes: a box whose bottom edge is within :data:`BOTTOM_MARGIN_PX` of the image's
lower border shows no ground contact (the road under it is outside the image) and is observed
through its top row and width; one cut by a side through its visible edge; one whose bottom lies
on a nearer box through its top row and width (:meth:`ObservationBatch.cue_validity
<frontal3d.pipeline.types.ObservationBatch.cue_validity>`). Every box is observed; the estimator
uses the cues each one shows.

**Distortion**: when the camera (the ``camera`` argument, a
:class:`~frontal3d.camera.CameraIntrinsics`) has lens distortion, the measured points are
undistorted with OpenCV (:meth:`~frontal3d.camera.CameraIntrinsics.undistort_points`,
:func:`undistorted_cues`): the contact point (bottom centre) and the top centre of each box, whose
rows give the box height, and the midpoints of its sides (the side columns). The observation then
lives in the undistorted pinhole image of ``K``
(what the estimators model); the box itself (``box_xyxy``, for drawing and matching) and the
border rule stay in the recorded image, and the frames are never undistorted.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from frontal3d.camera import CameraIntrinsics
from frontal3d.errors import InputDataError
from frontal3d.io.video import Frame
from frontal3d.perception.detections import contact_points_uv
from frontal3d.perception.tracked_boxes import TrackedBoxes
from frontal3d.pipeline.types import ObservationBatch
from frontal3d.pipeline.visibility import BottomCutMemory, box_visibility

if TYPE_CHECKING:
    from frontal3d.perception.tracking import MultiObjectTracker

__all__ = [
    "BOTTOM_MARGIN_PX",
    "contact_visible",
    "undistorted_cues",
    "undistorted_edges",
    "observation_batch",
    "perception_observations",
    "tracked_box_observations",
]

#: A box whose bottom edge is this close (px) to the image's lower border shows no ground contact.
BOTTOM_MARGIN_PX = 2.0


def contact_visible(
    box_xyxy: ArrayLike, image_height_px: float, *, bottom_margin_px: float = BOTTOM_MARGIN_PX
) -> NDArray[np.bool_]:
    """The border rule: which boxes show their ground contact (bottom edge inside the image).

    Parameters
    ----------
    box_xyxy : array_like, shape (N, 4)
        Boxes (px).
    image_height_px : float
        Height of the image (px).
    bottom_margin_px : float, keyword-only
        Margin to the lower border (px).

    Returns
    -------
    numpy.ndarray of bool, shape (N,)
        ``y2 < image_height_px - bottom_margin_px``.
    """
    b = np.asarray(box_xyxy, dtype=np.float64).reshape(-1, 4)
    return b[:, 3] < float(image_height_px) - bottom_margin_px


def undistorted_cues(
    box_xyxy: ArrayLike, camera: CameraIntrinsics | None
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The contact point and the height of each box, in the undistorted image of ``camera``.

    Parameters
    ----------
    box_xyxy : array_like, shape (N, 4)
        Boxes in the recorded image (px).
    camera : CameraIntrinsics or None
        The camera; without it, or without distortion, the box's own bottom centre and height.

    Returns
    -------
    contact_uv_px : numpy.ndarray, shape (N, 2)
        The bottom centre ``((x1 + x2) / 2, y2)`` undistorted (px).
    box_height_px : numpy.ndarray, shape (N,)
        The row of the undistorted bottom centre minus that of the undistorted top centre
        ``((x1 + x2) / 2, y1)`` (px).
    """
    contact, height, _ = _undistorted_box(box_xyxy, camera)
    return contact, height


def undistorted_edges(box_xyxy: ArrayLike, camera: CameraIntrinsics | None) -> NDArray[np.float64]:
    """The side columns and rows ``[u_left, v_top, u_right, v_bottom]`` of each box, undistorted.

    Parameters
    ----------
    box_xyxy : array_like, shape (N, 4)
        Boxes in the recorded image (px).
    camera : CameraIntrinsics or None
        Without it, or without distortion, the box itself.

    Returns
    -------
    numpy.ndarray, shape (N, 4)
        Columns of the undistorted midpoints of the left and right sides, rows of those of the top
        and bottom sides (px).
    """
    return _undistorted_box(box_xyxy, camera)[2]


def _undistorted_box(
    box_xyxy: ArrayLike, camera: CameraIntrinsics | None
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """``(contact_uv_px, box_height_px, edges_px)`` of :func:`undistorted_cues` and :func:`undistorted_edges`.

    One undistortion of the four side midpoints serves both: the bottom and top ones are the
    contact point and the top centre.
    """
    b = np.asarray(box_xyxy, dtype=np.float64).reshape(-1, 4)
    bottom = contact_points_uv(b)
    if camera is None or camera.distortion is None or b.shape[0] == 0:
        return bottom, b[:, 3] - b[:, 1], b.copy()
    xm, ym = bottom[:, 0], 0.5 * (b[:, 1] + b[:, 3])
    pts = np.concatenate([np.stack([b[:, 0], ym], 1), np.stack([xm, b[:, 1]], 1),
                          np.stack([b[:, 2], ym], 1), bottom])  # fmt: skip
    und = camera.undistort_points(pts).reshape(4, -1, 2)
    edges = np.stack([und[0, :, 0], und[1, :, 1], und[2, :, 0], und[3, :, 1]], axis=1)
    return und[3].copy(), und[3, :, 1] - und[1, :, 1], edges


def observation_batch(
    frame_index: int,
    t_s: float,
    *,
    track_ids: ArrayLike,
    box_xyxy: ArrayLike,
    class_names: Sequence[str],
    image_size: tuple[int, int],
    ended_track_ids: ArrayLike = (),
    image_bgr: NDArray[np.uint8] | None = None,
    sources: Sequence[str] | None = None,
    bottom_margin_px: float = BOTTOM_MARGIN_PX,
    confirmed: ArrayLike | None = None,
    camera: CameraIntrinsics | None = None,
    scores: ArrayLike | None = None,
    memory: BottomCutMemory | None = None,
) -> ObservationBatch:
    """One frame's observations from its track boxes (the one builder every source uses).

    Parameters
    ----------
    frame_index : int
    t_s : float
        Frame time (s) on the ego-motion's clock.
    track_ids : array_like of int, shape (N,)
    box_xyxy : array_like, shape (N, 4)
        Track boxes (px).
    class_names : sequence of str, length N
    image_size : (int, int), keyword-only
        ``(width, height)`` of the image (px), for the visibility flags.
    ended_track_ids : array_like of int, keyword-only
        Tracks that ended at or before this frame.
    image_bgr : numpy.ndarray, optional, keyword-only
        The frame, for the annotated video.
    sources : sequence of str, optional, keyword-only
        Where each box came from.
    bottom_margin_px : float, keyword-only
        Border margin (px): an edge this close to the image border is cut by it
        (:func:`~frontal3d.pipeline.visibility.box_visibility`).
    confirmed : array_like of bool, shape (N,), optional, keyword-only
        Which tracks are confirmed (default all).
    camera : CameraIntrinsics, optional, keyword-only
        The camera of the frames: with lens distortion, the contact point and the height are
        undistorted (:func:`undistorted_cues`; module docstring).
    memory : BottomCutMemory, optional, keyword-only
        The tracks cut at the image bottom before (the flag's hysteresis); read and updated. One
        per run; without it each frame is decided alone.

    Returns
    -------
    ObservationBatch
        Every box: contact point (bottom centre), height, side columns (in the undistorted
        image), box (as given) and visibility flags (from the recorded boxes and the image size).

    Raises
    ------
    InputDataError
        Inconsistent lengths or a box array that is not ``(N, 4)``.
    """
    ids = np.asarray(track_ids, dtype=np.int64).reshape(-1)
    boxes = np.asarray(box_xyxy, dtype=np.float64)
    if boxes.size == 0:
        boxes = boxes.reshape(0, 4)
    names = list(class_names)
    if boxes.ndim != 2 or boxes.shape != (ids.size, 4) or len(names) != ids.size:
        raise InputDataError(
            f"frame {frame_index}: expected one box [x1, y1, x2, y2] (px) and one class per track: "
            f"{ids.size} track ids, box_xyxy of shape {boxes.shape}, {len(names)} class names"
        )
    contact, height, edges = _undistorted_box(boxes, camera)  # one undistortion for all the cues
    ended = np.asarray(ended_track_ids, dtype=np.int64).reshape(-1)
    flags = box_visibility(boxes, image_size, margin_px=bottom_margin_px,
                           was_cut_bottom=None if memory is None else memory.previous(ids))  # fmt: skip
    if memory is not None:
        memory.record(ids, flags, ended)
    return ObservationBatch(
        frame_index=frame_index,
        t_s=t_s,
        track_ids=ids,
        class_names=tuple(str(n).lower() for n in names),
        contact_uv_px=contact,
        box_height_px=height,
        box_xyxy=boxes,
        ended_track_ids=ended,
        image_bgr=image_bgr,
        sources=None if sources is None else tuple(sources),
        confirmed=None if confirmed is None else np.asarray(confirmed, dtype=bool).reshape(-1),
        scores=None if scores is None else np.asarray(scores, dtype=np.float64).reshape(-1),
        edges_px=edges,
        visibility=flags,
    )


def perception_observations(
    frames: Iterable[Frame],
    tracker: MultiObjectTracker,
    *,
    keep_images: bool = False,
    include_tentative: bool = False,
    tentative_min_score: float | None = None,
    bottom_margin_px: float = BOTTOM_MARGIN_PX,
    detect_ahead: bool = False,
    camera: CameraIntrinsics | None = None,
) -> Iterator[ObservationBatch]:
    """The perception front end: frames -> 2-D tracks -> observation batches.

    Parameters
    ----------
    frames : iterable of frontal3d.io.video.Frame
        Decoded frames (a reader of :mod:`frontal3d.io.video`); ``frame.index`` becomes the
        batch's ``frame_index``.
    tracker : MultiObjectTracker
        Detector every ``detect_every`` frames, Median-flow in between.
    keep_images : bool, default False, keyword-only
        Put the frame image into each batch (needed for the annotated video).
    include_tentative : bool, default False, keyword-only
        Also observe tracks that are not confirmed yet (default: confirmed tracks only).
    tentative_min_score : float, optional, keyword-only
        Also observe the tentative tracks whose last detection scored at least this (an object
        seen once at a high score is reported from its first frame instead of waiting for its
        confirmation); their rows carry ``confirmed = False``. Default: none.
    bottom_margin_px : float, default :data:`BOTTOM_MARGIN_PX`, keyword-only
        The border margin of :func:`observation_batch`.
    detect_ahead : bool, default False, keyword-only
        Run the tracker's detector in a worker thread on the detector frames ahead of the
        tracking (:func:`frontal3d.perception.lookahead.detections_ahead`) and hand each frame's
        detections to the tracker with it: the same tracks as the tracker running its detector
        itself, with the detector overlapping decoding and Median-flow. Needs a tracker with a
        detector and no update yet.
    camera : CameraIntrinsics, optional, keyword-only
        The camera of the frames (its distortion, :func:`observation_batch`).

    Yields
    ------
    ObservationBatch
        One per frame; ``scores`` the tracker's (the score of each track's last detection);
        ``sources`` are the tracker's (``"detector"`` or ``"tracker"``);
        ``ended_track_ids`` are the tracker's
        (:attr:`~frontal3d.perception.tracking.TrackStates.ended_track_ids`: an id reported ended
        never comes back; a track that may still be re-identified is not ended yet).
    """
    feed: Iterator[tuple[Frame, Any]]
    if detect_ahead:
        from frontal3d.perception.lookahead import detections_ahead

        if tracker.detector is None:
            raise InputDataError("detect_ahead: the tracker has no detector to run ahead")
        feed = detections_ahead(frames, tracker.detector, detect_every=tracker.detect_every,
                                due=tracker.is_detector_frame)  # fmt: skip
    else:
        feed = ((f, None) for f in frames)  # a generator, to be closed alike
    memory = BottomCutMemory()
    try:
        for frame, dets in feed:
            if detect_ahead and (dets is not None) != tracker.is_detector_frame():
                raise InputDataError(
                    f"detect_ahead: frame {frame.index} is {'' if dets is not None else 'not '}a detector "
                    "frame ahead but the tracker's schedule says otherwise (a tracker updated before?)"
                )
            if detect_ahead:
                st = tracker.update(frame.image_bgr, frame.index, frame.t_s, detections=dets)
            else:
                st = tracker.update(frame.image_bgr, frame.index, frame.t_s)
            if include_tentative:
                sel = np.ones(len(st), dtype=bool)
            elif tentative_min_score is not None:
                sel = st.confirmed | (st.score >= tentative_min_score)
            else:
                sel = st.confirmed
            names = st.class_names
            yield observation_batch(
                frame.index, frame.t_s,
                track_ids=st.track_id[sel],
                box_xyxy=st.box_xyxy[sel],
                class_names=[names.get(int(c), "vehicle") for c in st.class_id[sel]],
                image_size=(frame.image_bgr.shape[1], frame.image_bgr.shape[0]),
                ended_track_ids=st.ended_track_ids,
                image_bgr=frame.image_bgr if keep_images else None,
                sources=[str(s) for s in st.source[sel]],
                bottom_margin_px=bottom_margin_px, confirmed=st.confirmed[sel], camera=camera,
                scores=st.score[sel], memory=memory,
            )  # fmt: skip
    finally:
        feed.close()  # a detector thread ahead ends with it


def tracked_box_observations(
    tracks: TrackedBoxes,
    *,
    t_s: ArrayLike,
    image_size: tuple[int, int],
    frames: Iterable[Frame] | None = None,
    bottom_margin_px: float = BOTTOM_MARGIN_PX,
    camera: CameraIntrinsics | None = None,
) -> Iterator[ObservationBatch]:
    """Observation batches from 2-D tracks made elsewhere (a user's tracker, or label boxes).

    Parameters
    ----------
    tracks : TrackedBoxes
        One row per (frame, track); a track ends after its last row.
    t_s : array_like, shape (n_frames,), keyword-only
        Time of every frame of the source (s); one batch per frame, also for frames without boxes.
    image_size : (int, int), keyword-only
        ``(width, height)`` of the frames (px).
    frames : iterable of Frame, optional, keyword-only
        The decoded frames, when the batches should carry their images (the annotated video);
        ``frame.index`` must follow ``0, 1, ...`` (an undecodable frame may be skipped).
    bottom_margin_px : float, keyword-only
        The border margin of :func:`observation_batch`.
    camera : CameraIntrinsics, optional, keyword-only
        The camera of the frames (its distortion, :func:`observation_batch`).

    Yields
    ------
    ObservationBatch
        One per frame, ``sources`` the boxes' ``tracks.source``, ``scores`` their ``tracks.score``.

    Raises
    ------
    InputDataError
        Boxes for a frame beyond the source's last one.
    """
    times = np.asarray(t_s, dtype=np.float64).reshape(-1)
    if len(tracks) and int(tracks.frame.max()) >= times.size:
        raise InputDataError(
            f"tracked boxes: rows for frame {int(tracks.frame.max())} but the source has {times.size} frames"
        )
    rows = tracks.rows_by_frame()
    ends = tracks.ends_by_frame()
    none = np.zeros(0, dtype=np.int64)
    images: Iterator[Any] = iter(frames) if frames is not None else iter(())
    pending: Frame | None = None
    memory = BottomCutMemory()
    for k in range(times.size):
        image = None
        if frames is not None:
            if pending is None:
                pending = next(images, None)
            if pending is not None and pending.index == k:
                image, pending = pending.image_bgr, None
        r = rows.get(k, none)
        yield observation_batch(
            k, float(times[k]),
            track_ids=tracks.track_id[r], box_xyxy=tracks.box_xyxy[r],
            class_names=[tracks.class_name[i] for i in r], image_size=image_size,
            ended_track_ids=ends.get(k, none), image_bgr=image, sources=[tracks.source] * r.size,
            bottom_margin_px=bottom_margin_px, camera=camera,
            scores=tracks.score[r] if tracks.score is not None else None, memory=memory,
        )  # fmt: skip
