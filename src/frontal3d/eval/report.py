"""The files ``evaluate`` writes: ``metrics.json``, ``metrics.md``, ``estimates.csv`` and the figures."""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from frontal3d.eval.consistency import Consistency
from frontal3d.eval.evaluate import Evaluation
from frontal3d.eval.metrics import REFERENCE_LABELS, BinnedMetrics
from frontal3d.eval.mot import HOTA_INSTALL
from frontal3d.io.files import write_atomic

__all__ = ["markdown_tables", "tracking_line", "write_outputs"]


def _cell(m: Any) -> str:
    if m.n == 0:
        return "–"
    return f"{100 * m.long_abs_rel:.1f} / {m.lat_mae_m:.2f}"


def markdown_tables(ev: Evaluation) -> str:
    """The results as Markdown: per filter and range bin, depth abs-rel % / lateral MAE m.

    One table per reference point (the headline one first), then the cue ablation when it was
    run. Empty bins are left out.
    """
    lines = [f"<!-- written by frontal3d evaluate: {ev.name}, {ev.boxes} boxes, cues {ev.cues}; "
             f"truth: {ev.truth.source} -->", ""]  # fmt: skip
    m = ev.matching
    if ev.label_recall is not None:
        lines += [f"Scored labels observed: {m['n_matched_scored']} of {m['n_scored_labels']} (recall "
                  f"{ev.label_recall:.2f}); scored: {ev.truth.selection}.", ""]  # fmt: skip
    _tracking_table(ev, lines)

    def table(title: str, rows: list[tuple[str, BinnedMetrics]]) -> None:
        # bins by the true z of this table's reference: their counts are its own
        first = rows[0][1]
        keep = [i for i, (_, m) in enumerate(first.bins) if m.n > 0]
        heads = [f"{first.bins[i][0][0]:g}-{first.bins[i][0][1]:g} m (n {first.bins[i][1].n})" for i in keep]
        lines.extend([f"**{title}** — longitudinal abs-rel (%) / lateral MAE (m)", "",
                      "| | " + " | ".join(heads) + " | overall |",
                      "|---|" + "---|" * (len(heads) + 1)])  # fmt: skip
        for name, bm in rows:
            cells = [_cell(bm.bins[i][1]) for i in keep] + [_cell(bm.overall)]
            lines.append(f"| {name} | " + " | ".join(cells) + " |")
        lines.append("")

    for ref in ev.references:
        table(f"vs {REFERENCE_LABELS.get(ref, ref)}", [(f, ev.main(f).metrics[ref]) for f in ev.filters])
    _consistency_table(ev, lines)
    _ttc_table(ev, lines)
    if len(ev.ablation_cues()) > 1:
        head = REFERENCE_LABELS.get(ev.references[0], ev.references[0])
        table(f"cue ablation, vs {head}",
              [(f"{f}, {c}", ev.runs[(f, c)].headline) for f in ev.filters for c in ev.ablation_cues()])
    return "\n".join(lines)


def tracking_line(ev: Evaluation) -> str | None:
    """The tracking quality in one line (``MOTA 0.996, IDF1 0.998, HOTA 0.81, ...``), None without it."""
    t = ev.tracking
    if t is None:
        return None
    hota = (f"HOTA {t.hota:.3f} (DetA {t.deta:.3f}, AssA {t.assa:.3f})" if t.hota is not None
            else f"HOTA not computed ({HOTA_INSTALL})")  # fmt: skip
    return ", ".join([
        f"MOTA {t.mota:.3f}", f"IDF1 {t.idf1:.3f}", hota, f"MOTP (1 - IoU) {t.motp:.3f}",
        f"precision {t.precision:.3f}", f"recall {t.recall:.3f}", f"{t.n_id_switches} id switches",
        f"{t.n_false_positives} false positives", f"{t.n_misses} misses of {t.n_truth}",
        f"{t.n_ignored + t.n_ignored_regions} track boxes ignored",
    ]) + f" ({t.library})"  # fmt: skip


