"""Distance-estimation metrics per range bin of the true longitudinal distance (DESIGN.md §7).

All functions are pure: they take arrays of estimated and true distances in the camera frame
(x right, z forward, metres) and return new values; nothing is stored between calls.

Definitions, over the ``n`` pairs of a bin (``d`` = estimated, ``d*`` = true longitudinal
distance ``z``; ``x``, ``x*`` the lateral distances):

- ``long_mae_m``   = mean ``|d − d*|`` (m)
- ``long_abs_rel`` = mean ``|d − d*| / d*`` (a fraction; 0.03 is 3 %)
- ``lat_mae_m``    = mean ``|x − x*|`` (m)
- ``long_rmse_m``  = sqrt(mean ``(d − d*)²``) (m)
- ``delta_1_25``   = fraction of pairs with ``max(d/d*, d*/d) < 1.25`` (Zhu & Fang, ICCV 2019);
  a non-positive estimate never passes.

A bin ``[lo, hi)`` holds the pairs with ``lo <= d* < hi``; an empty bin has ``n = 0`` and NaN
metrics (``None`` in JSON). ``overall`` is computed over every pair, in a bin or not.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from frontal3d.errors import InputDataError, ShapeError
from frontal3d.validation import as_array

if TYPE_CHECKING:
    import pandas as pd
    from rich.table import Table

__all__ = [
    "RANGE_BINS_M",
    "METRIC_KEYS",
    "DELTA_THRESHOLD",
    "DepthMetrics",
    "BinnedMetrics",
    "depth_metrics",
    "binned_metrics",
    "json_float",
    "metrics_table",
    "REFERENCES",
    "REFERENCE_LABELS",
    "TRUTH_COLUMNS",
    "score_references",
]

#: Range bins ``[lo, hi)`` of the true longitudinal distance (m), DESIGN.md §7.
RANGE_BINS_M: tuple[tuple[float, float], ...] = (
    (0.0, 10.0),
    (10.0, 20.0),
    (20.0, 30.0),
    (30.0, 40.0),
    (40.0, 50.0),
    (50.0, 70.0),
    (70.0, 100.0),
)

#: Keys of one metrics record, in report order.
METRIC_KEYS: tuple[str, ...] = (
    "n",
    "long_mae_m",
    "long_abs_rel",
    "lat_mae_m",
    "long_rmse_m",
    "delta_1_25",
)

#: Threshold of the δ accuracy (ratio).
DELTA_THRESHOLD = 1.25


def json_float(value: float) -> float | None:
    """``value`` as a JSON-safe float: ``None`` for NaN or infinity."""
    v = float(value)
    return v if math.isfinite(v) else None


@dataclass(frozen=True)
class DepthMetrics:
    """Accuracy of one set of (estimate, truth) pairs; see the module docstring.

    Attributes
    ----------
    n : int
        Number of pairs.
    long_mae_m, long_rmse_m : float
        Longitudinal mean absolute and root-mean-square error (m); NaN when ``n == 0``.
    long_abs_rel : float
        Mean absolute relative longitudinal error (fraction); NaN when ``n == 0``.
    lat_mae_m : float
        Lateral mean absolute error (m); NaN when ``n == 0``.
    delta_1_25 : float
        Fraction of pairs with ``max(d/d*, d*/d) < 1.25``; NaN when ``n == 0``.
    """

    n: int
    long_mae_m: float
    long_abs_rel: float
    lat_mae_m: float
    long_rmse_m: float
    delta_1_25: float

    def to_dict(self) -> dict[str, int | float | None]:
        """The record with the keys :data:`METRIC_KEYS`, NaN as ``None`` (JSON-ready)."""
        out: dict[str, int | float | None] = {"n": int(self.n)}
        for key in METRIC_KEYS[1:]:
            out[key] = json_float(getattr(self, key))
        return out


@dataclass(frozen=True)
class BinnedMetrics:
    """Metrics per range bin and overall.

    Attributes
    ----------
    bins : tuple of ((float, float), DepthMetrics)
        ``((lo, hi), metrics)`` for each bin ``[lo, hi)`` of the true distance (m), in order.
    overall : DepthMetrics
        Over all pairs.
    """

    bins: tuple[tuple[tuple[float, float], DepthMetrics], ...]
    overall: DepthMetrics

    def to_dict(self) -> dict[str, object]:
        """``{"bins": [{"range_m": [lo, hi], **metrics}], "overall": metrics}`` (JSON-ready)."""
        return {
            "bins": [{"range_m": [float(lo), float(hi)], **m.to_dict()} for (lo, hi), m in self.bins],
            "overall": self.overall.to_dict(),
        }

    def bin(self, lo: float, hi: float) -> DepthMetrics:
        """The metrics of bin ``[lo, hi)``.

        Raises
        ------
        InputDataError
            If there is no such bin.
        """
        for rng, m in self.bins:
            if rng == (float(lo), float(hi)):
                return m
        raise InputDataError(f"no range bin [{lo}, {hi}) m; bins are {[r for r, _ in self.bins]}")


def _pairs(
    z_est_m: ArrayLike, z_true_m: ArrayLike, x_est_m: ArrayLike, x_true_m: ArrayLike
) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    z = as_array(z_est_m, name="z_est_m", shape=("N",))
    zt = as_array(z_true_m, name="z_true_m", shape=("N",))
    x = as_array(x_est_m, name="x_est_m", shape=("N",))
    xt = as_array(x_true_m, name="x_true_m", shape=("N",))
    if not (z.shape == zt.shape == x.shape == xt.shape):
        raise ShapeError(
            f"z_est_m, z_true_m, x_est_m, x_true_m must have the same length, got "
            f"{z.shape[0]}, {zt.shape[0]}, {x.shape[0]}, {xt.shape[0]}"
        )
    if np.any(zt <= 0):
        k = int(np.argmax(zt <= 0))
        raise InputDataError(
            f"z_true_m: expected true distances > 0 m (in front of the camera), got {zt[k]!r} at {k}"
        )
    return z, zt, x, xt


def _metrics(z: NDArray, zt: NDArray, x: NDArray, xt: NDArray) -> DepthMetrics:
    n = int(z.size)
    if n == 0:
        nan = float("nan")
        return DepthMetrics(0, nan, nan, nan, nan, nan)
    err = z - zt
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(z > 0, np.maximum(z / zt, zt / np.where(z > 0, z, 1.0)), np.inf)
    return DepthMetrics(
        n=n,
        long_mae_m=float(np.mean(np.abs(err))),
        long_abs_rel=float(np.mean(np.abs(err) / zt)),
        lat_mae_m=float(np.mean(np.abs(x - xt))),
        long_rmse_m=float(np.sqrt(np.mean(err**2))),
        delta_1_25=float(np.mean(ratio < DELTA_THRESHOLD)),
    )


def depth_metrics(
    z_est_m: ArrayLike, z_true_m: ArrayLike, x_est_m: ArrayLike, x_true_m: ArrayLike
) -> DepthMetrics:
    """Metrics of all pairs (no binning).

    Parameters
    ----------
    z_est_m, z_true_m : array_like, shape (N,)
        Estimated and true longitudinal distance (m, camera z); true values > 0.
    x_est_m, x_true_m : array_like, shape (N,)
        Estimated and true lateral distance (m, camera x).

    Returns
    -------
    DepthMetrics

    Raises
    ------
    ShapeError
        On different lengths or non-finite values.
    InputDataError
        On a true distance <= 0.
    """
    return _metrics(*_pairs(z_est_m, z_true_m, x_est_m, x_true_m))


def binned_metrics(
    z_est_m: ArrayLike,
    z_true_m: ArrayLike,
    x_est_m: ArrayLike,
    x_true_m: ArrayLike,
    *,
    bins: Sequence[tuple[float, float]] = RANGE_BINS_M,
) -> BinnedMetrics:
    """Metrics per bin ``[lo, hi)`` of the true longitudinal distance, and overall.

    Parameters
    ----------
    z_est_m, z_true_m, x_est_m, x_true_m : array_like, shape (N,)
        As :func:`depth_metrics`.
    bins : sequence of (float, float), keyword-only
        Bins ``[lo, hi)`` (m), default :data:`RANGE_BINS_M`; each needs ``lo < hi``.

    Returns
    -------
    BinnedMetrics

    Raises
    ------
    ShapeError, InputDataError
        As :func:`depth_metrics`; also on a bin with ``lo >= hi``.
    """
    z, zt, x, xt = _pairs(z_est_m, z_true_m, x_est_m, x_true_m)
    out = []
    for b in bins:
        lo, hi = (float(v) for v in b)
        if not lo < hi:
            raise InputDataError(f"bins: expected lo < hi (m), got [{lo}, {hi})")
        m = (zt >= lo) & (zt < hi)
        out.append(((lo, hi), _metrics(z[m], zt[m], x[m], xt[m])))
    return BinnedMetrics(bins=tuple(out), overall=_metrics(z, zt, x, xt))


def _fmt(value: float, scale: float = 1.0, digits: int = 2) -> str:
    return "-" if not math.isfinite(value) else f"{value * scale:.{digits}f}"


def metrics_table(
    rows: Sequence[tuple[str, BinnedMetrics]], *, title: str, by: str = "bin"
) -> Table:
    """A rich table of binned metrics (abs-rel and δ in %, errors in m).

    Parameters
    ----------
    rows : sequence of (str, BinnedMetrics)
        Labelled results. With ``by="bin"`` there must be exactly one and the table has a row per
        non-empty bin plus ``overall``; with ``by="label"`` a row per label of the overall values.
    title : str, keyword-only
    by : {"bin", "label"}, keyword-only

    Returns
    -------
    rich.table.Table
    """
    from rich.table import Table

    if by not in ("bin", "label"):
        raise InputDataError(f"by: expected 'bin' or 'label', got {by!r}")
    if by == "bin" and len(rows) != 1:
        raise InputDataError(f"by='bin' needs exactly one result, got {len(rows)}")
    table = Table(title=title)
    table.add_column("range (m)" if by == "bin" else "", justify="right")
    for name in ("n", "long MAE m", "long abs-rel %", "lat MAE m", "long RMSE m", "δ<1.25 %"):
        table.add_column(name, justify="right")

    def add(label: str, m: DepthMetrics) -> None:
        table.add_row(label, str(m.n), _fmt(m.long_mae_m), _fmt(m.long_abs_rel, 100, 1),
                      _fmt(m.lat_mae_m), _fmt(m.long_rmse_m), _fmt(m.delta_1_25, 100, 1))

    if by == "bin":
        b = rows[0][1]
        for (lo, hi), m in b.bins:
            if m.n:
                add(f"{lo:g}-{hi:g}", m)
        add("overall", b.overall)
    else:
        for label, b in rows:
            add(label, b.overall)
    return table


#: Truth references an estimate is scored against, headline first (DESIGN.md §7): the footprint
#: point nearest the camera (what LiDAR and radar measure), the near-edge midpoint, the footprint
#: centre, the lowest footprint corner (what a box's bottom row shows).
REFERENCES: tuple[str, ...] = ("nearest", "near", "center", "low")
#: Words for each reference point, for tables and plots.
REFERENCE_LABELS: Mapping[str, str] = MappingProxyType({
    "nearest": "nearest footprint point", "near": "near-edge midpoint", "center": "box centre",
    "low": "lowest footprint corner", "given": "truth file's point",
})  # fmt: skip
#: The truth columns of :data:`REFERENCES`: ``z_nearest_m, x_nearest_m, z_near_m, ...`` (m).
TRUTH_COLUMNS = tuple(f"{axis}_{ref}_m" for ref in REFERENCES for axis in ("z", "x"))


def score_references(
    est: pd.DataFrame, matches: pd.DataFrame, *, references: Sequence[str] = REFERENCES
) -> tuple[pd.DataFrame, dict[str, BinnedMetrics]]:
    """Join estimates with their matched truth and compute the binned metrics per reference.

    Parameters
    ----------
    est : pandas.DataFrame
        Columns ``frame, track_id, z_long_m, x_lat_m`` (more are kept).
    matches : pandas.DataFrame
        Columns ``frame, track_id`` and ``z_<ref>_m, x_<ref>_m`` for each of ``references``
        (camera frame, m).
    references : sequence of str, keyword-only
        The reference points, headline first (default :data:`REFERENCES`).

    Returns
    -------
    (pandas.DataFrame, dict)
        The joined table (rows with a finite estimate; ``z_true_m``/``x_true_m`` = the headline
        reference) and ``{ref: BinnedMetrics}`` for each of ``references``.
    """
    refs = tuple(references)
    if not refs:
        raise InputDataError("references: expected at least one reference point")
    keys = ["frame", "track_id"]
    # the keys as integers on both sides: an empty table (a run too short to estimate anything, or
    # nothing matched) has no dtype of its own to agree on
    est = est.astype(dict.fromkeys(keys, np.int64))
    matches = matches.astype(dict.fromkeys(keys, np.int64))
    j = est.merge(matches, on=keys, how="inner")
    j = j[np.isfinite(j["z_long_m"]) & np.isfinite(j["x_lat_m"])].reset_index(drop=True)
    j["z_true_m"], j["x_true_m"] = j[f"z_{refs[0]}_m"], j[f"x_{refs[0]}_m"]
    out = {ref: binned_metrics(j["z_long_m"], j[f"z_{ref}_m"], j["x_lat_m"], j[f"x_{ref}_m"]) for ref in refs}
    return j, out
