"""Tracking quality of a run from maintained libraries: CLEAR MOT (MOTA, MOTP), identity (IDF1) and HOTA.

The counts and the metrics are those of `py-motmetrics <https://github.com/cheind/py-motmetrics>`_
(``motmetrics``, a dependency; the same definitions as the MOTChallenge devkit), not counted here:
per frame the run's tracks (the rows of ``tracks.csv``, with their boxes) and the truth's boxes go
into a ``motmetrics.MOTAccumulator`` with the distance ``1 - IoU`` (pairs under the IoU gate cannot
match), and ``motmetrics.metrics`` computes the rest. HOTA (with its detection and association
parts DetA, AssA) is TrackEval's (``trackeval.metrics.HOTA``, the benchmark's reference code) on
the same frames with their IoU as the similarity, averaged over its IoU thresholds 0.05..0.95, when
``trackeval`` is installed (below).

What is scored: the truth rows ``scored`` (the labels the distance metrics score: on KITTI the
Car and Van labels with ``occluded <= 1`` and a box not clipped). The other truth boxes (trucks,
occluded and clipped vehicles...) are *ignored*, as the KITTI devkit ignores them: a track box
that matches none of the scored boxes but covers one of those (IoU at the gate or above) is left
out of that frame (neither a true nor a false positive; counted in ``n_ignored``). Likewise a
track box that matches none of the scored boxes and lies at least half inside an ignored region
(``ignore_regions``: KITTI's ``DontCare`` regions, moved to the run's camera by
:func:`frontal3d.eval.truth.kitti_dontcare_regions`) is left out (``n_ignored_regions``), as the
KITTI devkit does. HOTA is computed on the frames so pruned.

HOTA needs TrackEval installed without its dependencies, ``pip install --no-deps 'trackeval>=1.3,<2'``
(its other requirements, numpy and scipy, are this project's): ``motmetrics`` 1.4.0 (the registry's
latest) has no HOTA, and TrackEval declares ``opencv-python``, which pip would install into the
same ``cv2`` folder as this project's ``opencv-contrib-python-headless`` and so replace it (the
Median-flow tracker is in the contrib build only). Without it :attr:`TrackingMetrics.hota` is None
and the reports say how to get it.
"""

from __future__ import annotations

import contextlib
import io
import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import pandas as pd

from frontal3d.errors import InputDataError
from frontal3d.eval.metrics import json_float

__all__ = ["MOT_LIBRARY", "HOTA_LIBRARY", "HOTA_INSTALL", "TrackingMetrics", "tracking_metrics"]

#: The library the CLEAR and identity metrics come from (its distribution name).
MOT_LIBRARY = "motmetrics"
#: The library HOTA comes from (optional; :data:`HOTA_INSTALL`).
HOTA_LIBRARY = "trackeval"
#: How to install it (without its opencv-python requirement: the module docstring says why).
HOTA_INSTALL = "pip install --no-deps 'trackeval>=1.3,<2'"
_BOX = ("box_x1_px", "box_y1_px", "box_x2_px", "box_y2_px")
#: motmetrics' metric names -> ours.
_NAMES = {
    "mota": "mota", "motp": "motp", "idf1": "idf1", "idp": "idp", "idr": "idr", "precision": "precision",
    "recall": "recall", "num_objects": "n_truth", "num_predictions": "n_predictions",
    "num_matches": "n_matches", "num_false_positives": "n_false_positives", "num_misses": "n_misses",
    "num_switches": "n_id_switches", "num_fragmentations": "n_fragmentations",
    "num_unique_objects": "n_truth_objects", "mostly_tracked": "mostly_tracked",
    "partially_tracked": "partially_tracked", "mostly_lost": "mostly_lost",
}  # fmt: skip


