from __future__ import annotations

import cv2
import numpy as np
import pytest

from frontal3d.errors import DependencyError, InputDataError
from frontal3d.perception import box_trackers
from frontal3d.perception.box_trackers import (
    KltBoxTracker,
    MedianFlowBoxTracker,
    has_median_flow,
    make_box_tracker,
)

W, H = 320, 200
TEX_W, TEX_H = 60, 40


@pytest.fixture(scope="module")
def scene() -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(3)
    background = np.full((H, W, 3), 90, np.uint8)
    texture = cv2.GaussianBlur(rng.integers(0, 256, (TEX_H, TEX_W, 3), dtype=np.uint8), (3, 3), 0)
    return background, texture


def render(scene, x: float, y: float, scale: float = 1.0) -> np.ndarray:
    """Textured rectangle with its top-left corner at (x, y) px, sub-pixel, scaled."""
    background, texture = scene
    m = np.array([[scale, 0.0, x], [0.0, scale, y]])
    out = background.copy()
    warped = cv2.warpAffine(texture, m, (W, H), flags=cv2.INTER_LINEAR)
    mask = cv2.warpAffine(np.full((TEX_H, TEX_W), 255, np.uint8), m, (W, H), flags=cv2.INTER_LINEAR)
    a = (mask.astype(np.float64) / 255.0)[..., None]
    return np.round(a * warped + (1.0 - a) * out).astype(np.uint8)


def _trackers() -> list:
    out = [pytest.param(KltBoxTracker, id="klt")]
    out.append(
        pytest.param(
            MedianFlowBoxTracker,
            id="medianflow",
            marks=pytest.mark.skipif(not has_median_flow(), reason="cv2.legacy absent"),
        )
    )
    return out


@pytest.mark.parametrize("cls", _trackers())
def test_translation_recovered_within_1px(scene, cls):
    x0, y0 = 80.0, 70.0
    tracker = cls()
    tracker.init(render(scene, x0, y0), [x0, y0, x0 + TEX_W, y0 + TEX_H])
    vx, vy = 2.7, -1.3  # px / frame, sub-pixel
    for k in range(1, 9):
        ok, box = tracker.update(render(scene, x0 + vx * k, y0 + vy * k))
        assert ok
        expected = np.array([x0 + vx * k, y0 + vy * k, x0 + vx * k + TEX_W, y0 + vy * k + TEX_H])
        np.testing.assert_allclose(box, expected, atol=1.0)


@pytest.mark.parametrize("cls", _trackers())
def test_scale_change_followed(scene, cls):
    x0, y0 = 100.0, 60.0
    tracker = cls()
    tracker.init(render(scene, x0, y0), [x0, y0, x0 + TEX_W, y0 + TEX_H])
    s = 1.0
    for _ in range(5):
        s *= 1.04  # the object approaches: 4 % per frame
        ok, box = tracker.update(render(scene, x0, y0, scale=s))
        assert ok
    width = box[2] - box[0]
    assert width == pytest.approx(TEX_W * s, rel=0.05)


def test_klt_reports_failure_when_texture_vanishes(scene):
    background, _ = scene
    x0, y0 = 80.0, 70.0
    tracker = KltBoxTracker()
    tracker.init(render(scene, x0, y0), [x0, y0, x0 + TEX_W, y0 + TEX_H])
    ok, _ = tracker.update(np.zeros_like(background))  # a black frame: nothing to track
    assert not ok


def test_klt_same_as_medianflow_on_translation(scene):
    if not has_median_flow():
        pytest.skip("cv2.legacy absent")
    x0, y0 = 60.0, 50.0
    boxes = []
    for cls in (KltBoxTracker, MedianFlowBoxTracker):
        t = cls()
        t.init(render(scene, x0, y0), [x0, y0, x0 + TEX_W, y0 + TEX_H])
        for k in range(1, 5):
            ok, b = t.update(render(scene, x0 + 3.2 * k, y0 + 0.6 * k))
            assert ok
        boxes.append(b)
    np.testing.assert_allclose(boxes[0], boxes[1], atol=1.0)


def test_update_before_init_and_bad_box(scene):
    with pytest.raises(InputDataError, match="before init"):
        KltBoxTracker().update(render(scene, 0, 0))
    with pytest.raises(InputDataError, match="at least 1 px"):
        KltBoxTracker().init(render(scene, 0, 0), [10, 10, 10.5, 30])


def test_make_box_tracker_options(monkeypatch):
    assert isinstance(make_box_tracker("klt"), KltBoxTracker)
    with pytest.raises(InputDataError, match="flow: expected"):
        make_box_tracker("lucas")  # type: ignore[arg-type]
    # without cv2.legacy: auto falls back to KLT, an explicit request fails clearly
    monkeypatch.setattr(box_trackers, "has_median_flow", lambda: False)
    assert isinstance(make_box_tracker("auto"), KltBoxTracker)
    with pytest.raises(DependencyError, match="cv2.legacy"):
        make_box_tracker("medianflow")
