"""Detector specs (``--detector``, ``--classes``, ``--score``, ``--tiles``): parsing, construction of
every adapter through :func:`build_detector`, the class mappings, and the errors."""

from __future__ import annotations

import importlib.util
import sys
import types
from pathlib import Path

import numpy as np
import pytest

from frontal3d.errors import DependencyError, InputDataError
from frontal3d.perception.detectors import (
    DEFAULT_SCORES,
    DetectorSpec,
    build_detector,
    make_detector,
    parse_classes,
    parse_detector_spec,
    score_thresholds,
)
from frontal3d.perception.detectors.base import COCO_NAMES, COCO_TF_IDS, VEHICLE_CLASSES, class_ids_for
from frontal3d.perception.detectors.riders import PARTNER_MIN_SCORE, RiderJoiningDetector


@pytest.mark.parametrize(
    ("spec", "expected"),
    [
        ("ssd", DetectorSpec("ssd")),
        (" SSD ", DetectorSpec("ssd")),
        ("ssd:models", DetectorSpec("ssd", Path("models"))),
        ("onnx:yolov8n.onnx", DetectorSpec("onnx", Path("yolov8n.onnx"))),
        ("onnx:C:/m/y.onnx", DetectorSpec("onnx", Path("C:/m/y.onnx"))),  # only the first ':' splits
        (
            "darknet:yolov3.cfg,yolov3.weights",
            DetectorSpec("darknet", Path("yolov3.weights"), Path("yolov3.cfg")),
        ),
        ("darknet:m/yolov3.weights", DetectorSpec("darknet", Path("m/yolov3.weights"), Path("m/yolov3.cfg"))),
        ("ultralytics:best.pt", DetectorSpec("ultralytics", Path("best.pt"))),
    ],
)
def test_parse_detector_spec(spec, expected):
    assert parse_detector_spec(spec) == expected


@pytest.mark.parametrize(
    ("spec", "match"),
    [
        ("yolo", r"expected one of ssd, onnx:PATH, darknet:CFG,WEIGHTS, ultralytics:PATH, got 'yolo'"),
        ("onnx", r"needs weights \(a model file\): give onnx:PATH"),
        ("ultralytics:", "give ultralytics:PATH"),
        ("darknet:a.cfg,b.weights,c,d", r"expected darknet:CFG,WEIGHTS \(two paths"),
        ("darknet:a.cfg,", r"expected darknet:CFG,WEIGHTS"),
    ],
)
def test_parse_detector_spec_errors(spec, match):
    with pytest.raises(InputDataError, match=match):
        parse_detector_spec(spec)


def test_parse_classes():
    assert parse_classes("car, bus,truck") == VEHICLE_CLASSES
    assert parse_classes("Person,bicycle,person") == ("person", "bicycle")
    assert parse_classes(["car"]) == ("car",)
    for bad in ("", "car,,bus", " , "):
        with pytest.raises(InputDataError, match="comma-separated class names"):
            parse_classes(bad)


def test_class_mappings_keep_truck_and_bus_apart():
    """COCO ``truck`` is TF id 8 and contiguous id 7; ``bus`` 6 and 5: never one for the other."""
    names = ("person", "bicycle", "car", "motorcycle", "bus", "truck")
    tf = class_ids_for(names, COCO_NAMES, COCO_TF_IDS)
    assert tf == {1: "person", 2: "bicycle", 3: "car", 4: "motorcycle", 6: "bus", 8: "truck"}
    yolo = class_ids_for(names, COCO_NAMES, range(len(COCO_NAMES)))
    assert yolo == {0: "person", 1: "bicycle", 2: "car", 3: "motorcycle", 5: "bus", 7: "truck"}
    with pytest.raises(
        InputDataError, match="COCO calls a pedestrian 'person'.*its classes: person, bicycle"
    ):
        class_ids_for(("pedestrian",), COCO_NAMES, COCO_TF_IDS)


