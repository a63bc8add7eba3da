"""Riders joined with their two-wheelers (``perception/detectors/riders.py``) and the grouped NMS."""

from __future__ import annotations

import numpy as np
import pytest

from frontal3d.errors import InputDataError, ShapeError
from frontal3d.perception.detections import Detections
from frontal3d.perception.detectors.riders import (
    PARTNER_MIN_SCORE,
    RiderJoiningDetector,
    join_riders,
    joins_riders,
    rider_on,
    suppression_groups,
)

NAMES = {1: "person", 2: "bicycle", 3: "car", 4: "motorcycle"}
# a cyclist seen from behind, as the SSD boxes it on KITTI 0000 at 7 m: the rider (head to the feet on
# the pedals) and the bicycle under it (handlebar to the road), overlapping with IoU 0.46
RIDER = [100.0, 20.0, 130.0, 90.0]
BIKE = [98.0, 50.0, 132.0, 100.0]


def _dets(rows):
    rows = list(rows)
    if not rows:
        return Detections.empty(NAMES)
    boxes, scores, ids = zip(*rows, strict=True)
    return Detections(np.array(boxes, float), np.array(scores, float), np.array(ids), NAMES)


def test_a_rider_and_its_bicycle_become_one_cyclist_box():
    out = join_riders(_dets([(RIDER, 0.8, 1), (BIKE, 0.15, 2)]), min_score=0.4)
    assert len(out) == 1 and out.class_names[int(out.class_ids[0])] == "bicycle"
    np.testing.assert_allclose(out.boxes_xyxy[0], [98, 20, 132, 100])  # the union: reaches the road
    assert out.scores[0] == pytest.approx(0.8)  # the higher of the two
    motor = join_riders(_dets([(RIDER, 0.5, 1), (BIKE, 0.9, 4)]), min_score=0.4)
    assert [motor.class_names[int(c)] for c in motor.class_ids] == ["motorcycle"] and motor.scores[0] == 0.9


@pytest.mark.parametrize(
    ("rider", "why"),
    [
        ([140.0, 20.0, 170.0, 100.0], "beside the bicycle: centre column outside it"),
        ([100.0, 60.0, 130.0, 100.0], "head below the bicycle's top"),
        ([100.0, 0.0, 130.0, 45.0], "feet above the bicycle's top"),
        ([100.0, 20.0, 130.0, 125.0], "feet far below the bicycle's bottom"),
    ],
)
def test_a_person_not_on_the_bicycle_is_not_joined(rider, why):
    assert not rider_on(np.array([rider]), np.array([BIKE]))[0, 0], why
    out = join_riders(_dets([(rider, 0.8, 1), (BIKE, 0.15, 2)]), min_score=0.4)
    assert [out.class_names[int(c)] for c in out.class_ids] == ["person"]  # the lone bicycle scores too low


def test_thresholds_of_the_join():
    # a weak rider joins nothing and goes; a strong lone bicycle stays; a partner under its floor is ignored
    out = join_riders(_dets([(RIDER, 0.3, 1), (BIKE, 0.6, 2)]), min_score=0.4)
    assert [out.class_names[int(c)] for c in out.class_ids] == ["bicycle"]
    np.testing.assert_allclose(out.boxes_xyxy[0], BIKE)
    out = join_riders(_dets([(RIDER, 0.8, 1), (BIKE, PARTNER_MIN_SCORE / 2, 2)]), min_score=0.4)
    np.testing.assert_allclose(out.boxes_xyxy, [RIDER])
    # cars are untouched, whatever their place; a car under the threshold goes
    car = [90.0, 50.0, 200.0, 110.0]
    out = join_riders(_dets([(car, 0.9, 3), (car, 0.2, 3)]), min_score=0.4)
    assert len(out) == 1 and out.class_ids[0] == 3
    assert len(join_riders(_dets([]), min_score=0.4)) == 0


def test_each_bicycle_takes_one_rider_the_strongest_first():
    other = [102.0, 22.0, 128.0, 88.0]  # a second person box on the same rider
    out = join_riders(_dets([(other, 0.5, 1), (RIDER, 0.9, 1), (BIKE, 0.2, 2)]), min_score=0.4)
    names = [out.class_names[int(c)] for c in out.class_ids]
    assert names == ["bicycle", "person"] and out.scores.tolist() == [0.9, 0.5]
    np.testing.assert_allclose(out.boxes_xyxy[1], other)


def test_rider_on_shapes_and_errors():
    assert rider_on(np.zeros((0, 4)), np.zeros((3, 4))).shape == (0, 3)
    assert rider_on(np.array([RIDER] * 5), np.array([BIKE, BIKE])).shape == (5, 2)
    with pytest.raises(InputDataError, match=r"min_score: expected a confidence in \[0, 1\], got 1.5"):
        join_riders(_dets([]), min_score=1.5)
    with pytest.raises(InputDataError, match="partner_min_score"):
        join_riders(_dets([]), min_score=0.4, partner_min_score=-1)


def test_joins_riders_and_groups():
    assert joins_riders(("person", "bicycle")) and joins_riders(["Motorcycle", "person", "car"])
    assert not joins_riders(("person",)) and not joins_riders(("car", "bicycle"))
    g = suppression_groups(np.array([1, 2, 3, 4, 9]), NAMES)
    assert g.tolist() == [1, 2, 0, 2, 0]  # riders, two-wheelers, the rest (an unknown id too)


def test_grouped_nms_keeps_a_rider_and_its_bicycle():
    d = _dets([(RIDER, 0.8, 1), (BIKE, 0.7, 2), ([99.0, 51.0, 131.0, 99.0], 0.6, 4)])
    assert len(d.nms(0.45)) == 1  # one class-agnostic NMS: the rider (IoU 0.46, 0.47) suppresses both
    assert len(d.nms(0.45, groups=np.zeros(3, int))) == 1  # one group given: the same
    kept = d.nms(0.45, groups=suppression_groups(d.class_ids, d.class_names))
    # the rider stays beside its bicycle; the motorcycle box on the bicycle is a duplicate in its group
    assert sorted(kept.class_names[int(c)] for c in kept.class_ids) == ["bicycle", "person"]
    with pytest.raises(ShapeError, match=r"groups: expected shape \(3,\)"):
        d.nms(0.45, groups=[0, 1])
    with pytest.raises(ShapeError, match="only with class_agnostic=True"):
        d.nms(0.45, class_agnostic=False, groups=[0, 1, 2])


class _Fixed:
    class_names = NAMES

    def __init__(self, dets):
        self.dets = dets

    def detect(self, frame_bgr):
        return self.dets


def test_rider_joining_detector():
    inner = _Fixed(_dets([(RIDER, 0.8, 1), (BIKE, 0.15, 2), ([0.0, 0.0, 5.0, 5.0], 0.2, 3)]))
    det = RiderJoiningDetector(inner, min_score=0.4)
    assert det.score_threshold == 0.4 and det.class_names == NAMES
    out = det.detect(np.zeros((120, 200, 3), np.uint8))
    assert [out.class_names[int(c)] for c in out.class_ids] == ["bicycle"]
    with pytest.raises(InputDataError, match="inner: expected a detector"):
        RiderJoiningDetector(object(), min_score=0.4)
    with pytest.raises(InputDataError, match="min_score"):
        RiderJoiningDetector(inner, min_score=2.0)
