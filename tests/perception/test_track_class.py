"""A track's class is the score-weighted majority of its detections; the detector-frame counts."""

from __future__ import annotations

import numpy as np

from frontal3d.perception.detections import Detections
from frontal3d.perception.tracking import MultiObjectTracker

W, H = 320, 200
BLANK = np.zeros((H, W, 3), np.uint8)
BOX = (50, 60, 150, 140)
NAMES = {3: "car", 6: "bus", 8: "truck"}


class StillBox:
    def init(self, frame_bgr, box_xyxy):
        self.box = np.asarray(box_xyxy, float).copy()

    def update(self, frame_bgr):
        return True, self.box.copy()


def _det(cls: int, score: float) -> Detections:
    return Detections(np.array([BOX], float), [score], [cls], NAMES)


def _classes(feed: dict[int, Detections], n: int) -> tuple[list[str], MultiObjectTracker]:
    mot = MultiObjectTracker(box_tracker_factory=StillBox, detect_every=1, reid_max_age=0)
    out = []
    for k in range(n):
        st = mot.update(BLANK, k, 0.1 * k, detections=feed.get(k, Detections.empty(NAMES)))
        out.append(st.class_names[int(st.class_id[0])] if len(st) else "-")
    return out, mot


def test_one_bus_detection_does_not_relabel_a_truck():
    """The issue's truck cab: truck on most frames, ``bus`` once (at a higher score): still a truck."""
    feed = {0: _det(8, 0.6), 1: _det(8, 0.5), 2: _det(6, 0.7), 3: _det(8, 0.5), 4: _det(8, 0.55)}
    names, _ = _classes(feed, 5)
    assert names == ["truck"] * 5


def test_the_class_follows_the_weight_of_evidence():
    # car once, then bus on every frame: bus once its summed score passes the car's
    feed = {0: _det(3, 0.9), 1: _det(6, 0.5), 2: _det(6, 0.5), 3: _det(6, 0.5)}
    names, _ = _classes(feed, 4)
    assert names == ["car", "car", "bus", "bus"]  # 0.9 vs 0.5, then 0.9 vs 1.0


def test_detector_frame_counts():
    feed = {0: _det(3, 0.9), 1: _det(3, 0.9), 4: _det(3, 0.8)}
    _, mot = _classes(feed, 6)
    assert mot.n_detector_frames == 6 and mot.n_frames_with_detections == 3
