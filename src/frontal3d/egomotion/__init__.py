"""Camera ego-motion (twist) from poses, GPS/IMU (KITTI oxts) or a CSV file (DESIGN.md section 6).

One module per job; every public name is re-exported here (``from frontal3d.egomotion import X``):

- :mod:`~frontal3d.egomotion.twist`: the twist type :class:`EgoMotion`, :func:`none_egomotion`
  and the twist CSV file (:func:`read_twist_csv`, :func:`write_twist_csv`);
- :mod:`~frontal3d.egomotion.poses`: twist from camera poses (:func:`from_poses`) and the pose
  file (:func:`read_pose_file`);
- :mod:`~frontal3d.egomotion.oxts`: twist from KITTI GPS/IMU records (:func:`from_oxts`);
- :mod:`~frontal3d.egomotion.kitti`: twist and camera poses of a KITTI sequence
  (:func:`from_kitti_sequence`, :func:`kitti_camera_poses`).

Frames and units: the camera frame is x right, y down, z forward (m). The camera twist is its own
linear velocity ``v_cam_mps`` (m/s) and angular velocity ``omega_cam_radps`` (rad/s), both
expressed in the camera frame. The KITTI IMU frame (oxts) is x forward, y left, z up.

Sample convention: sample ``k`` of an :class:`EgoMotion` holds over ``[t_s[k], t_s[k+1])``; from a
pose sequence it is the motion from pose ``k`` to pose ``k + 1``, expressed in the camera frame of
step ``k``.
"""

from frontal3d.egomotion.kitti import from_kitti_sequence, kitti_camera_poses
from frontal3d.egomotion.oxts import (
    OXTS_FIELDS,
    OxtsRecords,
    T_cam_imu_from_calib,
    from_oxts,
    read_oxts_dir,
    read_oxts_file,
)
from frontal3d.egomotion.poses import from_poses, read_pose_file
from frontal3d.egomotion.twist import (
    TWIST_CSV_COLUMNS,
    EgoMotion,
    none_egomotion,
    read_twist_csv,
    write_twist_csv,
)

__all__ = [
    "TWIST_CSV_COLUMNS",
    "OXTS_FIELDS",
    "EgoMotion",
    "OxtsRecords",
    "from_poses",
    "from_oxts",
    "from_kitti_sequence",
    "kitti_camera_poses",
    "read_pose_file",
    "read_oxts_file",
    "read_oxts_dir",
    "read_twist_csv",
    "write_twist_csv",
    "none_egomotion",
    "T_cam_imu_from_calib",
]
