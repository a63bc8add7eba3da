from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from frontal3d.errors import ShapeError
from frontal3d.perception.association import associate_iou, iou_matrix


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
