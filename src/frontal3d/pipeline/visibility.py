"""Which cues of a box are valid in its frame: cut by the image border, bottom hidden by a nearer box.

Decided per observation from the image and the frame's other boxes (:func:`box_visibility`), as
bit flags:

* :data:`CUT_BOTTOM`: the box's bottom is within ``margin_px`` of the image's lower border: the road
  under it is outside the image, no contact row; the box height spans a cut edge, no height cue;
  the top (roof) row with the height state and the camera height (row ``vt``) and the width remain.
  A track whose box was cut at the bottom in its previous observation stays cut while its bottom
  is within the box edge's noise of the border (:class:`BottomCutMemory`; :data:`CUT_DRIFT_FRACTION`
  of its height, at least :data:`EDGE_TOL_PX`): a box of a vehicle a few metres ahead drifts a few
  px up off the border (the queue's lead car at 3 m, 290 px tall: 2-7 px), and its bottom row then
  reads the car 35 % too far;
* :data:`CUT_LEFT` / :data:`CUT_RIGHT`: a side at the left/right border: the box centre is not the
  object's, nor is its width; the visible edge (row ``ur`` / ``ul``) with the width state gives the
  lateral position;
* :data:`CUT_TOP`: the top at the upper border: no height cue (nor top row);
* :data:`HIDDEN_BOTTOM`: the box's bottom sits on a nearer object -- another box whose bottom is
  lower in the image (by more than ``margin_px``), whose top edge is within a band of
  ``band_fraction`` of this box's height (at least ``edge_tol_px``: the two edges' noise) of this
  box's bottom, and which
  covers at least ``min_overlap`` of this box's width: the bottom row is the occluder's edge, not
  the road, and the box is the object's visible part, so its height is not the object's either:
  the top (roof) row and the width remain, as for a box cut at the bottom. A bottom deep inside
  the nearer box is not flagged:
  a box that extends below the occluder's top edge is an amodal one (a label, or a detector's
  guess of the whole object), whose bottom row is the road's (on KITTI 0000's label boxes flagging
  those too, with their box height as the cue, cost the switched SDRE up to 1.2 pp per range bin).

:func:`valid_rows` turns the flags into the valid measurement rows of the planar car model
(:data:`frontal3d.models.planar.ROWS`), :func:`cue_labels` into the names written in ``tracks.csv``
(``cues``: ``contact``, ``height``, ``top``, ``width``, ``edge`` joined by ``+``; ``truncated``:
the cut sides). The rules are boxes only: with a visible-part box (a detector's) a hidden bottom
also shortens the box, so the height cue then reads the object farther than it is.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from frontal3d.errors import InputDataError

__all__ = [
    "HIDDEN_BOTTOM",
    "CUT_BOTTOM",
    "CUT_LEFT",
    "CUT_RIGHT",
    "CUT_TOP",
    "BORDER_MARGIN_PX",
    "MIN_OVERLAP",
    "BAND_FRACTION",
    "EDGE_TOL_PX",
    "CUT_DRIFT_FRACTION",
    "DEPTH_ROWS",
    "BottomCutMemory",
    "box_visibility",
    "valid_rows",
    "depth_observed",
    "cue_labels",
    "truncated_labels",
]

HIDDEN_BOTTOM = 1
CUT_BOTTOM = 2
CUT_LEFT = 4
CUT_RIGHT = 8
CUT_TOP = 16

#: A box edge this close (px) to the image border is cut by it.
BORDER_MARGIN_PX = 2.0
#: A nearer box hides a bottom when it covers at least this fraction of the box's width.
MIN_OVERLAP = 0.5
#: ... and the bottom lies within this fraction of the box's height of the nearer box's top edge,
BAND_FRACTION = 0.15
#: ... or within this many px (the least band): three standard deviations of the difference of two
#: box edges, each with the estimator's pixel noise of 1.5 px (``EstimatorConfig.pixel_std_px``):
#: 3 · √2 · 1.5 ≈ 6.4 px. A visible part a few rows tall (a van over a car's roof shows 15-25 px)
#: needs it: there 0.15 of the box height is 2-4 px, less than the edges' noise.
EDGE_TOL_PX = 3.0 * np.sqrt(2.0) * 1.5
#: A box cut at the bottom before stays cut while its bottom is within this fraction of its height
#: of the border (at least :data:`EDGE_TOL_PX`): three standard deviations of a box edge's error
#: that grows with the box, taken as 1.5 % of its height (the simulated detector's; a box at IoU 0.9
#: with its object is off by about 2.5 % of its size per edge). 0.15, the hidden-bottom band,
#: dropped the contact of KITTI's pedestrians and cyclists walking off the bottom of the image (their
#: truth-box depth error 1.4 -> 4.3 %).
CUT_DRIFT_FRACTION = 3.0 * 0.015

#: Row -> the cue name it is reported under (``u``, the centre column, is the lateral position).
_ROW_CUE = {"v": "contact", "h": "height", "vt": "top", "w": "width", "ul": "edge", "ur": "edge"}
_CUE_ORDER = ("contact", "height", "top", "width", "edge")
#: Rows that carry depth (an observation without one is not an observation of its track).
DEPTH_ROWS = ("v", "h", "vt", "w")


def box_visibility(
    box_xyxy: ArrayLike,
    image_size: tuple[int, int],
    *,
    margin_px: float = BORDER_MARGIN_PX,
    min_overlap: float = MIN_OVERLAP,
    band_fraction: float = BAND_FRACTION,
    edge_tol_px: float = EDGE_TOL_PX,
    was_cut_bottom: ArrayLike | None = None,
) -> NDArray[np.uint8]:
    """The visibility flags of each box of one frame (module docstring).

    Parameters
    ----------
    box_xyxy : array_like, shape (N, 4)
        The frame's boxes ``[x1, y1, x2, y2]`` (px, the recorded image).
    image_size : (int, int)
        ``(width, height)`` of the image (px).
    margin_px : float, keyword-only
        Border margin (px), also the least drop of a nearer box's bottom.
    min_overlap : float, keyword-only
        Fraction of the box's width a nearer box must cover to hide its bottom.
    band_fraction : float, keyword-only
        Half-height of the band around the nearer box's top edge in which the bottom lies, as a
        fraction of the box's height ...
    edge_tol_px : float, keyword-only
        ... and at least this (px): the noise of two box edges (:data:`EDGE_TOL_PX`).
    was_cut_bottom : array_like of bool, shape (N,), optional, keyword-only
        Which boxes' tracks were cut at the bottom in their previous observation
        (:class:`BottomCutMemory`): those stay cut while their bottom is within
        :data:`CUT_DRIFT_FRACTION` of their height (at least ``edge_tol_px``) of the lower border.

    Returns
    -------
    numpy.ndarray of uint8, shape (N,)
        OR of :data:`HIDDEN_BOTTOM`, :data:`CUT_BOTTOM`, :data:`CUT_LEFT`, :data:`CUT_RIGHT`,
        :data:`CUT_TOP`; 0 for a box that shows every cue.
    """
    b = np.asarray(box_xyxy, dtype=np.float64).reshape(-1, 4)
    w_img, h_img = float(image_size[0]), float(image_size[1])
    if not (w_img > 0 and h_img > 0):
        raise InputDataError(f"image_size: expected (width, height) > 0 in px, got {image_size!r}")
    x1, y1, x2, y2 = b.T
    flags = np.zeros(b.shape[0], dtype=np.uint8)
    cut = y2 >= h_img - margin_px
    if was_cut_bottom is not None:
        was = np.asarray(was_cut_bottom, dtype=bool).reshape(-1)
        if was.shape != y2.shape:
            raise InputDataError(f"was_cut_bottom: expected {y2.size} flags, one per box, got {was.size}")
        cut |= was & (y2 >= h_img - np.maximum(max(margin_px, edge_tol_px), CUT_DRIFT_FRACTION * (y2 - y1)))
    flags |= np.where(cut, CUT_BOTTOM, 0).astype(np.uint8)
    flags |= np.where(x1 <= margin_px, CUT_LEFT, 0).astype(np.uint8)
    flags |= np.where(x2 >= w_img - margin_px, CUT_RIGHT, 0).astype(np.uint8)
    flags |= np.where(y1 <= margin_px, CUT_TOP, 0).astype(np.uint8)
    if b.shape[0] > 1:
        # pairwise: row i the box, column j the candidate occluder
        overlap = np.minimum(x2[:, None], x2[None, :]) - np.maximum(x1[:, None], x1[None, :])
        width = np.maximum(x2 - x1, 1e-9)[:, None]
        nearer = y2[None, :] > y2[:, None] + margin_px
        band = np.maximum(max(margin_px, edge_tol_px), band_fraction * (y2 - y1))[:, None]
        on_top = np.abs(y2[:, None] - y1[None, :]) <= band  # the bottom sits on j's top edge
        hides = nearer & on_top & (overlap >= min_overlap * width)
        np.fill_diagonal(hides, False)
        flags |= np.where(hides.any(axis=1), HIDDEN_BOTTOM, 0).astype(np.uint8)
    return flags


class BottomCutMemory:
    """Which tracks had their box cut at the image's lower border in their last observation.

    The hysteresis of :data:`CUT_BOTTOM` (module docstring): one per run, fed every frame's flags
    by :func:`~frontal3d.pipeline.observations.observation_batch`; a track keeps its state while
    unobserved and forgets it when it ends.
    """

    def __init__(self) -> None:
        self._cut: set[int] = set()

    def previous(self, track_ids: ArrayLike) -> NDArray[np.bool_]:
        """Per track id: was its box cut at the bottom when last observed."""
        ids = np.asarray(track_ids, dtype=np.int64).reshape(-1)
        return np.array([int(t) in self._cut for t in ids], dtype=bool)

    def record(self, track_ids: ArrayLike, flags: ArrayLike, ended_track_ids: ArrayLike = ()) -> None:
        """Remember this frame's flags of ``track_ids``; forget the ended tracks."""
        ids = np.asarray(track_ids, dtype=np.int64).reshape(-1)
        f = np.asarray(flags, dtype=np.int64).reshape(-1)
        for t, v in zip(ids.tolist(), f.tolist(), strict=True):
            if v & CUT_BOTTOM:
                self._cut.add(t)
            else:
                self._cut.discard(t)
        self._cut.difference_update(np.asarray(ended_track_ids, dtype=np.int64).reshape(-1).tolist())


