"""Figures of the calibration and the evaluation (matplotlib, written to PNG files).

Every function takes plain arrays or tables, draws with the non-interactive ``Agg`` backend and
returns the path it wrote; no figure is left open. Distances are in metres in the camera frame
(``z`` forward, ``x`` right), rows in pixels.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike

from frontal3d.eval.metrics import RANGE_BINS_M, REFERENCE_LABELS, BinnedMetrics
from frontal3d.models.observation import VerticalModel
from frontal3d.models.self_calibration import SelfCalibration

__all__ = [
    "plot_calibration_fit",
    "plot_track_estimates",
    "plot_error_vs_range",
    "plot_cue_ablation",
    "plot_self_calibration",
]

_COLORS = ("tab:red", "tab:blue", "tab:green", "tab:purple", "tab:orange", "tab:brown")


def _pyplot():  # noqa: ANN202
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path: str | Path) -> Path:  # noqa: ANN001
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(p, dpi=110)
    _pyplot().close(fig)
    return p


def plot_calibration_fit(
    z_m: ArrayLike,
    v_px: ArrayLike,
    models: Mapping[str, VerticalModel],
    path: str | Path,
    *,
    title: str = "contact-row calibration",
    horizon_row_px: float | None = None,
) -> Path:
    """Contact row against true depth with the fitted models (top) and their residuals (bottom).

    Parameters
    ----------
    z_m, v_px : array_like, shape (N,)
        True depth (m) and observed contact row (px) of each calibration pair.
    models : mapping of str to VerticalModel
        Label -> model; each is drawn as a curve ``v(Z)`` and its residuals ``v − v(Z)``.
    path : str or pathlib.Path
        PNG file to write.
    title : str, keyword-only
    horizon_row_px : float, optional, keyword-only
        Drawn as a dotted line (e.g. the calibrated horizon).

    Returns
    -------
    pathlib.Path
    """
    plt = _pyplot()
    z = np.asarray(z_m, dtype=float)
    v = np.asarray(v_px, dtype=float)
    fig, (ax, axr) = plt.subplots(2, 1, figsize=(7.5, 7.0), sharex=True,
                                  gridspec_kw={"height_ratios": [2, 1]})
    ax.scatter(z, v, s=9, color="0.35", label=f"ground truth ({z.size} pairs)", zorder=3)
    zz = np.linspace(max(0.5, 0.8 * float(z.min())), 1.25 * float(z.max()), 300)
    for i, (name, model) in enumerate(models.items()):
        c = _COLORS[i % len(_COLORS)]
        res = v - np.asarray(model.row(1.0 / z))
        rmse = float(np.sqrt(np.mean(res**2)))
        ax.plot(zz, model.row(1.0 / zz), color=c, lw=1.6, label=f"{name} (RMSE {rmse:.2f} px)")
        axr.scatter(z, res, s=7, color=c, alpha=0.7, label=name)
    if horizon_row_px is not None:
        ax.axhline(horizon_row_px, color="0.5", ls=":", lw=1, label=f"horizon {horizon_row_px:.1f} px")
    ax.axvspan(float(z.min()), float(z.max()), color="0.9", zorder=0, label="data range")
    ax.set_ylabel("contact row v (px, down)")
    ax.invert_yaxis()
    ax.set_title(title)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    axr.axhline(0.0, color="k", lw=0.8)
    axr.set_xlabel("true depth of the near-edge midpoint z (m)")
    axr.set_ylabel("residual v − model (px)")
    axr.grid(alpha=0.3)
    axr.legend(fontsize=8)
    fig.tight_layout()
    return _save(fig, path)


def plot_track_estimates(
    truth: pd.DataFrame,
    estimates: Mapping[str, pd.DataFrame],
    path: str | Path,
    *,
    title: str,
    references: Sequence[str] = ("near", "center"),
) -> Path:
    """Longitudinal and lateral distance of one track over time: truth and each estimator.

    Parameters
    ----------
    truth : pandas.DataFrame
        Columns ``t_s`` and ``z_<ref>_m, x_<ref>_m`` of the first of ``references`` (those of the
        others are drawn when present).
    estimates : mapping of str to pandas.DataFrame
        Label -> table with columns ``t_s, z_long_m, x_lat_m`` (and optionally ``std_z_m``).
    path : str or pathlib.Path
        PNG file to write.
    title : str, keyword-only
    references : sequence of str, keyword-only
        Truth reference points to draw, the first solid (the headline one), the others dashed.

    Returns
    -------
    pathlib.Path
    """
    plt = _pyplot()
    fig, (az, ax) = plt.subplots(2, 1, figsize=(8.0, 6.5), sharex=True)
    for axis, col_t, col_e, lab in ((az, "z", "z_long_m", "longitudinal z (m)"),
                                    (ax, "x", "x_lat_m", "lateral x (m)")):  # fmt: skip
        first, *more = references
        axis.plot(truth["t_s"], truth[f"{col_t}_{first}_m"], "k.-", lw=1.2, ms=3,
                  label=f"truth ({REFERENCE_LABELS.get(first, first)})")
        for j, ref in enumerate(more):
            if f"{col_t}_{ref}_m" in truth:
                grey = ("0.6", "0.75", "0.85")[j % 3]
                axis.plot(truth["t_s"], truth[f"{col_t}_{ref}_m"], color=grey, ls="--", lw=1,
                          label=f"truth ({REFERENCE_LABELS.get(ref, ref)})")
        for i, (name, est) in enumerate(estimates.items()):
            c = _COLORS[i % len(_COLORS)]
            axis.plot(est["t_s"], est[col_e], ".-", color=c, lw=1, ms=2.5, label=name)
            if col_e == "z_long_m" and "std_z_m" in est and np.isfinite(est["std_z_m"]).any():
                axis.fill_between(est["t_s"], est[col_e] - est["std_z_m"], est[col_e] + est["std_z_m"],
                                  color=c, alpha=0.08, lw=0)
        axis.set_ylabel(lab)
        axis.grid(alpha=0.3)
    az.set_title(title)
    az.legend(fontsize=8, ncol=2)
    ax.set_xlabel("time (s)")
    fig.tight_layout()
    return _save(fig, path)


def plot_error_vs_range(
    scored: Mapping[str, pd.DataFrame],
    binned: Mapping[str, BinnedMetrics],
    path: str | Path,
    *,
    title: str,
    bins: Sequence[tuple[float, float]] = RANGE_BINS_M,
) -> Path:
    """Relative depth error and lateral error against true depth, per estimator.

    Parameters
    ----------
    scored : mapping of str to pandas.DataFrame
        Label -> table with columns ``z_long_m, x_lat_m, z_true_m, x_true_m`` (m).
    binned : mapping of str to BinnedMetrics
        The same estimators' binned metrics (drawn as steps over the bins).
    path : str or pathlib.Path
        PNG file to write.
    title : str, keyword-only
    bins : sequence of (float, float), keyword-only
        Only bins with data are drawn.

    Returns
    -------
    pathlib.Path
    """
    plt = _pyplot()
    fig, (ar, al) = plt.subplots(2, 1, figsize=(8.0, 7.0), sharex=True)
    zmax = 0.0
    for i, (name, df) in enumerate(scored.items()):
        c = _COLORS[i % len(_COLORS)]
        zt = df["z_true_m"].to_numpy(float)
        if zt.size == 0:
            continue
        zmax = max(zmax, float(zt.max()))
        rel = (df["z_long_m"].to_numpy(float) - zt) / zt
        lat = df["x_lat_m"].to_numpy(float) - df["x_true_m"].to_numpy(float)
        ar.scatter(zt, 100 * rel, s=5, color=c, alpha=0.35)
        al.scatter(zt, lat, s=5, color=c, alpha=0.35)
        b = binned.get(name)
        if b is None:
            continue
        label: str | None = name
        for (lo, hi), m in b.bins:
            if m.n == 0:
                continue
            ar.hlines(100 * m.long_abs_rel, lo, hi, color=c, lw=2.2, label=label)
            al.hlines(m.lat_mae_m, lo, hi, color=c, lw=2.2, label=label)
            label = None
    for axis in (ar, al):
        axis.axhline(0.0, color="k", lw=0.8)
        axis.grid(alpha=0.3)
    ar.axhspan(-3, 3, color="tab:green", alpha=0.08, label="±3 % (paper target < 50 m)")
    al.axhspan(-0.3, 0.3, color="tab:green", alpha=0.08, label="±0.3 m (target < 30 m)")
    ar.set_ylabel("(z − z*) / z* (%)   bars: mean |.|")
    al.set_ylabel("x − x* (m)   bars: MAE")
    al.set_xlabel("true longitudinal distance z* (m)")
    edges = sorted({e for b in bins for e in b if e <= max(zmax, 10.0) + 10})
    al.set_xticks(edges)
    al.set_xlim(0, max(10.0, zmax * 1.05))
    ar.set_title(title)
    ar.legend(fontsize=8, ncol=2)
    al.legend(fontsize=8)
    fig.tight_layout()
    return _save(fig, path)


def plot_cue_ablation(
    results: Mapping[str, Mapping[str, BinnedMetrics]],
    path: str | Path,
    *,
    title: str,
) -> Path:
    """Depth abs-rel per range bin for each filter and cue set (one panel per filter).

    Parameters
    ----------
    results : mapping of str to mapping of str to BinnedMetrics
        ``filter -> cue set -> metrics``.
    path : str or pathlib.Path
        PNG file to write.
    title : str, keyword-only

    Returns
    -------
    pathlib.Path
    """
    plt = _pyplot()
    n = max(1, len(results))
    fig, axes = plt.subplots(1, n, figsize=(3.6 * n, 3.8), sharey=True, squeeze=False)
    for ax, (filt, by_cue) in zip(axes[0], results.items(), strict=False):
        labels: list[str] = []
        for i, (cue, b) in enumerate(by_cue.items()):
            used = [(r, m) for r, m in b.bins if m.n > 0]
            labels = [f"{int(lo)}-{int(hi)}" for (lo, hi), _ in used]
            x = np.arange(len(used)) + (i - (len(by_cue) - 1) / 2) * 0.8 / max(1, len(by_cue))
            ax.bar(x, [100 * m.long_abs_rel for _, m in used], width=0.8 / max(1, len(by_cue)),
                   color=_COLORS[i % len(_COLORS)], label=cue)
        ax.set_xticks(np.arange(len(labels)), labels, rotation=45, fontsize=8)
        ax.axhline(3.0, color="k", ls=":", lw=1)
        ax.set_title(filt, fontsize=10)
        ax.grid(alpha=0.3, axis="y")
    axes[0][0].set_ylabel("depth abs-rel (%)")
    axes[0][0].legend(fontsize=8)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return _save(fig, path)


def plot_self_calibration(res: SelfCalibration, path: str | Path, *, title: str = "self-calibration") -> Path:
    """The self-calibration's pencil: contact row against box height per track, lines through the horizon.

    Top: every box (px), coloured by track, with its track's fitted line ``v = v_h(u) + k b`` at the
    principal column and the horizon row (dotted). Bottom: the camera height each track implies
    (m) against its number of boxes, with the drive's estimate and its 95 % interval.

    Parameters
    ----------
    res : SelfCalibration
        From :func:`frontal3d.models.self_calibration.self_calibrate`.
    path : str or pathlib.Path
        PNG file to write.
    title : str, keyword-only

    Returns
    -------
    pathlib.Path
    """
    plt = _pyplot()
    fig, (ax, axh) = plt.subplots(2, 1, figsize=(7.5, 7.5), gridspec_kw={"height_ratios": [2, 1]})
    s, tix = res.samples, res.track_index
    cmap = plt.get_cmap("tab20")
    bmax = float(np.max(s.box_height_px)) * 1.05
    for t, row in res.tracks.iterrows():
        m = tix == t
        c = cmap(int(t) % 20)
        ax.plot(s.box_height_px[m], s.contact_v_px[m], ".", ms=3, color=c)
        ax.plot([0.0, bmax], [res.horizon_row_px, res.horizon_row_px + float(row["slope"]) * bmax], "-",
                lw=0.8, color=c, alpha=0.7)  # fmt: skip
    ax.axhline(res.horizon_row_px, ls=":", color="k", lw=1.0, label=f"horizon {res.horizon_row_px:.1f} px")
    ax.set_xlim(0.0, bmax)
    ax.invert_yaxis()
    ax.set_xlabel("box height b (px)")
    ax.set_ylabel("contact row v (px, down)")
    ax.set_title(title)
    ax.legend(loc="lower right", fontsize=8)
    ok = np.isfinite(res.tracks["camera_height_m"].to_numpy(dtype=float))
    axh.scatter(res.tracks["n_boxes"][ok], res.tracks["camera_height_m"][ok],
                s=10 + 400 * res.tracks["weight"][ok], color="tab:blue", alpha=0.7)  # fmt: skip
    lo, hi = res.camera_height_ci95_m
    axh.axhline(res.camera_height_m, color="tab:red", lw=1.0, label=f"estimate {res.camera_height_m:.2f} m")
    axh.axhspan(lo, hi, color="tab:red", alpha=0.15, label="95 % interval")
    axh.set_xlabel("boxes in the track")
    axh.set_ylabel("camera height implied (m)")
    axh.legend(loc="best", fontsize=8)
    fig.tight_layout()
    return _save(fig, path)
