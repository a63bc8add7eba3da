"""Object detectors behind one :class:`~frontal3d.perception.detectors.base.Detector` protocol.

``ssd`` (default, offline, shipped weights), ``onnx`` (YOLOv5/v8/v11 exports), ``darknet``
(YOLOv3 cfg + weights) and ``ultralytics`` (optional package). :func:`make_detector` builds one by
name; the modules are imported only when used.
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from frontal3d.errors import InputDataError
from frontal3d.perception.detectors.base import VEHICLE_CLASSES, Detector

__all__ = ["DETECTOR_KINDS", "Detector", "make_detector"]

DetectorKind = Literal["ssd", "onnx", "darknet", "ultralytics"]
#: The names :func:`make_detector` accepts.
DETECTOR_KINDS: tuple[str, ...] = ("ssd", "onnx", "darknet", "ultralytics")


def make_detector(
    kind: DetectorKind = "ssd",
    *,
    weights: str | Path | None = None,
    config: str | Path | None = None,
    score_threshold: float | None = None,
    classes: tuple[str, ...] = VEHICLE_CLASSES,
) -> Detector:
    """Build a detector by name.

    Parameters
    ----------
    kind : {"ssd", "onnx", "darknet", "ultralytics"}, default "ssd"
        Which detector.
    weights : path, optional
        Model file: required for ``onnx``, ``darknet`` (``.weights``) and ``ultralytics``; for
        ``ssd`` an optional folder holding the two SSD files.
    config : path, optional
        Darknet ``.cfg``; default: ``weights`` with the suffix ``.cfg``.
    score_threshold : float, optional
        Minimum confidence (default: each detector's own).
    classes : tuple of str, default ("car", "bus", "truck")
        COCO class names kept.

    Returns
    -------
    Detector

    Raises
    ------
    InputDataError
        On an unknown kind or missing weights.
    DependencyError
        When the detector's package or model files are not installed.
    """
    extra = {} if score_threshold is None else {"score_threshold": float(score_threshold)}
    if kind == "ssd":
        from frontal3d.perception.detectors.ssd_mobilenet import SsdMobilenetDetector

        return SsdMobilenetDetector(model_dir=weights, classes=classes, **extra)
    if kind not in DETECTOR_KINDS:
        raise InputDataError(f"detector: expected one of {list(DETECTOR_KINDS)}, got {kind!r}")
    if weights is None:
        raise InputDataError(f"the {kind!r} detector needs weights (a model file); none given")
    if kind == "onnx":
        from frontal3d.perception.detectors.yolo_onnx import YoloOnnxDetector

        return YoloOnnxDetector(weights, classes=classes, **extra)
    if kind == "darknet":
        from frontal3d.perception.detectors.darknet import DarknetYoloDetector

        cfg = Path(config) if config is not None else Path(weights).with_suffix(".cfg")
        return DarknetYoloDetector(cfg, weights, classes=classes, **extra)
    from frontal3d.perception.detectors.ultralytics import UltralyticsDetector

    return UltralyticsDetector(weights, classes=classes, **extra)
