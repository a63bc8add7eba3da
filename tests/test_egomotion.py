from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy.linalg import expm
from scipy.spatial.transform import Rotation

from frontal3d.egomotion import (
    OXTS_FIELDS,
    TWIST_CSV_COLUMNS,
    EgoMotion,
    OxtsRecords,
    T_cam_imu_from_calib,
    from_kitti_sequence,
    from_oxts,
    from_poses,
    kitti_camera_poses,
    none_egomotion,
    read_oxts_dir,
    read_oxts_file,
    read_pose_file,
    read_twist_csv,
    write_twist_csv,
)
from frontal3d.errors import InputDataError, ShapeError
from frontal3d.io.kitti import KittiSequence, read_tracking_calib

V_TRUE = np.array([0.3, -0.05, 8.0])
W_TRUE = np.array([0.01, -0.12, 0.02])


@pytest.fixture()
def rng() -> np.random.Generator:
    return np.random.default_rng(7)


def _times(rng: np.random.Generator, n: int) -> np.ndarray:
    return np.concatenate([[0.0], np.cumsum(rng.uniform(0.08, 0.12, n - 1))])


def _chord_poses(t: np.ndarray, T0: np.ndarray) -> np.ndarray:
    """Each step moves by R = exp(w dt), t = v dt in the frame of the step's start."""
    T = [T0]
    for dt in np.diff(t):
        step = np.eye(4)
        step[:3, :3] = Rotation.from_rotvec(W_TRUE * dt).as_matrix()
        step[:3, 3] = V_TRUE * dt
        T.append(T[-1] @ step)
    return np.array(T)


def _twist_poses(t: np.ndarray, T0: np.ndarray) -> np.ndarray:
    """Exact constant body twist: T(t) = T0 expm(xi t)."""
    xi = np.zeros((4, 4))
    xi[:3, :3] = np.array(
        [[0, -W_TRUE[2], W_TRUE[1]], [W_TRUE[2], 0, -W_TRUE[0]], [-W_TRUE[1], W_TRUE[0], 0]]
    )
    xi[:3, 3] = V_TRUE
    return np.array([T0 @ expm(xi * tk) for tk in t])


def _T0(rng: np.random.Generator) -> np.ndarray:
    T0 = np.eye(4)
    T0[:3, :3] = Rotation.random(random_state=rng).as_matrix()
    T0[:3, 3] = rng.normal(size=3) * 10
    return T0


# ---------------------------------------------------------------- from_poses
@pytest.mark.parametrize("n", [2, 5, 40])
def test_from_poses_chord_recovers_constant_twist(rng: np.random.Generator, n: int) -> None:
    t = _times(rng, n)
    ego = from_poses(_chord_poses(t, _T0(rng)), t)
    assert len(ego) == n - 1 and ego.source == "poses"
    np.testing.assert_allclose(ego.t_s, t[:-1])
    np.testing.assert_allclose(ego.v_cam_mps, np.tile(V_TRUE, (n - 1, 1)), atol=1e-9)
    np.testing.assert_allclose(ego.omega_cam_radps, np.tile(W_TRUE, (n - 1, 1)), atol=1e-9)


def test_from_poses_se3_recovers_continuous_twist(rng: np.random.Generator) -> None:
    t = _times(rng, 30)
    T = _twist_poses(t, _T0(rng))
    se3 = from_poses(T, t, method="se3")
    np.testing.assert_allclose(se3.v_cam_mps, np.tile(V_TRUE, (29, 1)), atol=1e-9)
    np.testing.assert_allclose(se3.omega_cam_radps, np.tile(W_TRUE, (29, 1)), atol=1e-9)
    # the chord rotates v by about |w| dt / 2: here ~0.12 * 0.1 / 2 * 8 m/s ~ 0.05 m/s
    chord = from_poses(T, t)
    err = np.abs(chord.v_cam_mps - V_TRUE).max()
    assert 0.02 < err < 0.08
    np.testing.assert_allclose(chord.omega_cam_radps, se3.omega_cam_radps, atol=1e-12)


def test_from_poses_3x4_and_no_mutation(rng: np.random.Generator) -> None:
    t = _times(rng, 6)
    T = _chord_poses(t, _T0(rng))
    T34 = T[:, :3, :].copy()
    before = T34.copy()
    e1, e2 = from_poses(T, t), from_poses(T34, t)
    np.testing.assert_array_equal(e1.v_cam_mps, e2.v_cam_mps)
    np.testing.assert_array_equal(T34, before)
    assert not e1.v_cam_mps.flags.writeable


def test_from_poses_errors(rng: np.random.Generator) -> None:
    t = _times(rng, 5)
    T = _chord_poses(t, _T0(rng))
    with pytest.raises(InputDataError, match=r"t_s\[3\] = .* is not after t_s\[2\]"):
        from_poses(T, t[[0, 1, 2, 2, 4]])
    with pytest.raises(ShapeError, match="5 poses but t_s has 4"):
        from_poses(T, t[:4])
    with pytest.raises(InputDataError, match="at least 2 poses, got 1"):
        from_poses(T[:1], t[:1])
    bad = T.copy()
    bad[2, 0, 0] = np.nan
    with pytest.raises(InputDataError, match=r"T_world_cam\[2\] .* non-finite"):
        from_poses(bad, t)
    skew = T.copy()
    skew[1, :3, :3] *= 1.01
    with pytest.raises(InputDataError, match=r"T_world_cam\[1\]: rotation block is not a rotation"):
        from_poses(skew, t)
    with pytest.raises(ShapeError, match=r"expected shape \(N, None, 4\)"):
        from_poses(np.zeros((5, 4)), t)


