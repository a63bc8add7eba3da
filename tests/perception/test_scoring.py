from __future__ import annotations

import numpy as np
import pytest

from frontal3d.perception.scoring import match_detections, match_tracks, summarize_ids

GT = np.array([[0, 0, 40, 40], [100, 0, 140, 40], [200, 0, 240, 40]], float)


def test_tp_fp_fn_and_ignore_rules():
    eligible = np.array([True, True, False])  # the third object is e.g. occluded
    det = np.array(
        [
            [1, 1, 41, 41],  # TP on gt 0
            [2, 0, 42, 40],  # duplicate of gt 0: FP
            [201, 0, 241, 40],  # matches the ignored gt 2: ignored
            [300, 0, 310, 15],  # only 15 px tall: ignored
            [400, 0, 440, 40],  # inside a DontCare region: ignored
            [500, 0, 540, 40],  # nothing there: FP
        ],
        float,
    )
    scores = np.array([0.9, 0.8, 0.7, 0.6, 0.5, 0.4])
    m = match_detections(det, scores, GT, eligible, dontcare_xyxy=[[390, 0, 450, 50]])
    assert (m.tp, m.fp, m.fn, m.ignored) == (1, 2, 1, 3)
    np.testing.assert_array_equal(m.matched_gt, [0, -1, -1, -1, -1, -1])


def test_higher_score_matches_first():
    det = np.array([[2, 0, 42, 40], [0, 0, 40, 40]], float)
    m = match_detections(det, [0.3, 0.9], GT[:1], [True])
    np.testing.assert_array_equal(m.matched_gt, [-1, 0])
    assert (m.tp, m.fp) == (1, 1)


def test_empty_inputs():
    m = match_detections(np.zeros((0, 4)), np.zeros(0), GT, [True, True, True])
    assert (m.tp, m.fp, m.fn) == (0, 0, 3)
    m = match_detections(GT, [0.5, 0.5, 0.5], np.zeros((0, 4)), np.zeros(0, bool))
    assert (m.tp, m.fp, m.fn) == (0, 3, 0)
    with pytest.raises(ValueError, match="gt_eligible: expected 3 flags"):
        match_detections(GT, [0.5] * 3, GT, [True])


def test_match_tracks():
    tracks = np.array([[101, 0, 141, 40], [0, 0, 20, 20]], float)  # track 1 has IoU 0.25 with gt 0
    np.testing.assert_array_equal(match_tracks(tracks, GT), [-1, 0, -1])
    np.testing.assert_array_equal(match_tracks(tracks, GT, iou_threshold=0.2), [1, 0, -1])


def test_summarize_ids():
    s = summarize_ids([-1, 4, 4, -1, 4, 7, 7, 4, -1, -1])
    assert (s.n_frames, s.n_matched, s.id_switches, s.main_id) == (10, 6, 2, 4)
    assert s.main_id_fraction == pytest.approx(0.4)
    none = summarize_ids([-1, -1])
    assert (none.main_id, none.id_switches, none.main_id_fraction) == (-1, 0, 0.0)
