from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from frontal3d.errors import InputDataError
from frontal3d.perception.detectors.base import Letterbox, letterbox
from frontal3d.perception.detectors.yolo_onnx import YoloOnnxDetector, decode_yolo_output

onnx = pytest.importorskip("onnx")
pytest.importorskip("onnxruntime")
from onnx import TensorProto, helper, numpy_helper  # noqa: E402

NET = 320
IMG_W, IMG_H = 400, 200  # letterbox: scale 0.8, 320x160 image, 80 px grey above and below
CAR, BUS, TRUCK, PERSON = 2, 5, 7, 0

# known boxes in original-image px, and which of them should survive
BOXES_IMG = np.array(
    [
        [10.0, 20.0, 110.0, 90.0],  # car, kept
        [200.0, 50.0, 260.0, 150.0],  # truck, kept
        [12.0, 22.0, 108.0, 92.0],  # car duplicate of row 0 with a lower score: suppressed
        [300.0, 100.0, 390.0, 190.0],  # person: not a vehicle
        [150.0, 10.0, 190.0, 60.0],  # bus below the score threshold
        [50.0, 120.0, 90.0, 180.0],  # bus, kept
    ]
)
CLASSES = [CAR, TRUCK, CAR, PERSON, BUS, BUS]
SCORES = [0.9, 0.8, 0.7, 0.95, 0.1, 0.6]
KEPT = [0, 1, 5]


def _net_cxcywh(boxes_img: np.ndarray) -> np.ndarray:
    net = boxes_img * 0.8 + np.array([0.0, 80.0, 0.0, 80.0])
    centre = (net[:, :2] + net[:, 2:]) / 2
    return np.hstack([centre, net[:, 2:] - net[:, :2]])


def v5_output(nc: int = 80) -> np.ndarray:
    rows = np.zeros((len(BOXES_IMG), 5 + nc), np.float32)
    rows[:, :4] = _net_cxcywh(BOXES_IMG)
    for i, (c, s) in enumerate(zip(CLASSES, SCORES, strict=True)):
        rows[i, 4] = 0.5  # objectness
        rows[i, 5 + c] = 2 * s  # class score: confidence 0.5 * 2s = s
        rows[i, 5 + (c + 1) % nc] = 0.2  # a weaker second class
    return rows[None]


def v8_output(nc: int = 80) -> np.ndarray:
    cols = np.zeros((4 + nc, len(BOXES_IMG)), np.float32)
    cols[:4] = _net_cxcywh(BOXES_IMG).T
    for i, (c, s) in enumerate(zip(CLASSES, SCORES, strict=True)):
        cols[4 + c, i] = s
    return cols[None]


def constant_model(path: Path, value: np.ndarray, *, names: str | None = None, dynamic=False) -> Path:
    """ONNX graph whose output is ``value`` whatever the image: Constant + ReduceSum(input * 0)."""
    shape = ["batch", 3, "h", "w"] if dynamic else [1, 3, NET, NET]
    inp = helper.make_tensor_value_info("images", TensorProto.FLOAT, shape)
    out = helper.make_tensor_value_info("output0", TensorProto.FLOAT, list(value.shape))
    nodes = [
        helper.make_node("Constant", [], ["known"], value=numpy_helper.from_array(value, "known")),
        helper.make_node("Constant", [], ["zero"], value=numpy_helper.from_array(np.float32(0.0), "zero")),
        helper.make_node("Mul", ["images", "zero"], ["masked"]),
        helper.make_node("ReduceSum", ["masked"], ["total"], keepdims=0),
        helper.make_node("Add", ["known", "total"], ["output0"]),
    ]
    graph = helper.make_graph(nodes, "constant_yolo", [inp], [out])
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
    model.ir_version = 8
    if names is not None:
        helper.set_model_props(model, {"names": names})
    onnx.checker.check_model(model)
    onnx.save(model, str(path))
    return path


