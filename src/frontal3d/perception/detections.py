"""The detections of one frame: a checked, frozen struct of arrays.

Boxes are ``xyxy`` in image pixels (``x`` right, ``y`` down, origin at the top-left corner of the
top-left pixel). The observation of an object is its ground-contact point, the bottom centre of its
box: :func:`contact_points_uv` is the one home of that rule (:meth:`Detections.contact_points_px`
and the tracker's ``TrackStates.contact_uv_px`` use it).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray

from frontal3d.errors import ShapeError
from frontal3d.validation import as_array, readonly_copy

__all__ = ["Detections", "contact_points_uv"]


def contact_points_uv(box_xyxy: ArrayLike) -> NDArray[np.float64]:
    """The observation model's ground-contact point of each box: its bottom centre.

    The estimators observe an object at the point where it meets the road, taken as the centre of
    the bottom edge of its 2-D box, ``[(x1 + x2) / 2, y2]``.

    Parameters
    ----------
    box_xyxy : array_like, shape (N, 4)
        Boxes ``[x1, y1, x2, y2]`` (px).

    Returns
    -------
    numpy.ndarray, shape (N, 2)
        Contact points ``(u, v)`` (px), a new array (non-finite where the box is).

    Raises
    ------
    ShapeError
        If ``box_xyxy`` is not of shape ``(N, 4)`` or cannot be converted to numbers.
    """
    b = as_array(box_xyxy, name="box_xyxy", shape=("N", 4), finite=False)
    return np.stack([0.5 * (b[:, 0] + b[:, 2]), b[:, 3]], axis=1)


@dataclass(frozen=True, eq=False)
class Detections:
    """Object detections of one image (struct of arrays, immutable).

    Parameters
    ----------
    boxes_xyxy : array_like, shape (N, 4)
        Boxes ``[x1, y1, x2, y2]`` in px of the image the detector saw, ``x2 >= x1``, ``y2 >= y1``.
    scores : array_like, shape (N,)
        Confidences in ``[0, 1]``.
    class_ids : array_like of int, shape (N,)
        Class index in the detector's own numbering (see ``class_names``).
    class_names : mapping of int to str, optional
        Names of (at least) the class ids that occur, e.g. ``{3: "car"}``.

    Raises
    ------
    ShapeError
        When the arrays have inconsistent lengths, non-finite values, inverted boxes, scores outside
        ``[0, 1]`` or non-integer class ids.

    Notes
    -----
    The arrays are copied and made read-only: the caller's arrays are never shared or mutated.
    """

    boxes_xyxy: NDArray[np.float64]
    scores: NDArray[np.float64]
    class_ids: NDArray[np.int64]
    class_names: Mapping[int, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        boxes = as_array(self.boxes_xyxy, name="boxes_xyxy", shape=("N", 4))
        scores = as_array(self.scores, name="scores", shape=("N",))
        ids_f = as_array(self.class_ids, name="class_ids", shape=("N",))
        if not (boxes.shape[0] == scores.shape[0] == ids_f.shape[0]):
            raise ShapeError(
                f"Detections: boxes_xyxy has {boxes.shape[0]} rows, scores {scores.shape[0]}, "
                f"class_ids {ids_f.shape[0]}; expected the same number N of each"
            )
        bad = np.flatnonzero((boxes[:, 2] < boxes[:, 0]) | (boxes[:, 3] < boxes[:, 1]))
        if bad.size:
            raise ShapeError(
                f"boxes_xyxy: expected x2 >= x1 and y2 >= y1, got row {bad[0]} = "
                f"{boxes[bad[0]].tolist()}"
            )
        bad = np.flatnonzero((scores < 0.0) | (scores > 1.0))
        if bad.size:
            raise ShapeError(f"scores: expected values in [0, 1], got {scores[bad[0]]!r} at {bad[0]}")
        if not np.all(ids_f == np.round(ids_f)):
            bad_i = int(np.flatnonzero(ids_f != np.round(ids_f))[0])
            raise ShapeError(f"class_ids: expected integers, got {ids_f[bad_i]!r} at {bad_i}")
        object.__setattr__(self, "boxes_xyxy", readonly_copy(boxes))
        object.__setattr__(self, "scores", readonly_copy(scores))
        object.__setattr__(self, "class_ids", readonly_copy(ids_f.astype(np.int64)))
        object.__setattr__(
            self, "class_names", MappingProxyType({int(k): str(v) for k, v in self.class_names.items()})
        )

    @classmethod
    def empty(cls, class_names: Mapping[int, str] | None = None) -> Detections:
        """Return detections with ``N = 0`` (shapes ``(0, 4)``, ``(0,)``, ``(0,)``)."""
        return cls(np.zeros((0, 4)), np.zeros(0), np.zeros(0, np.int64), dict(class_names or {}))

    @classmethod
    def concatenate(cls, parts: Sequence[Detections]) -> Detections:
        """Stack the detections of several parts (e.g. image tiles) into one value.

        Parameters
        ----------
        parts : sequence of Detections
            Detections in the same pixel frame; their ``class_names`` are merged.

        Returns
        -------
        Detections
            All rows, in order (no suppression: call :meth:`nms` afterwards).
        """
        names: dict[int, str] = {}
        for p in parts:
            names.update(p.class_names)
        if not parts:
            return cls.empty(names)
        return cls(
            np.concatenate([p.boxes_xyxy for p in parts]),
            np.concatenate([p.scores for p in parts]),
            np.concatenate([p.class_ids for p in parts]),
            names,
        )

    def __len__(self) -> int:
        return int(self.scores.shape[0])

    def filter(self, mask: ArrayLike) -> Detections:
        """Return the rows selected by a boolean mask ``(N,)`` or an integer index array."""
        sel = np.asarray(mask)
        if sel.dtype == bool and sel.shape != (len(self),):
            raise ShapeError(f"mask: expected a boolean array of shape ({len(self)},), got {sel.shape}")
        if sel.dtype != bool and not np.issubdtype(sel.dtype, np.integer):
            if sel.size:
                raise ShapeError(f"mask: expected booleans or integer indices, got dtype {sel.dtype}")
            sel = sel.astype(np.int64)
        return Detections(
            self.boxes_xyxy[sel], self.scores[sel], self.class_ids[sel], dict(self.class_names)
        )

    def contact_points_px(self) -> NDArray[np.float64]:
        """Ground-contact points: bottom centre ``[(x1 + x2) / 2, y2]`` of each box, px, ``(N, 2)``.

        See :func:`contact_points_uv`.
        """
        return contact_points_uv(self.boxes_xyxy)

    def nms(
        self, iou_threshold: float = 0.45, *, class_agnostic: bool = True, groups: ArrayLike | None = None
    ) -> Detections:
        """Greedy non-maximum suppression (``cv2.dnn.NMSBoxes``).

        Parameters
        ----------
        iou_threshold : float, default 0.45
            A box is suppressed when its IoU with a higher-scoring kept box exceeds this.
        class_agnostic : bool, default True
            Suppress across classes (one NMS over the merged vehicle classes) or within each class.
        groups : array_like of int, shape (N,), optional
            With ``class_agnostic``: suppress across classes only within each group (e.g. riders
            apart from their bicycles, :func:`~frontal3d.perception.detectors.riders.suppression_groups`);
            default one group.

        Returns
        -------
        Detections
            The kept rows, by decreasing score.
        """
        if not 0.0 <= iou_threshold <= 1.0:
            raise ShapeError(f"iou_threshold: expected a value in [0, 1], got {iou_threshold!r}")
        if len(self) == 0:
            return self
        b = self.boxes_xyxy
        xywh = np.stack([b[:, 0], b[:, 1], b[:, 2] - b[:, 0], b[:, 3] - b[:, 1]], axis=1)
        rects = [tuple(map(float, r)) for r in xywh]
        # shifted by +1 so that score 0 survives the (strict) score threshold of OpenCV
        scores = [float(s) + 1.0 for s in self.scores]
        if groups is not None:
            g = np.asarray(groups).reshape(-1)
            if g.shape != (len(self),):
                raise ShapeError(f"groups: expected shape ({len(self)},), one per detection, got {g.shape}")
            if not class_agnostic:
                raise ShapeError("groups: only with class_agnostic=True (else each class is its own group)")
        if class_agnostic and (groups is None or np.all(g == g[0])):
            keep = np.asarray(cv2.dnn.NMSBoxes(rects, scores, 0.0, float(iou_threshold)))
        else:
            ids = [int(c) for c in (self.class_ids if groups is None else g)]
            keep = np.asarray(cv2.dnn.NMSBoxesBatched(rects, scores, ids, 0.0, float(iou_threshold)))
        keep = keep.reshape(-1).astype(np.int64)
        keep = keep[np.argsort(-self.scores[keep], kind="stable")]
        return self.filter(keep)