@dataclass(frozen=True)
class TrackingMetrics:
    """The tracking quality of a run (the module docstring says how it is computed).

    Attributes
    ----------
    mota : float
        Multiple object tracking accuracy ``1 - (misses + false positives + id switches) / truth``
        (at most 1; negative when the errors outnumber the truth).
    motp : float
        Mean ``1 - IoU`` of the matched pairs (motmetrics' MOTP, a distance: 0 is perfect); the
        MOTChallenge's overlap form is ``1 - motp``.
    idf1, idp, idr : float
        Identity F1, precision and recall (the share of boxes matched to the right identity).
    precision, recall : float
        Of the track boxes (matched / predicted) and of the truth boxes (matched / truth).
    n_truth, n_predictions, n_matches, n_false_positives, n_misses, n_id_switches, n_fragmentations : int
        Scored truth boxes, track boxes scored, matches, false positives, misses, identity switches,
        fragmentations (a tracked truth object lost and found again).
    n_truth_objects, mostly_tracked, partially_tracked, mostly_lost : int
        Scored truth objects, those tracked over >= 80 % of their life, 20-80 %, < 20 %.
    n_ignored : int
        Track boxes left out because they cover an unscored truth box.
    n_ignored_regions : int
        Track boxes left out because they lie in an ignored region (KITTI's ``DontCare``).
    iou_gate : float
        Smallest IoU of a match (CLEAR and identity metrics; HOTA integrates over its thresholds).
    library : str
        ``"motmetrics <version>"``, with ``", trackeval <version>"`` when HOTA was computed.
    hota, deta, assa : float or None
        HOTA and its detection and association accuracy (TrackEval, the mean over the IoU
        thresholds 0.05..0.95); NaN without truth boxes (as MOTA); None when ``trackeval`` is not
        installed.
    """

    mota: float
    motp: float
    idf1: float
    idp: float
    idr: float
    precision: float
    recall: float
    n_truth: int
    n_predictions: int
    n_matches: int
    n_false_positives: int
    n_misses: int
    n_id_switches: int
    n_fragmentations: int
    n_truth_objects: int
    mostly_tracked: int
    partially_tracked: int
    mostly_lost: int
    n_ignored: int
    n_ignored_regions: int
    iou_gate: float
    library: str
    hota: float | None = None
    deta: float | None = None
    assa: float | None = None

    def to_dict(self) -> dict[str, Any]:
        """As JSON values (NaN and a HOTA not computed as None)."""
        return {k: json_float(v) if isinstance(v, float) else v for k, v in asdict(self).items()}


def _library() -> Any:
    try:
        import motmetrics
    except ImportError:  # a dependency of the project; only a broken install lacks it
        raise InputDataError("the tracking metrics need motmetrics: pip install 'motmetrics>=1.4'") from None
    return motmetrics


def _hota_library() -> Any | None:
    """``trackeval``, or None when it is not installed (its import prints about a missing extra)."""
    try:
        with contextlib.redirect_stdout(io.StringIO()):
            import trackeval
    except ImportError:
        return None
    return trackeval


def _hota(
    frames: list[tuple[np.ndarray, np.ndarray, np.ndarray]], trackeval: Any
) -> tuple[float, float, float]:
    """HOTA, DetA, AssA of per-frame ``(truth ids, track ids, IoU matrix)`` (TrackEval's HOTA)."""
    gt_ids = np.unique(np.concatenate([f[0] for f in frames])) if frames else np.zeros(0, np.int64)
    tr_ids = np.unique(np.concatenate([f[1] for f in frames])) if frames else np.zeros(0, np.int64)
    data = {  # TrackEval's sequence data: ids numbered 0..n-1, one array per frame
        "gt_ids": [np.searchsorted(gt_ids, f[0]) for f in frames],
        "tracker_ids": [np.searchsorted(tr_ids, f[1]) for f in frames],
        "similarity_scores": [f[2] for f in frames],
        "num_gt_ids": int(gt_ids.size), "num_tracker_ids": int(tr_ids.size),
        "num_gt_dets": int(sum(f[0].size for f in frames)),
        "num_tracker_dets": int(sum(f[1].size for f in frames)),
        "num_timesteps": len(frames),
    }  # fmt: skip
    if data["num_gt_dets"] == 0:  # nothing to score: undefined, as MOTA is
        return math.nan, math.nan, math.nan
    res = trackeval.metrics.HOTA().eval_sequence(data)
    return tuple(float(np.mean(res[k])) for k in ("HOTA", "DetA", "AssA"))  # type: ignore[return-value]


def _covered(boxes: np.ndarray, regions: np.ndarray) -> np.ndarray:
    """Per box (N, 4 xyxy px), the largest share of its area inside one of ``regions`` (R, 4)."""
    if not len(boxes) or not len(regions):
        return np.zeros(len(boxes))
    b, r = boxes[:, None, :], regions[None, :, :]
    w = np.clip(np.minimum(b[..., 2], r[..., 2]) - np.maximum(b[..., 0], r[..., 0]), 0, None)
    h = np.clip(np.minimum(b[..., 3], r[..., 3]) - np.maximum(b[..., 1], r[..., 1]), 0, None)
    area = np.maximum((boxes[:, 2] - boxes[:, 0]) * (boxes[:, 3] - boxes[:, 1]), 1e-12)
    return (w * h).max(axis=1) / area


