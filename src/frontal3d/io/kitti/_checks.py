"""Argument checks shared by the KITTI readers: a camera index, an existing file."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from frontal3d.errors import InputDataError

__all__: list[str] = []


def _check_camera(camera: int) -> int:
    if isinstance(camera, bool) or not isinstance(camera, int | np.integer) or not 0 <= camera <= 3:
        raise InputDataError(f"camera: expected an integer 0..3, got {camera!r}")
    return int(camera)


def _check_file(path: str | Path, what: str) -> Path:
    p = Path(path)
    if not p.is_file():
        raise InputDataError(f"{what}: file not found: {str(p)!r}")
    return p
