"""Which image cues of a vehicle the camera really sees: the visibility class of each truth row.

From the renderer's geometry alone (:func:`frontal3d.sim.render.visibility` and the projected
3-D boxes of :class:`~frontal3d.sim.drive.Drive`), never from an estimator, per frame and vehicle:

``truncated``
    the projected 3-D box reaches beyond the image's lower border (its contact row is outside the
    image), or beyond any other border while its bottom is not hidden;
``hidden_bottom``
    the bottom of the silhouette is inside the image, but the lowest unhidden silhouette pixel is
    more than ``tol_px`` above it: a nearer vehicle (or a tree) hides the vehicle's lower part, so
    the bottom of what is seen -- e.g. the roof line of the car in front -- is not its contact with
    the road;
``clear``
    the whole lower edge is seen where it is.

:func:`visible_part_boxes` gives the box a detector draws around what it sees: the bounding box
of the unhidden silhouette pixels, as a continuous box (pixel centres are integers, so a box over
pixel rows ``r0..r1`` spans ``r0 - 0.5 .. r1 + 0.5``), inside the image.

Image pixels: ``u`` right, ``v`` down (px); the image spans ``[-0.5, W - 0.5] x [-0.5, H - 0.5]``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from frontal3d.errors import InputDataError
from frontal3d.sim.drive import Drive
from frontal3d.sim.render import Visibility

__all__ = ["VISIBILITY_CLASSES", "EDGE_NAMES", "HIDDEN_TOL_PX", "CueVisibility", "visible_part_boxes",
           "cue_visibility"]  # fmt: skip

#: The visibility classes, in report order.
VISIBILITY_CLASSES: tuple[str, ...] = ("clear", "hidden_bottom", "truncated")
#: The image borders, in the order of :attr:`CueVisibility.truncated_edges`.
EDGE_NAMES: tuple[str, ...] = ("left", "top", "right", "bottom")
#: A silhouette bottom hidden by more than this (px) makes the row ``hidden_bottom``.
HIDDEN_TOL_PX = 2.0


@dataclass(frozen=True, eq=False)
class CueVisibility:
    """Visibility classes of every frame and vehicle (module docstring).

    Attributes
    ----------
    class_index : numpy.ndarray of int, shape (F, V)
        Index into :data:`VISIBILITY_CLASSES`; -1 where no pixel of the vehicle is seen.
    truncated_edges : numpy.ndarray of bool, shape (F, V, 4)
        The projected 3-D box reaches beyond the image's left, top, right, bottom border
        (:data:`EDGE_NAMES`); any edge also when part of the box is behind the near plane.
    bottom_hidden_px : numpy.ndarray, shape (F, V)
        Rows of the silhouette's lower part that are hidden: its bottom (cut at the image's lower
        border) minus the bottom of the visible part (px; NaN where nothing is seen).
    """

    class_index: NDArray[np.int64]
    truncated_edges: NDArray[np.bool_]
    bottom_hidden_px: NDArray[np.float64]

    def class_names(self) -> NDArray[np.object_]:
        """The class name of every frame and vehicle, shape (F, V) (``""`` where nothing is seen)."""
        names = np.array([*VISIBILITY_CLASSES, ""], dtype=object)
        return names[self.class_index]

    def edge_names(self) -> NDArray[np.object_]:
        """The truncated edges as text, e.g. ``"right+bottom"`` (``""`` for none), shape (F, V)."""
        F, V = self.class_index.shape
        out = np.full((F, V), "", dtype=object)
        for i, name in enumerate(EDGE_NAMES):
            on = self.truncated_edges[..., i]
            out[on] = np.where(out[on] == "", name, out[on] + "+" + name)
        return out


def visible_part_boxes(vis: Visibility) -> NDArray[np.float64]:
    """Boxes of the unhidden silhouette pixels as continuous boxes (px), shape (F, V, 4).

    ``[u_min - 0.5, v_min - 0.5, u_max + 0.5, v_max + 0.5]`` of the visible pixels' centres (NaN
    where nothing is seen): for an unhidden vehicle inside the image, its projected 3-D box to
    half a pixel.
    """
    return np.asarray(vis.visible_box_xyxy_px, float) + np.array([-0.5, -0.5, 0.5, 0.5])


def cue_visibility(drive: Drive, vis: Visibility, *, tol_px: float = HIDDEN_TOL_PX) -> CueVisibility:
    """The visibility class of every frame and vehicle of ``drive`` (module docstring).

    Parameters
    ----------
    drive : Drive
    vis : Visibility
        From :func:`frontal3d.sim.render.visibility` for the same drive.
    tol_px : float, keyword-only
        How much of the silhouette's bottom may be hidden (px) before the row is ``hidden_bottom``
        (default :data:`HIDDEN_TOL_PX`; the visible box is good to half a pixel).

    Returns
    -------
    CueVisibility

    Raises
    ------
    InputDataError
        When ``vis`` is not of this drive's shape, or ``tol_px`` is negative.
    """
    F, V = drive.n_frames, len(drive.vehicles)
    if vis.visible_fraction.shape != (F, V):
        raise InputDataError(f"vis: expected visibility of shape {(F, V)} for this drive, "
                             f"got {vis.visible_fraction.shape}")  # fmt: skip
    if not (np.isfinite(tol_px) and tol_px >= 0):
        raise InputDataError(f"tol_px: expected a tolerance >= 0 px, got {tol_px!r}")
    W, H = drive.intrinsics.image_size
    full = drive.box_xyxy_px
    seen_box = visible_part_boxes(vis)
    seen = np.isfinite(seen_box).all(axis=-1)
    with np.errstate(invalid="ignore"):
        edges = np.stack([full[..., 0] < -0.5, full[..., 1] < -0.5, full[..., 2] > W - 0.5,
                          full[..., 3] > H - 0.5], axis=-1)  # fmt: skip
        edges |= ~drive.in_front[..., None]
        hidden = np.minimum(full[..., 3], H - 0.5) - seen_box[..., 3]
    cls = np.full((F, V), -1, dtype=np.int64)
    bottom_out = edges[..., 3]
    is_hidden = ~bottom_out & (hidden > tol_px)
    cls[seen] = VISIBILITY_CLASSES.index("clear")
    cls[seen & edges.any(axis=-1)] = VISIBILITY_CLASSES.index("truncated")
    cls[seen & is_hidden] = VISIBILITY_CLASSES.index("hidden_bottom")
    cls[seen & bottom_out] = VISIBILITY_CLASSES.index("truncated")
    return CueVisibility(cls, edges & seen[..., None], np.where(seen, hidden, np.nan))
