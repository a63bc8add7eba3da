"""Twist from KITTI GPS/IMU records (frontal3d.egomotion.oxts)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from frontal3d.egomotion import (
    OXTS_FIELDS,
    OxtsRecords,
    T_cam_imu_from_calib,
    from_oxts,
    read_oxts_dir,
    read_oxts_file,
)
from frontal3d.errors import InputDataError, ShapeError
from frontal3d.io.kitti import read_tracking_calib


def test_oxts_parse_errors(tmp_path: Path) -> None:
    f = tmp_path / "o.txt"
    with pytest.raises(InputDataError, match=f"file not found: '{f}'"):
        read_oxts_file(f)
    f.write_text(" ".join(["1"] * 29) + "\n")
    with pytest.raises(InputDataError, match=r":1: expected 30 oxts fields .* got 29"):
        read_oxts_file(f)
    f.write_text(" ".join(["1"] * 29 + ["1.5"]) + "\n")
    with pytest.raises(InputDataError, match=r"field 'orimode': expected an integer, got 1.5"):
        read_oxts_file(f)
    with pytest.raises(InputDataError, match="no \\*.txt files"):
        read_oxts_dir(tmp_path / "nothing")


def test_from_oxts_synthetic_identity_mount() -> None:
    vals = np.zeros((2, len(OXTS_FIELDS)))
    vals[:, OXTS_FIELDS.index("vf")] = 10.0
    vals[:, OXTS_FIELDS.index("wu")] = 0.1
    rec = OxtsRecords.from_array(vals)
    # camera axes: x = -left, y = -up, z = forward; camera 2 m ahead of the IMU
    T = np.eye(4)
    T[:3, :3] = [[0, -1, 0], [0, 0, -1], [1, 0, 0]]
    T[:3, 3] = -T[:3, :3] @ [2.0, 0.0, 0.0]
    ego = from_oxts(rec, [0.0, 0.1], T)
    np.testing.assert_allclose(ego.omega_cam_radps, [[0, -0.1, 0]] * 2, atol=1e-15)
    # lever arm: turning left at 0.1 rad/s moves a point 2 m ahead 0.2 m/s to the left (-x)
    np.testing.assert_allclose(ego.v_cam_mps, [[-0.2, 0, 10.0]] * 2, atol=1e-15)
    with pytest.raises(ShapeError, match="t_s has 1 times for 2 oxts records"):
        from_oxts(rec, [0.0], T)
    with pytest.raises(InputDataError, match="axes: expected 'level' or 'body'"):
        from_oxts(rec, [0.0, 0.1], T, axes="world")  # type: ignore[arg-type]


@pytest.mark.data
def test_oxts_frame0(oxts_path: Path, kitti_dir: Path) -> None:
    rec = read_oxts_file(oxts_path)
    assert len(rec) == 1
    assert rec.lat[0] == pytest.approx(49.011212804408)
    assert rec.vf[0] == pytest.approx(3.5147680214713)
    assert rec.wu[0] == pytest.approx(0.14563031426063)
    assert rec.numsats[0] == 10 and rec.navstat[0] == 4 and rec.orimode[0] == 0
    assert len(read_oxts_dir(oxts_path.parent)) == 1

    calib = read_tracking_calib(kitti_dir / "calib" / "0000.txt")
    T = T_cam_imu_from_calib(calib, 0)
    for axes in ("level", "body"):
        ego = from_oxts(rec, [0.0], T, axes=axes)
        v, w = ego.v_cam_mps[0], ego.omega_cam_radps[0]
        # measured (level): omega = (-0.021, -0.1459, -0.016), v = (-0.205, 0.086, 3.575)
        assert w[1] == pytest.approx(-rec.wu[0], abs=0.002)
        assert v[2] == pytest.approx(rec.vf[0], abs=0.07)  # lever arm adds 0.06 m/s
        assert -0.25 < v[0] < -0.15  # turning left: the camera 1.1 m ahead moves left
    # without the lever arm (camera at the IMU) the forward speed is vf to 1 mm/s
    T_at_imu = T.copy()
    T_at_imu[:3, 3] = 0.0
    assert from_oxts(rec, [0.0], T_at_imu).v_cam_mps[0, 2] == pytest.approx(rec.vf[0], abs=1e-3)

