"""Coverage and NEES of reported intervals (frontal3d.eval.consistency)."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from frontal3d.eval.consistency import binned_consistency
from frontal3d.pipeline.estimation import Z95


def _rows(n: int, *, scale: float, rng: np.random.Generator, rho: float = 0.6) -> pd.DataFrame:
    """Estimates whose errors are Gaussian with covariance ``scale²`` times the reported one."""
    zt = rng.uniform(5.0, 45.0, n)
    xt = rng.uniform(-6.0, 6.0, n)
    sz, sx = 0.05 * zt, 0.02 * zt + 0.1
    c = rho * sz * sx
    L = np.linalg.cholesky(np.stack([np.stack([sz**2, c], -1), np.stack([c, sx**2], -1)], -2))
    e = scale * np.einsum("nij,nj->ni", L, rng.standard_normal((n, 2)))
    z, x = zt + e[:, 0], xt + e[:, 1]
    return pd.DataFrame({"z_long_m": z, "x_lat_m": x, "std_z_m": sz, "std_x_m": sx, "cov_zx_m2": c,
                         "z_lo_m": z - Z95 * sz, "z_hi_m": z + Z95 * sz, "x_lo_m": x - Z95 * sx,
                         "x_hi_m": x + Z95 * sx, "z_nearest_m": zt, "x_nearest_m": xt})  # fmt: skip


def test_honest_gaussian_errors_cover_95_percent_with_nees_2():
    d = _rows(40_000, scale=1.0, rng=np.random.default_rng(0))
    bc = binned_consistency(d, reference="nearest")
    o = bc.overall
    assert o.n == len(d)
    # binomial sd of a 0.95 coverage over 40,000 rows: 0.0011; of the NEES mean (chi2, 2 dof): 0.01
    assert abs(o.coverage_z - 0.95) < 0.005 and abs(o.coverage_x - 0.95) < 0.005
    assert abs(o.nees - 2.0) < 0.05
    for (lo, hi), c in bc.bins:
        if c.n > 2000:
            assert abs(c.coverage_z - 0.95) < 0.02 and abs(c.nees - 2.0) < 0.25, (lo, hi)


def test_overconfident_intervals_show_in_coverage_and_nees():
    # errors twice as large as reported: coverage P(|N(0,4)| < 1.96) = 0.673, NEES 2 * 4 = 8
    d = _rows(40_000, scale=2.0, rng=np.random.default_rng(1))
    o = binned_consistency(d, reference="nearest").overall
    assert abs(o.coverage_z - 0.673) < 0.01 and abs(o.coverage_x - 0.673) < 0.01
    assert abs(o.nees - 8.0) < 0.2


def test_nees_uses_the_full_covariance():
    # e = (1, 1) m, Σ = [[1, 0.5], [0.5, 1]] m²: eᵀ Σ⁻¹ e = 2 / 1.5; without the covariance 2
    d = pd.DataFrame({"z_long_m": [21.0], "x_lat_m": [3.0], "std_z_m": [1.0], "std_x_m": [1.0],
                      "cov_zx_m2": [0.5], "z_lo_m": [19.0], "z_hi_m": [23.0], "x_lo_m": [1.0],
                      "x_hi_m": [5.0], "z_nearest_m": [20.0], "x_nearest_m": [2.0]})  # fmt: skip
    assert binned_consistency(d, reference="nearest").overall.nees == pytest.approx(2.0 / 1.5)
    no_cov = d.drop(columns="cov_zx_m2")
    assert binned_consistency(no_cov, reference="nearest").overall.nees == pytest.approx(2.0)


def test_open_far_end_counts_and_rows_without_interval_are_left_out():
    d = _rows(1000, scale=1.0, rng=np.random.default_rng(3))
    d.loc[:9, "z_hi_m"] = np.inf  # depth not bounded above: still an interval
    d.loc[10:19, ["z_lo_m", "z_hi_m"]] = np.nan  # no interval at all (e.g. a coasting geometry row)
    bc = binned_consistency(d, reference="nearest")
    assert bc.overall.n == 990
    assert sum(c.n for _, c in bc.bins) == 990


def test_an_empty_table_gives_nan_not_an_error():
    d = _rows(10, scale=1.0, rng=np.random.default_rng(4)).iloc[:0]
    o = binned_consistency(d, reference="nearest").overall
    assert o.n == 0 and math.isnan(o.coverage_z) and math.isnan(o.nees)
    assert o.to_dict() == {"n": 0, "coverage_z": None, "coverage_x": None, "nees": None}


def test_missing_truth_reference_is_a_clear_error():
    d = _rows(10, scale=1.0, rng=np.random.default_rng(5))
    with pytest.raises(KeyError, match="z_center_m"):
        binned_consistency(d, reference="center")
