"""Twist and camera poses of a KITTI sequence (frontal3d.egomotion.kitti)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from frontal3d.egomotion import (
    T_cam_imu_from_calib,
    from_kitti_sequence,
    from_oxts,
    from_poses,
    kitti_camera_poses,
    read_oxts_file,
    read_pose_file,
)
from frontal3d.io.kitti import KittiSequence


@pytest.fixture(scope="module")
def seq(kitti_dir: Path) -> KittiSequence:
    return KittiSequence.open(kitti_dir, camera=3)


@pytest.mark.data
def test_orbslam3_poses(seq: KittiSequence, oxts_path: Path) -> None:
    assert seq.pose_path is not None
    T = read_pose_file(seq.pose_path)
    assert T.shape == (154, 4, 4)
    np.testing.assert_allclose(T[0], np.eye(4), atol=1e-9)
    ego0 = from_poses(T, seq.timestamps_s)
    speed = np.linalg.norm(ego0.v_cam_mps, axis=1)
    print(f"ORB-SLAM3 ego speed: min {speed.min():.2f}, median {np.median(speed):.2f}, "
          f"max {speed.max():.2f} m/s; yaw rate omega_y in "
          f"[{ego0.omega_cam_radps[:, 1].min():.3f}, {ego0.omega_cam_radps[:, 1].max():.3f}]")
    # measured: 2.98 .. 6.88 m/s (median 4.41), nearly all of it forward
    assert 2.5 < speed.min() and speed.max() < 7.5
    assert np.all(ego0.v_cam_mps[:, 2] > 0.98 * speed)
    # measured: omega_y in [-0.19, 0.26] rad/s, |omega_x|, |omega_z| < 0.1 rad/s
    assert np.abs(ego0.omega_cam_radps[:, 1]).max() < 0.3
    # frame 0 agrees with the oxts: v_z 3.525 vs 3.575 (lever arm incl.), omega_y -0.1424 vs -0.1459
    rec = read_oxts_file(oxts_path)
    ox = from_oxts(rec, [0.0], T_cam_imu_from_calib(seq.calib, 0))
    assert ego0.v_cam_mps[0, 2] == pytest.approx(ox.v_cam_mps[0, 2], abs=0.06)
    assert ego0.omega_cam_radps[0, 1] == pytest.approx(ox.omega_cam_radps[0, 1], abs=0.005)

    ego3 = from_kitti_sequence(seq)
    # The poses of camera 3: camera 3's centre is 0.47 m right of camera 0's, at every frame.
    T3 = kitti_camera_poses(seq)
    assert T3.shape == (154, 4, 4)
    np.testing.assert_allclose(T3[:, :3, :3], T[:, :3, :3])
    centre_in_cam0 = np.einsum("nji,nj->ni", T[:, :3, :3], T3[:, :3, 3] - T[:, :3, 3])
    # (the file's rotations are orthonormal to ~1e-7)
    np.testing.assert_allclose(centre_in_cam0, np.broadcast_to(-seq.calib.translation_m(3), (154, 3)),
                               atol=1e-6)
    assert len(ego3) == 153 and ego3.source == "poses:CameraTrajectory.txt"
    np.testing.assert_array_equal(ego3.omega_cam_radps, ego0.omega_cam_radps)
    dv = ego3.v_cam_mps - ego0.v_cam_mps
    np.testing.assert_allclose(
        dv, np.cross(ego0.omega_cam_radps, -seq.calib.translation_m(3)), atol=1e-12
    )
    # camera 3 is 0.47 m right of camera 0: v_z differs by -omega_y * 0.47 (measured max 0.12)
    assert 0.05 < np.abs(dv[:, 2]).max() < 0.15

