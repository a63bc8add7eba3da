"""Tests of frontal3d.eval.metrics: known values, bins, empty bins, errors, JSON form."""

from __future__ import annotations

import json
import math
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from frontal3d.errors import InputDataError, ShapeError
from frontal3d.eval.metrics import (
    METRIC_KEYS,
    RANGE_BINS_M,
    binned_metrics,
    depth_metrics,
    json_float,
)


def test_known_values_by_hand():
    # errors +1, -2, +3 m at 10, 20, 30 m; lateral errors 0.5, 0.1, 0.3 m
    z_true = np.array([10.0, 20.0, 30.0])
    z_est = np.array([11.0, 18.0, 33.0])
    x_true = np.array([1.0, -1.0, 0.0])
    x_est = np.array([1.5, -1.1, -0.3])
    m = depth_metrics(z_est, z_true, x_est, x_true)
    assert m.n == 3
    assert m.long_mae_m == pytest.approx(2.0)
    assert m.long_abs_rel == pytest.approx((0.1 + 0.1 + 0.1) / 3)
    assert m.lat_mae_m == pytest.approx(0.3)
    assert m.long_rmse_m == pytest.approx(math.sqrt((1 + 4 + 9) / 3))
    assert m.delta_1_25 == pytest.approx(1.0)


def test_delta_counts_ratio_both_ways_and_rejects_non_positive_estimates():
    z_true = np.full(5, 10.0)
    # ratios 1.2 (pass), 1/1.3 (fail), 1.25 exactly (fail: strict), 0 m and -5 m (fail)
    z_est = np.array([12.0, 10.0 / 1.3, 12.5, 0.0, -5.0])
    m = depth_metrics(z_est, z_true, np.zeros(5), np.zeros(5))
    assert m.delta_1_25 == pytest.approx(0.2)
    assert m.long_abs_rel == pytest.approx(np.mean(np.abs(z_est - 10.0) / 10.0))


def test_bins_are_half_open_and_overall_covers_everything():
    z_true = np.array([5.0, 10.0, 19.999, 45.0, 150.0])
    z_est = z_true * 1.1
    b = binned_metrics(z_est, z_true, np.zeros(5), np.full(5, 0.2))
    assert [r for r, _ in b.bins] == [tuple(map(float, r)) for r in RANGE_BINS_M]
    counts = {r: m.n for r, m in b.bins}
    assert counts[(0.0, 10.0)] == 1
    assert counts[(10.0, 20.0)] == 2
    assert counts[(40.0, 50.0)] == 1
    assert counts[(70.0, 100.0)] == 0
    assert b.overall.n == 5  # 150 m is in no bin but in the overall record
    assert b.bin(10, 20).long_abs_rel == pytest.approx(0.1)
    assert b.bin(10, 20).long_mae_m == pytest.approx(0.1 * (10.0 + 19.999) / 2)
    assert b.overall.lat_mae_m == pytest.approx(0.2)
    empty = b.bin(70, 100)
    assert math.isnan(empty.long_mae_m) and math.isnan(empty.delta_1_25)


def test_json_form_has_the_schema_keys_and_no_nan():
    b = binned_metrics([11.0], [10.0], [0.0], [0.0])
    d = b.to_dict()
    text = json.dumps(d, allow_nan=False)  # NaN would raise here
    back = json.loads(text)
    assert len(back["bins"]) == len(RANGE_BINS_M)
    for rec in back["bins"]:
        assert set(rec) == {"range_m", *METRIC_KEYS}
    assert back["bins"][1]["n"] == 1 and back["bins"][1]["range_m"] == [10.0, 20.0]
    assert back["bins"][0]["long_mae_m"] is None
    assert back["overall"]["long_abs_rel"] == pytest.approx(0.1)
    assert json_float(float("inf")) is None


def test_empty_input_gives_empty_metrics():
    m = depth_metrics([], [], [], [])
    assert m.n == 0 and math.isnan(m.long_abs_rel)
    assert m.to_dict()["long_abs_rel"] is None


def test_custom_bins_and_bad_bins():
    b = binned_metrics([1.0, 3.0], [1.0, 2.0], [0, 0], [0, 0], bins=[(0, 1.5), (1.5, 5)])
    assert [m.n for _, m in b.bins] == [1, 1]
    with pytest.raises(InputDataError, match="lo < hi"):
        binned_metrics([1.0], [1.0], [0], [0], bins=[(5, 5)])
    with pytest.raises(InputDataError, match="no range bin"):
        b.bin(0, 2)


def test_errors_quote_the_bad_input():
    with pytest.raises(ShapeError, match="same length"):
        depth_metrics([1.0, 2.0], [1.0], [0.0], [0.0])
    with pytest.raises(ShapeError, match="finite"):
        depth_metrics([np.nan], [1.0], [0.0], [0.0])
    with pytest.raises(InputDataError, match="> 0 m"):
        depth_metrics([1.0], [0.0], [0.0], [0.0])
    with pytest.raises(ShapeError, match="expected shape"):
        depth_metrics([[1.0]], [[1.0]], [[0.0]], [[0.0]])


