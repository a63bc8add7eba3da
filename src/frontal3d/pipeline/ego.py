"""The ego-motion of a run: which camera twist a source gets, and the estimator input at a time."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from frontal3d.egomotion import EgoMotion
from frontal3d.errors import InputDataError
from frontal3d.pipeline.sources import OpenedSource

__all__ = ["ego_input", "resolve_ego"]


def ego_input(ego: EgoMotion, t_s: float) -> NDArray[np.float64]:
    """The estimator input ``u = [v_cam (m/s), omega_cam (rad/s), 1]`` at time ``t_s`` (s).

    Zero-order hold: the ego-motion sample whose interval contains ``t_s`` (the motion from this
    frame to the next one for pose-derived samples), camera frame.

    Returns
    -------
    numpy.ndarray, shape (7,)
    """
    v, w = ego.at(t_s)
    u = np.empty(7)
    u[:3], u[3:6], u[6] = np.reshape(v, 3), np.reshape(w, 3), 1.0
    return u




def resolve_ego(
    source: OpenedSource,
    *,
    twist_csv: str | Path | None = None,
    kitti_poses: str | Path | None = None,
    no_ego: bool = False,
) -> tuple[EgoMotion, str | None]:
    """The camera ego-motion of a run, and a warning to show (or None).

    At most one of ``twist_csv`` (:func:`~frontal3d.egomotion.read_twist_csv`), ``kitti_poses``
    (a pose file in the KITTI odometry format, one pose per frame, differentiated at the frame
    times; for a KITTI source, camera-0 poses moved to its camera) and ``no_ego``. By default a
    KITTI source uses its ORB-SLAM3 poses; any other source, or ``no_ego``, runs without
    ego-motion, with a warning that the object-velocity states then carry the relative motion.
    """
    from frontal3d.egomotion import (
        from_kitti_sequence,
        from_poses,
        none_egomotion,
        read_pose_file,
        read_twist_csv,
    )

    if sum((twist_csv is not None, kitti_poses is not None, bool(no_ego))) > 1:
        raise InputDataError("give at most one of --ego, --ego-kitti-poses and --no-ego")
    relative = ("without ego-motion the object-velocity states carry the relative motion "
                "(object minus camera) and the camera's rotation is not compensated")  # fmt: skip
    t0 = float(source.t_s[0]) if source.n_frames else 0.0
    if no_ego:
        return none_egomotion([t0]), f"--no-ego: {relative}"
    if twist_csv is not None:
        ego = read_twist_csv(twist_csv)
        if not source.n_frames:
            return ego, None
        t_first, t_last = float(source.t_s[0]), float(source.t_s[-1])
        tol = 1e-6
        if float(ego.t_s[0]) > t_first + tol:
            raise InputDataError(
                f"{twist_csv}: ego-motion starts at {float(ego.t_s[0]):.3f} s, after the first frame at "
                f"{t_first:.3f} s; it must start at or before the first frame"
            )
        if float(ego.t_s[-1]) < t_last - tol:
            return ego, (f"{twist_csv}: ego-motion ends at {float(ego.t_s[-1]):.3f} s, before the last "
                         f"frame at {t_last:.3f} s; the last twist is held after it")  # fmt: skip
        return ego, None
    if kitti_poses is not None:
        T = read_pose_file(kitti_poses)
        n = min(T.shape[0], source.n_frames)
        if n < 2:
            raise InputDataError(f"{kitti_poses}: need at least 2 poses matching frames, got {n}")
        ego = from_poses(T[:n], source.t_s[:n], source=f"poses:{Path(kitti_poses).name}")
        if source.kitti is not None:
            ego = ego.to_camera(-source.kitti.calib.translation_m(source.kitti.camera))
        note = None
        if T.shape[0] < source.n_frames:
            note = (f"{kitti_poses}: {T.shape[0]} poses for {source.n_frames} frames; the last twist is "
                    "held after the last pose")  # fmt: skip
        elif T.shape[0] > source.n_frames:
            note = (f"{kitti_poses}: {T.shape[0]} poses for {source.n_frames} frames; the poses after frame "
                    f"{source.n_frames - 1} are not used")  # fmt: skip
        return ego, note
    if source.kitti is not None and source.kitti.pose_path is not None:
        return from_kitti_sequence(source.kitti), None
    return none_egomotion([t0]), f"no ego-motion given (--ego, --ego-kitti-poses): {relative}"