def test_ssd_spec_classes_score_and_tiles():
    det = build_detector("ssd", classes=("person", "motorcycle"), score_threshold=0.25, tiles=3,
                         enhance="none")
    assert isinstance(det, RiderJoiningDetector)  # riders and what they ride: joined
    assert det.class_names == {1: "person", 4: "motorcycle"} and det.score_threshold == 0.25
    assert det.inner.score_threshold == PARTNER_MIN_SCORE and len(det.inner.windows(621, 187)) == 3
    conditioned = build_detector("ssd", classes=("person", "bicycle"))  # the default enhance: auto
    assert isinstance(conditioned.inner, RiderJoiningDetector) and conditioned.score_threshold == 0.4
    alone = build_detector("ssd", classes=("person",), score_threshold=0.25, enhance="none")  # no pair
    assert not isinstance(alone, RiderJoiningDetector) and alone.score_threshold == 0.25
    assert len(build_detector("ssd", tiles=1, enhance="none").windows(621, 187)) == 1  # the whole frame
    default = build_detector(enhance="none")
    assert default.class_names == {3: "car", 6: "bus", 8: "truck"} and default.score_threshold == 0.4
    assert len(default.windows(621, 187)) == 2 and len(default.windows(1280, 720)) == 1  # auto
    d = default.detect(np.zeros((187, 621, 3), np.uint8))
    assert len(d) == 0


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"score_threshold": 1.5}, r"score_threshold: expected a confidence in \[0, 1\], got 1.5"),
        ({"score_threshold": -0.1}, r"score_threshold: expected a confidence in \[0, 1\]"),
        ({"tiles": 0}, "tiles: expected an integer >= 1"),
        ({"tiles": 2.5}, "tiles: expected an integer >= 1"),
        ({"classes": ("lorry",)}, r"\['lorry'\] are not classes of this detector"),
    ],
)
def test_build_detector_option_errors(kwargs, match):
    with pytest.raises(InputDataError, match=match):
        build_detector("ssd", **kwargs)


def test_missing_model_files_are_named(tmp_path):
    for spec in (f"onnx:{tmp_path}/y.onnx", f"ultralytics:{tmp_path}/b.pt",
                 f"darknet:{tmp_path}/y.cfg,{tmp_path}/y.weights"):  # fmt: skip
        with pytest.raises(InputDataError, match=f"model file not found: '{tmp_path}"):
            build_detector(spec)
    (tmp_path / "y.weights").write_bytes(b"")
    with pytest.raises(InputDataError, match=f"Darknet cfg not found: '{tmp_path}/y.cfg'"):
        build_detector(f"darknet:{tmp_path}/y.weights")
    with pytest.raises(InputDataError, match="model folder not found"):
        build_detector(f"ssd:{tmp_path}/none")
    with pytest.raises(InputDataError, match="only the ssd detector tiles its input"):
        make_detector("onnx", weights=tmp_path / "y.weights", tiles=2)


# ------------------------------------------------------------------------ the adapters, end to end
def test_onnx_adapter_through_its_spec(tmp_path):
    pytest.importorskip("onnx")
    pytest.importorskip("onnxruntime")
    from test_yolo_onnx import constant_model, v8_output  # the generated tiny model of its own tests

    path = constant_model(tmp_path / "m.onnx", v8_output())
    det = build_detector(f"onnx:{path}", classes=("car", "bus", "truck", "person"), score_threshold=0.5)
    assert det.class_names == {2: "car", 5: "bus", 7: "truck", 0: "person"} and det.score_threshold == 0.5
    d = det.detect(np.zeros((200, 400, 3), np.uint8))
    names = sorted(d.class_names[int(c)] for c in d.class_ids)
    assert names == ["bus", "car", "person", "truck"]  # score >= 0.5; the 0.1 bus and duplicate car go
    only = build_detector(f"onnx:{path}", classes=("person",)).detect(np.zeros((200, 400, 3), np.uint8))
    assert [only.class_names[int(c)] for c in only.class_ids] == ["person"]


def test_onnx_without_onnxruntime_names_the_extra(tmp_path, monkeypatch):
    (tmp_path / "m.onnx").write_bytes(b"x")
    monkeypatch.setitem(sys.modules, "onnxruntime", None)  # import onnxruntime -> ImportError
    with pytest.raises(DependencyError, match=r"pip install 'frontal3d\[onnx\]'"):
        build_detector(f"onnx:{tmp_path / 'm.onnx'}")


