"""The truth's time to collision and the TTC scores (frontal3d.eval.ttc)."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from frontal3d.eval.ttc import truth_ttc, ttc_scores

T = np.arange(50) * 0.1


def _truth(rows: list[tuple[int, int, float, float]]) -> pd.DataFrame:
    f, i, z, x = zip(*rows, strict=True)
    return pd.DataFrame({"frame": f, "track_id": i, "z_nearest_m": z, "x_nearest_m": x})


def test_constant_closing_speed_gives_the_exact_ttc():
    # object 1 closes at 4 m/s from 30 m in the lane; object 2 recedes; object 3 closes beside the lane
    rows = [(k, 1, 30.0 - 4.0 * T[k], 0.5) for k in range(20)]
    rows += [(k, 2, 10.0 + 1.0 * T[k], 0.0) for k in range(20)]
    rows += [(k, 3, 20.0 - 4.0 * T[k], -3.0) for k in range(20)]
    tt = truth_ttc(_truth(rows), T, reference="nearest", lane_half_width_m=1.75)
    one = tt[tt.gt_track_id == 1].sort_values("frame")
    assert one.vz_true_mps.to_numpy() == pytest.approx(-4.0)
    assert one.ttc_true_s.to_numpy() == pytest.approx((30.0 - 4.0 * T[:20]) / 4.0)
    assert tt[tt.gt_track_id == 2].ttc_true_s.isna().all()
    assert tt[tt.gt_track_id == 2].vz_true_mps.to_numpy() == pytest.approx(1.0)
    assert tt[tt.gt_track_id == 3].ttc_true_s.isna().all()
    wide = truth_ttc(_truth(rows), T, reference="nearest", lane_half_width_m=3.5)
    assert wide[wide.gt_track_id == 3].ttc_true_s.notna().all()


def test_the_slope_does_not_reach_across_a_gap_or_another_object():
    # object 1 seen in frames 0-1 and 10-11 at speeds -2 and -6 m/s; a single frame has no speed
    rows = [(0, 1, 20.0, 0.0), (1, 1, 19.8, 0.0), (10, 1, 15.0, 0.0), (11, 1, 14.4, 0.0), (3, 2, 9.0, 0.0)]
    tt = truth_ttc(_truth(rows), T, reference="nearest", lane_half_width_m=1.75)
    tt = tt.set_index(["gt_track_id", "frame"])
    assert tt.loc[(1, 0), "vz_true_mps"] == pytest.approx(-2.0)
    assert tt.loc[(1, 11), "vz_true_mps"] == pytest.approx(-6.0)
    assert math.isnan(tt.loc[(2, 3), "vz_true_mps"]) and math.isnan(tt.loc[(2, 3), "ttc_true_s"])


def test_scores_count_misses_errors_coverage_and_false_alarms():
    truth = pd.DataFrame({"frame": [0, 1, 2, 3, 4], "gt_track_id": 1,
                          "vz_true_mps": -1.0, "ttc_true_s": [2.0, 4.0, 5.0, 8.0, np.nan]})  # fmt: skip
    scored = pd.DataFrame({"frame": [0, 1, 2, 3, 4], "gt_track_id": 1,
                           "ttc_s": [2.2, 3.0, np.nan, 5.0, 4.0],
                           "ttc_lo_s": [1.8, 2.5, np.nan, 4.0, 3.0],
                           "ttc_hi_s": [2.6, 3.5, np.nan, 6.0, 5.0]})  # fmt: skip
    s = ttc_scores(scored, truth, horizon_s=6.0)
    assert s.n_truth == 3 and s.n_estimated == 2  # frames 0-2 below 6 s; frame 2 has no estimate
    assert s.abs_rel_mean == pytest.approx((0.1 + 0.25) / 2) and s.abs_rel_median == pytest.approx(0.175)
    assert s.coverage == pytest.approx(0.5)  # 2.0 in [1.8, 2.6]; 4.0 not in [2.5, 3.5]
    assert s.n_false_alarms == 2  # frame 3 (truth 8 s) and frame 4 (truth none) warned below 6 s
    d = s.to_dict()
    assert d["n_truth"] == 3 and d["horizon_s"] == 6.0


def test_no_estimated_ttc_gives_nan_scores_not_an_error():
    truth = pd.DataFrame({"frame": [0], "gt_track_id": [1], "vz_true_mps": [-5.0], "ttc_true_s": [3.0]})
    scored = pd.DataFrame({"frame": [0], "gt_track_id": [1], "ttc_s": [np.nan], "ttc_lo_s": [np.nan],
                           "ttc_hi_s": [np.nan]})  # fmt: skip
    s = ttc_scores(scored, truth)
    assert (s.n_truth, s.n_estimated, s.n_false_alarms) == (1, 0, 0)
    assert s.to_dict()["abs_rel_mean"] is None and s.to_dict()["coverage"] is None
