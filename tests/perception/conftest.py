"""Fixtures shared by the perception tests: the KITTI frames and one SSD detector per session."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest


@pytest.fixture(scope="session")
def kitti_frames(kitti_dir: Path) -> list[np.ndarray]:
    """The 154 BGR frames of KITTI 0000 camera 3 (621x187), loaded once."""
    from kitti_helpers import load_frames

    cv2.setNumThreads(2)
    return load_frames(kitti_dir)


@pytest.fixture(scope="session")
def ssd_detector():
    """The default SSD-MobileNet-v2 detector (its model package is a required dependency)."""
    from frontal3d.perception.detectors.ssd_mobilenet import SsdMobilenetDetector

    return SsdMobilenetDetector()
