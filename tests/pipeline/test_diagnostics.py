"""No silent empty run: the warning of a run with no track or rare detections, in the library."""

from __future__ import annotations

import json
import logging

import cv2
import numpy as np
import pytest

from frontal3d.errors import InputDataError
from frontal3d.perception.detections import Detections
from frontal3d.pipeline.diagnostics import MIN_DETECTION_SHARE, perception_warnings
from frontal3d.pipeline.ego import resolve_ego
from frontal3d.pipeline.run import run_source
from frontal3d.pipeline.sources import open_source

LOGGER = "frontal3d.pipeline.diagnostics"


def _folder(tmp_path, n: int, *, texture: bool) -> object:
    """``n`` identical 128x96 frames (grey, or a fixed noise texture Median-flow can follow)."""
    d = tmp_path / "imgs"
    d.mkdir()
    img = np.random.default_rng(0).integers(0, 255, (96, 128, 3), dtype=np.uint8) if texture else (
        np.full((96, 128, 3), 120, np.uint8))  # fmt: skip
    for k in range(n):
        cv2.imwrite(str(d / f"{k:04d}.png"), img)
    cal = tmp_path / "cam.json"
    cal.write_text(json.dumps({"fx": 100.0, "fy": 100.0, "cx": 64.0, "cy": 40.0, "fps": 10}))
    return open_source(d, calib=cal)


def _run(src, **kw):
    ego, _ = resolve_ego(src, no_ego=True)
    return run_source(src, ego=ego, out_dir=None, handle_sigint=False, **kw)[0]


# ------------------------------------------------------------------------------------ the rule
def test_no_warning_when_tracks_come_from_enough_detector_frames():
    assert (
        perception_warnings(n_frames=100, n_tracks=3, n_detector_frames=20, n_frames_with_detections=1) == ()
    )
    assert perception_warnings(n_frames=0, n_tracks=0, n_detector_frames=0, n_frames_with_detections=0) == ()
    assert (
        perception_warnings(n_frames=9, n_tracks=1, n_detector_frames=None, n_frames_with_detections=None)
        == ()
    )


def test_the_messages_name_numbers_causes_and_options():
    (w,) = perception_warnings(n_frames=50, n_tracks=0, n_detector_frames=10, n_frames_with_detections=0,
                               detect_every=5, classes=("car", "bus", "truck"),
                               score_threshold=0.4)  # fmt: skip
    assert w.startswith(
        "no tracks in 50 frames: the detector found objects in 0 of the 10 frames it ran on (0 %)"
    )
    assert "classes car,bus,truck; score >= 0.4" in w
    for option in ("--detect-every 1", "--score", "--classes", "contrast"):
        assert option in w
    assert "repeated" not in w  # nothing detected: the confirmation rule is not the cause
    (w,) = perception_warnings(n_frames=50, n_tracks=0, n_detector_frames=10, n_frames_with_detections=2,
                               detect_every=5)  # fmt: skip
    assert "found objects in 2 of the 10 frames" in w and "not repeated on 2 detector frames in a row" in w
    assert "every 5 frames" in w and "touch the image bottom" in w
    (w,) = perception_warnings(n_frames=3, n_tracks=0, n_detector_frames=1, n_frames_with_detections=1)
    assert "the run is too short: 1 detector frame(s), a track needs 2" in w
    # tracks, but detections in under 5 % of the detector frames
    (w,) = perception_warnings(n_frames=400, n_tracks=1, n_detector_frames=80, n_frames_with_detections=3)
    assert w.startswith(
        "the detector found objects in 3 of the 80 frames it ran on (4 %), under 5 %: 1 track(s)"
    )
    assert (
        perception_warnings(n_frames=400, n_tracks=1, n_detector_frames=80, n_frames_with_detections=4) == ()
    )
    assert MIN_DETECTION_SHARE == 0.05
    (w,) = perception_warnings(n_frames=9, n_tracks=0, n_detector_frames=None, n_frames_with_detections=None)
    assert "from the given 2-D boxes" in w


# ----------------------------------------------------------------------------------- real runs
def test_a_run_where_nothing_is_detected_warns_and_completes(tmp_path, caplog):
    src = _folder(tmp_path, 12, texture=False)
    with caplog.at_level(logging.WARNING, logger=LOGGER):
        s = _run(src, detector="ssd", classes=("car", "person"), score_threshold=0.5)
    assert s.status == "completed" and s.n_frames == 12 and s.n_tracks == 0
    # the adaptive schedule searches every frame while nothing is confirmed (fixed: frames 0, 5, 10)
    assert s.n_detector_frames == 12 and s.n_frames_with_detections == 0
    (w,) = s.warnings
    assert "no tracks in 12 frames" in w and "classes car,person; score >= 0.5" in w
    assert [r.getMessage() for r in caplog.records if r.name == LOGGER] == [w]


class _RareDetector:
    """Finds one box (a 30 px tall object standing on the road) on its first two calls only."""

    class_names = {3: "car"}
    score_threshold = 0.4

    def __init__(self) -> None:
        self.calls = 0

    def detect(self, frame_bgr):
        self.calls += 1
        if self.calls > 2:
            return Detections.empty(self.class_names)
        return Detections(np.array([[44.0, 40.0, 84.0, 70.0]]), [0.9], [3], self.class_names)


def test_a_run_with_rare_detections_warns_with_its_numbers(tmp_path, caplog):
    src = _folder(tmp_path, 60, texture=True)
    with caplog.at_level(logging.WARNING, logger=LOGGER):
        s = _run(src, detector=_RareDetector(), detect_every=1, detect_mode="sync")
    assert s.status == "completed" and s.n_tracks == 1 and s.n_rows > 0
    assert s.n_detector_frames == 60 and s.n_frames_with_detections == 2
    (w,) = s.warnings
    assert w.startswith("the detector found objects in 2 of the 60 frames it ran on (3 %), under 5 %")
    assert any(r.getMessage() == w for r in caplog.records)


def test_detector_options_need_a_spec(tmp_path):
    from frontal3d.perception.tracked_boxes import TrackedBoxes

    src = _folder(tmp_path, 2, texture=False)
    tracks = TrackedBoxes(np.array([0]), np.array([1]), np.array([[40.0, 40.0, 80.0, 70.0]]), ("car",))
    with pytest.raises(InputDataError, match="detector: not used with tracks"):
        _run(src, tracks=tracks, detector="ssd")
    with pytest.raises(
        InputDataError, match="classes, tiles: options of a detector spec, not used with a built"
    ):
        _run(src, detector=_RareDetector(), classes=("car",), tiles=2)


@pytest.mark.data
def test_a_normal_kitti_run_carries_its_counts_and_no_warning(kitti_dir):
    src = open_source(kitti_dir)
    s = _run(src, max_frames=30, video=False, plots=False)
    assert s.warnings == () and s.n_tracks > 0
    assert s.n_detector_frames == 11 and s.n_frames_with_detections == 11  # adaptive (fixed: 6)
