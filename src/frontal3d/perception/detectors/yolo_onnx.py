"""YOLO detectors exported to ONNX (Ultralytics YOLOv5 / v8 / v11 style), run by ONNX Runtime.

The user supplies the ``.onnx`` file; nothing is downloaded. Two output layouts are decoded:

* **v5**: ``(1, N, 5 + nc)`` rows ``[cx, cy, w, h, objectness, class scores...]``,
  confidence = objectness x class score;
* **v8 / v11**: ``(1, 4 + nc, N)`` columns ``[cx, cy, w, h, class scores...]`` (no objectness).

Boxes are in px of the letterboxed network input (as Ultralytics exports them); preprocessing is an
Ultralytics letterbox (aspect kept, grey 114 padding, centred), RGB, scaled to ``[0, 1]``, NCHW;
the letterbox is undone on the boxes. The class names come from the model's ``names`` metadata
(Ultralytics writes it) or default to the 80 COCO classes.
"""

from __future__ import annotations

import ast
from collections.abc import Sequence
from pathlib import Path
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from frontal3d.errors import DependencyError, InputDataError
from frontal3d.perception.detections import Detections
from frontal3d.perception.detectors.base import (
    COCO_NAMES,
    VEHICLE_CLASSES,
    Letterbox,
    check_frame,
    class_ids_for,
    letterbox,
)
from frontal3d.perception.detectors.riders import suppression_groups

__all__ = ["YoloOnnxDetector", "decode_yolo_output"]

Layout = Literal["auto", "v5", "v8"]


def decode_yolo_output(
    output: NDArray,
    *,
    n_classes: int,
    keep_class_ids: Sequence[int],
    geometry: Letterbox,
    image_size_wh: tuple[int, int],
    score_threshold: float,
    nms_iou: float,
    class_names: dict[int, str],
    layout: Layout = "auto",
) -> Detections:
    """Decode one YOLO output tensor into detections in original-image px.

    Parameters
    ----------
    output : numpy.ndarray, shape (1, N, 5 + nc), (1, 4 + nc, N) or without the batch axis
        Raw network output.
    n_classes : int
        Number of classes ``nc`` of the model.
    keep_class_ids : sequence of int
        Classes kept (0-based model ids); each box takes its best class over all ``nc`` classes
        and is kept when that class is one of these.
    geometry : Letterbox
        The letterbox applied to the image, undone on the boxes.
    image_size_wh : (int, int)
        Original image size, px (boxes are clipped to it).
    score_threshold : float
        Minimum confidence (objectness x class score for v5, class score for v8).
    nms_iou : float
        IoU of the single class-agnostic NMS over the kept classes.
    class_names : dict of int to str
        Names attached to the result.
    layout : {"auto", "v5", "v8"}, default "auto"
        Output layout; ``"auto"`` tells them apart from the shape and ``n_classes``.

    Returns
    -------
    Detections

    Raises
    ------
    InputDataError
        When the shape fits neither layout.
    """
    out = np.asarray(output, dtype=np.float64)
    if out.ndim == 3 and out.shape[0] == 1:
        out = out[0]
    if out.ndim != 2:
        raise InputDataError(f"YOLO output: expected shape (1, N, C) or (1, C, N), got {np.shape(output)}")
    r, c = out.shape
    v5_rows, v8_rows = c == 5 + n_classes, r == 4 + n_classes
    if layout == "auto":
        if v8_rows and v5_rows:  # e.g. (84, 85): anchors outnumber channels
            layout = "v8" if r < c else "v5"
        elif v8_rows or v5_rows:
            layout = "v8" if v8_rows else "v5"
        else:
            raise InputDataError(
                f"YOLO output of shape {np.shape(output)} fits neither (1, N, 5 + {n_classes}) (v5) "
                f"nor (1, 4 + {n_classes}, N) (v8/v11); check the class count or pass layout="
            )
    if layout == "v8":
        if not v8_rows:
            raise InputDataError(f"v8 layout: expected (1, {4 + n_classes}, N), got {np.shape(output)}")
        rows = out.T
        cls_scores = rows[:, 4:]
    elif layout == "v5":
        if not v5_rows:
            raise InputDataError(f"v5 layout: expected (1, N, {5 + n_classes}), got {np.shape(output)}")
        rows = out
        cls_scores = rows[:, 5:] * rows[:, 4:5]
    else:
        raise InputDataError(f"layout: expected 'auto', 'v5' or 'v8', got {layout!r}")
    best = np.argmax(cls_scores, axis=1)
    conf = cls_scores[np.arange(rows.shape[0]), best]
    keep = np.isin(best, np.asarray(list(keep_class_ids))) & (conf >= score_threshold)
    keep &= np.all(np.isfinite(rows[:, :4]), axis=1)
    rows, best, conf = rows[keep], best[keep], conf[keep]
    if rows.shape[0] == 0:
        return Detections.empty(class_names)
    cx, cy, w, h = rows[:, 0], rows[:, 1], np.abs(rows[:, 2]), np.abs(rows[:, 3])
    net = np.stack([cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2], axis=1)
    boxes = geometry.to_image(net)
    iw, ih = image_size_wh
    boxes = np.clip(boxes, 0.0, [iw, ih, iw, ih])
    boxes[:, 2:] = np.maximum(boxes[:, 2:], boxes[:, :2])
    dets = Detections(boxes, np.clip(conf, 0.0, 1.0), best, class_names)
    return dets.nms(nms_iou, groups=suppression_groups(dets.class_ids, dets.class_names))