def _tracking_table(ev: Evaluation, lines: list[str]) -> None:
    """The main run's tracking quality (:mod:`frontal3d.eval.mot`)."""
    t = ev.tracking
    if t is None:
        return
    heads = ["MOTA", "IDF1", "HOTA", "DetA", "AssA", "IDP", "IDR", "MOTP (1 - IoU)", "precision", "recall",
             "id switches", "fragmentations", "false positives", "misses", "truth boxes",
             "MT / PT / ML"]  # fmt: skip
    cells = [f"{v:.3f}" for v in (t.mota, t.idf1)]
    cells += ["–" if v is None else f"{v:.3f}" for v in (t.hota, t.deta, t.assa)]
    cells += [f"{v:.3f}" for v in (t.idp, t.idr, t.motp, t.precision, t.recall)]
    counts = (t.n_id_switches, t.n_fragmentations, t.n_false_positives, t.n_misses, t.n_truth)
    cells += [str(v) for v in counts]
    cells.append(f"{t.mostly_tracked} / {t.partially_tracked} / {t.mostly_lost}")
    lines.extend([f"**Tracking quality** ({t.library}; the {ev.filters[0]} run's tracks vs the scored truth "
                  f"boxes, IoU >= {t.iou_gate:g} (HOTA: over its IoU thresholds 0.05..0.95); {t.n_ignored} "
                  f"track boxes on unscored labels and {t.n_ignored_regions} in ignored regions (KITTI's "
                  "DontCare) left out"
                  + ("" if t.hota is not None else f"; HOTA not computed: {HOTA_INSTALL}") + ")", "",
                  "| " + " | ".join(heads) + " |", "|" + "---|" * len(heads),
                  "| " + " | ".join(cells) + " |", ""])  # fmt: skip


def _consistency_table(ev: Evaluation, lines: list[str]) -> None:
    """Coverage of the 95 % intervals of z and x and the mean NEES, per filter and range bin."""
    head = REFERENCE_LABELS.get(ev.references[0], ev.references[0])
    cons = {f: ev.consistency(f) for f in ev.filters}
    first = next(iter(cons.values()))
    keep = [i for i, (_, c) in enumerate(first.bins) if c.n > 0]
    if not keep:
        return
    heads = [f"{first.bins[i][0][0]:g}-{first.bins[i][0][1]:g} m" for i in keep]
    lines.extend([f"**95 % intervals, vs {head}** — coverage of z (%) / of x (%) / mean NEES of (z, x) "
                  "(honest: 95 / 95 / 2)", "",
                  "| | " + " | ".join(heads) + " | overall |",
                  "|---|" + "---|" * (len(heads) + 1)])  # fmt: skip

    def cell(c: Consistency) -> str:
        if c.n == 0:
            return "–"
        return f"{100 * c.coverage_z:.0f} / {100 * c.coverage_x:.0f} / {c.nees:.3g}"

    for f, bc in cons.items():
        cells = [cell(bc.bins[i][1]) for i in keep] + [cell(bc.overall)]
        lines.append(f"| {f} | " + " | ".join(cells) + " |")
    lines.append("")


def _ttc_table(ev: Evaluation, lines: list[str]) -> None:
    """Time-to-collision scores per filter (:mod:`frontal3d.eval.ttc`)."""
    scores = {f: ev.ttc(f) for f in ev.filters}
    h = next(iter(scores.values())).horizon_s
    lines.extend([f"**Time to collision**, truth TTC < {h:g} s in the host's lane "
                  f"(±{ev.config.lane_half_width_m:g} m)", "",
                  "| | truth rows | with a TTC | abs-rel mean (%) | median (%) | 95 % coverage (%) "
                  "| false alarms |",
                  "|---|---|---|---|---|---|---|"])  # fmt: skip

    def pct(v: float) -> str:
        return "–" if not np.isfinite(v) else f"{100 * v:.1f}"

    for f, t in scores.items():
        lines.append(f"| {f} | {t.n_truth} | {t.n_estimated} | {pct(t.abs_rel_mean)} "
                     f"| {pct(t.abs_rel_median)} | {pct(t.coverage)} | {t.n_false_alarms} |")  # fmt: skip
    lines.append("")


