"""Shared by the pipeline tests: the synthetic camera, exact observations and image folders.

Imported as ``from pipeline_helpers import ...`` (``tests/pipeline`` is on ``sys.path`` under
pytest's default import mode, as ``tests/perception/kitti_helpers.py`` is for the perception tests).
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from frontal3d.camera import CameraIntrinsics

INTR = CameraIntrinsics(fx=360.0, fy=360.0, cx=310.0, cy=90.0, width_px=620, height_px=188)
H_CAM = 1.65
DT = 0.1
CAR_H = 1.52


def observe(x_m: np.ndarray, z_m: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Exact pinhole contact point and box of cars at (x, z) on flat ground (level camera)."""
    u = INTR.fx * x_m / z_m + INTR.cx
    v = INTR.fy * H_CAM / z_m + INTR.cy
    h = INTR.fy * CAR_H / z_m
    w = INTR.fx * 1.7 / z_m
    box = np.stack([u - w / 2, v - h, u + w / 2, v], axis=1)
    return np.stack([u, v], axis=1), h, box


def _image_folder(tmp_path: Path, n: int = 3) -> Path:
    d = tmp_path / "imgs"
    d.mkdir()
    for k in range(n):
        cv2.imwrite(str(d / f"{k:04d}.png"), np.zeros((48, 64, 3), np.uint8))
    return d
