"""Scoring and report of the synthetic-drive demo (``frontal3d demo``) against its exact truth.

Inputs are plain tables, so this module knows nothing of how the drive was simulated:

* **estimates** (one table per filter): ``frame, t_s, track_id, z_long_m, x_lat_m, std_z_m,
  std_x_m, box_x1_px, box_y1_px, box_x2_px, box_y2_px`` -- the rows the estimation stage wrote,
  with the observed 2-D box of the track;
* **truth**: one row per frame and vehicle in the image: ``frame, t_s, track_id`` (the vehicle
  id), ``type``, the contact point ``x_near_m, z_near_m`` (midpoint of the footprint edge nearest
  the camera), the footprint centre ``x_center_m, z_center_m``, the projected 3-D box
  ``box_x1_px..box_y2_px`` clipped to the image, ``box_clipped`` and ``visible_fraction``.

Each estimated track is matched per frame to a vehicle by the IoU of its observed box with the
vehicle's projected box (Hungarian, IoU >= :data:`MATCH_IOU`; every vehicle in the image takes
part, so a track on an unscored vehicle is ignored rather than counted). Scored vehicles
(:data:`SELECTION`): at least half of the silhouette visible, box not clipped by the image border,
true depth below 100 m. Metrics per range bin are those of :mod:`frontal3d.eval.metrics`, and
``metrics.json`` has the keys of ``frontal3d evaluate``'s (plus a ``"demo"`` block).
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd

from frontal3d.errors import InputDataError
from frontal3d.eval.matching import match_by_iou
from frontal3d.eval.metrics import TRUTH_COLUMNS, BinnedMetrics, binned_metrics, score_references

if TYPE_CHECKING:
    from rich.table import Table

__all__ = [
    "MATCH_IOU",
    "MIN_VISIBLE_FRACTION",
    "MAX_DEPTH_M",
    "SELECTION",
    "BOX_COLUMNS",
    "scored_truth_mask",
    "match_estimates",
    "score_filter",
    "FilterScore",
    "demo_metrics_doc",
    "demo_table",
    "write_demo_report",
]

#: IoU gate of the track-to-vehicle matching.
MATCH_IOU = 0.5
#: Smallest visible fraction of a scored vehicle's silhouette.
MIN_VISIBLE_FRACTION = 0.5
#: Scored vehicles are closer than this (m): the last range bin ends there.
MAX_DEPTH_M = 100.0
#: The selection of scored vehicles, as written into metrics.json.
SELECTION = (
    f"visible_fraction >= {MIN_VISIBLE_FRACTION} (occlusion by vehicles and trees), projected 3-D box "
    f"not clipped by the image border, 0 < z_near_m < {MAX_DEPTH_M:g}"
)
BOX_COLUMNS = ("box_x1_px", "box_y1_px", "box_x2_px", "box_y2_px")


def scored_truth_mask(truth: pd.DataFrame) -> np.ndarray:
    """Rows of the truth table that are scored (:data:`SELECTION`)."""
    z = truth["z_near_m"].to_numpy(float)
    return (
        (truth["visible_fraction"].to_numpy(float) >= MIN_VISIBLE_FRACTION)
        & ~truth["box_clipped"].to_numpy(bool)
        & (z > 0)
        & (z < MAX_DEPTH_M)
    )


def match_estimates(tracks: pd.DataFrame, truth: pd.DataFrame) -> tuple[pd.DataFrame, dict[str, int]]:
    """Which vehicle each observed track is, per frame.

    Parameters
    ----------
    tracks : pandas.DataFrame
        Columns ``frame, track_id`` and :data:`BOX_COLUMNS` (the observed box), one row per track
        and frame.
    truth : pandas.DataFrame
        The truth table (module docstring), every vehicle in the image.

    Returns
    -------
    (pandas.DataFrame, dict)
        Rows ``frame, track_id, gt_track_id`` and the truth columns (near-edge midpoint, footprint
        centre, lowest corner: ``z_near_m, x_near_m, z_center_m, x_center_m, z_low_m, x_low_m``) for the
        tracks matched to a scored vehicle, and counts ``n_observations, n_matched_scored,
        n_matched_unscored, n_unmatched, n_scored_labels, n_scored_labels_missed``.
    """
    return match_by_iou(tracks, truth, scored_truth_mask(truth), track_box_columns=BOX_COLUMNS,
                        truth_box_columns=BOX_COLUMNS, truth_columns=TRUTH_COLUMNS, iou_gate=MATCH_IOU)


class FilterScore:
    """One filter's estimates joined with their truth, and the binned metrics.

    Attributes
    ----------
    filter : str
    scored : pandas.DataFrame
        Estimates with ``gt_track_id`` and the truth columns; ``z_true_m``/``x_true_m`` are the
        near-edge midpoint.
    near, center, low : BinnedMetrics
        Against the near-edge midpoint, the footprint centre and the lowest footprint corner.
    n_estimates, n_reinit : int
    """

    def __init__(self, filter_name: str, scored: pd.DataFrame, near: BinnedMetrics, center: BinnedMetrics,
                 low: BinnedMetrics, n_estimates: int, n_reinit: int) -> None:
        self.filter = filter_name
        self.scored = scored
        self.near = near
        self.center = center
        self.low = low
        self.n_estimates = int(n_estimates)
        self.n_reinit = int(n_reinit)

    def per_vehicle(self) -> dict[int, BinnedMetrics]:
        """Binned metrics of each scored vehicle (near-edge reference)."""
        out = {}
        for vid, g in self.scored.groupby("gt_track_id"):
            out[int(vid)] = binned_metrics(g["z_long_m"], g["z_true_m"], g["x_lat_m"], g["x_true_m"])
        return out


def score_filter(filter_name: str, estimates: pd.DataFrame, matches: pd.DataFrame, *,
                 n_reinit: int = 0) -> FilterScore:
    """Join one filter's estimates with the matched truth and compute the binned metrics.

    Parameters
    ----------
    filter_name : str
    estimates : pandas.DataFrame
        Columns ``frame, t_s, track_id, z_long_m, x_lat_m`` (and optionally ``std_z_m``).
    matches : pandas.DataFrame
        From :func:`match_estimates`.
    n_reinit : int, keyword-only
        Re-initialisations the estimator reported.

    Returns
    -------
    FilterScore
    """
    j, m = score_references(estimates, matches)
    return FilterScore(filter_name, j, m["near"], m["center"], m["low"], len(estimates), n_reinit)


def demo_metrics_doc(
    scores: Mapping[str, FilterScore],
    *,
    matching: Mapping[str, int],
    sequence: str,
    boxes: str,
    cues: str,
    ego_motion: str,
    vertical_model: Mapping[str, Any],
    dt_s: float,
    estimator_config: Mapping[str, Any],
    demo: Mapping[str, Any],
    vehicle_names: Mapping[int, str] | None = None,
) -> dict[str, Any]:
    """The ``metrics.json`` document: the keys of ``frontal3d evaluate``'s, plus ``"demo"``.

    ``"demo"`` gets, besides what is passed, ``"per_vehicle"``: per filter and vehicle the overall
    metrics (near-edge reference).
    """
    per_vehicle: dict[str, dict[str, Any]] = {}
    for f, s in scores.items():
        per_vehicle[f] = {}
        for vid, b in s.per_vehicle().items():
            rec: dict[str, Any] = dict(b.overall.to_dict())
            if vehicle_names and vid in vehicle_names:
                rec["name"] = vehicle_names[vid]
            per_vehicle[f][str(vid)] = rec
    return {
        "sequence": sequence,
        "camera": 0,
        "boxes": boxes,
        "cues": cues,
        "selection": SELECTION,
        "truth_reference": "midpoint of the footprint edge nearest the camera (z_near_m, x_near_m)",
        "ego_motion": ego_motion,
        "vertical_model": dict(vertical_model),
        "dt_s": float(dt_s),
        "estimator_config": dict(estimator_config),
        "matching": dict(matching),
        "results": {f: s.near.to_dict() for f, s in scores.items()},
        "results_center": {f: s.center.to_dict() for f, s in scores.items()},
        "results_low_corner": {f: s.low.to_dict() for f, s in scores.items()},
        "counts": {f: {"n_estimates": s.n_estimates, "n_scored": len(s.scored), "n_reinit": s.n_reinit}
                   for f, s in scores.items()},
        "demo": {**dict(demo), "per_vehicle": per_vehicle},
    }


def _pct(v: float) -> str:
    return "-" if not np.isfinite(v) else f"{100 * v:.1f}"


def _m(v: float) -> str:
    return "-" if not np.isfinite(v) else f"{v:.2f}"


def demo_table(scores: Mapping[str, BinnedMetrics], *, title: str) -> Table:
    """A rich table of the binned errors that fits 80 columns.

    One row per non-empty range bin and ``overall``; per filter one cell with the longitudinal
    abs-rel (%) and the lateral MAE (m).
    """
    from rich.table import Table

    if not scores:
        raise InputDataError("demo_table: no filter results")
    table = Table(title=title, caption="cells: longitudinal abs-rel %  /  lateral MAE m")
    table.add_column("range m", justify="right")
    table.add_column("n", justify="right")
    for f in scores:
        table.add_column(f, justify="right")

    def cell(m: Any) -> str:
        return f"{_pct(m.long_abs_rel)} / {_m(m.lat_mae_m)}"

    first = next(iter(scores.values()))
    for i, ((lo, hi), m0) in enumerate(first.bins):
        if all(b.bins[i][1].n == 0 for b in scores.values()):
            continue
        table.add_row(f"{lo:g}-{hi:g}", str(m0.n), *(cell(b.bins[i][1]) for b in scores.values()))
    table.add_row("overall", str(first.overall.n), *(cell(b.overall) for b in scores.values()), style="bold")
    return table


def write_demo_report(
    doc: Mapping[str, Any],
    scores: Mapping[str, FilterScore],
    truth: pd.DataFrame,
    out_dir: str | Path,
    *,
    plots: bool = True,
    vehicle_names: Mapping[int, str] | None = None,
    label: str = "synthetic drive",
) -> dict[str, Path]:
    """Write ``metrics.json``, ``estimates.csv`` and the figures into ``out_dir``.

    Figures: ``error_vs_range.png`` (relative depth error and lateral error against true depth,
    every filter) and ``vs_truth/vehicle_NN.png`` (estimated and true longitudinal and lateral
    distance over time of each scored vehicle, every filter).

    Returns
    -------
    dict of str to pathlib.Path
    """
    from frontal3d.eval.plots import plot_error_vs_range, plot_track_estimates

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written: dict[str, Path] = {}
    p = out / "metrics.json"
    p.write_text(json.dumps(doc, indent=2, allow_nan=False) + "\n")
    written["metrics"] = p
    tables = [s.scored.assign(filter=f) for f, s in scores.items()]
    p = out / "estimates.csv"
    table = pd.concat(tables, ignore_index=True) if tables else pd.DataFrame()
    table.to_csv(p, index=False, float_format="%.6g")
    written["estimates"] = p
    if not plots:
        return written
    written["error_vs_range"] = plot_error_vs_range(
        {f: s.scored for f, s in scores.items()}, {f: s.near for f, s in scores.items()},
        out / "error_vs_range.png", title=f"error vs range: {label}")  # fmt: skip
    sm = scored_truth_mask(truth)
    for vid, tr in truth[sm].groupby("track_id"):
        ests = {}
        for f, s in scores.items():
            g = s.scored[s.scored["gt_track_id"] == vid]
            if len(g):
                ests[f] = g.sort_values("frame")
        if not ests:
            continue
        name = (vehicle_names or {}).get(int(vid), str(tr["type"].iloc[0]))
        written[f"vehicle_{int(vid)}"] = plot_track_estimates(
            _with_gaps(tr.sort_values("frame")), {f: _with_gaps(e) for f, e in ests.items()},
            out / "vs_truth" / f"vehicle_{int(vid):02d}.png", title=f"{label}: vehicle {int(vid)}, {name}")
    return written


def _with_gaps(df: pd.DataFrame) -> pd.DataFrame:
    """Insert a NaN row where consecutive frames are more than 1 apart, so that lines break."""
    f = df["frame"].to_numpy()
    if f.size < 2:
        return df
    cut = np.flatnonzero(np.diff(f) > 1)
    if cut.size == 0:
        return df
    gaps = df.iloc[cut].copy()
    for c in gaps.columns:
        if c not in ("frame",) and pd.api.types.is_float_dtype(gaps[c]):
            gaps[c] = np.nan
    gaps["frame"] = gaps["frame"] + 0.5
    return pd.concat([df, gaps]).sort_values("frame", kind="stable").reset_index(drop=True)

