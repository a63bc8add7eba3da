"""Multi-object 2-D tracking: a detector every ``n`` frames, Median-flow in between.

Lifecycle of a track (hits and misses count at *detector frames*):

* born **tentative** from a detection no track claimed; **confirmed** once it has ``confirm_hits``
  detector hits; a tentative track that misses a detection is dropped;
* a detector hit (IoU association, :func:`~frontal3d.perception.association.associate_iou`)
  snaps the box to the detection and re-initialises the box tracker on it (corrects drift);
  the track's class is the one with the largest sum of detection scores over its hits;
* a confirmed track ends after ``max_misses`` consecutive misses spanning at least
  ``max_misses * detect_every`` frames (a schedule that detects more often does not end it sooner),
  or at the first detector frame
  that does not confirm it after its box tracker reported a failure (failed tracks are not output
  in between: their box is unknown);
* a track whose box leaves the image (visible fraction below ``min_visible_fraction``) ends at once;
* with ``reid_max_age > 0`` an ended confirmed track is remembered that many frames, and a new
  or tentative track whose detection matches it in size, place and colour
  (:mod:`~frontal3d.perception.reid`) takes its id again, confirmed (the object was hidden, e.g.
  behind a passing vehicle). A tentative track's id is therefore provisional.

Ended tracks (:attr:`TrackStates.ended_track_ids`). Every :meth:`MultiObjectTracker.update`
reports the ids that ended in that frame, and an id reported ended **never appears again**, so a
consumer may finalise whatever it holds for it (the estimator bank drops its state). A track that
can still be re-identified is *not* ended: a confirmed track ended by misses or by a box-tracker
failure goes into the re-identification memory and its id is reported ended only when the memory
forgets it (``reid_max_age`` frames after its last detection) -- until then it is merely absent
from the frame's tracks and may come back under the same id. Reported at once are tracks that
cannot come back: tracks leaving the image, tentative tracks that missed a detection, tracks
without re-identification (``reid_max_age=0``) and the provisional id of a tentative track that
re-identification gave an older id.

Where the detector runs (``detect_mode``): inside :meth:`MultiObjectTracker.update` on its own
frame (``"sync"``), or in a worker thread whose detections are applied a few frames later
(``"async"``, see :meth:`MultiObjectTracker.update`; on KITTI 0000, 5 frames late, recall falls
from 0.80 to 0.67 and precision from 0.71 to 0.54). For recorded video,
:func:`frontal3d.perception.lookahead.detections_ahead` runs the detector ahead instead and hands
its detections in with their frame: the ``"sync"`` results, with the detector off the thread.

Which frames are detector frames (``schedule``): every ``detect_every``-th (``"fixed"``), or,
``"adaptive"``, also every frame while nothing confirmed is in view, while a track is tentative
(it is confirmed or dropped at the next frame instead of ``detect_every`` frames later) and for a
few frames after a confirmed track was lost (:meth:`MultiObjectTracker.detection_due`).

Two thresholds (``start_score``, ByteTrack): a detection under ``start_score`` (down to the
detector's own threshold) never starts a track but may extend a confirmed one, so a vehicle whose
score dips for a few frames keeps its track and id.

Track ids are consecutive integers from 0, owned by the tracker instance.
"""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from frontal3d.errors import InputDataError
from frontal3d.perception.association import associate_two_stage
from frontal3d.perception.box_trackers import BoxTracker, make_box_tracker
from frontal3d.perception.detections import Detections, contact_points_uv
from frontal3d.perception.detectors.base import Detector, check_frame
from frontal3d.perception.reid import ReidMemory, appearance_hsv
from frontal3d.perception.track_states import Source, TrackState, TrackStates

__all__ = ["EXTEND_IOU_GATE", "REDETECT_FRAMES", "MultiObjectTracker", "TrackState", "TrackStates",
           "transfer_box"]

#: Updates after a confirmed track is lost during which the adaptive schedule detects on every frame.
REDETECT_FRAMES = 2
#: Minimum IoU for a low-score detection to extend a track (ByteTrack's second association).
EXTEND_IOU_GATE = 0.5