def valid_rows(flags: ArrayLike, rows: Sequence[str]) -> NDArray[np.bool_]:
    """Which measurement ``rows`` each observation shows, from its visibility ``flags``.

    Parameters
    ----------
    flags : array_like of int, shape (N,)
        From :func:`box_visibility` (0: every cue).
    rows : sequence of str
        The model's rows (:attr:`frontal3d.models.planar.PlanarCarModel.rows`).

    Returns
    -------
    numpy.ndarray of bool, shape (N, len(rows))
        A clear box shows ``u, v, h``; one whose bottom is cut or hidden ``u, vt, w``; the width
        ``w`` enters only when the contact does not (an
        oblique object's box is wider than the object: on KITTI 0000, where most cars are parked
        at 3-50° to the camera axis, the width cue in every frame costs the switched SDRE 1.3-25 pp per
        range bin);
        the redundant ``vt, ul, ur`` stand in for ``v``, ``u`` only when those are cut. Without
        the edge rows (no width cue) a box cut at a side keeps its centre column.
    """
    f = np.asarray(flags, dtype=np.int64).reshape(-1)
    return _rows_of_flags(tuple(rows))[f & _ALL_FLAGS]  # the rules below, tabled by flag value


_ALL_FLAGS = HIDDEN_BOTTOM | CUT_BOTTOM | CUT_LEFT | CUT_RIGHT | CUT_TOP


