"""Perception front end: detections, detectors, IoU association, Median-flow tracking.

Knows nothing of filters or cameras' 3-D geometry: everything here is in image px and frame
indices. The observation of an object is the bottom centre of its box (``contact_uv_px``).
"""

from __future__ import annotations

from frontal3d.perception.association import Assignment, associate_iou, iou_matrix
from frontal3d.perception.detections import Detections
from frontal3d.perception.detectors import Detector, make_detector
from frontal3d.perception.tracking import MultiObjectTracker, TrackState, TrackStates

__all__ = [
    "Assignment",
    "Detections",
    "Detector",
    "MultiObjectTracker",
    "TrackState",
    "TrackStates",
    "associate_iou",
    "iou_matrix",
    "make_detector",
]
