"""Twist from camera poses and the pose file (frontal3d.egomotion.poses)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from egomotion_helpers import _T0, V_TRUE, W_TRUE, _chord_poses, _times, _twist_poses

from frontal3d.egomotion import from_poses, read_pose_file
from frontal3d.errors import InputDataError, ShapeError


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

