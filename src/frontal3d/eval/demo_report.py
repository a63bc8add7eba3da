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
true depth below 100 m (the ``queue`` scenario scores from a fifth of the silhouette visible,
truncated boxes included: :func:`selection`). ``metrics.json`` has the keys of
``frontal3d evaluate``'s plus a ``"demo"`` block (:func:`demo_doc`).

Every scored row also has a **visibility class** from the renderer's geometry (the truth's
``visibility`` column, :mod:`frontal3d.sim.visibility_class`: ``clear``, ``hidden_bottom``,
``truncated``); :func:`per_visibility` scores each class per range bin, :func:`coverage` counts
per vehicle the scored frames that have an estimate.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd

from frontal3d.errors import InputDataError
from frontal3d.eval.evaluate import Evaluation, RunResult
from frontal3d.eval.metrics import REFERENCES, BinnedMetrics, binned_metrics, json_float
from frontal3d.eval.truth import BOX_COLUMNS, GroundTruth
from frontal3d.sim.visibility_class import VISIBILITY_CLASSES

if TYPE_CHECKING:
    from rich.table import Table

__all__ = [
    "MIN_VISIBLE_FRACTION",
    "MAX_DEPTH_M",
    "SELECTION",
    "selection",
    "scored_truth_mask",
    "drive_truth",
    "per_vehicle",
    "per_visibility",
    "coverage",
    "demo_doc",
    "demo_table",
    "visibility_table",
    "coverage_table",
    "visibility_markdown",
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


def selection(*, min_visible_fraction: float = MIN_VISIBLE_FRACTION, truncated: bool = False) -> str:
    """The selection of scored rows in words (:data:`SELECTION` with the defaults)."""
    if min_visible_fraction == MIN_VISIBLE_FRACTION and not truncated:
        return SELECTION
    cut = ("boxes cut by the image border included" if truncated
           else "projected 3-D box not clipped by the image border")  # fmt: skip
    return (f"visible_fraction >= {min_visible_fraction:g} (occlusion by vehicles and trees), {cut}, "
            f"0 < z_near_m < {MAX_DEPTH_M:g}")


def scored_truth_mask(
    truth: pd.DataFrame, *, min_visible_fraction: float = MIN_VISIBLE_FRACTION, truncated: bool = False
) -> np.ndarray:
    """Rows of the drive's truth table that are scored (:func:`selection`; :data:`SELECTION` by default).

    Parameters
    ----------
    truth : pandas.DataFrame
        Columns ``visible_fraction``, ``box_clipped``, ``z_near_m`` (m).
    min_visible_fraction : float, keyword-only
        Smallest visible fraction of the silhouette scored.
    truncated : bool, keyword-only
        Also score rows whose projected box is clipped by the image border.
    """
    z = truth["z_near_m"].to_numpy(float)
    keep = (truth["visible_fraction"].to_numpy(float) >= min_visible_fraction) & (z > 0) & (z < MAX_DEPTH_M)
    return keep if truncated else keep & ~truth["box_clipped"].to_numpy(bool)


def drive_truth(
    truth: pd.DataFrame, *, source: str, min_visible_fraction: float = MIN_VISIBLE_FRACTION,
    truncated: bool = False,
) -> GroundTruth:  # fmt: skip
    """The drive's truth table as a :class:`~frontal3d.eval.truth.GroundTruth` (module docstring).

    ``min_visible_fraction`` and ``truncated`` select the scored rows (:func:`scored_truth_mask`).
    """
    missing = [c for c in ("frame", "track_id", "type", "visible_fraction", "box_clipped", *BOX_COLUMNS)
               if c not in truth.columns]  # fmt: skip
    if missing:
        raise InputDataError(f"drive truth: missing columns {missing}")
    mask = scored_truth_mask(truth, min_visible_fraction=min_visible_fraction, truncated=truncated)
    table = truth.assign(**{"class": truth["type"].astype(str).str.lower(), "scored": mask})
    return GroundTruth(table, REFERENCES, selection(min_visible_fraction=min_visible_fraction,
                                                    truncated=truncated), source)  # fmt: skip


def per_vehicle(run: RunResult) -> dict[int, BinnedMetrics]:
    """Binned metrics of each scored vehicle of one run (headline reference)."""
    return {int(vid): binned_metrics(g["z_long_m"], g["z_true_m"], g["x_lat_m"], g["x_true_m"])
            for vid, g in run.scored.groupby("gt_track_id")}  # fmt: skip


def _with_class(scored: pd.DataFrame, truth: pd.DataFrame) -> pd.DataFrame:
    """``scored`` (keys ``frame, gt_track_id``) with the truth's ``visibility`` column."""
    if "visibility" not in truth.columns:
        raise InputDataError("drive truth: no 'visibility' column (the renderer's visibility classes)")
    cls = truth[["frame", "track_id", "visibility"]].rename(columns={"track_id": "gt_track_id"})
    keys = ["frame", "gt_track_id"]
    return scored.astype(dict.fromkeys(keys, np.int64)).merge(cls.astype(dict.fromkeys(keys, np.int64)),
                                                                on=keys, how="left")  # fmt: skip


def per_visibility(scored: pd.DataFrame, truth: pd.DataFrame) -> dict[str, BinnedMetrics]:
    """Binned metrics of one run's scored estimates per visibility class of their truth rows.

    Parameters
    ----------
    scored : pandas.DataFrame
        A run's scored estimates (:attr:`RunResult.scored`: ``frame, gt_track_id, z_long_m,
        z_true_m, x_lat_m, x_true_m``; m, camera frame).
    truth : pandas.DataFrame
        The drive's truth (``frame, track_id, visibility``).

    Returns
    -------
    dict of str to BinnedMetrics
        One per class of :data:`~frontal3d.sim.visibility_class.VISIBILITY_CLASSES`, in that order
        (empty classes have ``n = 0``).
    """
    j = _with_class(scored, truth)
    out = {}
    for c in VISIBILITY_CLASSES:
        g = j[j["visibility"] == c]
        out[c] = binned_metrics(g["z_long_m"], g["z_true_m"], g["x_lat_m"], g["x_true_m"])
    return out


def coverage(scored: pd.DataFrame, truth: pd.DataFrame) -> dict[int, dict[str, Any]]:
    """Per scored vehicle: its scored frames, how many have an estimate, and the closest of each.

    Parameters
    ----------
    scored : pandas.DataFrame
        A run's scored estimates (``frame, gt_track_id, z_true_m``).
    truth : pandas.DataFrame
        The drive's truth (``frame, track_id, scored, visibility, z_nearest_m``).

    Returns
    -------
    dict of int to dict
        ``{"n_visible", "n_estimated", "fraction", "closest_visible_m", "closest_estimated_m",
        "n_visible_by_class", "n_estimated_by_class"}`` per vehicle id (depths: the nearest
        footprint point, m).
    """
    t = truth[truth["scored"].to_numpy(bool)]
    est = _with_class(scored.drop_duplicates(["frame", "gt_track_id"]), truth)
    out: dict[int, dict[str, Any]] = {}
    for vid, g in t.groupby("track_id"):
        e = est[est["gt_track_id"] == vid]
        n_vis, n_est = len(g), len(e)
        out[int(vid)] = {
            "n_visible": n_vis, "n_estimated": n_est, "fraction": json_float(n_est / n_vis),
            "closest_visible_m": json_float(float(g["z_nearest_m"].min())),
            "closest_estimated_m": json_float(float(e["z_true_m"].min())) if n_est else None,
            "n_visible_by_class": {c: int((g["visibility"] == c).sum()) for c in VISIBILITY_CLASSES},
            "n_estimated_by_class": {c: int((e["visibility"] == c).sum()) for c in VISIBILITY_CLASSES},
        }  # fmt: skip
    return out


def demo_doc(
    ev: Evaluation, *, demo: Mapping[str, Any], vehicle_names: Mapping[int, str] | None = None
) -> dict[str, Any]:
    """The demo's ``metrics.json``: :meth:`Evaluation.to_json` plus ``"demo"``.

    ``"demo"`` gets, besides what is passed, ``"per_vehicle"``: per filter and vehicle the overall
    metrics (headline reference); ``"per_visibility"``: per filter and visibility class the binned
    metrics (:func:`per_visibility`); ``"coverage"``: per filter and vehicle :func:`coverage`; and
    ``"visibility_counts"``: the scored truth rows per class.
    """
    pv: dict[str, dict[str, Any]] = {}
    for f in ev.filters:
        pv[f] = {}
        for vid, b in per_vehicle(ev.main(f)).items():
            rec: dict[str, Any] = dict(b.overall.to_dict())
            if vehicle_names and vid in vehicle_names:
                rec["name"] = vehicle_names[vid]
            pv[f][str(vid)] = rec
    truth = ev.truth.table
    per_vis = {f: {c: b.to_dict() for c, b in per_visibility(ev.main(f).scored, truth).items()}
               for f in ev.filters}  # fmt: skip
    cov = {f: {str(v): c for v, c in coverage(ev.main(f).scored, truth).items()} for f in ev.filters}
    scored = truth[truth["scored"].to_numpy(bool)]
    counts = {c: int((scored["visibility"] == c).sum()) for c in VISIBILITY_CLASSES}
    return {**ev.to_json(), "camera": 0, "demo": {**dict(demo), "per_vehicle": pv, "per_visibility": per_vis,
                                                  "coverage": cov, "visibility_counts": counts}}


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


def visibility_table(scores: Mapping[str, Mapping[str, BinnedMetrics]], *, title: str) -> Table:
    """A rich table of the errors per visibility class: one row per class, one cell per filter.

    ``scores``: per filter, :func:`per_visibility`'s result. Cells: longitudinal abs-rel (%) / lateral
    MAE (m) over the class's scored estimates; ``n`` is the first filter's.
    """
    from rich.table import Table

    if not scores:
        raise InputDataError("visibility_table: no filter results")
    table = Table(title=title, caption="cells: longitudinal abs-rel %  /  lateral MAE m")
    table.add_column("visibility", justify="left")
    table.add_column("n", justify="right")
    for f in scores:
        table.add_column(f, justify="right")
    first = next(iter(scores.values()))
    for c in VISIBILITY_CLASSES:
        cells = [f"{_pct(s[c].overall.long_abs_rel)} / {_m(s[c].overall.lat_mae_m)}" for s in scores.values()]
        table.add_row(c, str(first[c].overall.n), *cells)
    return table


def coverage_table(cov: Mapping[int, Mapping[str, Any]], names: Mapping[int, str], *, title: str) -> Table:
    """A rich table of :func:`coverage`: per vehicle the scored frames with an estimate."""
    from rich.table import Table

    table = Table(title=title)
    for head, just in (("vehicle", "left"), ("estimated / visible frames", "right"),
                       ("closest visible m", "right"), ("closest estimated m", "right"),
                       ("truncated: estimated / visible", "right")):  # fmt: skip
        table.add_column(head, justify=just)  # type: ignore[arg-type]
    for vid, c in cov.items():
        est = c["closest_estimated_m"]
        table.add_row(f"{vid} {names.get(vid, '')}".strip(), f"{c['n_estimated']} / {c['n_visible']}",
                      f"{c['closest_visible_m']:.1f}", "-" if est is None else f"{est:.1f}",
                      f"{c['n_estimated_by_class']['truncated']} / {c['n_visible_by_class']['truncated']}")
    return table


def visibility_markdown(ev: Evaluation, *, vehicle_names: Mapping[int, str] | None = None) -> str:
    """The per-visibility tables and the coverage per vehicle as Markdown (appended to metrics.md).

    Per filter and visibility class, longitudinal abs-rel (%) / lateral MAE (m) per range bin and
    overall (headline reference); then per vehicle the scored frames with an estimate.
    """
    truth = ev.truth.table
    lines = ["**By visibility class** (the renderer's geometry: clear / hidden bottom / truncated), "
             "vs the headline reference — longitudinal abs-rel (%) / lateral MAE (m)", ""]  # fmt: skip
    per = {f: per_visibility(ev.main(f).scored, truth) for f in ev.filters}
    first = per[ev.filters[0]]
    bins = [(lo, hi) for (lo, hi), _ in next(iter(first.values())).bins]
    lines += ["| filter | class | " + " | ".join(f"{lo:g}-{hi:g} m" for lo, hi in bins) + " | overall |",
              "|---|---|" + "---|" * (len(bins) + 1)]  # fmt: skip

    def cell(m: Any) -> str:
        return "–" if m.n == 0 else f"{100 * m.long_abs_rel:.1f} / {m.lat_mae_m:.2f} (n {m.n})"

    for f, by in per.items():
        for c, b in by.items():
            row = " | ".join(cell(m) for _, m in b.bins)
            lines.append(f"| {f} | {c} | {row} | {cell(b.overall)} |")
    lines += ["", "**Coverage**: scored frames with an estimate, per vehicle "
              f"({ev.filters[0]}; every filter runs on the same observations)", "",
              "| vehicle | estimated / visible | closest visible (m) | closest estimated (m) | "
              + " | ".join(f"{c}: est. / vis." for c in VISIBILITY_CLASSES) + " |",
              "|---|---|---|---|" + "---|" * len(VISIBILITY_CLASSES)]  # fmt: skip
    for vid, c in coverage(ev.main(ev.filters[0]).scored, truth).items():
        name = (vehicle_names or {}).get(vid, "")
        est = c["closest_estimated_m"]
        by = " | ".join(f"{c['n_estimated_by_class'][k]} / {c['n_visible_by_class'][k]}"
                        for k in VISIBILITY_CLASSES)  # fmt: skip
        closest = "–" if est is None else f"{est:.1f}"
        lines.append(f"| {vid} {name} | {c['n_estimated']} / {c['n_visible']} | "
                     f"{c['closest_visible_m']:.1f} | {closest} | {by} |")
    lines.append("")
    return "\n".join(lines)