def test_darknet_adapter_through_its_spec(tmp_path):
    import struct

    from test_darknet import CFG, _logit  # the 1x1-grid model of its own tests

    bias = np.array([0, 0, np.log(2), 0, _logit(0.8), _logit(0.9), _logit(0.1),
                     _logit(0.25), _logit(0.75), 0, np.log(0.5), _logit(0.6), _logit(0.2), _logit(0.7)],
                    np.float32)  # fmt: skip
    cfg, weights = tmp_path / "tiny.cfg", tmp_path / "tiny.weights"
    cfg.write_text(CFG)
    with weights.open("wb") as f:
        f.write(struct.pack("<iii", 0, 2, 0) + struct.pack("<q", 0))
        f.write(bias.tobytes() + np.zeros(14 * 3, np.float32).tobytes())
    # a two-class model: without its names the COCO ones are assumed, and the first frame says so
    det = build_detector(f"darknet:{cfg},{weights}", classes=("person", "bicycle"), score_threshold=0.3)
    assert det.class_names == {0: "person", 1: "bicycle"} and det.score_threshold == 0.3
    with pytest.raises(InputDataError, match="has 2 classes but 80 class names"):
        det.detect(np.zeros((32, 32, 3), np.uint8))
    names = tmp_path / "tiny.names"
    names.write_text("cyclist\nscooter\n")
    det = build_detector(f"darknet:{cfg},{weights},{names}", classes=("scooter",), score_threshold=0.3)
    d = det.detect(np.zeros((32, 32, 3), np.uint8))
    # anchor 1 only: best class 1 (0.7), confidence 0.6 x 0.7 = 0.42 >= 0.3
    assert [d.class_names[int(c)] for c in d.class_ids] == ["scooter"]
    np.testing.assert_allclose(d.scores, [0.6 * 0.7], atol=1e-4)
    same = build_detector(f"darknet:{weights}", classes=("person",))  # cfg beside the weights
    assert same.class_names == {0: "person"}
    with pytest.raises(InputDataError, match="only the ssd detector tiles"):
        build_detector(f"darknet:{cfg},{weights},{names}", classes=("scooter",), tiles=2)


class _FakeYOLO:
    names = {i: n for i, n in enumerate(COCO_NAMES)}

    def __init__(self, path):
        self.path = path


def test_ultralytics_adapter_through_its_spec(tmp_path, monkeypatch):
    mod = types.ModuleType("ultralytics")
    mod.YOLO = _FakeYOLO  # type: ignore[attr-defined]
    monkeypatch.setitem(sys.modules, "ultralytics", mod)
    (tmp_path / "best.pt").write_bytes(b"x")
    det = build_detector(f"ultralytics:{tmp_path / 'best.pt'}", classes=("truck", "bus"), score_threshold=0.6)
    assert det.class_names == {7: "truck", 5: "bus"} and det.score_threshold == 0.6


@pytest.mark.skipif(importlib.util.find_spec("ultralytics") is not None, reason="ultralytics installed")
def test_ultralytics_without_the_package_names_the_extra(tmp_path):
    (tmp_path / "best.pt").write_bytes(b"x")
    with pytest.raises(DependencyError, match=r"pip install 'frontal3d\[ultralytics\]'"):
        build_detector(f"ultralytics:{tmp_path / 'best.pt'}")


def test_an_opencv_without_readnetfromtensorflow_is_named(monkeypatch):
    """What cv2 looks like after opencv-python 5.x replaced opencv-contrib-python-headless 4.x."""
    import cv2

    monkeypatch.delattr(cv2.dnn, "readNetFromTensorflow")
    with pytest.raises(DependencyError, match=r"lacks .*opencv-python 5\.x pulled in by ultralytics"):
        build_detector("ssd")


def test_score_thresholds_start_and_floor():
    assert score_thresholds("ssd") == (0.4, 0.4)  # one threshold by default
    assert score_thresholds("onnx") == (DEFAULT_SCORES["onnx"],) * 2
    assert score_thresholds("ssd", extend_score=0.2) == (0.4, 0.2)
    assert score_thresholds("ssd", score=0.5, extend_score=0.1) == (0.5, 0.1)
    assert score_thresholds("ssd", score=0.3, extend_score=0.6) == (0.3, 0.3)  # a floor above is the start
    with pytest.raises(InputDataError, match=r"extend_score: expected a confidence in \[0, 1\], got 1.5"):
        score_thresholds("ssd", extend_score=1.5)
    with pytest.raises(InputDataError, match="detector: expected one of"):
        score_thresholds("yolo")