@functools.lru_cache(maxsize=16)
def _rows_of_flags(rows: tuple[str, ...]) -> NDArray[np.bool_]:
    """:func:`valid_rows` of every flag value ``0 .. 31`` (read-only), one row each (a pure memo)."""
    table = _rule_rows(np.arange(_ALL_FLAGS + 1), rows)
    table.flags.writeable = False
    return table


def _rule_rows(f: NDArray[np.int64], rows: Sequence[str]) -> NDArray[np.bool_]:
    hidden, bottom = (f & HIDDEN_BOTTOM) > 0, (f & CUT_BOTTOM) > 0
    left, right, top = (f & CUT_LEFT) > 0, (f & CUT_RIGHT) > 0, (f & CUT_TOP) > 0
    side = left | right
    edges = "ul" in rows and "ur" in rows
    contact = ~(hidden | bottom)
    rule = {
        "u": ~side if edges else np.ones(f.size, dtype=bool),
        "v": contact,
        "h": ~(bottom | top | hidden),
        "vt": (bottom | hidden) & ~top,
        "w": ~side & ~contact,
        "ul": right & ~left,
        "ur": left & ~right,
    }
    unknown = [r for r in rows if r not in rule]
    if unknown:
        raise InputDataError(f"rows: unknown measurement rows {unknown}, expected names of {tuple(rule)}")
    return np.stack([rule[r] for r in rows], axis=1) if len(rows) else np.zeros((f.size, 0), bool)


def depth_observed(valid: NDArray[np.bool_], rows: Sequence[str]) -> NDArray[np.bool_]:
    """Per observation: at least one valid row carries depth (:data:`DEPTH_ROWS`)."""
    cols = [i for i, r in enumerate(rows) if r in DEPTH_ROWS]
    return valid[:, cols].any(axis=1) if cols else np.zeros(valid.shape[0], dtype=bool)


def cue_labels(valid: NDArray[np.bool_], rows: Sequence[str]) -> NDArray[np.object_]:
    """The cues that entered each observation's update, as ``tracks.csv`` writes them.

    ``contact``, ``height``, ``top``, ``width``, ``edge`` (in this order) joined by ``+``; the
    centre column is not named (``edge`` replaces it when a side is cut).
    """
    out = np.empty(valid.shape[0], dtype=object)
    for i in range(valid.shape[0]):
        names = {_ROW_CUE[r] for r, ok in zip(rows, valid[i], strict=True) if ok and r in _ROW_CUE}
        out[i] = "+".join(c for c in _CUE_ORDER if c in names)
    return out


def truncated_labels(flags: ArrayLike) -> NDArray[np.object_]:
    """The image borders that cut each box: ``left``, ``right``, ``top``, ``bottom`` joined by ``+``.

    Empty for a box inside the image.
    """
    f = np.asarray(flags, dtype=np.int64).reshape(-1)
    sides = ((CUT_LEFT, "left"), (CUT_RIGHT, "right"), (CUT_TOP, "top"), (CUT_BOTTOM, "bottom"))
    out = np.empty(f.size, dtype=object)
    for i, v in enumerate(f):
        out[i] = "+".join(name for bit, name in sides if v & bit)
    return out