def test_from_poses_interpolates_bad_pose(rng: np.random.Generator) -> None:
    t = _times(rng, 8)
    T = _chord_poses(t, _T0(rng))
    T[3] = np.nan
    ego = from_poses(T, t, on_bad="interpolate")
    # steps 2 and 3 touch pose 3; filled from the neighbours (all equal the true twist)
    np.testing.assert_allclose(ego.v_cam_mps, np.tile(V_TRUE, (7, 1)), atol=1e-9)


# ---------------------------------------------------------------- EgoMotion
def test_egomotion_at_hold_and_linear() -> None:
    t = np.array([0.0, 1.0, 2.0])
    v = np.array([[0, 0, 1.0], [0, 0, 3.0], [0, 0, 5.0]])
    ego = EgoMotion(t_s=t, v_cam_mps=v, omega_cam_radps=-v, source="test")
    vq, wq = ego.at(0.5)
    assert vq.shape == (3,) and vq[2] == 1.0 and wq[2] == -1.0
    vq, _ = ego.at([0.0, 0.999, 1.0, 7.0])
    assert vq.shape == (4, 3)
    np.testing.assert_array_equal(vq[:, 2], [1.0, 1.0, 3.0, 5.0])
    vq, wq = ego.at(np.array([[0.5, 1.5]]), mode="linear")
    assert vq.shape == (1, 2, 3)
    np.testing.assert_allclose(vq[0, :, 2], [2.0, 4.0])
    np.testing.assert_allclose(wq[0, :, 2], [-2.0, -4.0])
    with pytest.raises(InputDataError, match=r"-0.1 s is before the first ego-motion sample"):
        ego.at(-0.1)
    with pytest.raises(InputDataError, match="mode: expected 'hold' or 'linear'"):
        ego.at(0.0, mode="cubic")  # type: ignore[arg-type]


def test_egomotion_nan_rows() -> None:
    t = np.array([0.0, 1.0, 2.0, 3.0])
    v = np.array([[0, 0, 1.0], [0, np.nan, 2.0], [0, 0, 3.0], [np.inf, 0, 0]])
    w = np.zeros((4, 3))
    with pytest.raises(InputDataError, match=r"non-finite twist in row 1 \(t = 1.0 s\).*2 bad"):
        EgoMotion(t_s=t, v_cam_mps=v, omega_cam_radps=w, source="test")
    ego = EgoMotion(t_s=t, v_cam_mps=v, omega_cam_radps=w, source="test", on_bad="interpolate")
    np.testing.assert_allclose(ego.v_cam_mps, [[0, 0, 1], [0, 0, 2], [0, 0, 3], [0, 0, 3]])
    assert np.isnan(v[1, 1])  # caller's array untouched
    with pytest.raises(InputDataError, match="all 1 rows are non-finite"):
        EgoMotion(t_s=[0.0], v_cam_mps=[[np.nan] * 3], omega_cam_radps=[[0.0] * 3], source="x",
                  on_bad="interpolate")


def test_egomotion_validation() -> None:
    with pytest.raises(ShapeError, match=r"v_cam_mps: expected shape \(N, 3\)"):
        EgoMotion(t_s=[0.0, 1.0], v_cam_mps=np.zeros((2, 2)), omega_cam_radps=np.zeros((2, 3)),
                  source="x")
    with pytest.raises(ShapeError, match="same length, got 2, 3, 2"):
        EgoMotion(t_s=[0.0, 1.0], v_cam_mps=np.zeros((3, 3)), omega_cam_radps=np.zeros((2, 3)),
                  source="x")
    with pytest.raises(InputDataError, match=r"t_s\[1\] = 0.0 s is not after t_s\[0\] = 1.0 s"):
        none_egomotion([1.0, 0.0])
    with pytest.raises(InputDataError, match="on_bad: expected 'raise' or 'interpolate'"):
        EgoMotion(t_s=[0.0], v_cam_mps=np.zeros((1, 3)), omega_cam_radps=np.zeros((1, 3)),
                  source="x", on_bad="skip")  # type: ignore[arg-type]


def test_none_egomotion() -> None:
    ego = none_egomotion(np.arange(5) * 0.1)
    assert ego.source == "none" and len(ego) == 5
    v, w = ego.at(0.25)
    assert not v.any() and not w.any()