def _metadata_names(meta: dict[str, str]) -> list[str] | None:
    raw = meta.get("names")
    if not raw:
        return None
    try:
        parsed = ast.literal_eval(raw)
    except (ValueError, SyntaxError):
        return None
    if isinstance(parsed, dict):
        try:
            return [str(parsed[k]) for k in sorted(parsed, key=int)]
        except (TypeError, ValueError):
            return None
    if isinstance(parsed, list | tuple):
        return [str(v) for v in parsed]
    return None


class YoloOnnxDetector:
    """A YOLOv5/v8/v11 ONNX export run by ONNX Runtime on the CPU.

    Parameters
    ----------
    weights : path
        The ``.onnx`` file.
    input_size : int, optional
        Square network input, px; default: the model's static input size, else 640.
    classes : sequence of str, default ("car", "bus", "truck")
        Class names kept (merged and suppressed together).
    class_names : sequence of str, optional
        The model's class names in id order; default: its ``names`` metadata, else COCO-80.
    score_threshold : float, default 0.25
    nms_iou : float, default 0.45
    layout : {"auto", "v5", "v8"}, default "auto"
    threads : int, optional
        ONNX Runtime intra-op threads (default: its own choice).

    Raises
    ------
    DependencyError
        When ``onnxruntime`` is not installed.
    InputDataError
        When the file is missing, cannot be loaded, or a wanted class is unknown.
    """

    def __init__(
        self,
        weights: str | Path,
        *,
        input_size: int | None = None,
        classes: Sequence[str] = VEHICLE_CLASSES,
        class_names: Sequence[str] | None = None,
        score_threshold: float = 0.25,
        nms_iou: float = 0.45,
        layout: Layout = "auto",
        threads: int | None = None,
    ) -> None:
        try:
            import onnxruntime as ort
        except ImportError as exc:
            raise DependencyError(
                "the ONNX YOLO detector needs onnxruntime: pip install 'frontal3d[onnx]'"
            ) from exc
        path = Path(weights)
        if not path.is_file():
            raise InputDataError(f"ONNX weights not found: {str(path)!r}")
        opts = ort.SessionOptions()
        if threads is not None:
            opts.intra_op_num_threads = int(threads)
            opts.inter_op_num_threads = 1
        try:
            self._session = ort.InferenceSession(str(path), opts, providers=["CPUExecutionProvider"])
        except Exception as exc:  # onnxruntime raises its own exception types
            raise InputDataError(f"cannot load ONNX model {str(path)!r}: {exc}") from exc
        inp = self._session.get_inputs()[0]
        self._input_name = inp.name
        self._input_dtype = np.float16 if "float16" in inp.type else np.float32
        shape = list(inp.shape)
        static = len(shape) == 4 and all(isinstance(s, int) for s in shape[2:])
        if input_size is None:
            input_size = int(shape[3]) if static else 640
        if static and (shape[2], shape[3]) != (input_size, input_size):
            raise InputDataError(
                f"input_size {input_size} differs from the model's static input {shape[2]}x{shape[3]}"
            )
        self.input_size = int(input_size)
        if class_names is None:
            meta = self._session.get_modelmeta().custom_metadata_map
            class_names = _metadata_names(dict(meta)) or list(COCO_NAMES)
        self.model_class_names = tuple(class_names)
        self.class_names = class_ids_for(
            classes, self.model_class_names, range(len(self.model_class_names))
        )
        self.score_threshold = float(score_threshold)
        self.nms_iou = float(nms_iou)
        self.layout: Layout = layout

    def detect(self, frame_bgr: NDArray[np.uint8]) -> Detections:
        """Detect the wanted classes in one BGR frame; boxes in px of ``frame_bgr``."""
        img = check_frame(frame_bgr)
        h, w = img.shape[:2]
        boxed, geom = letterbox(img, (self.input_size, self.input_size))
        blob = boxed[:, :, ::-1].transpose(2, 0, 1)[None].astype(self._input_dtype) / 255.0
        out = self._session.run(None, {self._input_name: np.ascontiguousarray(blob)})[0]
        return decode_yolo_output(
            out,
            n_classes=len(self.model_class_names),
            keep_class_ids=sorted(self.class_names),
            geometry=geom,
            image_size_wh=(w, h),
            score_threshold=self.score_threshold,
            nms_iou=self.nms_iou,
            class_names=self.class_names,
            layout=self.layout,
        )
