"""Time to collision against the truth: the truth's closing speed and TTC, and the scores.

The truth's relative velocity along ``z`` of an object is the slope of its ``z_<ref>_m`` over the
frame times, a least-squares line through the frames ``k-2 .. k+2`` it is seen in (fewer at the
ends of its track; a frame alone has none). Its TTC is ``z / −vz`` when it closes (``vz < 0``)
and its lateral position lies within the host's lane (``|x_<ref>_m| <= lane_half_width_m``);
otherwise it has none (NaN), as the estimator's ``ttc_s``
(:class:`~frontal3d.pipeline.estimation.TrackEstimates`).

Scored (:func:`ttc_scores`) on the rows whose truth TTC is below ``horizon_s`` (default 6 s, the
range a forward-collision warning acts on): how many of them got an estimated TTC, its abs-rel
error (mean and median) and the coverage of ``[ttc_lo_s, ttc_hi_s]``; and the false alarms, rows
with an estimated TTC below the horizon whose truth has none or one above it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike

from frontal3d.eval.metrics import json_float

__all__ = ["TTC_HORIZON_S", "TtcScores", "truth_ttc", "ttc_scores"]

#: Truth TTCs below this (s) are scored: the range of a forward-collision warning.
TTC_HORIZON_S = 6.0
_HALF_WINDOW = 2


def truth_ttc(
    table: pd.DataFrame,
    t_s: ArrayLike,
    *,
    reference: str,
    lane_half_width_m: float,
) -> pd.DataFrame:
    """The truth's closing speed and time to collision per row.

    Parameters
    ----------
    table : pandas.DataFrame
        Truth rows ``frame, track_id, z_<reference>_m, x_<reference>_m``
        (:attr:`~frontal3d.eval.truth.GroundTruth.table`).
    t_s : array_like
        Time (s) of each frame index of the drive.
    reference : str, keyword-only
    lane_half_width_m : float, keyword-only
        Half-width of the host's lane (m).

    Returns
    -------
    pandas.DataFrame
        ``frame, gt_track_id, vz_true_mps, ttc_true_s`` (NaN where there is none).
    """
    t_all = np.asarray(t_s, dtype=float)
    d = table[["frame", "track_id", f"z_{reference}_m", f"x_{reference}_m"]].dropna()
    d = d.sort_values(["track_id", "frame"], kind="stable")
    frame = d["frame"].to_numpy(np.int64)
    ok = (frame >= 0) & (frame < t_all.size)
    d, frame = d[ok], frame[ok]
    t = t_all[frame]
    z = d[f"z_{reference}_m"].to_numpy(float)
    x = d[f"x_{reference}_m"].to_numpy(float)
    ids = d["track_id"].to_numpy(np.int64)
    # least-squares slope over the neighbours within ±2 frames of the same object (rows sorted by
    # object and frame: the neighbours are within ±2 rows)
    n = np.zeros(z.size)
    st, sz, stt, stz = (np.zeros(z.size) for _ in range(4))
    for k in range(-_HALF_WINDOW, _HALF_WINDOW + 1):
        j = np.arange(z.size) + k
        inside = (j >= 0) & (j < z.size)
        jj = np.where(inside, j, 0)
        use = inside & (ids[jj] == ids) & (np.abs(frame[jj] - frame) <= _HALF_WINDOW)
        tk, zk = np.where(use, t[jj] - t, 0.0), np.where(use, z[jj], 0.0)
        n += use
        st, sz, stt, stz = st + tk, sz + zk, stt + tk * tk, stz + tk * zk
    with np.errstate(divide="ignore", invalid="ignore"):
        den = n * stt - st * st
        vz = np.where((n >= 2) & (den > 0), (n * stz - st * sz) / den, np.nan)
    with np.errstate(divide="ignore", invalid="ignore"):
        ttc = np.where((vz < 0) & (np.abs(x) <= lane_half_width_m), z / -vz, np.nan)
    return pd.DataFrame({"frame": frame, "gt_track_id": ids, "vz_true_mps": vz, "ttc_true_s": ttc})


@dataclass(frozen=True)
class TtcScores:
    """Time-to-collision scores of one run (see the module docstring).

    Attributes
    ----------
    n_truth : int
        Scored rows whose truth TTC is below the horizon.
    n_estimated : int
        Of those, rows with an estimated TTC.
    abs_rel_mean, abs_rel_median : float
        ``|ttc − ttc_true| / ttc_true`` over the ``n_estimated`` rows.
    coverage : float
        Fraction of the ``n_estimated`` rows whose truth TTC lies in ``[ttc_lo_s, ttc_hi_s]``.
    n_false_alarms : int
        Scored rows with an estimated TTC below the horizon whose truth has none or a larger one.
    horizon_s : float
    """

    n_truth: int
    n_estimated: int
    abs_rel_mean: float
    abs_rel_median: float
    coverage: float
    n_false_alarms: int
    horizon_s: float

    def to_dict(self) -> dict[str, int | float | None]:
        """The record, NaN as ``None`` (JSON-ready)."""
        return {"horizon_s": self.horizon_s, "n_truth": self.n_truth, "n_estimated": self.n_estimated,
                "abs_rel_mean": json_float(self.abs_rel_mean),
                "abs_rel_median": json_float(self.abs_rel_median),
                "coverage": json_float(self.coverage), "n_false_alarms": self.n_false_alarms}  # fmt: skip


def ttc_scores(scored: pd.DataFrame, truth: pd.DataFrame, *, horizon_s: float = TTC_HORIZON_S) -> TtcScores:
    """Score the estimated TTCs of ``scored`` against ``truth`` (:func:`truth_ttc`).

    Parameters
    ----------
    scored : pandas.DataFrame
        Estimates joined with their truth: ``frame, gt_track_id, ttc_s, ttc_lo_s, ttc_hi_s``.
    truth : pandas.DataFrame
        :func:`truth_ttc`'s table.
    horizon_s : float, keyword-only

    Returns
    -------
    TtcScores
    """
    j = scored[["frame", "gt_track_id", "ttc_s", "ttc_lo_s", "ttc_hi_s"]].merge(
        truth, on=["frame", "gt_track_id"], how="left"
    )
    tt = j["ttc_true_s"].to_numpy(float)
    te = j["ttc_s"].to_numpy(float)
    near = np.isfinite(tt) & (tt < horizon_s)
    est = near & np.isfinite(te)
    with np.errstate(invalid="ignore"):
        false_alarm = np.isfinite(te) & (te < horizon_s) & ~near
    if est.any():
        err = np.abs(te[est] - tt[est]) / tt[est]
        lo, hi = j["ttc_lo_s"].to_numpy(float)[est], j["ttc_hi_s"].to_numpy(float)[est]
        mean, median = float(err.mean()), float(np.median(err))
        cov = float(((tt[est] >= lo) & (tt[est] <= hi)).mean())
    else:
        mean = median = cov = math.nan
    n_fa = int(false_alarm.sum())
    return TtcScores(int(near.sum()), int(est.sum()), mean, median, cov, n_fa, float(horizon_s))
