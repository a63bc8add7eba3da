from __future__ import annotations

import struct
from pathlib import Path

import numpy as np
import pytest

from frontal3d.errors import InputDataError
from frontal3d.perception.detectors.darknet import DarknetYoloDetector, read_darknet_input_size

CFG = """[net]
# a 1x1-grid YOLO head on a 32x32 input: the conv output is its bias, whatever the image
width=32
height=32
channels=3

[maxpool]
size=32
stride=32

[convolutional]
filters=14
size=1
stride=1
pad=0
activation=linear

[yolo]
mask=0,1
anchors=16,16, 8,24
classes=2
num=2
"""


def _logit(p: float) -> float:
    return float(np.log(p / (1 - p)))


@pytest.fixture
def tiny_model(tmp_path: Path) -> tuple[Path, Path]:
    # anchor 0: centre (0.5, 0.5), w = 2 * 16/32 = 1.0, h = 16/32 = 0.5, obj 0.8, classes (0.9, 0.1)
    # anchor 1: centre (0.25, 0.75), w = 8/32, h = 0.5 * 24/32, obj 0.6, classes (0.2, 0.7)
    bias = np.array(
        [0, 0, np.log(2), 0, _logit(0.8), _logit(0.9), _logit(0.1),
         _logit(0.25), _logit(0.75), 0, np.log(0.5), _logit(0.6), _logit(0.2), _logit(0.7)],
        np.float32,
    )  # fmt: skip
    cfg, weights = tmp_path / "tiny.cfg", tmp_path / "tiny.weights"
    cfg.write_text(CFG)
    with weights.open("wb") as f:
        f.write(struct.pack("<iii", 0, 2, 0) + struct.pack("<q", 0))
        f.write(bias.tobytes() + np.zeros(14 * 3, np.float32).tobytes())
    return cfg, weights


def test_read_input_size(tiny_model, tmp_path):
    assert read_darknet_input_size(tiny_model[0]) == (32, 32)
    bad = tmp_path / "bad.cfg"
    bad.write_text("[convolutional]\nwidth=3\n")
    with pytest.raises(InputDataError, match=r"width= and height= in a leading \[net\]"):
        read_darknet_input_size(bad)


def test_decoded_boxes_equal_known(tiny_model):
    frame = np.random.default_rng(1).integers(0, 255, (50, 100, 3), dtype=np.uint8)
    det = DarknetYoloDetector(*tiny_model, classes=("van", "lorry"), class_names=("van", "lorry"))
    d = det.detect(frame)
    # rows are normalised to the (resized) input, i.e. to the image: scale by 100 x 50 px
    np.testing.assert_allclose(
        d.boxes_xyxy, [[0.0, 12.5, 100.0, 37.5], [12.5, 28.125, 37.5, 46.875]], atol=1e-3
    )
    np.testing.assert_allclose(d.scores, [0.8 * 0.9, 0.6 * 0.7], atol=1e-5)
    np.testing.assert_array_equal(d.class_ids, [0, 1])
    only_van = DarknetYoloDetector(*tiny_model, classes=("van",), class_names=("van", "lorry"))
    assert len(only_van.detect(frame)) == 1
    strict = DarknetYoloDetector(*tiny_model, classes=("van", "lorry"), class_names=("van", "lorry"),
                                 score_threshold=0.5)  # fmt: skip
    np.testing.assert_allclose(strict.detect(frame).scores, [0.72], atol=1e-5)


def test_letterbox_option_undoes_padding(tiny_model):
    frame = np.zeros((50, 100, 3), np.uint8)  # letterboxed into 32x16 + 8 px bands
    det = DarknetYoloDetector(*tiny_model, classes=("van",), class_names=("van", "lorry"), letterbox=True)
    d = det.detect(frame)
    # anchor 0 in net px: x 0..32, y 8..24 -> image: scale 0.32, pad_y 8 -> y 0..50
    np.testing.assert_allclose(d.boxes_xyxy, [[0.0, 0.0, 100.0, 50.0]], atol=1e-3)


def test_errors(tiny_model, tmp_path):
    with pytest.raises(InputDataError, match="Darknet weights file not found"):
        DarknetYoloDetector(tiny_model[0], tmp_path / "none.weights")
    frame = np.zeros((50, 100, 3), np.uint8)
    coco = DarknetYoloDetector(*tiny_model)  # COCO names: 80 != the model's 2 classes
    with pytest.raises(InputDataError, match="has 2 classes but 80 class names"):
        coco.detect(frame)