def test_inputs_are_not_modified():
    z_est = np.array([11.0, 18.0, 33.0, 150.0])
    z_true = np.array([10.0, 20.0, 30.0, 120.0])
    x_est = np.array([1.5, -1.1, -0.3, 2.0])
    x_true = np.array([1.0, -1.0, 0.0, 2.5])
    inputs = (z_est, z_true, x_est, x_true)
    before = [a.copy() for a in inputs]
    binned_metrics(*inputs)
    depth_metrics(*inputs)
    for a, b in zip(inputs, before, strict=True):
        np.testing.assert_array_equal(a, b)  # values unchanged
        assert a.flags.writeable  # and the caller's arrays not frozen behind its back
    # Read-only inputs are accepted: an in-place write would raise here, and the result is the same.
    frozen = [a.copy() for a in before]
    for a in frozen:
        a.setflags(write=False)
    assert binned_metrics(*frozen).to_dict() == binned_metrics(*before).to_dict()  # (NaN-free form)


def _delta_oracle(z_est: np.ndarray, z_true: np.ndarray) -> float:
    """δ < 1.25 pair by pair, as the metric defines it: the ratio ``max(d/d*, d*/d)`` formed in
    float64 from the two distances actually passed (not from the factor that made them), strict."""
    hits = [float(d) > 0 and max(float(d) / float(t), float(t) / float(d)) < 1.25
            for d, t in zip(z_est, z_true, strict=True)]  # fmt: skip
    return sum(hits) / len(hits)


#: Factors at the δ boundary and one float step either side of it, drawn besides any factor.
_BOUNDARY_FACTORS = (1.25, 0.8, *(float(np.nextafter(f, to)) for f in (1.25, 0.8) for to in (0.0, 2.0)))


@settings(max_examples=50, deadline=None)
@given(
    st.lists(st.floats(0.5, 99.0), min_size=1, max_size=30),
    st.floats(0.5, 2.0) | st.sampled_from(_BOUNDARY_FACTORS),
)
# The old oracle, ``max(factor, 1/factor) < 1.25``, failed here: 3.0 * 0.8 = 2.4000000000000004,
# so the ratio the metric sees is 3.0 / 2.4000000000000004 = 1.2499999999999998 (counted), while
# 1 / 0.8 rounds to 1.25 (not counted).
@example(z_true=[3.0], factor=0.8)
def test_scaled_estimates_have_known_relative_error(z_true, factor):
    zt = np.array(z_true)
    z_est = zt * factor
    b = binned_metrics(z_est, zt, zt, zt)
    assert b.overall.long_abs_rel == pytest.approx(abs(factor - 1.0), rel=1e-9, abs=1e-12)
    assert b.overall.lat_mae_m == 0.0
    assert b.overall.delta_1_25 == _delta_oracle(z_est, zt)
    if abs(max(factor, 1 / factor) - 1.25) > 1e-9:  # away from the boundary: all pairs or none
        assert b.overall.delta_1_25 == (1.0 if max(factor, 1 / factor) < 1.25 else 0.0)
    assert sum(m.n for _, m in b.bins) == zt.size


def test_delta_at_exactly_1_25_is_not_counted_and_one_step_below_is():
    """The boundary by construction: over-estimates of 8 m and under-estimates of 10 m (dividing
    by 8 is exact), at ratio exactly 1.25 and one float step of the estimate either side of it."""
    z_true = np.array([8.0, 8.0, 8.0, 10.0, 10.0, 10.0])
    z_est = np.array([10.0, np.nextafter(10.0, 0.0), np.nextafter(10.0, 20.0),
                      8.0, np.nextafter(8.0, 16.0), np.nextafter(8.0, 0.0)])  # fmt: skip
    exact = [max(Fraction(d) / Fraction(t), Fraction(t) / Fraction(d))
             for d, t in zip(z_est, z_true, strict=True)]  # fmt: skip
    q = Fraction(5, 4)
    assert exact[0] == exact[3] == q  # exactly 1.25
    assert exact[1] < q and exact[4] < q  # just below
    assert exact[2] > q and exact[5] > q  # just above
    # the float ratios the metric forms are 1.25 and its neighbours, on the same side as the exact ones
    below, above = np.nextafter(1.25, 0.0), np.nextafter(1.25, 2.0)
    assert [z_est[0] / 8.0, z_est[1] / 8.0, z_est[2] / 8.0] == [1.25, below, above]
    assert [10.0 / z_est[3], 10.0 / z_est[4], 10.0 / z_est[5]] == [1.25, below, above]
    counted = [depth_metrics([d], [t], [0.0], [0.0]).delta_1_25 for d, t in zip(z_est, z_true, strict=True)]
    assert counted == [0.0, 1.0, 0.0, 0.0, 1.0, 0.0]  # strict: 1.25 itself is not within 1.25
    assert depth_metrics(z_est, z_true, np.zeros(6), np.zeros(6)).delta_1_25 == 2 / 6
