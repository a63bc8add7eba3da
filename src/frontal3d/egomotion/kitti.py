"""Ego-motion of a KITTI tracking sequence's camera from the sequence's camera-0 pose file."""

from __future__ import annotations

from typing import TYPE_CHECKING, Literal

import numpy as np
from numpy.typing import NDArray

from frontal3d.egomotion.poses import from_poses, read_pose_file
from frontal3d.egomotion.twist import EgoMotion, OnBad
from frontal3d.errors import InputDataError

if TYPE_CHECKING:
    from frontal3d.io.kitti import KittiSequence

__all__ = ["from_kitti_sequence", "kitti_camera_poses"]


def from_kitti_sequence(
    seq: KittiSequence, *, method: Literal["chord", "se3"] = "chord", on_bad: OnBad = "raise"
) -> EgoMotion:
    """Twist of the sequence's camera from its camera-0 pose file and frame timestamps.

    Parameters
    ----------
    seq : frontal3d.io.kitti.KittiSequence
        With ``pose_path`` (``ego_poses_orbslam3/CameraTrajectory.txt``).
    method, on_bad : keyword-only
        As :func:`from_poses`.

    Returns
    -------
    EgoMotion
        ``n_frames - 1`` samples at the frame times, in the frame of ``seq.camera`` (moved from
        camera 0 with :meth:`EgoMotion.to_camera`), ``source="poses:<file name>"``.
    """
    T = _kitti_pose_file(seq)
    ego = from_poses(
        T, seq.timestamps_s, method=method, on_bad=on_bad, source=f"poses:{seq.pose_path.name}"
    )
    return ego.to_camera(-seq.calib.translation_m(seq.camera))


def _kitti_pose_file(seq: KittiSequence) -> NDArray[np.float64]:
    if seq.pose_path is None:
        raise InputDataError(
            f"{seq.root}: no pose file (expected ego_poses_orbslam3/CameraTrajectory.txt)"
        )
    T = read_pose_file(seq.pose_path)
    if T.shape[0] != seq.n_frames:
        raise InputDataError(f"{seq.pose_path}: {T.shape[0]} poses for {seq.n_frames} frames")
    return T


def kitti_camera_poses(seq: KittiSequence) -> NDArray[np.float64]:
    """Poses of the sequence's camera (camera -> world, world = camera 0 at frame 0), one per frame.

    Parameters
    ----------
    seq : frontal3d.io.kitti.KittiSequence
        With ``pose_path`` (camera-0 poses, one per frame).

    Returns
    -------
    numpy.ndarray, shape (n_frames, 4, 4)
        ``T_world_cam0 @ T_cam0_camc``: camera ``c`` sits at ``-translation_m(c)`` in camera 0.

    Raises
    ------
    InputDataError
        Without a pose file, or when it does not hold one pose per frame.
    """
    T = _kitti_pose_file(seq)
    offset = np.eye(4)
    offset[:3, 3] = -seq.calib.translation_m(seq.camera)
    return T @ offset
