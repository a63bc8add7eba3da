"""KITTI tracking calibration (frontal3d.io.kitti.calib)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from frontal3d.errors import CalibrationError, InputDataError
from frontal3d.io.kitti import TrackingCalib, read_tracking_calib


def test_calib_values(calib: TrackingCalib) -> None:
    assert calib.P[2][0, 0] == pytest.approx(721.5377)
    assert calib.P[3][0, 3] == pytest.approx(-339.5242)
    assert calib.R0_rect.shape == (3, 3)
    np.testing.assert_allclose(calib.R0_rect @ calib.R0_rect.T, np.eye(3), atol=1e-5)
    assert calib.Tr_velo_to_cam.shape == (4, 4)
    assert calib.Tr_imu_to_velo[0, 3] == pytest.approx(-0.8086759)
    assert not calib.P[0].flags.writeable


def test_baseline_exact(calib: TrackingCalib) -> None:
    # t = K^-1 P[:, 3]: x = (P[0,3] - cx t_z) / fx, t_z = P[2,3]
    P3 = calib.P[3]
    expected = -(P3[0, 3] - P3[0, 2] * P3[2, 3]) / P3[0, 0]
    assert calib.baseline_m(3) == pytest.approx(expected, abs=1e-12)
    assert calib.baseline_m(3) == pytest.approx(0.47286, abs=1e-5)
    # the shortcut P[0,3] / -fx is 2.3 mm off because it drops the cx * t_z term
    assert calib.baseline_m(3) - P3[0, 3] / -P3[0, 0] == pytest.approx(0.0023, abs=1e-4)
    assert calib.baseline_m(0) == 0.0
    assert calib.baseline_m(1) == pytest.approx(0.537150588, abs=1e-9)  # ORB-SLAM3 bf / fx
    # stereo colour pair 2-3: KITTI's 0.54 m
    assert calib.baseline_m(3) - calib.baseline_m(2) == pytest.approx(0.5327, abs=1e-3)


def test_to_camera_matches_projection(calib: TrackingCalib) -> None:
    rng = np.random.default_rng(0)
    pts = rng.uniform([-10, -2, 2], [10, 3, 60], size=(5, 3))
    for cam in range(4):
        P = calib.projection(cam)
        h = np.c_[pts, np.ones(5)] @ P.T
        uv_P = h[:, :2] / h[:, 2:]
        uv_K = calib.intrinsics(cam).project(calib.to_camera(pts, cam))
        np.testing.assert_allclose(uv_K, uv_P, atol=1e-9)


def test_intrinsics_half_scale(calib: TrackingCalib) -> None:
    k = calib.intrinsics(3, scale=0.5)
    assert (k.fx, k.cx, k.cy) == pytest.approx((360.76885, 304.77965, 86.427))
    assert k.image_size == (621, 187)
    np.testing.assert_allclose(calib.projection(3, 0.5)[:2], calib.P[3][:2] * 0.5)
    np.testing.assert_allclose(calib.projection(3, 0.5)[2], calib.P[3][2])


def test_T_cam_imu_axes(calib: TrackingCalib) -> None:
    R = calib.T_cam_imu(0)[:3, :3]
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-5)
    # IMU forward -> camera z, IMU left -> camera -x, IMU up -> camera -y (within ~1 deg)
    np.testing.assert_allclose(R @ [1, 0, 0], [0, 0, 1], atol=0.02)
    np.testing.assert_allclose(R @ [0, 1, 0], [-1, 0, 0], atol=0.02)
    np.testing.assert_allclose(R @ [0, 0, 1], [0, -1, 0], atol=0.02)
    # camera 3 frame: same rotation, translated by t_3
    T3 = calib.T_cam_imu(3)
    np.testing.assert_allclose(T3[:3, :3], R)
    np.testing.assert_allclose(T3[:3, 3] - calib.T_cam_imu(0)[:3, 3], calib.translation_m(3))


def test_calib_tracking_aliases(tmp_path: Path, kitti_dir: Path) -> None:
    text = (kitti_dir / "calib" / "0000.txt").read_text()
    text = (
        text.replace("R0_rect:", "R_rect")
        .replace("Tr_velo_to_cam:", "Tr_velo_cam")
        .replace("Tr_imu_to_velo:", "Tr_imu_velo")
    )
    f = tmp_path / "0001.txt"
    f.write_text(text)
    c = read_tracking_calib(f)
    assert c.baseline_m(3) == pytest.approx(0.47286, abs=1e-5)


def test_calib_wrong_count(tmp_path: Path, kitti_dir: Path) -> None:
    lines = (kitti_dir / "calib" / "0000.txt").read_text().splitlines()
    lines[2] = lines[2].rsplit(" ", 3)[0]  # P2 loses values
    f = tmp_path / "bad.txt"
    f.write_text("\n".join(lines))
    with pytest.raises(CalibrationError, match=r"P2: expected 12 values, got"):
        read_tracking_calib(f)


def test_calib_missing_key_and_non_numeric(tmp_path: Path, kitti_dir: Path) -> None:
    lines = (kitti_dir / "calib" / "0000.txt").read_text().splitlines()
    f = tmp_path / "nokey.txt"
    f.write_text("\n".join(line for line in lines if not line.startswith("R0_rect")))
    with pytest.raises(CalibrationError, match=r"missing key R0_rect or R_rect"):
        read_tracking_calib(f)
    f.write_text("\n".join(lines).replace("P1: 7.215377000000e+02", "P1: abc"))
    with pytest.raises(CalibrationError, match=r"P1: expected numbers, got 'abc"):
        read_tracking_calib(f)


def test_calib_missing_file(tmp_path: Path) -> None:
    missing = tmp_path / "nope.txt"
    with pytest.raises(InputDataError, match=str(missing)):
        read_tracking_calib(missing)


def test_calib_bad_camera(calib: TrackingCalib) -> None:
    with pytest.raises(InputDataError, match=r"expected an integer 0..3, got 4"):
        calib.baseline_m(4)

