"""Plots of the simulation study (paper Figs 4-7, Remarks 9-10), written as PNG files.

Every figure has one panel per state (``s1 = X/Z``, ``s2 = Y/Z``, ``s3 = 1/Z`` in 1/m) and, where the
curves overlap, a magnified inset (``Axes.inset_axes``) of a window after the transient. Curves are
thinned to at most :data:`MAX_POINTS` samples per line (every n-th sample) to keep the files small.
Matplotlib's ``Agg`` backend is used; nothing is shown on screen.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402
from matplotlib.ticker import NullFormatter, NullLocator  # noqa: E402
from numpy.typing import NDArray  # noqa: E402

from frontal3d.sim.study import FILTER_LABELS, FILTER_NAMES, RunningStats, Trajectories  # noqa: E402

__all__ = [
    "MAX_POINTS",
    "FILTER_STYLE",
    "plot_states",
    "plot_errors",
    "plot_mc_mean",
    "plot_mc_variance",
    "plot_p_condition",
    "plot_switching_sweep",
]

#: Most samples drawn per curve.
MAX_POINTS = 2500
#: Colour, line width and z-order per estimator (the same in every figure).
FILTER_STYLE: dict[str, dict[str, Any]] = {
    "uio": {"color": "#d62728", "lw": 1.3, "zorder": 3},
    "sdre": {"color": "#1f77b4", "lw": 1.3, "zorder": 4},
    "switched_sdre": {"color": "#ff7f0e", "lw": 1.3, "zorder": 5},
    "ekf": {"color": "#2ca02c", "lw": 1.1, "ls": "--", "zorder": 4},
}
_TRUTH_STYLE = {"color": "black", "lw": 2.4, "zorder": 2, "alpha": 0.8}
_STATE_LABELS = ("$s_1 = X/Z$", "$s_2 = Y/Z$", "$s_3 = 1/Z$ (1/m)")
_DPI = 100


def _stride(n: int) -> int:
    return max(1, int(np.ceil(n / MAX_POINTS)))


def _window(t: NDArray, t_lo: float, t_hi: float) -> NDArray:
    return (t >= t_lo) & (t <= t_hi)


def _ylim(values: Sequence[NDArray], *, pad: float = 0.12, log: bool = False) -> tuple[float, float]:
    v = np.concatenate([np.ravel(x) for x in values])
    v = v[np.isfinite(v)]
    if log:
        v = v[v > 0]
    if v.size == 0:
        return (1e-12, 1.0) if log else (-1.0, 1.0)
    lo, hi = float(v.min()), float(v.max())
    if log:
        decades = max(np.log10(hi / lo), 0.1)
        return lo / 10 ** (pad * decades), hi * 10 ** (pad * decades)
    span = hi - lo if hi > lo else max(abs(hi), 1e-12)
    return lo - pad * span, hi + pad * span


def _few_decades(ax: Axes, lo: float, hi: float) -> None:
    """On a log axis spanning less than about a decade, label three ticks of our own."""
    if np.log10(hi / lo) < 1.2:
        ticks = np.geomspace(lo * 1.1, hi / 1.1, 3)
        ax.set_yticks(ticks, [f"{v:.1e}" for v in ticks])
        ax.yaxis.set_minor_locator(NullLocator())


def _make_room(
    ax: Axes, values: Sequence[NDArray], *, log: bool = False, top_fraction: float = 0.45
) -> tuple[float, float]:
    """Set y-limits so the data fill the lower part of the panel and the inset has the top.

    Returns the y-range of the data part, which the inset's magnified window must stay inside.
    """
    lo, hi = _ylim(values, pad=0.04, log=log)
    if log:
        span = np.log10(hi) - np.log10(lo)
        ax.set_ylim(lo, 10 ** (np.log10(hi) + span * top_fraction / (1 - top_fraction)))
    else:
        ax.set_ylim(lo, hi + (hi - lo) * top_fraction / (1 - top_fraction))
    return lo, hi


def _inset(
    ax: Axes,
    curves: Sequence[tuple[NDArray, NDArray, dict[str, Any]]],
    *,
    t_lo: float,
    t_hi: float,
    log: bool = False,
    within: tuple[float, float] | None = None,
    bounds: Sequence[float] = (0.40, 0.57, 0.58, 0.40),
) -> Axes:
    """Magnified inset of ``curves`` (``(t, y, style)``) over ``[t_lo, t_hi]`` in the panel's top.

    ``within`` (the data range of the panel) bounds the magnified window, so that its frame and
    connectors stay inside the panel.
    """
    axins = ax.inset_axes(list(bounds))
    vals = []
    for t, y, style in curves:
        m = _window(t, t_lo, t_hi)
        axins.plot(t[m], y[m], **style)
        vals.append(y[m])
    axins.set_xlim(t_lo, t_hi)
    if log:
        axins.set_yscale("log")
    lo, hi = _ylim(vals, log=log)
    if within is not None:
        lo, hi = max(lo, within[0]), min(hi, within[1])
    axins.set_ylim(lo, hi)
    if log:
        axins.yaxis.set_minor_formatter(NullFormatter())
        _few_decades(axins, lo, hi)
    axins.tick_params(labelsize=7)
    axins.yaxis.get_offset_text().set_fontsize(7)
    axins.grid(True, alpha=0.3)
    axins.set_facecolor("#fbfbfb")
    ax.indicate_inset_zoom(axins, edgecolor="0.4", alpha=0.6)
    return axins


def _finish(fig: plt.Figure, path: str | Path) -> Path:
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(p, dpi=_DPI)
    plt.close(fig)
    return p


def _legend(fig: plt.Figure, names: Sequence[str], *, truth: bool = False) -> None:
    handles = []
    if truth:
        handles.append(plt.Line2D([], [], **_TRUTH_STYLE, label="truth"))
    for n in names:
        st = {k: v for k, v in FILTER_STYLE[n].items() if k != "zorder"}
        handles.append(plt.Line2D([], [], **st, label=FILTER_LABELS[n]))
    fig.legend(
        handles=handles,
        loc="upper center",
        ncol=len(handles),
        frameon=False,
        fontsize=9,
        bbox_to_anchor=(0.5, 0.955),
    )


def _magnify_window(t: NDArray, transient_s: float, fraction: float = 0.2) -> tuple[float, float]:
    t_end = float(t[-1])
    span = max((t_end - transient_s) * fraction, 10 * float(t[1] - t[0]))
    return t_end - span, t_end


def plot_states(
    traj: Trajectories,
    path: str | Path,
    *,
    title: str,
    transient_s: float,
    run: int = 0,
    names: Sequence[str] = FILTER_NAMES,
) -> Path:
    """True vs estimated states of one run (paper Figs 4-5), with magnified insets.

    Parameters
    ----------
    traj : Trajectories
        From :func:`~frontal3d.sim.study.run_scenario`.
    path : str or Path
        PNG file to write.
    title : str
        Figure title.
    transient_s : float
        The insets magnify the end of the run: the last 2.5 % of ``[transient_s, t_end]`` for
        ``s1, s2``, the last 20 % for ``s3``.
    run : int, default 0
        Which run of the batch.
    names : sequence of str
        Estimators to draw.

    Returns
    -------
    Path
    """
    t = traj.t_s
    k = _stride(t.size)
    fig, axes = plt.subplots(3, 1, figsize=(9, 9.5), sharex=True)
    for i, ax in enumerate(axes):
        # s1, s2 move fast and the estimates sit within 1e-3 of them: magnify a short window
        t_lo, t_hi = _magnify_window(t, transient_s, fraction=0.025 if i < 2 else 0.2)
        truth = traj.truth[:, run, i]
        curves = [(t[::k], truth[::k], _TRUTH_STYLE)]
        curves += [(t[::k], traj.estimate(n)[::k, run, i], FILTER_STYLE[n]) for n in names]
        for tt, yy, st in curves:
            ax.plot(tt, yy, **st)
        within = _make_room(ax, [truth] + [traj.estimate(n)[:, run, i] for n in names])
        # the inset uses every sample in its window (no thinning)
        _inset(
            ax,
            [(t, truth, _TRUTH_STYLE)] + [(t, traj.estimate(n)[:, run, i], FILTER_STYLE[n]) for n in names],
            t_lo=t_lo,
            t_hi=t_hi,
            within=within,
        )
        ax.set_ylabel(_STATE_LABELS[i])
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("time (s)")
    fig.suptitle(title, fontsize=12, y=0.99)
    _legend(fig, names, truth=True)
    fig.tight_layout(rect=(0, 0, 1, 0.935))
    return _finish(fig, path)


def plot_errors(
    traj: Trajectories,
    path: str | Path,
    *,
    title: str,
    transient_s: float,
    run: int = 0,
    names: Sequence[str] = FILTER_NAMES,
) -> Path:
    """Estimation errors ``e = s − ŝ`` of one run, with insets magnifying the time after the transient.

    Parameters are those of :func:`plot_states`. The main panels show ``t >= transient_s / 4`` at a
    scale set by the errors after the transient; the inset magnifies the last 20 % of the run.
    """
    t = traj.t_s
    k = _stride(t.size)
    t_lo, t_hi = _magnify_window(t, transient_s)
    fig, axes = plt.subplots(3, 1, figsize=(9, 9.5), sharex=True)
    for i, ax in enumerate(axes):
        errs = {n: traj.truth[:, run, i] - traj.estimate(n)[:, run, i] for n in names}
        for n in names:
            ax.plot(t[::k], errs[n][::k], **FILTER_STYLE[n])
        ax.axhline(0.0, color="0.3", lw=0.6)
        after = t >= min(transient_s, t[-1])
        within = _make_room(ax, [errs[n][after] for n in names] + [np.zeros(1)])
        _inset(ax, [(t, errs[n], FILTER_STYLE[n]) for n in names], t_lo=t_lo, t_hi=t_hi, within=within)
        ax.set_ylabel("error " + _STATE_LABELS[i])
        ax.grid(True, alpha=0.3)
        ax.axvspan(0, transient_s, color="0.9", zorder=0)
    axes[-1].set_xlabel("time (s)   (grey: transient, excluded from the metrics; early errors are clipped)")
    fig.suptitle(title, fontsize=12, y=0.99)
    _legend(fig, names)
    fig.tight_layout(rect=(0, 0, 1, 0.935))
    return _finish(fig, path)


def _mc_plot(
    stats: RunningStats,
    path: str | Path,
    *,
    title: str,
    transient_s: float,
    values: NDArray,
    ylabel: str,
    log: bool,
    names: Sequence[str],
) -> Path:
    t = stats.t_s
    k = _stride(t.size)
    t_lo, t_hi = _magnify_window(t, transient_s, fraction=0.35)
    fig, axes = plt.subplots(3, 1, figsize=(9, 9.5), sharex=True)
    for i, ax in enumerate(axes):
        cols = {n: values[:, stats.column(n), i] for n in names}
        for n in names:
            ax.plot(t[::k], cols[n][::k], **FILTER_STYLE[n])
        if log:
            ax.set_yscale("log")
            ax.yaxis.set_minor_formatter(NullFormatter())
        else:
            ax.axhline(0.0, color="0.3", lw=0.6)
        after = t >= min(transient_s, t[-1])
        within = _make_room(ax, [cols[n][after] for n in names], log=log)
        if log:
            _few_decades(ax, *within)
        _inset(
            ax, [(t, cols[n], FILTER_STYLE[n]) for n in names], t_lo=t_lo, t_hi=t_hi, log=log, within=within
        )
        ax.set_ylabel(ylabel + " " + _STATE_LABELS[i], fontsize=9)
        ax.grid(True, alpha=0.3)
        ax.axvspan(0, transient_s, color="0.9", zorder=0)
    axes[-1].set_xlabel("time (s)   (grey: transient, excluded from the metrics; early values are clipped)")
    fig.suptitle(title, fontsize=12, y=0.99)
    _legend(fig, names)
    fig.tight_layout(rect=(0, 0, 1, 0.935))
    return _finish(fig, path)


def plot_mc_mean(
    stats: RunningStats,
    path: str | Path,
    *,
    title: str,
    transient_s: float,
    names: Sequence[str] = FILTER_NAMES,
) -> Path:
    """Mean over runs of the error ``e(t)`` per state and estimator (paper Fig. 6), with insets."""
    return _mc_plot(
        stats,
        path,
        title=title,
        transient_s=transient_s,
        values=stats.mean_err(),
        ylabel="mean error",
        log=False,
        names=names,
    )


def plot_mc_variance(
    stats: RunningStats,
    path: str | Path,
    *,
    title: str,
    transient_s: float,
    names: Sequence[str] = FILTER_NAMES,
) -> Path:
    """Variance over runs of the error ``e(t)`` per state and estimator (paper Fig. 7), log scale, insets."""
    return _mc_plot(
        stats,
        path,
        title=title,
        transient_s=transient_s,
        values=stats.var_err(),
        ylabel="error variance",
        log=True,
        names=names,
    )


def plot_p_condition(
    stats: RunningStats,
    path: str | Path,
    *,
    title: str,
    names: Sequence[str] = ("sdre", "switched_sdre", "ekf"),
) -> Path:
    """Mean over runs of ``λmax(P) / λmin(P)`` vs time (paper Remark 10), log scale.

    Parameters
    ----------
    stats : RunningStats
        Must record the ratio for ``names`` (the Riccati-based estimators).
    path : str or Path
    title : str
    names : sequence of str
        Columns to draw.
    """
    t = stats.cond_t_s
    mc = stats.mean_cond()
    fig, ax = plt.subplots(figsize=(9, 4.2))
    for n in names:
        if n in stats.cond_columns:
            ax.semilogy(
                t,
                mc[:, stats.cond_columns.index(n)],
                label=FILTER_LABELS[n],
                **{k: v for k, v in FILTER_STYLE[n].items() if k != "zorder"},
            )
    ax.set_xlabel("time (s)")
    ax.set_ylabel(r"mean $\lambda_{max}(P) / \lambda_{min}(P)$")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(frameon=False, fontsize=9)
    ax.set_title(title, fontsize=11)
    fig.tight_layout()
    return _finish(fig, path)


def plot_switching_sweep(summary: Mapping[str, Any], path: str | Path, *, title: str) -> Path:
    """Mean absolute error vs switching period (paper Remark 9), one panel per state.

    Parameters
    ----------
    summary : mapping
        A ``summary.json`` document with a ``switching_sweep`` list (see
        :func:`~frontal3d.sim.summary.summarize`); the common SDRE (no switching) and the design's
        ``N_s`` are drawn as references.
    path : str or Path
    title : str
    """
    rows = sorted(summary["switching_sweep"], key=lambda r: r["period_s"])
    per = np.array([r["period_s"] for r in rows])
    fig, axes = plt.subplots(1, 3, figsize=(11, 3.8))
    sdre = summary["filters"]["sdre"]["mean_abs_err"]
    sw = summary["filters"]["switched_sdre"]["mean_abs_err"]
    ns_s = summary["design"]["switching_period_steps"] * summary["dt_s"]
    for i, ax in enumerate(axes):
        err = np.array([np.nan if r["mean_abs_err"][i] is None else r["mean_abs_err"][i] for r in rows])
        ax.semilogx(
            per, err, "o-", color=FILTER_STYLE["switched_sdre"]["color"], label="switched SDRE (sweep)"
        )
        if sdre[i] is not None:
            ax.axhline(sdre[i], color=FILTER_STYLE["sdre"]["color"], lw=1.2, label="SDRE (no switching)")
        if sw[i] is not None:
            ax.plot([ns_s], [sw[i]], "s", color="black", ms=6, label=f"design $N_s$ = {ns_s:g} s")
        ax.set_xlabel("switching period $N_s\\,dt$ (s)")
        ax.set_title(_STATE_LABELS[i], fontsize=10)
        ax.grid(True, which="both", alpha=0.3)
        ax.ticklabel_format(axis="y", style="sci", scilimits=(-2, 2))
    axes[0].set_ylabel("mean |error| after the transient")
    axes[0].legend(frameon=False, fontsize=8)
    fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    return _finish(fig, path)
