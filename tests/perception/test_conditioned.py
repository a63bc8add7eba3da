"""The conditioned detector (``--enhance``): what the inner detector sees, the automatic switch."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from frontal3d.errors import InputDataError
from frontal3d.perception.detections import Detections
from frontal3d.perception.detectors import build_detector
from frontal3d.perception.detectors.conditioned import (
    AUTO_DARK_THRESHOLD,
    AUTO_HAZE_THRESHOLD,
    DEFAULT_ENHANCE,
    ENHANCE_MODES,
    ConditionedDetector,
    choose_operation,
    condition_frame,
    haze_statistic,
    parse_enhance,
)
from frontal3d.perception.detectors.conditioning import clahe_luminance, dehaze_dark_channel, gamma_correct
from frontal3d.sim.haze import add_haze, rising_transmission


class Recorder:
    """A detector that keeps the frames it was given."""

    class_names = {3: "car"}
    score_threshold = 0.4

    def __init__(self) -> None:
        self.seen: list[np.ndarray] = []

    def detect(self, frame_bgr):
        self.seen.append(frame_bgr)
        return Detections.empty(self.class_names)


@pytest.fixture
def scene() -> np.ndarray:
    img = np.random.default_rng(5).integers(0, 256, size=(60, 90, 3), dtype=np.uint8)
    img[:10] = 200
    return img


def test_none_passes_the_frame_itself(scene):
    assert condition_frame(scene, "none") is scene


@pytest.mark.parametrize(("mode", "op"), [("clahe", clahe_luminance), ("dehaze", dehaze_dark_channel)])
def test_the_inner_detector_sees_the_conditioned_frame(scene, mode, op):
    inner = Recorder()
    det = ConditionedDetector(inner, mode)
    hazy = add_haze(scene, 0.4)
    det.detect(hazy)
    assert np.array_equal(inner.seen[0], op(hazy))
    assert det.class_names == {3: "car"} and det.score_threshold == 0.4


def test_auto_dehazes_hazy_frames_and_brightens_dark_ones(scene):
    hazy = add_haze(scene, 0.4)
    dark = (scene // 2).astype(np.uint8)  # mean luminance ~0.3, still clear (dark channel ~0)
    assert haze_statistic(scene) < AUTO_HAZE_THRESHOLD < haze_statistic(hazy)
    assert cv2.cvtColor(scene, cv2.COLOR_BGR2GRAY).mean() / 255 > AUTO_DARK_THRESHOLD
    assert choose_operation(hazy, "auto") == "dehaze" and choose_operation(scene, "auto") == "none"
    assert choose_operation(dark, "auto") == "gamma"
    assert choose_operation(hazy, "clahe") == "clahe"
    inner = Recorder()
    det = ConditionedDetector(inner, "auto")
    for frame in (scene, hazy, dark):
        det.detect(frame)
    assert inner.seen[0] is scene
    assert np.array_equal(inner.seen[1], dehaze_dark_channel(hazy))
    assert np.array_equal(inner.seen[2], gamma_correct(dark))
    grey = [cv2.cvtColor(f, cv2.COLOR_BGR2GRAY).mean() for f in (dark, inner.seen[2])]
    assert grey[1] > grey[0]


def test_build_detector_wraps_unless_told_none():
    det = build_detector("ssd", enhance="auto")
    assert isinstance(det, ConditionedDetector) and det.mode == "auto"
    assert set(det.class_names.values()) == {"car", "bus", "truck"}
    assert not isinstance(build_detector("ssd", enhance="none"), ConditionedDetector)
    default = build_detector("ssd")  # the default conditioning is auto (docs/adverse.md, "The default")
    assert isinstance(default, ConditionedDetector) and default.mode == DEFAULT_ENHANCE == "auto"


@pytest.mark.parametrize("bad", ["fog", "", "dehaze2"])
def test_unknown_mode_is_one_clear_error(bad):
    with pytest.raises(InputDataError, match="enhance: expected one of none, auto, clahe"):
        parse_enhance(bad)
    with pytest.raises(InputDataError, match="enhance: expected one of"):
        build_detector("ssd", enhance=bad)


def test_modes_parse():
    assert parse_enhance(None) == DEFAULT_ENHANCE and parse_enhance(" CLAHE ") == "clahe"
    assert all(parse_enhance(m) == m for m in ENHANCE_MODES)
    with pytest.raises(InputDataError, match="inner: expected a detector"):
        ConditionedDetector(object(), "clahe")  # type: ignore[arg-type]


@pytest.mark.data
def test_switch_on_kitti_frames(kitti_frames):
    """Every 3rd frame of KITTI 0000: the clear ones (under-exposed: mean luminance 0.3-0.4) get
    the gamma step, every hazy one (uniform t = 0.3..0.6 and t rising 0.2 -> 0.6, A = 200) is
    dehazed. Measured on all 154 frames: the haze statistic is 0.098-0.204 clear, >= 0.373 hazy
    (t = 0.6 the highest transmission)."""
    frames = kitti_frames[::3]
    rising = rising_transmission(frames[0].shape, horizon_row_px=86.427)
    clear = [haze_statistic(f) for f in frames]
    assert max(clear) < AUTO_HAZE_THRESHOLD
    assert all(choose_operation(f, "auto") == "gamma" for f in frames)
    for t in (0.3, 0.4, 0.5, 0.6, rising):
        hazy = [add_haze(f, t) for f in frames]
        assert min(haze_statistic(h) for h in hazy) > AUTO_HAZE_THRESHOLD
        assert all(choose_operation(h, "auto") == "dehaze" for h in hazy)
