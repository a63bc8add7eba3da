"""The demo's truth, selection and report (``frontal3d demo``), scored by the evaluate path.

The drive's truth table (:meth:`frontal3d.sim.drive.Drive.truth_table` with a ``visible_fraction``
column: one row per frame and vehicle in the image, its reference points ``x/z_nearest_m``,
``x/z_near_m``, ``x/z_center_m``, ``x/z_low_m`` and its projected 3-D box ``box_x1_px..box_y2_px``
clipped to the image) becomes a :class:`~frontal3d.eval.truth.GroundTruth`
(:func:`drive_truth`); the demo is then scored exactly as ``frontal3d evaluate`` scores a drive
(:func:`frontal3d.eval.evaluate.score_recorded`: tracks matched to vehicles by the IoU of their
observed box with the vehicle's projected box, Hungarian, IoU >= 0.5; every vehicle in the image
takes part, so a track on an unscored vehicle is ignored rather than counted). Scored vehicles
(:data:`SELECTION`): at least half of the silhouette visible, box not clipped by the image border,
true depth below 100 m. ``metrics.json`` has the keys of ``frontal3d evaluate``'s plus a
``"demo"`` block (:func:`demo_doc`).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd

from frontal3d.errors import InputDataError
from frontal3d.eval.evaluate import Evaluation, RunResult
from frontal3d.eval.metrics import REFERENCES, BinnedMetrics, binned_metrics
from frontal3d.eval.truth import BOX_COLUMNS, GroundTruth

if TYPE_CHECKING:
    from rich.table import Table

__all__ = [
    "MIN_VISIBLE_FRACTION",
    "MAX_DEPTH_M",
    "SELECTION",
    "scored_truth_mask",
    "drive_truth",
    "per_vehicle",
    "demo_doc",
    "demo_table",
]

#: Smallest visible fraction of a scored vehicle's silhouette.
MIN_VISIBLE_FRACTION = 0.5
#: Scored vehicles are closer than this (m): the last range bin ends there.
MAX_DEPTH_M = 100.0
#: The selection of scored vehicles, as written into metrics.json.
SELECTION = (
    f"visible_fraction >= {MIN_VISIBLE_FRACTION} (occlusion by vehicles and trees), projected 3-D box "
    f"not clipped by the image border, 0 < z_near_m < {MAX_DEPTH_M:g}"
)


def scored_truth_mask(truth: pd.DataFrame) -> np.ndarray:
    """Rows of the drive's truth table that are scored (:data:`SELECTION`)."""
    z = truth["z_near_m"].to_numpy(float)
    return (
        (truth["visible_fraction"].to_numpy(float) >= MIN_VISIBLE_FRACTION)
        & ~truth["box_clipped"].to_numpy(bool)
        & (z > 0)
        & (z < MAX_DEPTH_M)
    )


def drive_truth(truth: pd.DataFrame, *, source: str) -> GroundTruth:
    """The drive's truth table as a :class:`~frontal3d.eval.truth.GroundTruth` (module docstring)."""
    missing = [c for c in ("frame", "track_id", "type", "visible_fraction", "box_clipped", *BOX_COLUMNS)
               if c not in truth.columns]  # fmt: skip
    if missing:
        raise InputDataError(f"drive truth: missing columns {missing}")
    table = truth.assign(**{"class": truth["type"].astype(str).str.lower(),
                            "scored": scored_truth_mask(truth)})
    return GroundTruth(table, REFERENCES, SELECTION, source)


def per_vehicle(run: RunResult) -> dict[int, BinnedMetrics]:
    """Binned metrics of each scored vehicle of one run (headline reference)."""
    return {int(vid): binned_metrics(g["z_long_m"], g["z_true_m"], g["x_lat_m"], g["x_true_m"])
            for vid, g in run.scored.groupby("gt_track_id")}  # fmt: skip


def demo_doc(
    ev: Evaluation, *, demo: Mapping[str, Any], vehicle_names: Mapping[int, str] | None = None
) -> dict[str, Any]:
    """The demo's ``metrics.json``: :meth:`Evaluation.to_json` plus ``"demo"``.

    ``"demo"`` gets, besides what is passed, ``"per_vehicle"``: per filter and vehicle the overall
    metrics (headline reference).
    """
    pv: dict[str, dict[str, Any]] = {}
    for f in ev.filters:
        pv[f] = {}
        for vid, b in per_vehicle(ev.main(f)).items():
            rec: dict[str, Any] = dict(b.overall.to_dict())
            if vehicle_names and vid in vehicle_names:
                rec["name"] = vehicle_names[vid]
            pv[f][str(vid)] = rec
    return {**ev.to_json(), "camera": 0, "demo": {**dict(demo), "per_vehicle": pv}}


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
