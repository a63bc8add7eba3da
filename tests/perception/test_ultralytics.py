from __future__ import annotations

import importlib.util
import sys
import types
from types import SimpleNamespace

import numpy as np
import pytest

from frontal3d.errors import DependencyError, InputDataError
from frontal3d.perception.detectors.ultralytics import UltralyticsDetector


@pytest.mark.skipif(importlib.util.find_spec("ultralytics") is not None, reason="ultralytics installed")
def test_missing_package_is_a_clear_dependency_error(tmp_path):
    w = tmp_path / "yolov8n.pt"
    w.write_bytes(b"x")
    with pytest.raises(DependencyError, match=r"pip install 'frontal3d\[ultralytics\]'"):
        UltralyticsDetector(w)


class FakeYOLO:
    """Stands in for ultralytics.YOLO: records the predict call, returns fixed boxes."""

    names = {0: "person", 1: "bicycle", 2: "car", 3: "motorcycle", 4: "airplane", 5: "bus", 6: "train",
             7: "truck"}  # fmt: skip
    last_kwargs: dict = {}

    def __init__(self, path):
        self.path = path

    def predict(self, img, **kwargs):
        FakeYOLO.last_kwargs = kwargs
        boxes = SimpleNamespace(
            xyxy=np.array([[10.0, 20.0, 50.0, 60.0], [-5.0, 30.0, 700.0, 90.0]], np.float32),
            conf=np.array([0.9, 0.4], np.float32),
            cls=np.array([2.0, 7.0], np.float32),
        )
        return [SimpleNamespace(boxes=boxes)]


@pytest.fixture
def fake_ultralytics(monkeypatch):
    mod = types.ModuleType("ultralytics")
    mod.YOLO = FakeYOLO  # type: ignore[attr-defined]
    monkeypatch.setitem(sys.modules, "ultralytics", mod)
    return mod


def test_adapter_with_a_stand_in_package(fake_ultralytics, tmp_path):
    w = tmp_path / "model.pt"
    w.write_bytes(b"x")
    det = UltralyticsDetector(w, score_threshold=0.3, input_size=320)
    d = det.detect(np.zeros((100, 640, 3), np.uint8))
    np.testing.assert_allclose(d.boxes_xyxy, [[10, 20, 50, 60], [0, 30, 640, 90]])  # clipped
    np.testing.assert_array_equal(d.class_ids, [2, 7])
    assert d.class_names == {2: "car", 5: "bus", 7: "truck"}
    kw = FakeYOLO.last_kwargs
    assert kw["classes"] == [2, 5, 7] and kw["conf"] == 0.3 and kw["imgsz"] == 320
    assert kw["agnostic_nms"] is True and kw["device"] == "cpu"


def test_weights_must_be_a_local_file(fake_ultralytics):
    with pytest.raises(InputDataError, match="nothing is downloaded"):
        UltralyticsDetector("yolov8n.pt")
