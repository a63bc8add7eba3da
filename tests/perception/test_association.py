from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from frontal3d.errors import ShapeError
from frontal3d.perception.association import associate_iou, associate_two_stage, iou_matrix


def test_iou_known_values():
    a = np.array([[0, 0, 10, 10], [0, 0, 2, 2]], float)
    b = np.array([[0, 0, 10, 10], [5, 0, 15, 10], [20, 20, 30, 30], [0, 0, 5, 5]], float)
    expected = np.array(
        [
            [1.0, 50 / 150, 0.0, 25 / 100],
            [4 / 100, 0.0, 0.0, 4 / 25],
        ]
    )
    np.testing.assert_allclose(iou_matrix(a, b), expected, rtol=0, atol=1e-12)


@pytest.mark.parametrize(("n", "m"), [(0, 0), (0, 3), (2, 0), (1, 1), (5, 4)])
def test_iou_shapes(n, m):
    rng = np.random.default_rng(n * 10 + m)
    a = np.sort(rng.uniform(0, 50, (n, 2, 2)), axis=1).reshape(n, 4)[:, [0, 2, 1, 3]]
    b = np.sort(rng.uniform(0, 50, (m, 2, 2)), axis=1).reshape(m, 4)[:, [0, 2, 1, 3]]
    assert iou_matrix(a, b).shape == (n, m)


def test_iou_zero_area_is_zero():
    z = np.array([[1, 1, 1, 1]], float)
    assert iou_matrix(z, z)[0, 0] == 0.0


def test_iou_shape_error():
    with pytest.raises(ShapeError, match=r"boxes_a_xyxy: expected shape \(None, 4\)"):
        iou_matrix(np.zeros((2, 3)), np.zeros((1, 4)))


@settings(max_examples=60, deadline=None)
@given(
    st.lists(
        st.tuples(
            st.floats(0, 100), st.floats(0, 100), st.floats(0.5, 50), st.floats(0.5, 50)
        ),
        min_size=1,
        max_size=6,
    )
)
def test_iou_symmetric_bounded_and_self_one(xywh):
    b = np.array([[x, y, x + w, y + h] for x, y, w, h in xywh])
    m = iou_matrix(b, b)
    np.testing.assert_allclose(m, m.T, atol=1e-12)
    assert np.all((m >= 0) & (m <= 1 + 1e-12))
    np.testing.assert_allclose(np.diag(m), 1.0, atol=1e-12)


def test_associate_optimal_not_greedy():
    # Greedy on the best pair (t0-d0, IoU 0.82) would leave t1 without an admissible partner;
    # the assignment matches both tracks (t0-d1 and t1-d0, IoU 0.43 each).
    tracks = np.array([[0, 0, 10, 10], [5, 0, 15, 10]], float)
    dets = np.array([[1, 0, 11, 10], [-4, 0, 6, 10]], float)
    iou = iou_matrix(tracks, dets)
    np.testing.assert_allclose(iou, [[9 / 11, 6 / 14], [6 / 14, 1 / 19]])
    a = associate_iou(tracks, dets, iou_gate=0.3)
    np.testing.assert_array_equal(a.matches, [[0, 1], [1, 0]])
    assert a.unmatched_tracks.size == 0 and a.unmatched_detections.size == 0


def test_associate_gate_and_unmatched():
    tracks = np.array([[0, 0, 10, 10], [100, 100, 110, 110], [50, 50, 60, 60]], float)
    dets = np.array([[1, 1, 11, 11], [200, 200, 210, 210], [55, 50, 65, 60]], float)
    a = associate_iou(tracks, dets, iou_gate=0.4)  # t2-d2 has IoU 1/3: gated out
    np.testing.assert_array_equal(a.matches, [[0, 0]])
    np.testing.assert_array_equal(a.unmatched_tracks, [1, 2])
    np.testing.assert_array_equal(a.unmatched_detections, [1, 2])
    b = associate_iou(tracks, dets, iou_gate=0.3)
    np.testing.assert_array_equal(b.matches, [[0, 0], [2, 2]])


def test_associate_empty_sides():
    a = associate_iou(np.zeros((0, 4)), np.array([[0, 0, 1, 1.0]]))
    assert a.matches.shape == (0, 2)
    np.testing.assert_array_equal(a.unmatched_detections, [0])
    b = associate_iou(np.array([[0, 0, 1, 1.0]]), np.zeros((0, 4)))
    np.testing.assert_array_equal(b.unmatched_tracks, [0])