def tracking_metrics(
    tracks: pd.DataFrame, truth: pd.DataFrame, *, scored: np.ndarray, iou_gate: float = 0.5,
    ignore_regions: pd.DataFrame | None = None, region_overlap: float = 0.5,
) -> TrackingMetrics:  # fmt: skip
    """Score a run's 2-D tracks against the truth's boxes with ``motmetrics``.

    Parameters
    ----------
    tracks : pandas.DataFrame
        The run's rows: ``frame, track_id`` and ``box_x1_px..box_y2_px`` (px; rows without a
        finite box are left out), e.g. ``tracks.csv`` or the recorder's table.
    truth : pandas.DataFrame
        ``frame, track_id`` and the same box columns (rows without a box are left out).
    scored : numpy.ndarray of bool, shape (len(truth),)
        Which truth rows are scored; the others are ignored (module docstring).
    iou_gate : float, keyword-only
        Smallest IoU of a match (0.5, the MOTChallenge's and KITTI's).
    ignore_regions : pandas.DataFrame, optional, keyword-only
        ``frame`` and the box columns: regions (KITTI's ``DontCare``) where a track box that
        matches no scored truth box is ignored when at least ``region_overlap`` of its area lies
        in one region (the KITTI devkit's rule); counted in ``n_ignored_regions``.
    region_overlap : float, keyword-only
        That share (0.5, KITTI's).

    Returns
    -------
    TrackingMetrics

    Raises
    ------
    InputDataError
        Missing columns, or ``scored`` of the wrong length.
    """
    from frontal3d.perception.association import associate_iou, iou_matrix

    mm = _library()
    regions = ignore_regions if ignore_regions is not None else pd.DataFrame(columns=["frame", *_BOX])
    for name, df in (("tracks", tracks), ("truth", truth), ("ignore_regions", regions)):
        need = ("frame", *_BOX) if name == "ignore_regions" else ("frame", "track_id", *_BOX)
        missing = [c for c in need if c not in df.columns]
        if missing:
            raise InputDataError(f"tracking metrics: {name} lacks columns {missing}")
    sc = np.asarray(scored, dtype=bool).reshape(-1)
    if sc.shape != (len(truth),):
        raise InputDataError(f"tracking metrics: {sc.size} scored flags for {len(truth)} truth rows")
    box = list(_BOX)
    tr = tracks[np.isfinite(tracks[box].to_numpy(float)).all(axis=1)]
    has_box = np.isfinite(truth[box].to_numpy(float)).all(axis=1)
    gt = truth[has_box].assign(_scored=sc[has_box])
    acc = mm.MOTAccumulator(auto_id=False)
    frames: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
    by_frame = {int(f): g for f, g in gt.groupby("frame")}
    empty = gt.iloc[:0]
    region_by_frame = {int(f): r[list(_BOX)].to_numpy(float) for f, r in regions.groupby("frame")}
    n_ignored = n_regions = 0
    for f in sorted(set(by_frame) | {int(f) for f in tr["frame"].unique()}):
        g = by_frame.get(f, empty)
        h = tr[tr["frame"] == f]
        gs, gi = g[g["_scored"].to_numpy(bool)], g[~g["_scored"].to_numpy(bool)]
        hb = h[box].to_numpy(float)
        if len(gi) and len(h):
            free = associate_iou(hb, gs[box].to_numpy(float), iou_gate=iou_gate).unmatched_tracks
            drop = free[iou_matrix(hb[free], gi[box].to_numpy(float)).max(axis=1) >= iou_gate]
            if drop.size:
                n_ignored += int(drop.size)
                keep = np.setdiff1d(np.arange(len(h)), drop)
                h, hb = h.iloc[keep], hb[keep]
        rb = region_by_frame.get(f)
        if rb is not None and len(h):
            free = associate_iou(hb, gs[box].to_numpy(float), iou_gate=iou_gate).unmatched_tracks
            drop = free[_covered(hb[free], rb) >= region_overlap]
            if drop.size:
                n_regions += int(drop.size)
                keep = np.setdiff1d(np.arange(len(h)), drop)
                h, hb = h.iloc[keep], hb[keep]
        iou = iou_matrix(gs[box].to_numpy(float), hb).reshape(len(gs), len(h))
        dist = np.where(iou >= iou_gate, 1.0 - iou, np.nan)
        g_ids, h_ids = gs["track_id"].to_numpy(np.int64), h["track_id"].to_numpy(np.int64)
        acc.update(g_ids, h_ids, dist, frameid=f)
        frames.append((g_ids, h_ids, iou))
    summary = mm.metrics.create().compute(acc, metrics=list(_NAMES), name="run")
    row = summary.iloc[0]
    vals = {ours: row[theirs] for theirs, ours in _NAMES.items()}
    floats = ("mota", "motp", "idf1", "idp", "idr", "precision", "recall")
    library = f"{MOT_LIBRARY} {mm.__version__}"
    te = _hota_library()
    hota = deta = assa = None
    if te is not None:
        hota, deta, assa = _hota(frames, te)
        library += f", {HOTA_LIBRARY} {te.__version__}"
    return TrackingMetrics(
        **{k: float(v) for k, v in vals.items() if k in floats},
        **{k: int(v) for k, v in vals.items() if k not in floats},
        n_ignored=n_ignored, n_ignored_regions=n_regions, iou_gate=float(iou_gate), library=library,
        hota=hota, deta=deta, assa=assa,
    )  # fmt: skip
