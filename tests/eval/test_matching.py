"""Matching of observed tracks to truth objects: by id, by box IoU, by the projected contact point."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from frontal3d.eval.matching import match_by_contact, match_by_id, match_by_iou

BOX = ["box_x1_px", "box_y1_px", "box_x2_px", "box_y2_px"]
COLS = ["z_near_m", "x_near_m"]


def _truth() -> tuple[pd.DataFrame, np.ndarray]:
    """Three objects in frame 0: a scored car, an unscored (occluded) van, a scored car without a track."""
    t = pd.DataFrame(
        {
            "frame": [0, 0, 0],
            "track_id": [1, 2, 3],
            "box_x1_px": [100.0, 300.0, 500.0],
            "box_y1_px": [80.0, 70.0, 90.0],
            "box_x2_px": [140.0, 360.0, 520.0],
            "box_y2_px": [110.0, 120.0, 100.0],
            "z_near_m": [20.0, 12.0, 40.0],
            "x_near_m": [-3.0, 2.0, 5.0],
        }
    )
    return t, np.array([True, False, True])


def _tracks() -> pd.DataFrame:
    return pd.DataFrame(
        {
            "frame": [0, 0, 0],
            "track_id": [10, 11, 12],
            "box_x1_px": [101.0, 302.0, 700.0],
            "box_y1_px": [81.0, 71.0, 90.0],
            "box_x2_px": [141.0, 361.0, 720.0],
            "box_y2_px": [111.0, 121.0, 100.0],
        }
    )


def test_iou_matching_ignores_unscored_objects_and_counts_false_positives():
    t, scored = _truth()
    m, c = match_by_iou(
        _tracks(), t, scored, track_box_columns=BOX, truth_box_columns=BOX, truth_columns=COLS, iou_gate=0.5
    )
    assert m[["track_id", "gt_track_id", "z_near_m"]].values.tolist() == [[10, 1, 20.0]]
    assert c == {
        "n_observations": 3,
        "n_matched_scored": 1,
        "n_matched_unscored": 1,
        "n_unmatched": 1,
        "n_scored_labels": 2,
        "n_scored_labels_missed": 1,
    }


def test_id_matching_joins_the_truths_own_ids():
    t, scored = _truth()
    tracks = pd.DataFrame({"frame": [0, 0, 0, 1], "track_id": [1, 2, 9, 1]})
    m, c = match_by_id(tracks, t, scored, truth_columns=COLS)
    assert m[["frame", "track_id", "gt_track_id", "x_near_m"]].values.tolist() == [[0, 1, 1, -3.0]]
    assert c == {
        "n_observations": 4,
        "n_matched_scored": 1,
        "n_matched_unscored": 1,
        "n_unmatched": 2,
        "n_scored_labels": 2,
        "n_scored_labels_missed": 1,
    }


def test_contact_matching_uses_the_projected_point_and_its_gates():
    t, scored = _truth()
    t = t.drop(columns=BOX)
    # projected points: object 1 at the bottom centre of track 10's box, object 2 inside track 11's
    # columns but far above its bottom edge (not matched), object 3 outside every box
    uv = np.array([[121.0, 111.0], [331.0, 60.0], [900.0, 100.0]])
    m, c = match_by_contact(_tracks(), t, scored, track_box_columns=BOX, truth_uv_px=uv, truth_columns=COLS)
    assert m[["track_id", "gt_track_id"]].values.tolist() == [[10, 1]]
    assert c["n_matched_scored"] == 1 and c["n_unmatched"] == 2 and c["n_matched_unscored"] == 0
    # two objects in one box's columns: the one nearer its bottom centre wins
    two = pd.DataFrame(
        {"frame": [0, 0], "track_id": [1, 2], "z_near_m": [20.0, 30.0], "x_near_m": [0.0, 0.0]}
    )
    uv2 = np.array([[125.0, 104.0], [121.0, 110.0]])
    m2, _ = match_by_contact(
        _tracks().iloc[:1],
        two,
        np.array([True, True]),
        track_box_columns=BOX,
        truth_uv_px=uv2,
        truth_columns=COLS,
    )
    assert m2["gt_track_id"].tolist() == [2]
    # a truth point behind the camera (NaN projection) never matches
    m3, c3 = match_by_contact(
        _tracks(), t, scored, track_box_columns=BOX, truth_uv_px=np.full((3, 2), np.nan), truth_columns=COLS
    )
    assert len(m3) == 0 and c3["n_unmatched"] == 3


@pytest.mark.parametrize("fn", ["iou", "contact"])
def test_matching_without_tracks(fn):
    t, scored = _truth()
    empty = _tracks().iloc[:0]
    if fn == "iou":
        m, c = match_by_iou(
            empty, t, scored, track_box_columns=BOX, truth_box_columns=BOX, truth_columns=COLS, iou_gate=0.5
        )
    else:
        m, c = match_by_contact(
            empty, t, scored, track_box_columns=BOX, truth_uv_px=np.zeros((3, 2)), truth_columns=COLS
        )
    assert len(m) == 0 and c["n_scored_labels_missed"] == 2
