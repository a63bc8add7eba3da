"""Ground truth of a drive, from KITTI labels or a documented CSV: what ``evaluate`` scores against.

A :class:`GroundTruth` is one table, one row per (frame, object), with the true position of each
object at one or more **reference points** (camera frame of the run's camera, m):

``nearest``
    the footprint point nearest the camera (the closest point of the 3-D box's ground rectangle;
    DESIGN.md §7's headline reference: what LiDAR and radar measure, what braking needs);
``near``
    the midpoint of the footprint edge nearest the camera;
``center``
    the bottom centre of the 3-D box;
``low``
    the footprint corner of smallest depth (the one the 2-D box's bottom row shows);
``given``
    the point a user's truth file gives (:func:`read_truth_csv`).

(:data:`frontal3d.eval.metrics.REFERENCES` lists the first four.) The first reference of
:attr:`GroundTruth.references` is the headline one. A ``scored`` column says which rows are
scored; boxes (``box_x1_px`` ... ``box_y2_px``, px of the run's frames) are optional and serve
two jobs: matching the run's tracks to objects by IoU, and, as :meth:`GroundTruth.tracked_boxes`,
a detection source beside the detector (``--boxes truth``).

The truth CSV (:func:`read_truth_csv`), header required, one row per frame and object::

    frame,object_id,class,z_m,x_m[,x1_px,y1_px,x2_px,y2_px]
    0,3,car,23.41,-2.05,410.0,160.2,470.9,205.5

``z_m``/``x_m``: longitudinal and lateral position of the object's reference point (m; camera
frame of the camera the frames come from: x right, z forward), the point your truth measures (a
LiDAR cluster's nearest point, a radar return...). ``frame`` is the frame index of the source.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from frontal3d.errors import InputDataError
from frontal3d.eval.metrics import REFERENCES
from frontal3d.io.files import read_csv_table
from frontal3d.perception.tracked_boxes import TrackedBoxes

__all__ = [
    "BOX_COLUMNS",
    "KITTI_SCORED_CLASSES",
    "KITTI_BOX_CLASSES",
    "KITTI_MAX_OCCLUDED",
    "KITTI_DONTCARE_NEAREST_M",
    "kitti_dontcare_regions",
    "KITTI_TYPES",
    "KITTI_CLASS_NAMES",
    "GroundTruth",
    "kitti_types_for",
    "kitti_scored_mask",
    "kitti_truth",
    "read_truth_csv",
    "TRUTH_CSV_COLUMNS",
]

#: Box columns of a truth table (px).
BOX_COLUMNS: tuple[str, ...] = ("box_x1_px", "box_y1_px", "box_x2_px", "box_y2_px")
#: KITTI label types scored.
KITTI_SCORED_CLASSES: tuple[str, ...] = ("Car", "Van")
#: KITTI label types whose boxes the truth-box source feeds (the vehicles a detector reports).
KITTI_BOX_CLASSES: tuple[str, ...] = ("Car", "Van", "Truck")
#: The KITTI label types a detector's class stands for: COCO name -> (types scored, types whose
#: boxes take part, e.g. as truth boxes fed, or so that a track on them is not unmatched).
#: ``car``, ``bus`` and ``truck`` (the vehicles) score Car and Van as before; KITTI has no motorcycle.
KITTI_TYPES: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "car": (KITTI_SCORED_CLASSES, KITTI_BOX_CLASSES),
    "bus": (KITTI_SCORED_CLASSES, KITTI_BOX_CLASSES),
    "truck": (KITTI_SCORED_CLASSES, KITTI_BOX_CLASSES),
    "person": (("Pedestrian",), ("Pedestrian", "Person_sitting")),
    "bicycle": (("Cyclist",), ("Cyclist",)),
}
#: The class names (the detector's, selecting the size prior) the truth gives KITTI types other
#: than the vehicles, which keep their own (``car``, ``van``, ``truck``).
KITTI_CLASS_NAMES: dict[str, str] = {"Pedestrian": "person", "Person_sitting": "person", "Cyclist": "bicycle"}
#: Largest KITTI occlusion level scored (0 fully visible, 1 partly occluded, 2 largely occluded).
KITTI_MAX_OCCLUDED = 1
#: Required columns of the truth CSV (boxes optional).
TRUTH_CSV_COLUMNS: tuple[str, ...] = ("frame", "object_id", "class", "z_m", "x_m")


@dataclass(frozen=True, eq=False)
class GroundTruth:
    """The truth of one drive (see the module docstring).

    Attributes
    ----------
    table : pandas.DataFrame
        Columns ``frame, track_id, class, scored``, ``z_<ref>_m, x_<ref>_m`` for each of
        ``references``, and :data:`BOX_COLUMNS` (NaN where a row has no box).
    references : tuple of str
        Reference points present, headline first.
    selection : str
        Which rows are scored, in words (written into metrics.json).
    source : str
        Where the truth came from.
    ignore_regions : pandas.DataFrame or None
        Regions where a track box that matches no scored row is neither right nor wrong (KITTI's
        ``DontCare`` regions, :func:`kitti_dontcare_regions`): columns ``frame`` and
        :data:`BOX_COLUMNS` (px of the run's frames); None: none.
    """

    table: pd.DataFrame
    references: tuple[str, ...]
    selection: str
    source: str
    ignore_regions: pd.DataFrame | None = None

    def __post_init__(self) -> None:
        need = ["frame", "track_id", "class", "scored", *BOX_COLUMNS]
        need += [f"{a}_{r}_m" for r in self.references for a in ("z", "x")]
        missing = [c for c in need if c not in self.table.columns]
        if missing or not self.references:
            raise InputDataError(f"GroundTruth: missing columns {missing} (references {self.references})")

    @property
    def has_boxes(self) -> bool:
        """Whether every scored row has a finite box (then tracks are matched by IoU)."""
        b = self.table.loc[self.table["scored"].to_numpy(bool), list(BOX_COLUMNS)].to_numpy(float)
        return bool(np.isfinite(b).all()) and len(self.table) > 0

    @property
    def truth_columns(self) -> tuple[str, ...]:
        """``z_<ref>_m, x_<ref>_m`` of every reference."""
        return tuple(f"{a}_{r}_m" for r in self.references for a in ("z", "x"))

    def tracked_boxes(self, *, classes: Iterable[str] | None = None) -> TrackedBoxes:
        """The rows with a box in the image, as a detection source (ids are the truth's object ids).

        Parameters
        ----------
        classes : iterable of str, optional, keyword-only
            Keep these classes only (lower-case names); default all rows with a box.
        """
        t = self.table
        b = t[list(BOX_COLUMNS)].to_numpy(float)
        with np.errstate(invalid="ignore"):  # no box, or one clipped to nothing: nothing to see
            keep = np.isfinite(b).all(axis=1) & (b[:, 2] > b[:, 0]) & (b[:, 3] > b[:, 1])
        if classes is not None:
            keep &= t["class"].isin([c.lower() for c in classes]).to_numpy()
        g = t[keep]
        if not len(g):
            raise InputDataError(f"{self.source}: no truth rows with boxes to feed as detections")
        box = g[list(BOX_COLUMNS)].to_numpy(float)
        ids = g["track_id"].to_numpy()
        return TrackedBoxes(g["frame"].to_numpy(), ids, box, tuple(g["class"]), None, "truth")

    def scored_rows(self) -> pd.DataFrame:
        """The scored rows."""
        return self.table[self.table["scored"].to_numpy(bool)]


def kitti_types_for(classes: Iterable[str]) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """The KITTI label types scored, and those whose boxes take part, for a detector's classes.

    Parameters
    ----------
    classes : iterable of str
        COCO class names (:data:`KITTI_TYPES`: the vehicles score Car and Van, ``person``
        Pedestrian, ``bicycle`` Cyclist).

    Returns
    -------
    (tuple of str, tuple of str)
        Scored types and box types, each once, in :data:`KITTI_TYPES` order.

    Raises
    ------
    InputDataError
        When none of the classes has a KITTI label type.
    """
    names = [str(c).lower() for c in classes]
    scored = [t for c in names if c in KITTI_TYPES for t in KITTI_TYPES[c][0]]
    boxes = [t for c in names if c in KITTI_TYPES for t in KITTI_TYPES[c][1]]
    if not scored:
        raise InputDataError(
            f"classes {names}: no KITTI label type to score them against; KITTI labels "
            + ", ".join(f"{c} as {'/'.join(t[0])}" for c, t in KITTI_TYPES.items())
            + " (it has no motorcycle type)"
        )
    return tuple(dict.fromkeys(scored)), tuple(dict.fromkeys(boxes))


#: The nearest depth (m) assumed for a KITTI ``DontCare`` region when moving it to another camera.
KITTI_DONTCARE_NEAREST_M = 10.0


def kitti_scored_mask(gt: pd.DataFrame, *, types: Sequence[str] = KITTI_SCORED_CLASSES) -> np.ndarray:
    """Rows of a :func:`frontal3d.io.kitti.ground_truth` table that are scored.

    ``types`` (default :data:`KITTI_SCORED_CLASSES`), ``occluded <= KITTI_MAX_OCCLUDED``, 2-D box
    not clipped.
    """
    visible = gt["occluded"].to_numpy() <= KITTI_MAX_OCCLUDED
    return gt["type"].isin(list(types)).to_numpy() & visible & ~gt["box2d_clipped"].to_numpy(bool)


def kitti_truth(seq: object, *, classes: Iterable[str] | None = None) -> GroundTruth:
    """The truth of a KITTI tracking sequence with labels, in its camera's frame and pixels.

    Scored: the label types of ``classes`` (:func:`kitti_types_for`; default the vehicles,
    :data:`KITTI_SCORED_CLASSES`) with ``occluded <= KITTI_MAX_OCCLUDED`` and a 2-D box not
    clipped by the image border. Boxes: the hand-drawn label boxes moved to the sequence's camera
    (:func:`frontal3d.io.kitti.ground_truth`), for every label of the box types (default
    :data:`KITTI_BOX_CLASSES`). The ``class`` column is the lower-cased type for the vehicles
    (``car``, ``van``, ``truck``) and the detector's name for the others (:data:`KITTI_CLASS_NAMES`:
    Pedestrian -> ``person``, Cyclist -> ``bicycle``), which selects the estimator's size prior.

    Parameters
    ----------
    seq : frontal3d.io.kitti.KittiSequence
        With labels.
    classes : iterable of str, optional, keyword-only
        The detector's class names (COCO), e.g. ``("person", "bicycle")``; default the vehicles.
    """
    from frontal3d.io.kitti import BOX2D_XYXY_COLUMNS, ground_truth

    scored_types, box_types = (
        (KITTI_SCORED_CLASSES, KITTI_BOX_CLASSES) if classes is None else kitti_types_for(classes)
    )
    gt = ground_truth(seq, classes=tuple(dict.fromkeys((*scored_types, *box_types))))  # type: ignore[arg-type]
    refs = tuple(r for r in REFERENCES if f"z_{r}_m" in gt.columns)
    scored = kitti_scored_mask(gt, types=scored_types)
    kind = gt["type"].to_numpy()
    names = np.array([KITTI_CLASS_NAMES.get(t, t.lower()) for t in kind], dtype=object)
    table = pd.DataFrame({
        "frame": gt["frame"].to_numpy(np.int64), "track_id": gt["track_id"].to_numpy(np.int64),
        "class": names, "type": kind, "scored": scored,
        **{c: gt[c].to_numpy(float) for r in refs for c in (f"z_{r}_m", f"x_{r}_m")},
        **dict(zip(BOX_COLUMNS, gt[list(BOX2D_XYXY_COLUMNS)].to_numpy(float).T, strict=True)),
    })  # fmt: skip
    selection = (f"type in {list(scored_types)}, occluded <= {KITTI_MAX_OCCLUDED}, 2-D label box not "
                 "clipped by the image border (box2d_clipped False)")  # fmt: skip
    root = getattr(seq, "root", Path("."))
    calib = getattr(seq, "calib_path", None)
    name = root.name if calib is None else f"{root.name}/{calib.stem}"
    camera = getattr(seq, "camera", "?")
    return GroundTruth(table, refs, selection, f"KITTI labels of {name}, camera {camera}",
                       ignore_regions=kitti_dontcare_regions(seq))  # fmt: skip


def kitti_dontcare_regions(seq: object, *, nearest_m: float = KITTI_DONTCARE_NEAREST_M) -> pd.DataFrame:
    """KITTI's ``DontCare`` regions in the sequence's camera and pixels.

    The regions are drawn in ``image_02``; a point at depth ``z`` moves to camera ``c`` by the
    disparity ``(P2[0,3] - Pc[0,3]) / z`` (full-resolution px), and the regions have no depth. Each
    is therefore widened toward that shift by the disparity at ``nearest_m`` (so it covers its
    content at any depth from ``nearest_m`` on), then scaled to the images on disk.

    Parameters
    ----------
    seq : frontal3d.io.kitti.KittiSequence
        With labels (none: an empty table).
    nearest_m : float, keyword-only
        The nearest depth assumed for a region (m).

    Returns
    -------
    pandas.DataFrame
        ``frame`` and :data:`BOX_COLUMNS` (px), one row per region.
    """
    from frontal3d.io.kitti import select_labels

    labels = getattr(seq, "labels", None)
    if labels is None or not len(labels):
        return pd.DataFrame({"frame": np.zeros(0, np.int64), **{c: np.zeros(0) for c in BOX_COLUMNS}})
    dc = select_labels(labels, classes=(), include_dontcare=True)
    scale = float(getattr(seq, "scale", 1.0))
    P = seq.calib.P  # type: ignore[attr-defined]
    shift = (P[2][0, 3] - P[int(seq.camera)][0, 3]) / nearest_m  # type: ignore[attr-defined]
    xyxy = dc[["x1", "y1", "x2", "y2"]].to_numpy(np.float64).reshape(-1, 4).copy()
    if shift > 0:  # the content moves left in camera c
        xyxy[:, 0] -= shift
    else:
        xyxy[:, 2] -= shift
    xyxy *= scale
    return pd.DataFrame({"frame": dc["frame"].to_numpy(np.int64),
                         **dict(zip(BOX_COLUMNS, xyxy.T, strict=True))})  # fmt: skip


def read_truth_csv(path: str | Path, *, classes: Sequence[str] | None = None) -> GroundTruth:
    """Read a truth CSV (see the module docstring); every row is scored.

    Parameters
    ----------
    path : path
    classes : sequence of str, optional, keyword-only
        Score only these classes (lower-case); default every row.

    Raises
    ------
    InputDataError
        A missing or unreadable file, missing columns, non-numeric or non-finite positions, an
        object twice in a frame, boxes given for some rows only.
    """
    p = Path(path)
    df = read_csv_table(p, what="truth CSV")
    missing = [c for c in TRUTH_CSV_COLUMNS if c not in df.columns]
    if missing:
        raise InputDataError(
            f"{p}: missing column(s) {missing}; expected {','.join(TRUTH_CSV_COLUMNS)}"
            "[,x1_px,y1_px,x2_px,y2_px] (docs/evaluation.md)"
        )
    src_box = ("x1_px", "y1_px", "x2_px", "y2_px")
    have_box = [c for c in src_box if c in df.columns]
    if have_box and len(have_box) != 4:
        raise InputDataError(f"{p}: give all four box columns {list(src_box)} or none, got {have_box}")
    try:
        z = df["z_m"].to_numpy(np.float64)
        x = df["x_m"].to_numpy(np.float64)
        frame = df["frame"].to_numpy(np.float64)
        oid = df["object_id"].to_numpy(np.float64)
        box = df[list(src_box)].to_numpy(np.float64) if have_box else np.full((len(df), 4), np.nan)
    except (TypeError, ValueError) as exc:
        raise InputDataError(f"{p}: frame, object_id, z_m, x_m and the box must be numbers ({exc})") from None
    bad = ~(np.isfinite(z) & np.isfinite(x) & np.isfinite(frame) & np.isfinite(oid)) | (z <= 0)
    bad |= (frame != np.round(frame)) | (oid != np.round(oid)) | (frame < 0)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise InputDataError(
            f"{p}, data row {i + 1}: expected integer frame >= 0 and object_id, finite x_m and z_m > 0, got "
            f"{df.iloc[i][list(TRUTH_CSV_COLUMNS)].tolist()}"
        )
    if have_box:
        nb = ~np.isfinite(box).all(axis=1) | (box[:, 2] <= box[:, 0]) | (box[:, 3] <= box[:, 1])
        if nb.any():
            i = int(np.flatnonzero(nb)[0])
            raise InputDataError(f"{p}, data row {i + 1}: box {box[i].tolist()} is not x1 < x2, y1 < y2 (px)")
    key = pd.DataFrame({"f": frame, "o": oid})
    dup = key.duplicated()
    if dup.any():
        i = int(np.flatnonzero(dup.to_numpy())[0])
        raise InputDataError(f"{p}: object {int(oid[i])} appears twice in frame {int(frame[i])}")
    cls = df["class"].astype(str).str.lower().to_numpy()
    scored = np.ones(len(df), dtype=bool) if classes is None else np.isin(cls, [c.lower() for c in classes])
    table = pd.DataFrame({
        "frame": frame.astype(np.int64), "track_id": oid.astype(np.int64), "class": cls, "scored": scored,
        "z_given_m": z, "x_given_m": x, **dict(zip(BOX_COLUMNS, box.T, strict=True)),
    }).sort_values(["frame", "track_id"], kind="stable").reset_index(drop=True)  # fmt: skip
    what = "every row" if classes is None else f"rows of class {list(classes)}"
    return GroundTruth(table, ("given",), f"{what} of {p.name}", str(p))