def test_to_camera_lever_arm() -> None:
    ego = EgoMotion(t_s=[0.0], v_cam_mps=[[0.0, 0.0, 10.0]], omega_cam_radps=[[0.0, -0.2, 0.0]],
                    source="x")
    moved = ego.to_camera([0.5, 0.0, 0.0])
    # yawing left (omega_y < 0 about the down axis) moves a camera 0.5 m to the right forward
    np.testing.assert_allclose(moved.v_cam_mps, [[0.0, 0.0, 10.1]])
    np.testing.assert_array_equal(moved.omega_cam_radps, ego.omega_cam_radps)


def test_to_camera_matches_offset_pose_sequence(rng: np.random.Generator) -> None:
    """Twist of a camera mounted at an offset == twist from the offset camera's own poses."""
    t = _times(rng, 20)
    T = _twist_poses(t, _T0(rng))
    offset = np.array([0.47, -0.002, 0.003])
    T_off = np.eye(4)
    T_off[:3, 3] = offset
    moved = from_poses(T, t, method="se3").to_camera(offset)
    direct = from_poses(T @ T_off, t, method="se3")
    np.testing.assert_allclose(moved.v_cam_mps, direct.v_cam_mps, atol=1e-9)


# ---------------------------------------------------------------- CSV
def test_csv_round_trip(tmp_path: Path, rng: np.random.Generator) -> None:
    n = 12
    df = pd.DataFrame(rng.normal(size=(n, 7)), columns=list(TWIST_CSV_COLUMNS))
    df["t_s"] = _times(rng, n)
    f = tmp_path / "twist.csv"
    df[list(reversed(TWIST_CSV_COLUMNS))].to_csv(f, index=False)  # column order is free
    ego = read_twist_csv(f)
    assert ego.source == "csv:twist.csv" and len(ego) == n
    np.testing.assert_allclose(ego.v_cam_mps, df[["vx_mps", "vy_mps", "vz_mps"]], rtol=1e-14)
    np.testing.assert_allclose(ego.omega_cam_radps, df[["wx_radps", "wy_radps", "wz_radps"]],
                               rtol=1e-14)
    g = tmp_path / "again.csv"
    write_twist_csv(ego, g)
    again = read_twist_csv(g)
    np.testing.assert_array_equal(again.v_cam_mps, ego.v_cam_mps)
    np.testing.assert_array_equal(again.t_s, ego.t_s)


def test_csv_errors(tmp_path: Path) -> None:
    f = tmp_path / "t.csv"
    with pytest.raises(InputDataError, match=f"file not found: '{f}'"):
        read_twist_csv(f)
    f.write_text("t,vx_mps,vy_mps,vz_mps,wx_radps,wy_radps,wz_radps\n0,0,0,0,0,0,0\n")
    with pytest.raises(InputDataError, match=r"expected columns \['t_s'.*found \['t', .*missing "
                       r"\['t_s'\], unexpected \['t'\]"):
        read_twist_csv(f)
    f.write_text("t_s,vx_mps,vy_mps,vz_mps,wx_radps,wy_radps,wz_radps\n0,0,0,1,0,0,0\n"
                 "0.1,0,,1,0,0,0\n0.2,0,0,1,0,0,0\n")
    with pytest.raises(InputDataError, match=r"non-finite twist in row 1 \(t = 0.1 s\)"):
        read_twist_csv(f)
    np.testing.assert_allclose(read_twist_csv(f, on_bad="interpolate").v_cam_mps[:, 2], 1.0)
    f.write_text("t_s,vx_mps,vy_mps,vz_mps,wx_radps,wy_radps,wz_radps\n0,0,0,1,0,0,0\n"
                 "0,0,0,1,0,0,0\n")
    with pytest.raises(InputDataError, match=r"t_s\[1\] = 0.0 s is not after"):
        read_twist_csv(f)
    f.write_text("t_s,vx_mps,vy_mps,vz_mps,wx_radps,wy_radps,wz_radps\n0,a,0,1,0,0,0\n")
    with pytest.raises(InputDataError, match="non-numeric value"):
        read_twist_csv(f)


# ---------------------------------------------------------------- pose file
def test_pose_file_errors(tmp_path: Path) -> None:
    f = tmp_path / "poses.txt"
    with pytest.raises(InputDataError, match=f"file not found: '{f}'"):
        read_pose_file(f)
    f.write_text("1 0 0 0 0 1 0 0 0 0 1\n")
    with pytest.raises(InputDataError, match=r":1: expected 12 numbers \(a 3x4 pose\), got 11"):
        read_pose_file(f)
    f.write_text("")
    with pytest.raises(InputDataError, match="no poses"):
        read_pose_file(f)
    f.write_text("1 0 0 0 0 1 0 0 0 0 1 5\n")
    T = read_pose_file(f)
    assert T.shape == (1, 4, 4) and T[0, 2, 3] == 5.0 and T[0, 3, 3] == 1.0


# ---------------------------------------------------------------- oxts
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


# ---------------------------------------------------------------- real data
@pytest.fixture(scope="module")
def seq(kitti_dir: Path) -> KittiSequence:
    return KittiSequence.open(kitti_dir, camera=3)


@pytest.fixture(scope="module")
def oxts_path(kitti_dir: Path) -> Path:
    return next(kitti_dir.glob("raw_*_meta/*/oxts/data/0000000000.txt"))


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
