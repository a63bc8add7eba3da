from __future__ import annotations

import numpy as np
import pytest

from frontal3d.errors import Frontal3dError, ShapeError
from frontal3d.perception.detections import Detections, contact_points_uv


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(7)


def _random_dets(rng: np.random.Generator, n: int) -> Detections:
    xy = rng.uniform(0, 500, size=(n, 2))
    wh = rng.uniform(1, 80, size=(n, 2))
    return Detections(np.hstack([xy, xy + wh]), rng.uniform(0, 1, n), rng.integers(1, 9, n), {3: "car"})


@pytest.mark.parametrize("n", [0, 1, 5])
def test_shapes_and_len(rng, n):
    d = _random_dets(rng, n)
    assert len(d) == n
    assert d.boxes_xyxy.shape == (n, 4)
    assert d.scores.shape == (n,)
    assert d.class_ids.shape == (n,) and d.class_ids.dtype == np.int64
    assert d.contact_points_px().shape == (n, 2)


def test_empty():
    d = Detections.empty({3: "car"})
    assert len(d) == 0 and d.boxes_xyxy.shape == (0, 4)
    assert d.class_names[3] == "car"


def test_contact_points_are_bottom_centre():
    d = Detections([[10, 20, 30, 60], [0, 0, 1, 2]], [0.5, 0.9], [3, 8])
    np.testing.assert_array_equal(d.contact_points_px(), [[20.0, 60.0], [0.5, 2.0]])


def test_contact_points_uv_values_shapes_and_errors():
    got = contact_points_uv([[10, 20, 30, 60], [0, 0, 1, 2], [-4.5, 3.0, 5.5, 7.25]])
    assert got.shape == (3, 2) and got.dtype == np.float64
    np.testing.assert_array_equal(got, [[20.0, 60.0], [0.5, 2.0], [0.5, 7.25]])
    assert contact_points_uv(np.zeros((0, 4))).shape == (0, 2)
    for bad in ([10, 20, 30, 60], np.zeros((2, 3)), np.zeros((1, 2, 4))):
        with pytest.raises(ShapeError, match=r"box_xyxy: expected shape \(N, 4\)") as err:
            contact_points_uv(bad)
        assert isinstance(err.value, Frontal3dError)


def test_arrays_are_copied_and_read_only():
    boxes = np.array([[0.0, 0.0, 10.0, 10.0]])
    d = Detections(boxes, [0.5], [3])
    boxes[0, 0] = 5.0
    assert d.boxes_xyxy[0, 0] == 0.0
    with pytest.raises(ValueError, match="read-only"):
        d.boxes_xyxy[0, 0] = 1.0
    with pytest.raises(AttributeError):
        d.scores = np.zeros(1)  # type: ignore[misc]


@pytest.mark.parametrize(
    ("boxes", "scores", "ids", "match"),
    [
        ([[0, 0, 10, 10]], [0.5, 0.6], [3], "same number N"),
        ([[0, 0, 10]], [0.5], [3], r"boxes_xyxy: expected shape \(N, 4\)"),
        ([[10, 0, 5, 10]], [0.5], [3], "x2 >= x1"),
        ([[0, 10, 5, 2]], [0.5], [3], "y2 >= y1"),
        ([[0, 0, np.nan, 10]], [0.5], [3], "finite"),
        ([[0, 0, 10, 10]], [1.5], [3], r"scores: expected values in \[0, 1\]"),
        ([[0, 0, 10, 10]], [-0.1], [3], r"scores: expected values in \[0, 1\]"),
        ([[0, 0, 10, 10]], [0.5], [2.5], "class_ids: expected integers"),
        ([[0, 0, 10, 10]], [[0.5]], [3], r"scores: expected shape \(N\)"),
    ],
)
def test_validation_errors(boxes, scores, ids, match):
    with pytest.raises(ShapeError, match=match):
        Detections(boxes, scores, ids)


def test_filter_mask_and_indices(rng):
    d = _random_dets(rng, 5)
    mask = d.scores > 0.5
    f = d.filter(mask)
    assert len(f) == int(mask.sum())
    np.testing.assert_array_equal(f.boxes_xyxy, d.boxes_xyxy[mask])
    g = d.filter(np.array([4, 0]))
    np.testing.assert_array_equal(g.class_ids, d.class_ids[[4, 0]])
    assert len(d.filter(np.array([], dtype=np.int64))) == 0
    assert g.class_names == d.class_names


def test_filter_errors(rng):
    d = _random_dets(rng, 3)
    with pytest.raises(ShapeError, match=r"boolean array of shape \(3,\)"):
        d.filter(np.array([True, False]))
    with pytest.raises(ShapeError, match="booleans or integer indices"):
        d.filter(np.array([0.5]))


def test_nms_known_values():
    # box 1 overlaps box 0 with IoU 81/119 = 0.68; box 2 overlaps box 0 with IoU 50/150 = 0.33
    boxes = [[0, 0, 10, 10], [1, 1, 11, 11], [5, 0, 15, 10], [100, 100, 110, 110]]
    d = Detections(boxes, [0.9, 0.8, 0.7, 0.0], [3, 6, 3, 8])
    kept = d.nms(0.45)
    np.testing.assert_array_equal(kept.boxes_xyxy, np.array(boxes, float)[[0, 2, 3]])
    np.testing.assert_allclose(kept.scores, [0.9, 0.7, 0.0])
    assert len(d.nms(0.3)) == 2  # box 2 suppressed too
    assert len(d.nms(0.45, class_agnostic=False)) == 4  # box 1 is another class


def test_nms_errors_and_empty():
    assert len(Detections.empty().nms(0.5)) == 0
    with pytest.raises(ShapeError, match="iou_threshold"):
        Detections.empty().nms(1.5)


def test_concatenate_merges_names(rng):
    a = Detections([[0, 0, 1, 1]], [0.5], [3], {3: "car"})
    b = Detections([[2, 2, 3, 3]], [0.6], [6], {6: "bus"})
    c = Detections.concatenate([a, b])
    assert len(c) == 2 and dict(c.class_names) == {3: "car", 6: "bus"}
    assert len(Detections.concatenate([])) == 0
