"""Readers for KITTI tracking sequences: calibration, labels, timestamps, images, ground truth.

One module per job; every public name is re-exported here (``from frontal3d.io.kitti import X``):

- :mod:`~frontal3d.io.kitti.calib`: the tracking-format calibration (:class:`TrackingCalib`);
- :mod:`~frontal3d.io.kitti.labels`: the tracking labels (:func:`read_labels`, :func:`select_labels`) and
  tracking results (:func:`read_tracking_results`);
- :mod:`~frontal3d.io.kitti.timestamps`: KITTI raw ``timestamps.txt`` (:func:`read_timestamps`);
- :mod:`~frontal3d.io.kitti.sequence`: a sequence folder seen through one camera
  (:class:`KittiSequence`);
- :mod:`~frontal3d.io.kitti.truth`: per-object ground truth in that camera (:func:`ground_truth`).

Frames and units (DESIGN.md sections 1 and 7):

- ``rect0``: the rectified camera-0 frame of KITTI (x right, y down, z forward, metres). Label
  3-D positions ``(x, y, z)`` (bottom centre of the box) are in this frame.
- ``cam c``: the rectified frame of camera ``c`` (0..3). All rectified cameras share the rotation
  of ``rect0``; ``P_c = K [I | t_c]`` so a point is ``X_cam_c = X_rect0 + t_c`` with
  ``t_c = K^-1 P_c[:, 3]`` (:meth:`TrackingCalib.translation_m`). Projecting ``X_cam_c`` with the
  intrinsics of camera ``c`` equals projecting ``X_rect0`` with ``P_c`` exactly.
- Pixels: full-resolution KITTI pixels unless the name says otherwise; :class:`KittiSequence`
  reports everything in the pixels of the images it found (e.g. 621x187 = full resolution halved).

The on-disk layout :meth:`KittiSequence.open` understands is described in
:mod:`frontal3d.io.kitti.sequence`.
"""

from frontal3d.io.kitti.calib import FULL_RES_SIZE_PX, TrackingCalib, read_tracking_calib
from frontal3d.io.kitti.labels import (
    DONTCARE_TRACK_ID,
    LABEL_COLUMNS,
    VEHICLE_CLASSES,
    read_labels,
    read_tracking_results,
    select_labels,
)
from frontal3d.io.kitti.sequence import KittiSequence
from frontal3d.io.kitti.timestamps import read_timestamps, read_timestamps_ns
from frontal3d.io.kitti.truth import (
    BOX2D_XYXY_COLUMNS,
    BOX3D_XYXY_COLUMNS,
    CONTACT_UV_COLUMNS,
    NEAR_PLANE_M,
    NEAR_UV_COLUMNS,
    ground_truth,
)
from frontal3d.models.cuboid import box_corners

__all__ = [
    "LABEL_COLUMNS",
    "DONTCARE_TRACK_ID",
    "VEHICLE_CLASSES",
    "FULL_RES_SIZE_PX",
    "NEAR_PLANE_M",
    "BOX2D_XYXY_COLUMNS",
    "BOX3D_XYXY_COLUMNS",
    "CONTACT_UV_COLUMNS",
    "NEAR_UV_COLUMNS",
    "TrackingCalib",
    "KittiSequence",
    "read_tracking_calib",
    "read_labels",
    "read_tracking_results",
    "select_labels",
    "read_timestamps",
    "read_timestamps_ns",
    "box_corners",
    "ground_truth",
]
