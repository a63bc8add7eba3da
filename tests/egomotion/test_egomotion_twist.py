"""The twist type, no ego-motion and the twist CSV (frontal3d.egomotion.twist)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from egomotion_helpers import _T0, _times, _twist_poses

from frontal3d.egomotion import (
    TWIST_CSV_COLUMNS,
    EgoMotion,
    from_poses,
    none_egomotion,
    read_twist_csv,
    write_twist_csv,
)
from frontal3d.errors import InputDataError, ShapeError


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

