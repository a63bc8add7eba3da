"""The tracks of one frame, the value :class:`~frontal3d.perception.tracking.MultiObjectTracker` outputs.

:class:`TrackStates` is a struct of arrays over the ``K`` tracks output in a frame (ids, class,
box clipped to the image, ground-contact point, score, truncation, source, confirmation) plus the
ids that ended in that frame; iterating it gives one :class:`TrackState` per track. The lifecycle
that fills it (birth, confirmation, misses, re-identification, and when an id counts as ended) is
documented in :mod:`frontal3d.perception.tracking`, which re-exports both types.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from frontal3d.errors import InputDataError
from frontal3d.validation import readonly_copy

__all__ = ["Source", "TrackState", "TrackStates"]

#: Where a track's box comes from in a frame: a detection of the frame, or the box tracker.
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
        Ground-contact point, bottom centre of ``box_xyxy``, px
        (:func:`~frontal3d.perception.detections.contact_points_uv`).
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
        Ground-contact point, bottom centre of each box, px
        (:func:`~frontal3d.perception.detections.contact_points_uv`).
    score : numpy.ndarray, shape (K,)
    truncated : numpy.ndarray of bool, shape (K,)
    source : numpy.ndarray of str, shape (K,)
        ``"detector"`` or ``"tracker"``.
    confirmed : numpy.ndarray of bool, shape (K,)
    class_names : mapping of int to str
        Names of the class ids (from the detector).
    ended_track_ids : numpy.ndarray of int, shape (M,)
        Ids that ended in this frame (sorted; never among ``track_id`` and never seen again; see
        :mod:`frontal3d.perception.tracking` for when a track counts as ended). Not rows:
        :meth:`select` keeps them.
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
            object.__setattr__(self, name, readonly_copy(getattr(self, name)))
        ended = np.asarray(self.ended_track_ids, dtype=np.int64).reshape(-1)
        both = np.intersect1d(ended, self.track_id)
        if both.size:
            raise InputDataError(f"TrackStates: tracks {both.tolist()} are both output and ended")
        object.__setattr__(self, "ended_track_ids", readonly_copy(np.unique(ended)))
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