@dataclass
class _Track:
    track_id: int
    box_xyxy: NDArray[np.float64]
    class_id: int
    score: float
    box_tracker: BoxTracker
    hits: int = 1
    misses: int = 0
    confirmed: bool = False
    lost: bool = False
    source: Source = "detector"
    appearance: NDArray[np.float32] | None = None
    last_seen_frame: int = 0
    born_update: int = 0  # the tracker's update count at its birth (the adaptive schedule's grid test)
    last_detection_xyxy: NDArray[np.float64] | None = None
    # summed detection score per class id: the track's class is the one with the largest sum
    class_votes: dict[int, float] = field(default_factory=dict)
    # asynchronous mode: box and lost flag at each frame whose detections are in flight
    history: dict[int, tuple[NDArray[np.float64], bool]] = field(default_factory=dict)


@dataclass
class _Pending:
    """A detector call in flight: its frame and the frames tracked since (asynchronous mode)."""

    frame_index: int
    future: Future[Detections]
    frames: list[NDArray[np.uint8]]  # frames[0] is the detector's frame, then one per later update
    update_index: int = 0  # the tracker's update count at the detector's frame


def transfer_box(
    det_xyxy: NDArray[np.float64], track_then_xyxy: NDArray[np.float64], track_now_xyxy: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Carry a box from an earlier frame to now by a track's motion between the two frames.

    The track's box went from ``track_then_xyxy`` to ``track_now_xyxy`` (a shift of its centre and
    a scale of its width and height); ``det_xyxy``, seen in the earlier frame, is moved alike: its
    offset from the track's centre and its size are scaled, and it follows the centre.

    Parameters
    ----------
    det_xyxy, track_then_xyxy, track_now_xyxy : numpy.ndarray, shape (4,)
        Boxes, px.

    Returns
    -------
    numpy.ndarray, shape (4,)
        ``det_xyxy`` in the current frame, px.
    """
    d, a, b = (np.asarray(x, dtype=np.float64) for x in (det_xyxy, track_then_xyxy, track_now_xyxy))
    wh_a = np.maximum(a[2:] - a[:2], 1e-9)
    scale = (b[2:] - b[:2]) / wh_a
    c_a, c_b, c_d = 0.5 * (a[:2] + a[2:]), 0.5 * (b[:2] + b[2:]), 0.5 * (d[:2] + d[2:])
    c = c_b + scale * (c_d - c_a)
    half = 0.5 * (d[2:] - d[:2]) * scale
    return np.concatenate([c - half, c + half])


def _vote(votes: dict[int, float], class_id: int, score: float) -> int:
    """Add a detection's score to its class's sum and return the class of the largest sum.

    A track's class is the score-weighted majority of its detections, not the last one's: one
    frame where the detector calls a truck cab ``bus`` (or a van ``car``) does not relabel the track
    and swap its size prior. Ties go to the class seen first.
    """
    votes[class_id] = votes.get(class_id, 0.0) + score
    return max(votes, key=votes.__getitem__)


class MultiObjectTracker:
    """Detector every ``detect_every`` frames, one box tracker per object in between.

    Parameters
    ----------
    detector : Detector, optional
        Run on detector frames when :meth:`update` gets no ``detections``. Without a detector the
        tracker is driven only by the ``detections`` passed to :meth:`update` (e.g. simulated).
    detect_every : int, default 5
        The detector runs on the first frame and then every ``detect_every``-th update.
    iou_gate : float, default 0.3
        Minimum IoU for a detection to be associated with a track.
    confirm_hits : int, default 2
        Detector hits for a tentative track to become confirmed.
    max_misses : int, default 2
        Consecutive detector frames without a hit after which a confirmed track ends.
    flow : {"auto", "medianflow", "klt"}, default "auto"
        Box tracker between detector frames (see :func:`~frontal3d.perception.box_trackers.make_box_tracker`).
    border_margin_px : float, default 2.0
        A box closer than this to the image border is flagged ``truncated``.
    min_visible_fraction : float, default 0.3
        A track ends when less than this fraction of its box area is inside the image.
    box_tracker_factory : callable, optional
        Overrides ``flow`` with a zero-argument factory returning a
        :class:`~frontal3d.perception.box_trackers.BoxTracker`.
    reid_max_age : int, default 30
        Frames an ended confirmed track can be re-identified in (0 disables re-identification).
    reid_max_appearance_distance : float, default 0.45
        Bhattacharyya distance of the colour histograms allowed for a re-identification. On KITTI
        0000 (small, low-contrast crops) true and false candidates that pass the size and place
        gates lie at 0.28-0.56; 0.45 keeps the van's id through its occlusion (0.35 does not) and
        merges no two labelled objects.
    detect_mode : {"sync", "async"}, default "sync"
        ``"sync"``: the internal detector runs inside :meth:`update` on its frame. ``"async"``: it
        runs in a worker thread (``cv2.dnn`` releases the GIL) on a copy of frame ``k`` while the
        following frames are tracked; its detections are applied a few frames later (see
        :meth:`update`). Detections passed to :meth:`update` are always applied at once.
    detect_latency_frames : int, optional
        ``"async"`` only. ``None``: apply the detections of frame ``k`` at the first update after
        they are ready, and at the latest at frame ``k + detect_every`` (waiting for them there,
        so the detector still sees every ``detect_every``-th frame). An integer ``L`` in
        ``1..detect_every``: apply them exactly at frame ``k + L`` (waiting if needed) -- the same
        results on every run, whatever the machine's speed.
    schedule : {"fixed", "adaptive"}, default "fixed"
        ``"fixed"``: the detector runs on every ``detect_every``-th update only. ``"adaptive"``:
        also on every update while no confirmed track is in view, while a track is tentative, and
        for ``redetect_frames`` updates after a confirmed track was lost (:meth:`detection_due`).
        In ``"async"`` mode an update off the grid starts a call only when none is in flight.
        (``frontal3d run`` and :func:`~frontal3d.pipeline.run.run_source` default to
        ``"adaptive"``.)
    redetect_frames : int, default 2
        ``schedule="adaptive"``: updates after a confirmed track's loss that run the detector.
    start_score : float, default 0.0
        Two-threshold association (ByteTrack,
        :func:`~frontal3d.perception.association.associate_two_stage`): detections scoring at
        least this may start a track and are matched to every track first; those under it only
        extend a confirmed track the high ones left unmatched, and never start one. 0: every
        detection may start a track (one association). The detector's own threshold is the floor.
    extend_iou_gate : float, default 0.5
        Minimum IoU of a low-score detection with the track it extends.

    Notes
    -----
    In ``"async"`` mode the detector owns one worker thread; :meth:`close` (or ``with``) ends it.
    The tracker keeps copies of the frames since the frame in flight (at most
    ``detect_every + 1``).
    """

    def __init__(
        self,
        detector: Detector | None = None,
        *,
        detect_every: int = 5,
        iou_gate: float = 0.3,
        confirm_hits: int = 2,
        max_misses: int = 2,
        flow: Literal["auto", "medianflow", "klt"] = "auto",
        border_margin_px: float = 2.0,
        min_visible_fraction: float = 0.3,
        box_tracker_factory: Callable[[], BoxTracker] | None = None,
        reid_max_age: int = 30,
        reid_max_appearance_distance: float = 0.45,
        detect_mode: Literal["sync", "async"] = "sync",
        detect_latency_frames: int | None = None,
        schedule: Literal["adaptive", "fixed"] = "fixed",
        redetect_frames: int = REDETECT_FRAMES,
        start_score: float = 0.0,
        extend_iou_gate: float = EXTEND_IOU_GATE,
    ) -> None:
        for name, value in (("detect_every", detect_every), ("confirm_hits", confirm_hits),
                            ("max_misses", max_misses)):  # fmt: skip
            if int(value) != value or value < 1:
                raise InputDataError(f"{name}: expected an integer >= 1, got {value!r}")
        if schedule not in ("adaptive", "fixed"):
            raise InputDataError(f"schedule: expected 'adaptive' or 'fixed', got {schedule!r}")
        if isinstance(redetect_frames, bool) or int(redetect_frames) != redetect_frames \
                or redetect_frames < 0:  # fmt: skip
            raise InputDataError(f"redetect_frames: expected an integer >= 0, got {redetect_frames!r}")
        for name, value in (("start_score", start_score), ("extend_iou_gate", extend_iou_gate)):
            if isinstance(value, bool) or not 0.0 <= float(value) <= 1.0:
                raise InputDataError(f"{name}: expected a value in [0, 1], got {value!r}")
        if not 0.0 < min_visible_fraction <= 1.0:
            raise InputDataError(
                f"min_visible_fraction: expected a value in (0, 1], got {min_visible_fraction!r}"
            )
        if detect_mode not in ("sync", "async"):
            raise InputDataError(f"detect_mode: expected 'sync' or 'async', got {detect_mode!r}")
        if detect_latency_frames is not None:
            if detect_mode != "async":
                raise InputDataError("detect_latency_frames: only for detect_mode='async'")
            if int(detect_latency_frames) != detect_latency_frames or not (
                    1 <= detect_latency_frames <= detect_every):  # fmt: skip
                raise InputDataError(
                    f"detect_latency_frames: expected an integer in 1..detect_every ({detect_every}), "
                    f"got {detect_latency_frames!r}"
                )
        self.detector = detector
        self.detect_every = int(detect_every)
        self.iou_gate = float(iou_gate)
        self.confirm_hits = int(confirm_hits)
        self.max_misses = int(max_misses)
        self.border_margin_px = float(border_margin_px)
        self.min_visible_fraction = float(min_visible_fraction)
        self.detect_mode = detect_mode
        self.schedule = schedule
        self.redetect_frames = int(redetect_frames)
        self.start_score = float(start_score)
        self.extend_iou_gate = float(extend_iou_gate)
        self.detect_latency_frames = None if detect_latency_frames is None else int(detect_latency_frames)
        #: Frames between each asynchronous detector frame and the frame its detections were applied
        #: to (one entry per applied call; empty in "sync" mode).
        self.detection_latencies_frames: list[int] = []
        #: Detector frames whose detections were applied, and those of them with at least one
        #: detection (the numbers of a run's "nothing detected" warning).
        self.n_detector_frames = 0
        self.n_frames_with_detections = 0
        if box_tracker_factory is None:
            make_box_tracker(flow)  # fail now on a bad option or a missing cv2.legacy

            def box_tracker_factory() -> BoxTracker:
                return make_box_tracker(flow)

        self._new_box_tracker = box_tracker_factory
        self._tracks: list[_Track] = []
        self._ended: list[int] = []  # ids ended since the last update returned
        self._next_id = 0
        self._n_updates = 0  # updates done: the index of the next one
        self._last_loss: int | None = None  # update in which a confirmed track was last lost
        self._class_names: dict[int, str] = dict(getattr(detector, "class_names", {}) or {})
        self._last_frame_index: int | None = None
        self._pending: list[_Pending] = []  # detector calls in flight, oldest first
        self._executor: ThreadPoolExecutor | None = None
        if int(reid_max_age) != reid_max_age or reid_max_age < 0:
            raise InputDataError(f"reid_max_age: expected an integer >= 0, got {reid_max_age!r}")
        self._reid = (
            ReidMemory(max_age_frames=int(reid_max_age), max_appearance_distance=reid_max_appearance_distance)
            if reid_max_age > 0
            else None
        )

    @property
    def n_tracks(self) -> int:
        """Number of live tracks (tentative, confirmed and temporarily lost)."""
        return len(self._tracks)

    def is_detector_frame(self) -> bool:
        """Whether the next :meth:`update` without ``detections`` runs (or, async, starts) the detector.

        False without a detector; otherwise :meth:`detection_due`.
        """
        return self.detector is not None and self.detection_due()

    def detection_due(self) -> bool:
        """Whether the schedule asks for detections at the next :meth:`update`.

        Every ``detect_every``-th update from the first (the grid, both schedules); with
        ``schedule="adaptive"`` also every update while no confirmed track is in view, while a
        track born on a grid update is tentative (so it is confirmed, or dropped, at the next
        update), and for ``redetect_frames`` updates after a confirmed track was lost (its box
        tracker failed, or it ended by misses). A track born on an extra update waits for the
        grid: in a crowded street every extra detection brings new tentative boxes, which would
        keep the detector on every frame (KITTI 0000 at ``detect_every=5``: 95 detector calls in
        154 frames and 9 id switches, against 73 and 4; docs/framework.md). What a caller
        feeding ``detections`` itself should follow
        (:class:`~frontal3d.sim.observe.ExternalDetectionFeed` does).
        """
        if self._n_updates % self.detect_every == 0:
            return True
        if self.schedule == "fixed":
            return False
        if not any(t.confirmed and not t.lost for t in self._tracks):
            return True  # nothing confirmed in view: find it
        if any(not t.confirmed and t.born_update % self.detect_every == 0 for t in self._tracks):
            return True  # a tentative track of the grid: confirm it, or drop it, at the next frame
        return self._last_loss is not None and self._n_updates - self._last_loss <= self.redetect_frames

    def _note_loss(self, tr: _Track) -> None:
        if tr.confirmed:
            self._last_loss = self._n_updates

    def close(self) -> None:
        """Drop a detection in flight and end the detector's worker thread (async mode); idempotent."""
        self._pending = []
        for tr in self._tracks:
            tr.history.clear()
        if self._executor is not None:
            self._executor.shutdown(wait=True, cancel_futures=True)
            self._executor = None

    def __enter__(self) -> MultiObjectTracker:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def update(
        self,
        frame_bgr: NDArray[np.uint8],
        frame_index: int,
        t_s: float,
        *,
        detections: Detections | None = None,
    ) -> TrackStates:
        """Advance all tracks to a new frame.

        Every track's box tracker moves it into the frame; then detections, if any, are associated
        (IoU) with the tracks and correct them, and unclaimed ones start tracks.

        In ``"async"`` mode the detector's frame ``k`` is copied to the worker thread and this
        update returns the boxes tracked so far. When its detections arrive (an update ``j > k``,
        see ``detect_latency_frames``) they are associated with the track boxes *as they were at
        frame k* (each track keeps its box at the frames in flight); every matched detection, and
        every unclaimed one (a new track), is carried from ``k`` to ``j`` by a fresh box tracker
        over the frames in between, which then tracks it on (if the flow fails on it, a matched
        track's box is the detection moved by the track's own motion, :func:`transfer_box`).
        Misses, confirmation and re-identification count as if the detections had come at frame
        ``k``. Tracks born after frame ``k`` (from detections passed in) take no part.

        Parameters
        ----------
        frame_bgr : numpy.ndarray of uint8, shape (H, W, 3)
            The frame.
        frame_index : int
            Index of the frame in its sequence (increasing).
        t_s : float
            Frame time, s.
        detections : Detections, optional
            Detections of this frame from an external feed; when given, this is a detector frame
            and the internal detector is not run.

        Returns
        -------
        TrackStates
            The tentative and confirmed tracks with a known box in this frame (``confirmed``
            tells them apart); lost tracks are not included. ``source`` is ``"detector"`` for the
            tracks a detection corrected in this update (in async mode: a detection of an earlier
            frame, carried forward).
        """
        img = check_frame(frame_bgr)
        if self._last_frame_index is not None and frame_index <= self._last_frame_index:
            raise InputDataError(
                f"frame_index: expected more than the previous {self._last_frame_index}, got {frame_index}"
            )
        if detections is not None and not isinstance(detections, Detections):
            raise InputDataError(f"detections: expected a Detections value, got {type(detections).__name__}")
        self._last_frame_index = j = int(frame_index)
        h, w = img.shape[:2]
        # decided before the frame is tracked: what detection_due() said to a caller (the frames
        # ahead of it, perception.lookahead) must be what this update does
        run_detector = detections is None and self.is_detector_frame()
        if run_detector and self._pending and self._n_updates % self.detect_every:
            run_detector = False  # async, off the grid: a second call would only queue behind the first
        self._predict(img, w, h)
        if self._pending:
            frame = img.copy()  # the caller may reuse its buffer
            for p in self._pending:
                p.frames.append(frame)
        if detections is not None or (run_detector and self.detect_mode == "sync"):
            if detections is None:
                detections = self._detector().detect(img)
                if not isinstance(detections, Detections):
                    raise InputDataError(
                        f"detector: expected a Detections value, got {type(detections).__name__}"
                    )
            self._class_names.update(detections.class_names)
            self._apply(detections, [img], j, w, h, now_of=None, update_index=self._n_updates)
            self._n_updates += 1
            return self._states(j, float(t_s), w, h)
        if run_detector:  # submitted first: the worker goes on with it while this thread applies
            self._submit(img, j)
        self._apply_pending(j, w, h)
        self._n_updates += 1
        return self._states(j, float(t_s), w, h)

    # -- asynchronous detection -------------------------------------------------------------------
    def _detector(self) -> Detector:
        if self.detector is None:  # is_detector_frame() is False without one
            raise InputDataError("internal: no detector")
        return self.detector

    def _submit(self, img: NDArray[np.uint8], frame_index: int) -> None:
        if self._executor is None:
            self._executor = ThreadPoolExecutor(max_workers=1, thread_name_prefix="frontal3d-detector")
        frame = img.copy()  # the caller may reuse its buffer; the worker reads this one
        for tr in self._tracks:
            tr.history[frame_index] = (tr.box_xyxy.copy(), tr.lost)
        future = self._executor.submit(self._detector().detect, frame)
        self._pending.append(_Pending(frame_index, future, [frame], self._n_updates))

    def _apply_pending(self, frame_index: int, w: int, h: int) -> None:
        """Apply the detector calls in flight that are due at this frame (oldest first)."""
        while self._pending and self._pending[0].frame_index < frame_index:
            p = self._pending[0]
            age = frame_index - p.frame_index
            if self.detect_latency_frames is not None:
                due = age >= self.detect_latency_frames
            else:  # as soon as ready, at the latest when the next call is submitted
                due = p.future.done() or len(self._pending) > 1 or age >= self.detect_every
            if not due:
                return
            dets = p.future.result()  # waits when due but not ready; re-raises a detector error
            self._pending.pop(0)
            if not isinstance(dets, Detections):
                raise InputDataError(f"detector: expected a Detections value, got {type(dets).__name__}")
            self._class_names.update(dets.class_names)
            self.detection_latencies_frames.append(age)
            k = p.frame_index
            self._apply(dets, p.frames, k, w, h, now_of=lambda tr, k=k: k in tr.history,
                        update_index=p.update_index)  # fmt: skip
            for tr in self._tracks:
                tr.history.pop(k, None)
                if any(q.frame_index == frame_index for q in self._pending):
                    # a call submitted at this very frame: its boxes are the corrected ones
                    tr.history[frame_index] = (tr.box_xyxy.copy(), tr.lost)

    def _carry(
        self, box_xyxy: NDArray[np.float64], frames: list[NDArray[np.uint8]]
    ) -> tuple[BoxTracker, NDArray[np.float64]] | None:
        """A fresh box tracker started on ``frames[0]`` and run to ``frames[-1]``; None if it fails."""
        bt = self._new_box_tracker()
        bt.init(frames[0], box_xyxy)
        box = np.asarray(box_xyxy, dtype=np.float64).copy()
        for f in frames[1:]:
            ok, box = bt.update(f)
            if not ok:
                return None
        return bt, box

    # -- the steps of an update ------------------------------------------------------------------
    def _visible_fraction(self, box: NDArray[np.float64], w: int, h: int) -> float:
        area = (box[2] - box[0]) * (box[3] - box[1])
        cw = min(box[2], w) - max(box[0], 0.0)
        ch = min(box[3], h) - max(box[1], 0.0)
        if area <= 0.0 or cw <= 0.0 or ch <= 0.0:
            return 0.0
        return float(cw * ch / area)

    def _predict(self, img: NDArray[np.uint8], w: int, h: int) -> None:
        alive: list[_Track] = []
        for tr in self._tracks:
            if not tr.lost:
                ok, box = tr.box_tracker.update(img)
                if ok:
                    tr.box_xyxy, tr.source = box, "tracker"
                else:
                    tr.lost = True
                    self._note_loss(tr)
            if self._visible_fraction(tr.box_xyxy, w, h) >= self.min_visible_fraction:
                alive.append(tr)
            else:
                self._ended.append(tr.track_id)  # left the image: not coming back
        self._tracks = alive

    def _end(self, tr: _Track) -> None:
        """Retire a track: into the re-identification memory, or ended for good."""
        if self._reid is not None and tr.confirmed and tr.appearance is not None:
            box = tr.box_xyxy if tr.last_detection_xyxy is None else tr.last_detection_xyxy
            self._reid.remember(tr.track_id, box, tr.last_seen_frame, tr.appearance, tr.class_id, tr.score)
        else:
            self._ended.append(tr.track_id)

    def _apply(
        self,
        dets: Detections,
        frames: list[NDArray[np.uint8]],
        frame_index: int,
        w: int,
        h: int,
        *,
        now_of: Callable[[_Track], bool] | None,
        update_index: int,
    ) -> None:
        """Associate the detections of frame ``frame_index`` (``frames[0]``) and correct the tracks.

        ``frames[-1]`` is the current frame. With one frame (``now_of`` None) the detections are of
        the current frame and every track takes part; otherwise only the tracks ``now_of`` accepts
        (those alive at the detector's frame, whose ``history`` holds their box there).
        """
        img_k, img_now = frames[0], frames[-1]
        late = len(frames) > 1
        self.n_detector_frames += 1
        self.n_frames_with_detections += int(bool(np.any(dets.scores >= self.start_score)))
        cand = [t for t in self._tracks if now_of is None or now_of(t)]
        then = [t.history[frame_index][0] if late else t.box_xyxy for t in cand]
        was_lost = [t.history[frame_index][1] if late else t.lost for t in cand]
        # high-score detections to every track, then low-score ones to the confirmed tracks left
        a = associate_two_stage(np.array(then).reshape(-1, 4), dets.boxes_xyxy, dets.scores,
                                start_score=self.start_score, extendable=[t.confirmed for t in cand],
                                iou_gate=self.iou_gate, extend_iou_gate=self.extend_iou_gate)  # fmt: skip
        young: list[_Track] = []  # tentative tracks hit in this frame, and births: may be re-identified
        for ti, di in a.matches:
            tr = cand[ti]
            if not tr.confirmed:
                young.append(tr)
            det = dets.boxes_xyxy[di].copy()
            tr.score = float(dets.scores[di])
            tr.class_id = _vote(tr.class_votes, int(dets.class_ids[di]), tr.score)
            tr.hits += 1
            tr.misses = 0
            tr.confirmed = tr.confirmed or tr.hits >= self.confirm_hits
            tr.last_seen_frame = frame_index
            tr.last_detection_xyxy = det.copy()
            if self._reid is not None:
                new = appearance_hsv(img_k, det)
                tr.appearance = new if tr.appearance is None else 0.5 * (tr.appearance + new)
            if not late:
                tr.box_xyxy, tr.lost, tr.source = det, False, "detector"
                tr.box_tracker.init(img_now, det)
                continue
            # the detection carried from its frame to now by a fresh box tracker (on KITTI 0000 at
            # 5 frames of latency, three detector phases: recall 0.69 / 0.75 / 0.68 and precision
            # 0.54 / 0.55 / 0.57, against 0.62 / 0.64 / 0.68 and 0.46 / 0.50 / 0.52 moving it by the
            # track's own motion, which drifted); that, when the flow fails on the detection box
            carried = self._carry(det, frames)
            if carried is not None:
                tr.box_tracker, box = carried
            elif not tr.lost and not was_lost[ti]:
                box = np.clip(transfer_box(det, then[ti], tr.box_xyxy), 0.0, [w, h, w, h])
                if box[2] - box[0] < 1.0 or box[3] - box[1] < 1.0:
                    tr.lost = True
                    self._note_loss(tr)
                    continue
                tr.box_tracker.init(img_now, box)
            else:
                tr.lost = True  # detected, but not trackable to now; the next detection decides
                self._note_loss(tr)
                continue
            tr.box_xyxy, tr.lost, tr.source = box, False, "detector"
        ended = set()
        for ti in a.unmatched_tracks:
            tr = cand[ti]
            tr.misses += 1
            # misses count in frames, not detector calls: a schedule that detects more often does
            # not end a track sooner (max_misses grid periods without a hit)
            unseen = frame_index - tr.last_seen_frame >= self.max_misses * self.detect_every
            if not tr.confirmed or was_lost[ti] or (tr.misses >= self.max_misses and unseen):
                ended.add(id(tr))
                self._note_loss(tr)
                self._end(tr)
        self._tracks = [t for t in self._tracks if id(t) not in ended]
        births: list[_Track] = []
        for di in a.unmatched_detections:
            det = dets.boxes_xyxy[di].copy()
            if det[2] - det[0] < 1.0 or det[3] - det[1] < 1.0:
                continue  # a degenerate detection cannot seed a box tracker
            if late:
                carried = self._carry(det, frames)
                if carried is None:
                    continue
                bt, box = carried
            else:
                bt, box = self._new_box_tracker(), det.copy()
                bt.init(img_now, box)
            births.append(
                _Track(
                    track_id=-1, box_xyxy=box, class_id=int(dets.class_ids[di]), score=float(dets.scores[di]),
                    box_tracker=bt, confirmed=self.confirm_hits <= 1, last_seen_frame=frame_index,
                    born_update=update_index,
                    last_detection_xyxy=det.copy(),
                    appearance=appearance_hsv(img_k, det) if self._reid is not None else None,
                    class_votes={int(dets.class_ids[di]): float(dets.scores[di])},
                )  # fmt: skip
            )
        young += births
        if self._reid is not None and young and len(self._reid):
            looks = [appearance_hsv(img_k, t.last_detection_xyxy) if t.appearance is None else t.appearance
                     for t in young]  # fmt: skip
            boxes_young = np.array([t.last_detection_xyxy for t in young]).reshape(-1, 4)
            revived = self._reid.match(boxes_young, looks, frame_index)
            for yi, old_id in revived.items():
                tr = young[yi]
                if tr.track_id >= 0:
                    self._ended.append(tr.track_id)  # its provisional id is dropped for good
                tr.track_id = old_id  # a tentative id is provisional: the object is back
                tr.confirmed = True
                tr.hits = max(tr.hits, self.confirm_hits)
        for tr in births:
            if tr.track_id < 0:
                tr.track_id = self._next_id
                self._next_id += 1
        self._tracks += births

    def _states(self, frame_index: int, t_s: float, w: int, h: int) -> TrackStates:
        if self._reid is not None:  # ids the memory forgets now can no longer come back
            self._ended += self._reid.forget_older_than(frame_index)
        shown = [t for t in self._tracks if not t.lost]
        ended, self._ended = self._ended, []
        raw = np.array([t.box_xyxy for t in shown], dtype=np.float64).reshape(-1, 4)
        box = np.clip(raw, 0.0, [w, h, w, h])
        m = self.border_margin_px
        truncated = (box[:, 0] <= m) | (box[:, 1] <= m) | (box[:, 2] >= w - m) | (box[:, 3] >= h - m)
        return TrackStates(
            frame_index=frame_index,
            t_s=t_s,
            track_id=np.array([t.track_id for t in shown], dtype=np.int64),
            class_id=np.array([t.class_id for t in shown], dtype=np.int64),
            box_xyxy=box,
            contact_uv_px=contact_points_uv(box),
            score=np.array([t.score for t in shown], dtype=np.float64),
            truncated=truncated,
            source=np.array([t.source for t in shown], dtype="<U8"),
            confirmed=np.array([t.confirmed for t in shown], dtype=bool),
            ended_track_ids=np.array(ended, dtype=np.int64),
            class_names=self._class_names,
        )
