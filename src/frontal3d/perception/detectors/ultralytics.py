"""Ultralytics' own ``YOLO`` runtime (``.pt``, ``.onnx``, ... weights), when it is installed.

``ultralytics`` is optional. It requires ``opencv-python``, which pip installs beside this project's
``opencv-contrib-python-headless`` 4.x into the same ``cv2`` folder, replacing it (no Median-flow,
no ``readNetFromTensorflow``); so the extra ``frontal3d[ultralytics]`` brings Ultralytics' other
requirements and Ultralytics itself is installed without its dependencies
(``pip install 'frontal3d[ultralytics]' && pip install --no-deps 'ultralytics>=8.4,<8.5'``; README).
The weights must be a local file: the path is checked before Ultralytics sees it, because given a
bare model name (``yolov8n.pt``) Ultralytics would try to download it.
"""

from __future__ import annotations

import importlib
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from frontal3d.errors import DependencyError, InputDataError
from frontal3d.perception.detections import Detections
from frontal3d.perception.detectors.base import VEHICLE_CLASSES, check_frame, class_ids_for

__all__ = ["UltralyticsDetector"]


def _to_numpy(value: Any) -> NDArray:
    """A torch tensor (any device) or array-like as a NumPy array."""
    for step in ("detach", "cpu", "numpy"):
        if hasattr(value, step):
            value = getattr(value, step)()
    return np.asarray(value)


class UltralyticsDetector:
    """Detect with ``ultralytics.YOLO`` on the CPU.

    Parameters
    ----------
    weights : path
        A local weights file (``.pt``, ``.onnx``, ...).
    classes : sequence of str, default ("car", "bus", "truck")
        Class names kept (merged and suppressed together).
    score_threshold : float, default 0.25
    nms_iou : float, default 0.45
        IoU of Ultralytics' NMS (class-agnostic across the kept classes).
    input_size : int, default 640
        Inference size, px.

    Raises
    ------
    DependencyError
        When the ``ultralytics`` package is not importable.
    InputDataError
        When the weights file does not exist or a wanted class is unknown to the model.
    """

    def __init__(
        self,
        weights: str | Path,
        *,
        classes: Sequence[str] = VEHICLE_CLASSES,
        score_threshold: float = 0.25,
        nms_iou: float = 0.45,
        input_size: int = 640,
    ) -> None:
        try:
            yolo_cls = importlib.import_module("ultralytics").YOLO
        except ImportError as exc:
            raise DependencyError(
                "the 'ultralytics' detector needs the optional package ultralytics: "
                "pip install 'frontal3d[ultralytics]' && pip install --no-deps 'ultralytics>=8.4,<8.5' "
                "(without --no-deps it replaces this project's OpenCV; README), or use --detector "
                "onnx:PATH with an exported model"
            ) from exc
        path = Path(weights)
        if not path.is_file():
            raise InputDataError(
                f"Ultralytics weights not found: {str(path)!r} (a local file is required; "
                "nothing is downloaded)"
            )
        self._model = yolo_cls(str(path))
        names = self._model.names
        model_names = [names[k] for k in sorted(names)] if isinstance(names, dict) else list(names)
        self.class_names = class_ids_for(classes, model_names, range(len(model_names)))
        self.score_threshold = float(score_threshold)
        self.nms_iou = float(nms_iou)
        self.input_size = int(input_size)

    def detect(self, frame_bgr: NDArray[np.uint8]) -> Detections:
        """Detect the wanted classes in one BGR frame; boxes in px of ``frame_bgr``."""
        img = check_frame(frame_bgr)
        results = self._model.predict(
            img,
            imgsz=self.input_size,
            conf=self.score_threshold,
            iou=self.nms_iou,
            classes=sorted(self.class_names),
            agnostic_nms=True,
            device="cpu",
            verbose=False,
        )
        if not results:
            return Detections.empty(self.class_names)
        boxes = results[0].boxes
        xyxy = _to_numpy(boxes.xyxy).reshape(-1, 4).astype(np.float64)
        h, w = img.shape[:2]
        xyxy = np.clip(xyxy, 0.0, [w, h, w, h])
        xyxy[:, 2:] = np.maximum(xyxy[:, 2:], xyxy[:, :2])
        return Detections(
            xyxy,
            np.clip(_to_numpy(boxes.conf).reshape(-1).astype(np.float64), 0.0, 1.0),
            _to_numpy(boxes.cls).reshape(-1).astype(np.int64),
            self.class_names,
        )
