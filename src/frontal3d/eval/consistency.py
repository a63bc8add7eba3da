"""Are the reported uncertainties honest? Coverage of the 95 % intervals and the NEES, per range bin.

For each estimate with its truth:

* **coverage**: the fraction of rows whose true ``z`` lies in ``[z_lo_m, z_hi_m]`` (and true ``x``
  in ``[x_lo_m, x_hi_m]``); an honest 95 % interval covers about 95 % of the rows (the filters'
  intervals: :class:`~frontal3d.pipeline.estimation.TrackEstimates`);
* **NEES** (normalised estimation error squared) of ``(z, x)``: ``eᵀ Σ⁻¹ e`` with ``e`` the error
  and ``Σ`` the reported 2x2 covariance (``std_z_m²``, ``std_x_m²``, ``cov_zx_m2``); its mean is 2
  for a consistent estimator, larger when the reported uncertainty is too small.

Rows without an interval (NaN) are left out of both; ``n`` counts the rows used. Bins are those of
:data:`frontal3d.eval.metrics.RANGE_BINS_M`, by the true ``z``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from frontal3d.eval.metrics import RANGE_BINS_M, json_float

__all__ = ["CONSISTENCY_KEYS", "Consistency", "BinnedConsistency", "binned_consistency"]

#: Keys of one consistency record, in report order.
CONSISTENCY_KEYS: tuple[str, ...] = ("n", "coverage_z", "coverage_x", "nees")


@dataclass(frozen=True)
class Consistency:
    """Coverage of the 95 % intervals of z and x, and the mean NEES of (z, x), over ``n`` rows."""

    n: int
    coverage_z: float
    coverage_x: float
    nees: float

    def to_dict(self) -> dict[str, int | float | None]:
        """The record, NaN as ``None`` (JSON-ready)."""
        return {"n": int(self.n), "coverage_z": json_float(self.coverage_z),
                "coverage_x": json_float(self.coverage_x), "nees": json_float(self.nees)}  # fmt: skip


@dataclass(frozen=True)
class BinnedConsistency:
    """:class:`Consistency` per range bin and overall."""

    bins: tuple[tuple[tuple[float, float], Consistency], ...]
    overall: Consistency

    def to_dict(self) -> dict[str, object]:
        """``{"bins": [{"range_m": [lo, hi], **record}], "overall": record}`` (JSON-ready)."""
        return {"bins": [{"range_m": [float(lo), float(hi)], **c.to_dict()} for (lo, hi), c in self.bins],
                "overall": self.overall.to_dict()}  # fmt: skip


def _consistency(d: pd.DataFrame, zt: np.ndarray, xt: np.ndarray) -> Consistency:
    if not len(d):
        nan = math.nan
        return Consistency(0, nan, nan, nan)
    z, x = d["z_long_m"].to_numpy(float), d["x_lat_m"].to_numpy(float)
    cov_z = (zt >= d["z_lo_m"].to_numpy(float)) & (zt <= d["z_hi_m"].to_numpy(float))
    cov_x = (xt >= d["x_lo_m"].to_numpy(float)) & (xt <= d["x_hi_m"].to_numpy(float))
    vz, vx = d["std_z_m"].to_numpy(float) ** 2, d["std_x_m"].to_numpy(float) ** 2
    c = d["cov_zx_m2"].to_numpy(float) if "cov_zx_m2" in d else np.zeros(len(d))
    c = np.where(np.isfinite(c), c, 0.0)
    ez, ex = z - zt, x - xt
    det = vz * vx - c * c
    with np.errstate(divide="ignore", invalid="ignore"):
        nees = (vx * ez * ez - 2.0 * c * ez * ex + vz * ex * ex) / det
    ok = np.isfinite(nees) & (det > 0)
    return Consistency(len(d), float(cov_z.mean()), float(cov_x.mean()),
                       float(nees[ok].mean()) if ok.any() else math.nan)  # fmt: skip


def binned_consistency(
    scored: pd.DataFrame,
    *,
    reference: str,
    bins: Sequence[tuple[float, float]] = RANGE_BINS_M,
) -> BinnedConsistency:
    """Coverage and NEES of scored estimates against one reference point, per bin of its true ``z``.

    Parameters
    ----------
    scored : pandas.DataFrame
        Estimates joined with their truth (:func:`frontal3d.eval.metrics.score_references`):
        ``z_long_m, x_lat_m, std_z_m, std_x_m, z_lo_m, z_hi_m, x_lo_m, x_hi_m`` (``cov_zx_m2``
        optional: 0 without it) and ``z_<reference>_m, x_<reference>_m``.
    reference : str, keyword-only
        The truth reference point (``"nearest"``, ``"near"``...).
    bins : sequence of (float, float), keyword-only

    Returns
    -------
    BinnedConsistency
    """
    finite = ["z_lo_m", "x_lo_m", "x_hi_m", "std_z_m", "std_x_m"]  # z_hi_m may be +inf (far side open)
    ok = np.isfinite(scored[finite].to_numpy(float)).all(axis=1) & ~np.isnan(scored["z_hi_m"].to_numpy(float))
    d = scored[ok]
    zt_all, xt_all = d[f"z_{reference}_m"].to_numpy(float), d[f"x_{reference}_m"].to_numpy(float)
    out = []
    for lo, hi in bins:
        m = (zt_all >= lo) & (zt_all < hi)
        out.append(((float(lo), float(hi)), _consistency(d[m], zt_all[m], xt_all[m])))
    return BinnedConsistency(tuple(out), _consistency(d, zt_all, xt_all))
