"""The 3-D point of each estimate, for the formats that carry one (KITTI tracking, MOTChallenge, Rerun)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from frontal3d.camera import CameraIntrinsics
from frontal3d.pipeline.types import FrameResult

__all__ = ["contact_points_m"]


def contact_points_m(result: FrameResult, camera: CameraIntrinsics) -> NDArray[np.float64]:
    """The estimated ground-contact point of each row in the camera frame (m).

    ``X = x_lat_m`` and ``Z = z_long_m`` are the estimates; ``Y`` (down) is not estimated: it is
    the height of the observed contact pixel's ray at depth ``Z``, ``(v_px - cy) Z / fy`` (the
    pixel undistorted, :attr:`FrameResult.v_px`), which is the camera height above the road for
    a level camera and a contact row on the road.

    Parameters
    ----------
    result : FrameResult
    camera : CameraIntrinsics
        The camera of the run (its ``fy``, ``cy``, px).

    Returns
    -------
    numpy.ndarray, shape (K, 3)
        ``(X, Y, Z)`` per row (m; camera frame: x right, y down, z forward).
    """
    z = np.asarray(result.z_long_m, dtype=np.float64)
    y = (np.asarray(result.v_px, dtype=np.float64) - camera.cy) * z / camera.fy
    return np.stack([np.asarray(result.x_lat_m, dtype=np.float64), y, z], axis=1)