def test_associate_gate_error():
    with pytest.raises(ShapeError, match=r"iou_gate: expected a value in \[0, 1\]"):
        associate_iou(np.zeros((0, 4)), np.zeros((0, 4)), iou_gate=-0.1)


# -- two stages (ByteTrack) ----------------------------------------------------------------------
T2 = np.array([[0, 0, 10, 10], [100, 0, 110, 10], [200, 0, 210, 10]], float)


def test_two_stage_low_scores_only_extend():
    """t0 takes the high d0; the low d1 extends t1; the low d3 (no track) is dropped, the high d2
    (no track) is returned to start one."""
    dets = np.array([[1, 0, 11, 10], [101, 0, 111, 10], [300, 0, 310, 10], [400, 0, 410, 10]], float)
    a = associate_two_stage(T2, dets, [0.9, 0.2, 0.8, 0.3], start_score=0.5)
    np.testing.assert_array_equal(a.matches, [[0, 0], [1, 1]])
    np.testing.assert_array_equal(a.unmatched_tracks, [2])
    np.testing.assert_array_equal(a.unmatched_detections, [2])


def test_two_stage_high_scores_come_first():
    """A high and a low detection overlap one track: the high one wins, whatever IoU is larger;
    the low one is dropped (it cannot start a track)."""
    tracks = T2[:1]
    dets = np.array([[3, 0, 13, 10], [0, 0, 10, 10]], float)  # the low one is the exact overlap
    a = associate_two_stage(tracks, dets, [0.6, 0.3], start_score=0.5)
    np.testing.assert_array_equal(a.matches, [[0, 0]])
    assert a.unmatched_detections.size == 0


def test_two_stage_gates_and_extendable():
    # IoU 9/11 = 0.82 passes a 0.5 extend gate, 0.5 not a 0.9 one
    dets = np.array([[1, 0, 11, 10]], float)
    assert associate_two_stage(T2[:1], dets, [0.2], start_score=0.5).matches.tolist() == [[0, 0]]
    assert associate_two_stage(T2[:1], dets, [0.2], start_score=0.5, extend_iou_gate=0.9).matches.size == 0
    # a track not extendable (tentative) takes no low-score detection, but still a high one
    assert associate_two_stage(T2[:1], dets, [0.2], start_score=0.5, extendable=[False]).matches.size == 0
    assert associate_two_stage(T2[:1], dets, [0.7], start_score=0.5,
                               extendable=[False]).matches.tolist() == [[0, 0]]  # fmt: skip


@given(st.integers(0, 5), st.integers(0, 6), st.integers(0, 2**31 - 1))
def test_two_stage_with_start_score_zero_is_one_association(n, m, seed):
    rng = np.random.default_rng(seed)
    xy = rng.uniform(0, 50, (n + m, 2))
    boxes = np.hstack([xy, xy + rng.uniform(5, 20, (n + m, 2))])
    tracks, dets = boxes[:n], boxes[n:]
    scores = rng.uniform(0, 1, m)
    a, b = associate_two_stage(tracks, dets, scores, start_score=0.0), associate_iou(tracks, dets)
    np.testing.assert_array_equal(a.matches, b.matches)
    np.testing.assert_array_equal(a.unmatched_tracks, b.unmatched_tracks)
    np.testing.assert_array_equal(a.unmatched_detections, b.unmatched_detections)
    # every detection is matched at most once, every track at most once
    c = associate_two_stage(tracks, dets, scores, start_score=0.5)
    assert len(set(c.matches[:, 0])) == len(c.matches) and len(set(c.matches[:, 1])) == len(c.matches)
    assert np.all(scores[c.unmatched_detections] >= 0.5)


def test_two_stage_errors():
    with pytest.raises(ShapeError, match="extendable: expected 3 flags"):
        associate_two_stage(T2, np.zeros((0, 4)), [], start_score=0.5, extendable=[True])
    with pytest.raises(ShapeError, match=r"extend_iou_gate: expected a value in \[0, 1\]"):
        associate_two_stage(T2, np.zeros((0, 4)), [], start_score=0.5, extend_iou_gate=2.0)
    with pytest.raises(ShapeError, match="detection_scores"):
        associate_two_stage(T2, np.zeros((2, 4)), [0.5], start_score=0.5)
