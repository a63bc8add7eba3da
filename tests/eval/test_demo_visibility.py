"""The demo's scores per visibility class and its coverage per vehicle, on a small known table."""

from __future__ import annotations

import math

import pandas as pd
import pytest

from frontal3d.errors import InputDataError
from frontal3d.eval.demo_report import SELECTION, coverage, per_visibility, scored_truth_mask, selection
from frontal3d.eval.demo_scenarios import DEFAULT_SCENARIO, DEMO_SCENARIOS, demo_scenario


def _tables():
    # vehicle 1: clear at 10 m (est 11, +10 %) and at 20 m (est 19, -5 %), truncated at 3 m (est 3.6, +20 %),
    # then truncated at 2.9 m without an estimate; vehicle 2: hidden bottom at 15 m read at 45 m (+200 %)
    truth = pd.DataFrame({
        "frame": [0, 1, 2, 3, 0, 1], "track_id": [1, 1, 1, 1, 2, 2],
        "visibility": ["clear", "clear", "truncated", "truncated", "hidden_bottom", "hidden_bottom"],
        "scored": [True, True, True, True, True, False],
        "z_nearest_m": [10.0, 20.0, 3.0, 2.9, 15.0, 16.0],
    })  # fmt: skip
    scored = pd.DataFrame({
        "frame": [0, 1, 2, 0], "track_id": [7, 7, 7, 8], "gt_track_id": [1, 1, 1, 2],
        "z_long_m": [11.0, 19.0, 3.6, 45.0], "z_true_m": [10.0, 20.0, 3.0, 15.0],
        "x_lat_m": [0.1, -0.2, 0.0, 1.0], "x_true_m": [0.0, 0.0, 0.0, 0.5],
    })  # fmt: skip
    return scored, truth


def test_per_visibility_scores_each_class_on_its_own_rows():
    scored, truth = _tables()
    by = per_visibility(scored, truth)
    assert list(by) == ["clear", "hidden_bottom", "truncated"]
    assert by["clear"].overall.n == 2 and by["clear"].overall.long_abs_rel == pytest.approx(0.075)
    assert by["clear"].overall.lat_mae_m == pytest.approx(0.15)
    assert by["clear"].bin(10, 20).n == 1 and by["clear"].bin(20, 30).long_abs_rel == pytest.approx(0.05)
    assert by["hidden_bottom"].overall.long_abs_rel == pytest.approx(2.0)
    assert by["truncated"].bin(0, 10).long_abs_rel == pytest.approx(0.2)
    assert sum(b.overall.n for b in by.values()) == len(scored)


def test_coverage_counts_scored_frames_with_an_estimate():
    scored, truth = _tables()
    cov = coverage(scored, truth)
    assert set(cov) == {1, 2}
    lead = cov[1]
    assert (lead["n_visible"], lead["n_estimated"]) == (4, 3) and lead["fraction"] == pytest.approx(0.75)
    assert lead["closest_visible_m"] == pytest.approx(2.9)
    assert lead["closest_estimated_m"] == pytest.approx(3.0)
    assert lead["n_visible_by_class"] == {"clear": 2, "hidden_bottom": 0, "truncated": 2}
    assert lead["n_estimated_by_class"] == {"clear": 2, "hidden_bottom": 0, "truncated": 1}
    assert cov[2]["n_visible"] == 1  # its unscored frame does not count


def test_no_estimate_gives_an_empty_class_and_no_closest_range():
    scored, truth = _tables()
    empty = scored.iloc[:0]
    by = per_visibility(empty, truth)
    assert all(b.overall.n == 0 and math.isnan(b.overall.long_abs_rel) for b in by.values())
    assert coverage(empty, truth)[1]["closest_estimated_m"] is None


def test_a_truth_without_classes_is_a_clear_error():
    scored, truth = _tables()
    with pytest.raises(InputDataError, match="visibility"):
        per_visibility(scored, truth.drop(columns="visibility"))


def test_the_selection_of_the_scenarios():
    assert selection() == SELECTION and "not clipped" in SELECTION
    assert "cut by the image border included" in selection(min_visible_fraction=0.2, truncated=True)
    truth = pd.DataFrame({"visible_fraction": [1.0, 0.3, 1.0], "box_clipped": [False, False, True],
                          "z_near_m": [10.0, 10.0, 3.0]})  # fmt: skip
    assert list(scored_truth_mask(truth)) == [True, False, False]
    assert list(scored_truth_mask(truth, min_visible_fraction=0.2, truncated=True)) == [True, True, True]
    assert DEFAULT_SCENARIO == next(iter(DEMO_SCENARIOS)) == "drive"
    assert demo_scenario("queue").boxes == "visible" and demo_scenario("drive").boxes == "projected"
    with pytest.raises(InputDataError, match="expected one of drive, queue, got 'jam'"):
        demo_scenario("jam")