def write_outputs(
    ev: Evaluation,
    out_dir: str | Path,
    *,
    plots: bool = True,
    doc: Mapping[str, Any] | None = None,
    track_plots: str = "tracks/track_{id:03d}.png",
    object_names: Mapping[int, str] | None = None,
    markdown_extra: str = "",
) -> dict[str, Path]:
    """Write ``metrics.json``, ``metrics.md``, ``estimates.csv`` and the figures into ``out_dir``.

    Files: ``metrics.json`` (``doc``, default :meth:`Evaluation.to_json`); ``estimates.csv``
    (every run's scored estimates with their truth); ``metrics.md`` (:func:`markdown_tables`);
    ``error_vs_range.png``; ``ablation.png`` (with more than one cue set); one figure per scored
    object (``track_plots``, formatted with its truth ``id``: z and x over time, every filter, main
    cue set; lines break where frames are missing).

    Parameters
    ----------
    ev : Evaluation
    out_dir : path
    plots : bool, keyword-only
    doc : mapping, optional, keyword-only
        The metrics.json document, when it has more than :meth:`Evaluation.to_json` (the demo's).
    track_plots : str, keyword-only
        Path of an object's figure under ``out_dir``.
    object_names : mapping of int to str, optional, keyword-only
        Names of the truth objects, for the figures' titles (default their class).
    markdown_extra : str, keyword-only
        Markdown appended to ``metrics.md`` (the demo's tables by visibility class).

    Returns
    -------
    dict of str to pathlib.Path
        What was written.
    """
    from frontal3d.eval.plots import plot_cue_ablation, plot_error_vs_range, plot_track_estimates

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written: dict[str, Path] = {}
    p = out / "metrics.json"
    document = dict(doc) if doc is not None else ev.to_json()
    write_atomic(p, json.dumps(document, indent=2, allow_nan=False) + "\n")
    written["metrics"] = p
    table = pd.concat([r.scored.assign(filter=r.filter, cues=r.cues) for r in ev.runs.values()],
                      ignore_index=True)
    p = out / "estimates.csv"
    write_atomic(p, table.to_csv(index=False, float_format="%.6g"))
    written["estimates"] = p
    p = out / "metrics.md"
    write_atomic(p, markdown_tables(ev) + (f"\n{markdown_extra}" if markdown_extra else ""))
    written["markdown"] = p
    if not plots:
        return written
    label = f"{ev.name}, {ev.boxes} boxes, cues {ev.cues}"
    written["error_vs_range"] = plot_error_vs_range(
        {f: ev.main(f).scored for f in ev.filters}, {f: ev.main(f).headline for f in ev.filters},
        out / "error_vs_range.png", title=f"error vs range: {label}")
    if len(ev.ablation_cues()) > 1:
        written["ablation"] = plot_cue_ablation(
            {f: {c: ev.runs[(f, c)].headline for c in ev.ablation_cues()} for f in ev.filters},
            out / "ablation.png", title=f"cue ablation: {ev.name}, {ev.boxes} boxes")
    truth = ev.truth.scored_rows().copy()
    t = ev.t_s
    truth["t_s"] = t[truth["frame"].to_numpy()] - t[0]
    for tid, tr in truth.groupby("track_id"):
        ests = {}
        for f in ev.filters:
            s = ev.main(f).scored
            s = s[s["gt_track_id"] == tid]
            if len(s):
                ests[f] = _with_gaps(s.sort_values("frame"))
        if not ests:
            continue
        kind = (object_names or {}).get(int(tid), str(tr["class"].iloc[0]))
        written[f"track_{tid}"] = plot_track_estimates(
            _with_gaps(tr.sort_values("frame")), ests, out / track_plots.format(id=int(tid)),
            title=f"{label}: {kind} {int(tid)}", references=ev.references[:2])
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
        if c != "frame" and pd.api.types.is_float_dtype(gaps[c]):
            gaps[c] = np.nan
    gaps["frame"] = gaps["frame"] + 0.5
    return pd.concat([df, gaps]).sort_values("frame", kind="stable").reset_index(drop=True)
