"""KITTI tracking results (``--format kitti``): one line per track and frame, the 18 fields of the format.

The KITTI tracking benchmark's result file (the label format of ``label_02/SSSS.txt`` plus a
score), space separated::

    frame track_id type truncated occluded alpha x1 y1 x2 y2 h w l X Y Z rotation_y score

What the framework knows, and how each field is filled:

============== =====================================================================================
field          written
============== =====================================================================================
frame          the frame index (0 = the first frame), as ``tracks.csv``
track_id       the track id, as ``tracks.csv``
type           the class as a KITTI type (:data:`KITTI_TYPE`): car ``Car``, van ``Van``, truck and
               bus ``Truck`` (KITTI has no bus), person ``Pedestrian``, bicycle and motorcycle
               ``Cyclist`` (the rider with the vehicle), any other ``Misc``
truncated      ``-1`` (not estimated; KITTI's value for an unknown field)
occluded       ``-1`` (not estimated)
alpha          ``-10`` (the observation angle needs the yaw, which is not estimated)
x1 y1 x2 y2    the track's box (px) in the frames the run read, as ``box_x1_px..box_y2_px`` of
               ``tracks.csv``; for a KITTI folder those are the chosen camera's images at the scale
               on disk (``image_03`` at half resolution for the shared sample), not KITTI's
               full-resolution ``image_02``; ``-1`` when the observations came without boxes
h w l          ``-1 -1 -1`` (the 3-D size is not estimated)
X Y Z          the estimated ground-contact point (m): ``X = x_lat_m``, ``Z = z_long_m`` and
               ``Y`` the contact pixel's ray at that depth
               (:func:`~frontal3d.pipeline.formats.points.contact_points_m`). For a KITTI folder in
               KITTI's reference frame (rectified camera 0: the run's camera moved by its calib
               translation, as the labels' ``x y z``), otherwise in the run's camera frame. It is
               the point ``tracks.csv`` reports (the box-bottom centre on the road, near the
               vehicle's nearest face), **not** KITTI's bottom centre of the 3-D box, which lies
               about half a vehicle length further for a vehicle seen from behind
rotation_y     ``-10`` (not estimated)
score          ``score`` of ``tracks.csv`` (the track's last detection score), ``1`` when unknown
               (truth boxes, a ``--boxes`` file without scores)
============== =====================================================================================

Pixels with 2 decimals, metres with 4, scores with 4. Read it back with
:func:`frontal3d.io.kitti.labels.read_tracking_results`.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from pathlib import Path
from types import MappingProxyType

import numpy as np
from numpy.typing import ArrayLike

from frontal3d.camera import CameraIntrinsics
from frontal3d.errors import InputDataError
from frontal3d.pipeline.formats._lines import LineFileWriter, number
from frontal3d.pipeline.formats.points import contact_points_m
from frontal3d.pipeline.types import FrameResult

__all__ = ["KITTI_TYPE", "KITTI_OTHER_TYPE", "kitti_type", "kitti_tracking_writer"]

#: Class (the detector's or the truth's name) -> KITTI type.
KITTI_TYPE: Mapping[str, str] = MappingProxyType({
    "car": "Car", "van": "Van", "truck": "Truck", "bus": "Truck", "person": "Pedestrian",
    "pedestrian": "Pedestrian", "bicycle": "Cyclist", "cyclist": "Cyclist", "motorcycle": "Cyclist",
    "tram": "Tram",
})  # fmt: skip
#: The KITTI type of any other class.
KITTI_OTHER_TYPE = "Misc"


def kitti_type(class_name: str) -> str:
    """The KITTI type of a class name (:data:`KITTI_TYPE`, else :data:`KITTI_OTHER_TYPE`)."""
    return KITTI_TYPE.get(str(class_name).lower(), KITTI_OTHER_TYPE)


def _lines(result: FrameResult, camera: CameraIntrinsics, t_cam_m: np.ndarray) -> Iterator[str]:
    cols = result.columns()
    xyz = contact_points_m(result, camera) - t_cam_m
    box = np.stack([cols[c] for c in ("box_x1_px", "box_y1_px", "box_x2_px", "box_y2_px")], axis=1)
    for i in range(len(result)):
        b = " ".join(number(v, 2, "-1") for v in box[i])
        loc = " ".join(f"{v:.4f}" for v in xyz[i])
        head = f"{result.frame_index} {int(result.track_ids[i])} {kitti_type(result.class_names[i])}"
        yield f"{head} -1 -1 -10 {b} -1 -1 -1 {loc} -10 {number(cols['score'][i], 4, '1')}"


def kitti_tracking_writer(
    path: str | Path, *, camera: CameraIntrinsics, t_cam_m: ArrayLike | None = None
) -> LineFileWriter:
    """A result sink writing KITTI tracking results (the module docstring says what each field holds).

    Parameters
    ----------
    path : path
        The file (e.g. ``tracks_kitti.txt``); overwritten.
    camera : CameraIntrinsics, keyword-only
        The run's camera (for ``Y``).
    t_cam_m : array_like, shape (3,), optional, keyword-only
        For a KITTI sequence: ``t`` with ``X_cam = X_rect0 + t`` (m,
        :meth:`frontal3d.io.kitti.KittiCalibration.translation_m` of the run's camera); the
        locations are then written in KITTI's reference frame. Default zero: the camera frame.

    Returns
    -------
    LineFileWriter
    """
    t = np.zeros(3) if t_cam_m is None else np.asarray(t_cam_m, dtype=np.float64).reshape(-1)
    if t.shape != (3,) or not np.isfinite(t).all():
        raise InputDataError(f"t_cam_m: expected 3 finite numbers (m), got {t_cam_m!r}")
    return LineFileWriter(path, lambda r: _lines(r, camera, t))