@pytest.fixture
def frame() -> np.ndarray:
    return np.random.default_rng(0).integers(0, 255, (IMG_H, IMG_W, 3), dtype=np.uint8)


def test_letterbox_geometry(frame):
    boxed, geom = letterbox(frame, (NET, NET))
    assert boxed.shape == (NET, NET, 3)
    assert geom == Letterbox(scale=0.8, pad_x=0.0, pad_y=80.0)
    assert np.all(boxed[:80] == 114) and np.all(boxed[240:] == 114)
    np.testing.assert_allclose(geom.to_image(BOXES_IMG * 0.8 + [0, 80, 0, 80]), BOXES_IMG)


@pytest.mark.parametrize("layout", ["v5", "v8"])
def test_decoded_boxes_equal_known_after_undoing_letterbox(tmp_path, frame, layout):
    value = v5_output() if layout == "v5" else v8_output()
    det = YoloOnnxDetector(constant_model(tmp_path / f"{layout}.onnx", value), score_threshold=0.25)
    assert det.input_size == NET
    d = det.detect(frame)
    np.testing.assert_allclose(d.boxes_xyxy, BOXES_IMG[KEPT], atol=1e-3)
    np.testing.assert_array_equal(d.class_ids, [CAR, TRUCK, BUS])
    np.testing.assert_allclose(d.scores, np.array(SCORES)[KEPT], atol=1e-6)
    assert d.class_names == {CAR: "car", BUS: "bus", TRUCK: "truck"}


def test_dynamic_input_defaults_to_640(tmp_path):
    det = YoloOnnxDetector(constant_model(tmp_path / "d.onnx", v8_output(), dynamic=True))
    assert det.input_size == 640


def test_metadata_names_and_custom_classes(tmp_path, frame):
    nc = 3
    value = np.zeros((1, 4 + nc, 2), np.float32)
    value[0, :4, 0] = [160, 160, 80, 40]  # centre of the net = centre of the image
    value[0, 4 + 1, 0] = 0.9  # class 1 = "lorry"
    value[0, :4, 1] = [100, 150, 20, 20]
    value[0, 4 + 2, 1] = 0.9  # class 2 = "cat": not kept
    path = constant_model(tmp_path / "m.onnx", value, names="{0: 'person', 1: 'lorry', 2: 'cat'}")
    det = YoloOnnxDetector(path, classes=("lorry",))
    assert det.model_class_names == ("person", "lorry", "cat")
    d = det.detect(frame)
    np.testing.assert_allclose(d.boxes_xyxy, [[150.0, 75.0, 250.0, 125.0]], atol=1e-3)
    assert d.class_names == {1: "lorry"}
    with pytest.raises(InputDataError, match=r"\['car'\] are not classes of this detector"):
        YoloOnnxDetector(path, classes=("car",))


def test_decode_rejects_unknown_layout():
    geom = Letterbox(1.0, 0.0, 0.0)
    kw = dict(
        n_classes=80, keep_class_ids=[2], geometry=geom, image_size_wh=(10, 10),
        score_threshold=0.1, nms_iou=0.5, class_names={2: "car"},
    )  # fmt: skip
    with pytest.raises(InputDataError, match="fits neither"):
        decode_yolo_output(np.zeros((1, 100, 7)), **kw)
    with pytest.raises(InputDataError, match="v5 layout: expected"):
        decode_yolo_output(v8_output(), layout="v5", **kw)
    assert len(decode_yolo_output(np.zeros((1, 84, 0)), **kw)) == 0


def test_missing_or_bad_file(tmp_path):
    with pytest.raises(InputDataError, match="ONNX weights not found"):
        YoloOnnxDetector(tmp_path / "nope.onnx")
    bad = tmp_path / "bad.onnx"
    bad.write_bytes(b"not a model")
    with pytest.raises(InputDataError, match="cannot load ONNX model"):
        YoloOnnxDetector(bad)
