"""Riders joined with their two-wheelers: a ``person`` on a ``bicycle`` is one cyclist box.

A COCO detector sees a cyclist as two objects: the rider (``person``) and the bicycle alone
(``bicycle``, about 1 m high). The object the estimator and a KITTI ``Cyclist`` label mean is the
two together (``models/priors.py``: ``bicycle`` is the vehicle with its rider, 1.72 m), whose box
reaches the road at the wheels and spans the bicycle seen at an angle; the rider's box alone ends
at the feet on the pedals, above the road, and is narrower. :func:`join_riders` replaces each
rider and the two-wheeler under it by their union, of the two-wheeler's class;
:class:`RiderJoiningDetector` does it after any detector (``build_detector`` puts it in when the
classes hold ``person`` and ``bicycle`` or ``motorcycle``).

Where a rider sits on its machine (rows from the road up, from the class statistics of
``models/priors.py``): the feet on the pedals or footpegs are 0.1-0.45 m above the road, inside the
rows of the two-wheeler's box (its handlebar or saddle top at 0.9-1.1 m on a bicycle, 1.1-1.5 m on
a motorcycle); the rider's head, at 1.4-1.95 m, is above the machine's top; seen from any side the
rider is over the machine, so the centre column of the rider's box is within the machine's
columns. A pair passes when all three hold (:func:`rider_on`), the bottom row with a tolerance of
:data:`RIDER_BOTTOM_TOLERANCE` of the machine's box height for the detector's loose edges.

The detector scores a bicycle seen from behind low (on KITTI 0000 the best bicycle box on the
cyclist scores 0.08 in the median, the rider 0.43; docs/evaluation.md §7), so a two-wheeler takes
part as a rider's partner from :data:`PARTNER_MIN_SCORE` up: the rider's own score carries the pair.
A two-wheeler without a rider needs the detector's threshold as before. Riders and two-wheelers
are different objects that overlap by nature, so the detectors' class-agnostic suppression keeps
them apart (:func:`suppression_groups`; the SSD, ONNX and Darknet adapters); otherwise a rider's box
suppresses its bicycle's. The Ultralytics adapter runs Ultralytics' own class-agnostic NMS, which
still may.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from numpy.typing import NDArray

from frontal3d.errors import InputDataError
from frontal3d.perception.detections import Detections
from frontal3d.perception.detectors.base import Detector

__all__ = [
    "PARTNER_MIN_SCORE",
    "RIDDEN_CLASSES",
    "RIDER_BOTTOM_TOLERANCE",
    "RIDER_CLASS",
    "RiderJoiningDetector",
    "join_riders",
    "joins_riders",
    "rider_on",
    "suppression_groups",
]

#: The class of a rider.
RIDER_CLASS = "person"
#: The classes a rider sits on.
RIDDEN_CLASSES: tuple[str, ...] = ("bicycle", "motorcycle")
#: Lowest score of a two-wheeler box that joins a rider (a confident rider carries the pair).
PARTNER_MIN_SCORE = 0.1
#: How far below the two-wheeler's box the rider's bottom edge may lie, as a fraction of that
#: box's height (the detector's box edges wander by a few px).
RIDER_BOTTOM_TOLERANCE = 0.25


def joins_riders(classes: object) -> bool:
    """Whether a set of class names holds a rider and a class it rides (``person`` and ``bicycle``...)."""
    names = {str(c).lower() for c in classes}  # type: ignore[attr-defined]
    return RIDER_CLASS in names and any(c in names for c in RIDDEN_CLASSES)


def suppression_groups(class_ids: NDArray[np.int64], class_names: Mapping[int, str]) -> NDArray[np.int64]:
    """Group of each detection for a class-agnostic NMS that keeps riders and two-wheelers apart.

    Parameters
    ----------
    class_ids : numpy.ndarray of int, shape (N,)
        The detections' class ids.
    class_names : mapping of int to str
        Their names.

    Returns
    -------
    numpy.ndarray of int, shape (N,)
        1 for a rider (``person``), 2 for a two-wheeler (:data:`RIDDEN_CLASSES`), 0 for every other
        class (the vehicles suppress each other across their classes, as before).
    """
    ids = np.asarray(class_ids, dtype=np.int64).reshape(-1)
    names = np.array([str(class_names.get(int(c), "")) for c in ids], dtype=object)
    groups = np.zeros(ids.shape[0], dtype=np.int64)
    groups[names == RIDER_CLASS] = 1
    groups[np.isin(names, RIDDEN_CLASSES)] = 2
    return groups


def rider_on(rider_xyxy: NDArray[np.float64], ridden_xyxy: NDArray[np.float64]) -> NDArray[np.bool_]:
    """Whether each rider box sits on each two-wheeler box (module docstring).

    Parameters
    ----------
    rider_xyxy : numpy.ndarray, shape (R, 4)
        Rider boxes, px.
    ridden_xyxy : numpy.ndarray, shape (B, 4)
        Two-wheeler boxes, px.

    Returns
    -------
    numpy.ndarray of bool, shape (R, B)
        The rider's centre column within the machine's columns, its bottom row within the machine's
        rows (down to :data:`RIDER_BOTTOM_TOLERANCE` of its height below them) and its top row above
        the machine's.
    """
    p = np.asarray(rider_xyxy, dtype=np.float64).reshape(-1, 4)[:, None, :]
    b = np.asarray(ridden_xyxy, dtype=np.float64).reshape(-1, 4)[None, :, :]
    cx = 0.5 * (p[..., 0] + p[..., 2])
    h = b[..., 3] - b[..., 1]
    over = (b[..., 0] <= cx) & (cx <= b[..., 2])
    feet = (b[..., 1] <= p[..., 3]) & (p[..., 3] <= b[..., 3] + RIDER_BOTTOM_TOLERANCE * h)
    head = p[..., 1] < b[..., 1]
    return over & feet & head


def join_riders(
    dets: Detections, *, min_score: float, partner_min_score: float = PARTNER_MIN_SCORE
) -> Detections:
    """Replace each rider and the two-wheeler it sits on by one box of the two-wheeler's class.

    Riders (``person``, score >= ``min_score``) are taken by decreasing score; each joins the
    highest-scoring free two-wheeler (score >= ``partner_min_score``) it sits on (:func:`rider_on`).
    The pair becomes their union box, of the two-wheeler's class, with the higher of the two
    scores. Every other detection is kept when it scores at least ``min_score``.

    Parameters
    ----------
    dets : Detections
        One frame's detections, with scores down to ``partner_min_score`` (or lower).
    min_score : float
        The detector's threshold: what a detection needs on its own.
    partner_min_score : float, default :data:`PARTNER_MIN_SCORE`
        What a two-wheeler needs to join a rider (at most ``min_score``).

    Returns
    -------
    Detections
        The joined pairs first (by decreasing score), then the other kept detections in their order.
    """
    for name, v in (("min_score", min_score), ("partner_min_score", partner_min_score)):
        if isinstance(v, bool) or not 0.0 <= float(v) <= 1.0:
            raise InputDataError(f"{name}: expected a confidence in [0, 1], got {v!r}")
    partner_min_score = min(float(partner_min_score), float(min_score))
    groups = suppression_groups(dets.class_ids, dets.class_names)
    s = dets.scores
    riders = np.flatnonzero((groups == 1) & (s >= min_score))
    ridden = np.flatnonzero((groups == 2) & (s >= partner_min_score))
    taken = np.zeros(len(dets), dtype=bool)
    boxes, scores, ids = [], [], []
    if riders.size and ridden.size:
        on = rider_on(dets.boxes_xyxy[riders], dets.boxes_xyxy[ridden])
        for ri in np.argsort(-s[riders], kind="stable"):
            cand = np.flatnonzero(on[ri] & ~taken[ridden])
            if cand.size == 0:
                continue
            bj = int(ridden[cand[np.argmax(s[ridden[cand]])]])
            pi = int(riders[ri])
            a, b = dets.boxes_xyxy[pi], dets.boxes_xyxy[bj]
            boxes.append(np.concatenate([np.minimum(a[:2], b[:2]), np.maximum(a[2:], b[2:])]))
            scores.append(max(float(s[pi]), float(s[bj])))
            ids.append(int(dets.class_ids[bj]))
            taken[[pi, bj]] = True
    rest = np.flatnonzero(~taken & (s >= min_score))
    order = np.argsort(-np.asarray(scores), kind="stable") if scores else np.zeros(0, np.int64)
    return Detections(
        np.concatenate([np.array(boxes).reshape(-1, 4)[order], dets.boxes_xyxy[rest]]),
        np.concatenate([np.asarray(scores, dtype=np.float64)[order], s[rest]]),
        np.concatenate([np.asarray(ids, dtype=np.int64)[order], dets.class_ids[rest]]),
        dict(dets.class_names),
    )


class RiderJoiningDetector:
    """Run ``inner`` (built with a threshold at most ``partner_min_score``) and join its riders.

    Parameters
    ----------
    inner : Detector
        The detector, run with a threshold at most ``partner_min_score`` so that low-scoring
        two-wheelers reach the join, and with :func:`suppression_groups` in its NMS.
    min_score : float
        The threshold of the detections returned (what ``inner`` would have used alone).
    partner_min_score : float, default :data:`PARTNER_MIN_SCORE`
        What a two-wheeler needs to join a rider.

    Attributes
    ----------
    inner : Detector
    score_threshold : float
        ``min_score``.
    """

    def __init__(
        self, inner: Detector, *, min_score: float, partner_min_score: float = PARTNER_MIN_SCORE
    ) -> None:
        if not isinstance(inner, Detector):
            raise InputDataError(
                f"inner: expected a detector (an object with detect()), got {type(inner).__name__}"
            )
        join_riders(Detections.empty(), min_score=min_score, partner_min_score=partner_min_score)  # checks
        self.inner = inner
        self.score_threshold = float(min_score)
        self.partner_min_score = min(float(partner_min_score), self.score_threshold)

    @property
    def class_names(self) -> dict[int, str]:
        """The inner detector's class names (``{id: name}``)."""
        return getattr(self.inner, "class_names", {})

    def detect(self, frame_bgr: NDArray[np.uint8]) -> Detections:
        """The inner detector's detections, riders joined (:func:`join_riders`)."""
        return join_riders(self.inner.detect(frame_bgr), min_score=self.score_threshold,
                           partner_min_score=self.partner_min_score)  # fmt: skip
