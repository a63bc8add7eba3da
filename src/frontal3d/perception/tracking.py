"""Multi-object 2-D tracking: a detector every ``n`` frames, Median-flow in between.

Lifecycle of a track (all counts at *detector frames*):

* born **tentative** from a detection no track claimed; **confirmed** once it has ``confirm_hits``
  detector hits; a tentative track that misses a detection is dropped;
* a detector hit (IoU association, :func:`~frontal3d.perception.association.associate_iou`)
  snaps the box to the detection and re-initialises the box tracker on it (corrects drift);
* a confirmed track ends after ``max_misses`` consecutive misses, or at the first detector frame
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

Track ids are consecutive integers from 0, owned by the tracker instance.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from frontal3d.errors import InputDataError
from frontal3d.perception.association import associate_iou
from frontal3d.perception.box_trackers import BoxTracker, make_box_tracker
from frontal3d.perception.detections import Detections
from frontal3d.perception.detectors.base import Detector, check_frame
from frontal3d.perception.reid import ReidMemory, appearance_hsv

__all__ = ["MultiObjectTracker", "TrackState", "TrackStates"]

Source = Literal["detector", "tracker"]


@dataclass(frozen=True)
class TrackState:
    """One track in one frame (a row of :class:`TrackStates`).

    Attributes
    ----------
    frame_index : int
    t_s : float
        Frame time, s.
    track_id : int
    class_id : int
        Class of the last detection associated with the track (detector's numbering).
    box_xyxy : numpy.ndarray, shape (4,)
        Box in px, clipped to the image.
    contact_uv_px : numpy.ndarray, shape (2,)
        Ground-contact point, bottom centre of ``box_xyxy``, px.
    score : float
        Confidence of the last associated detection.
    truncated : bool
        The box touches the image border (within the tracker's margin).
    source : {"detector", "tracker"}
        Whether the box comes from a detection in this frame or from the box tracker.
    confirmed : bool
    """

    frame_index: int
    t_s: float
    track_id: int
    class_id: int
    box_xyxy: NDArray[np.float64]
    contact_uv_px: NDArray[np.float64]
    score: float
    truncated: bool
    source: Source
    confirmed: bool


def _ro(arr: NDArray) -> NDArray:
    arr = np.array(arr, copy=True)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class TrackStates:
    """The tracks output in one frame, as a struct of arrays over ``K`` tracks.

    Attributes
    ----------
    frame_index : int
    t_s : float
        Frame time, s.
    track_id : numpy.ndarray of int, shape (K,)
    class_id : numpy.ndarray of int, shape (K,)
    box_xyxy : numpy.ndarray, shape (K, 4)
        Boxes in px, clipped to the image.
    contact_uv_px : numpy.ndarray, shape (K, 2)
        Bottom centre of each box, px.
    score : numpy.ndarray, shape (K,)
    truncated : numpy.ndarray of bool, shape (K,)
    source : numpy.ndarray of str, shape (K,)
        ``"detector"`` or ``"tracker"``.
    confirmed : numpy.ndarray of bool, shape (K,)
    class_names : mapping of int to str
        Names of the class ids (from the detector).
    ended_track_ids : numpy.ndarray of int, shape (M,)
        Ids that ended in this frame (sorted; never among ``track_id`` and never seen again; see
        the module docstring for when a track counts as ended). Not rows: :meth:`select` keeps them.
    """

    frame_index: int
    t_s: float
    track_id: NDArray[np.int64]
    class_id: NDArray[np.int64]
    box_xyxy: NDArray[np.float64]
    contact_uv_px: NDArray[np.float64]
    score: NDArray[np.float64]
    truncated: NDArray[np.bool_]
    source: NDArray[np.str_]
    confirmed: NDArray[np.bool_]
    class_names: Mapping[int, str] = field(default_factory=dict)
    ended_track_ids: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, np.int64))

    def __post_init__(self) -> None:
        for name in ("track_id", "class_id", "box_xyxy", "contact_uv_px", "score", "truncated",
                     "source", "confirmed"):  # fmt: skip
            object.__setattr__(self, name, _ro(getattr(self, name)))
        ended = np.asarray(self.ended_track_ids, dtype=np.int64).reshape(-1)
        both = np.intersect1d(ended, self.track_id)
        if both.size:
            raise InputDataError(f"TrackStates: tracks {both.tolist()} are both output and ended")
        object.__setattr__(self, "ended_track_ids", _ro(np.unique(ended)))
        object.__setattr__(self, "class_names", MappingProxyType(dict(self.class_names)))

    def __len__(self) -> int:
        return int(self.track_id.shape[0])

    def __iter__(self) -> Iterator[TrackState]:
        for i in range(len(self)):
            yield TrackState(
                frame_index=self.frame_index,
                t_s=self.t_s,
                track_id=int(self.track_id[i]),
                class_id=int(self.class_id[i]),
                box_xyxy=self.box_xyxy[i],
                contact_uv_px=self.contact_uv_px[i],
                score=float(self.score[i]),
                truncated=bool(self.truncated[i]),
                source=str(self.source[i]),  # type: ignore[arg-type]
                confirmed=bool(self.confirmed[i]),
            )

    def select(self, mask: NDArray[np.bool_]) -> TrackStates:
        """Return the tracks where ``mask`` ``(K,)`` is true (e.g. ``states.confirmed``)."""
        m = np.asarray(mask, dtype=bool)
        return TrackStates(
            self.frame_index, self.t_s, self.track_id[m], self.class_id[m], self.box_xyxy[m],
            self.contact_uv_px[m], self.score[m], self.truncated[m], self.source[m],
            self.confirmed[m], dict(self.class_names), self.ended_track_ids,
        )  # fmt: skip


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
    last_detection_xyxy: NDArray[np.float64] | None = None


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
    ) -> None:
        for name, value in (("detect_every", detect_every), ("confirm_hits", confirm_hits),
                            ("max_misses", max_misses)):  # fmt: skip
            if int(value) != value or value < 1:
                raise InputDataError(f"{name}: expected an integer >= 1, got {value!r}")
        if not 0.0 < min_visible_fraction <= 1.0:
            raise InputDataError(
                f"min_visible_fraction: expected a value in (0, 1], got {min_visible_fraction!r}"
            )
        self.detector = detector
        self.detect_every = int(detect_every)
        self.iou_gate = float(iou_gate)
        self.confirm_hits = int(confirm_hits)
        self.max_misses = int(max_misses)
        self.border_margin_px = float(border_margin_px)
        self.min_visible_fraction = float(min_visible_fraction)
        if box_tracker_factory is None:
            make_box_tracker(flow)  # fail now on a bad option or a missing cv2.legacy

            def box_tracker_factory() -> BoxTracker:
                return make_box_tracker(flow)

        self._new_box_tracker = box_tracker_factory
        self._tracks: list[_Track] = []
        self._ended: list[int] = []  # ids ended since the last update returned
        self._next_id = 0
        self._since_detection: int | None = None
        self._class_names: dict[int, str] = dict(getattr(detector, "class_names", {}) or {})
        self._last_frame_index: int | None = None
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
        """Whether the next :meth:`update` without ``detections`` runs the detector."""
        if self.detector is None:
            return False
        return self._since_detection is None or self._since_detection >= self.detect_every - 1

    def update(
        self,
        frame_bgr: NDArray[np.uint8],
        frame_index: int,
        t_s: float,
        *,
        detections: Detections | None = None,
    ) -> TrackStates:
        """Advance all tracks to a new frame.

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
            tells them apart); lost tracks are not included.
        """
        img = check_frame(frame_bgr)
        if self._last_frame_index is not None and frame_index <= self._last_frame_index:
            raise InputDataError(
                f"frame_index: expected more than the previous {self._last_frame_index}, got {frame_index}"
            )
        self._last_frame_index = int(frame_index)
        h, w = img.shape[:2]
        if self._reid is not None:  # ids the memory forgets now can no longer come back
            self._ended += self._reid.forget_older_than(int(frame_index))
        self._predict(img, w, h)
        if detections is None and self.detector is not None and self.is_detector_frame():
            detections = self.detector.detect(img)
        if detections is not None:
            if not isinstance(detections, Detections):
                raise InputDataError(
                    f"detections: expected a Detections value, got {type(detections).__name__}"
                )
            self._class_names.update(detections.class_names)
            self._correct(img, detections, int(frame_index))
            self._since_detection = 0
        elif self._since_detection is not None:
            self._since_detection += 1
        return self._states(int(frame_index), float(t_s), w, h)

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

    def _correct(self, img: NDArray[np.uint8], dets: Detections, frame_index: int) -> None:
        boxes = np.array([t.box_xyxy for t in self._tracks]).reshape(-1, 4)
        a = associate_iou(boxes, dets.boxes_xyxy, iou_gate=self.iou_gate)
        young: list[_Track] = []  # tentative tracks hit in this frame, and births: may be re-identified
        for ti, di in a.matches:
            tr = self._tracks[ti]
            if not tr.confirmed:
                young.append(tr)
            tr.box_xyxy = dets.boxes_xyxy[di].copy()
            tr.class_id, tr.score = int(dets.class_ids[di]), float(dets.scores[di])
            tr.hits += 1
            tr.misses = 0
            tr.lost = False
            tr.source = "detector"
            tr.confirmed = tr.confirmed or tr.hits >= self.confirm_hits
            tr.box_tracker.init(img, tr.box_xyxy)
            tr.last_seen_frame = frame_index
            tr.last_detection_xyxy = tr.box_xyxy.copy()
            if self._reid is not None:
                new = appearance_hsv(img, tr.box_xyxy)
                tr.appearance = new if tr.appearance is None else 0.5 * (tr.appearance + new)
        ended = set()
        for ti in a.unmatched_tracks:
            tr = self._tracks[ti]
            tr.misses += 1
            if not tr.confirmed or tr.lost or tr.misses >= self.max_misses:
                ended.add(int(ti))
                self._end(tr)
        self._tracks = [t for i, t in enumerate(self._tracks) if i not in ended]
        births: list[_Track] = []
        for di in a.unmatched_detections:
            box = dets.boxes_xyxy[di].copy()
            if box[2] - box[0] < 1.0 or box[3] - box[1] < 1.0:
                continue  # a degenerate detection cannot seed a box tracker
            bt = self._new_box_tracker()
            bt.init(img, box)
            births.append(
                _Track(
                    track_id=-1, box_xyxy=box, class_id=int(dets.class_ids[di]), score=float(dets.scores[di]),
                    box_tracker=bt, confirmed=self.confirm_hits <= 1, last_seen_frame=frame_index,
                    last_detection_xyxy=box.copy(),
                    appearance=appearance_hsv(img, box) if self._reid is not None else None,
                )  # fmt: skip
            )
        young += births
        if self._reid is not None and young and len(self._reid):
            looks = [appearance_hsv(img, t.box_xyxy) if t.appearance is None else t.appearance for t in young]
            boxes_young = np.array([t.box_xyxy for t in young]).reshape(-1, 4)
            revived = self._reid.match(boxes_young, looks, frame_index)
            for k, old_id in revived.items():
                if young[k].track_id >= 0:
                    self._ended.append(young[k].track_id)  # its provisional id is dropped for good
                young[k].track_id = old_id  # a tentative id is provisional: the object is back
                young[k].confirmed = True
                young[k].hits = max(young[k].hits, self.confirm_hits)
        for tr in births:
            if tr.track_id < 0:
                tr.track_id = self._next_id
                self._next_id += 1
        self._tracks += births

    def _states(self, frame_index: int, t_s: float, w: int, h: int) -> TrackStates:
        shown = [t for t in self._tracks if not t.lost]
        ended, self._ended = self._ended, []
        raw = np.array([t.box_xyxy for t in shown], dtype=np.float64).reshape(-1, 4)
        box = np.clip(raw, 0.0, [w, h, w, h])
        m = self.border_margin_px
        truncated = (box[:, 0] <= m) | (box[:, 1] <= m) | (box[:, 2] >= w - m) | (box[:, 3] >= h - m)
        contact = np.stack([0.5 * (box[:, 0] + box[:, 2]), box[:, 3]], axis=1)
        return TrackStates(
            frame_index=frame_index,
            t_s=t_s,
            track_id=np.array([t.track_id for t in shown], dtype=np.int64),
            class_id=np.array([t.class_id for t in shown], dtype=np.int64),
            box_xyxy=box,
            contact_uv_px=contact,
            score=np.array([t.score for t in shown], dtype=np.float64),
            truncated=truncated,
            source=np.array([t.source for t in shown], dtype="<U8"),
            confirmed=np.array([t.confirmed for t in shown], dtype=bool),
            ended_track_ids=np.array(ended, dtype=np.int64),
            class_names=self._class_names,
        )
