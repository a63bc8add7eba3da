"""Camera twist from a sequence of camera poses (:func:`from_poses`) and the KITTI pose-file reader.

Sample ``k`` is the motion from pose ``k`` to pose ``k + 1``, expressed in the camera frame of
step ``k`` (x right, y down, z forward, m).
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from frontal3d.egomotion.twist import EgoMotion, OnBad, _check_on_bad, _check_times
from frontal3d.errors import InputDataError, ShapeError
from frontal3d.validation import as_array, read_text

__all__ = ["from_poses", "read_pose_file"]


def _so3_left_jacobian_inv(phi: NDArray) -> NDArray:
    """Inverse of the SO(3) left Jacobian ``V(phi)`` for rotation vectors ``phi (..., 3)``."""
    theta = np.linalg.norm(phi, axis=-1)[..., None, None]
    Phi = np.zeros(phi.shape[:-1] + (3, 3))
    Phi[..., 0, 1], Phi[..., 0, 2] = -phi[..., 2], phi[..., 1]
    Phi[..., 1, 0], Phi[..., 1, 2] = phi[..., 2], -phi[..., 0]
    Phi[..., 2, 0], Phi[..., 2, 1] = -phi[..., 1], phi[..., 0]
    small = theta < 1e-4
    th = np.where(small, 1.0, theta)
    coef = np.where(
        small,
        1.0 / 12.0 + theta**2 / 720.0,
        1.0 / th**2 - (1.0 + np.cos(th)) / (2.0 * th * np.sin(th)),
    )
    return np.eye(3) - 0.5 * Phi + coef * (Phi @ Phi)


def from_poses(
    T_world_cam: ArrayLike,
    t_s: ArrayLike,
    *,
    method: Literal["chord", "se3"] = "chord",
    on_bad: OnBad = "raise",
    source: str = "poses",
    rotation_tol: float = 1e-5,
) -> EgoMotion:
    """Camera twist from a sequence of camera-to-world poses (DESIGN.md section 6).

    For each step ``k`` the relative motion ``T = inv(T_k) T_{k+1}`` (rotation ``R``, translation
    ``t``, in the camera frame of step ``k``) gives ``omega = log(R) / dt`` and

    - ``method="chord"`` (default, DESIGN.md): ``v = t / dt``, the mean velocity over the step;
    - ``method="se3"``: ``v = V(log R)^-1 t / dt``, the constant body twist whose exponential is
      ``T`` (exact for a camera moving with a constant twist; differs from the chord by a
      rotation of ``v`` through about ``|omega| dt / 2``).

    Parameters
    ----------
    T_world_cam : array_like, shape (N, 4, 4) or (N, 3, 4)
        Poses (m): a camera-frame point ``p`` is at ``R p + t`` in the world.
    t_s : array_like, shape (N,)
        Pose times (s), strictly increasing.
    method : {"chord", "se3"}, keyword-only
        See above.
    on_bad : {"raise", "interpolate"}, keyword-only
        Non-finite poses raise (naming the pose), or the steps touching them are interpolated.
    source : str, keyword-only
        Stored in the result.
    rotation_tol : float, keyword-only
        Tolerance of the check ``R^T R = I`` (poses files carry about 9 digits).

    Returns
    -------
    EgoMotion
        ``N - 1`` samples at ``t_s[:-1]``; sample ``k`` holds over ``[t_s[k], t_s[k+1])``.

    Raises
    ------
    ShapeError
        On badly shaped inputs.
    InputDataError
        Fewer than two poses, non-increasing times, a non-rotation, or non-finite poses.
    """
    _check_on_bad(on_bad)
    if method not in ("chord", "se3"):
        raise InputDataError(f"method: expected 'chord' or 'se3', got {method!r}")
    T = as_array(T_world_cam, name="T_world_cam", shape=("N", None, 4), finite=False)
    if T.shape[1] not in (3, 4):
        raise ShapeError(f"T_world_cam: expected shape (N, 4, 4) or (N, 3, 4), got {T.shape}")
    t = as_array(t_s, name="t_s", shape=("N",))
    if T.shape[0] != t.shape[0]:
        raise ShapeError(f"T_world_cam has {T.shape[0]} poses but t_s has {t.shape[0]} times")
    if T.shape[0] < 2:
        raise InputDataError(f"from_poses: expected at least 2 poses, got {T.shape[0]}")
    _check_times(t, "t_s")
    finite = np.isfinite(T.reshape(T.shape[0], -1)).all(axis=1)
    if on_bad == "raise" and not finite.all():
        k = int(np.argmax(~finite))
        raise InputDataError(
            f"T_world_cam[{k}] (t = {float(t[k])!r} s) has non-finite values; pass on_bad='interpolate'"
        )
    R = T[:, :3, :3]
    p = T[:, :3, 3]
    if T.shape[1] == 4:
        last = T[finite, 3]
        if not np.allclose(last, [0.0, 0.0, 0.0, 1.0]):
            k = int(np.flatnonzero(finite)[np.argmax(~np.isclose(last, [0, 0, 0, 1]).all(1))])
            raise InputDataError(f"T_world_cam[{k}]: expected last row [0, 0, 0, 1], got {T[k, 3]}")
    ortho = np.abs(np.swapaxes(R, 1, 2) @ R - np.eye(3)).max(axis=(1, 2))
    det = np.linalg.det(np.where(finite[:, None, None], R, np.eye(3)))
    bad_rot = finite & ((ortho > rotation_tol) | (det <= 0))
    if bad_rot.any():
        k = int(np.argmax(bad_rot))
        raise InputDataError(
            f"T_world_cam[{k}]: rotation block is not a rotation (|R^T R - I| = {ortho[k]:.3g}, "
            f"det = {det[k]:.6g}); expected |R^T R - I| <= {rotation_tol:g}"
        )
    ok = finite[:-1] & finite[1:]
    dt = np.diff(t)
    Rk = np.where(ok[:, None, None], R[:-1], np.eye(3))
    Rk1 = np.where(ok[:, None, None], R[1:], np.eye(3))
    R_rel = np.swapaxes(Rk, 1, 2) @ Rk1
    t_rel = np.einsum("nji,nj->ni", Rk, np.where(ok[:, None], p[1:] - p[:-1], 0.0))
    phi = Rotation.from_matrix(R_rel).as_rotvec()
    if method == "se3":
        t_rel = np.einsum("nij,nj->ni", _so3_left_jacobian_inv(phi), t_rel)
    v = t_rel / dt[:, None]
    w = phi / dt[:, None]
    v[~ok] = np.nan
    w[~ok] = np.nan
    return EgoMotion(t_s=t[:-1], v_cam_mps=v, omega_cam_radps=w, source=source, on_bad=on_bad)


def read_pose_file(path: str | Path) -> NDArray[np.float64]:
    """Read poses in the KITTI odometry format (12 numbers a line: a row-major 3x4 matrix).

    Parameters
    ----------
    path : str or pathlib.Path
        E.g. ``ego_poses_orbslam3/CameraTrajectory.txt`` (``T_world_cam0``, metres).

    Returns
    -------
    numpy.ndarray, shape (N, 4, 4)
        Homogeneous poses.

    Raises
    ------
    InputDataError
        Missing, empty or non-text file, or a line without 12 numbers.
    """
    p = Path(path)
    if not p.is_file():
        raise InputDataError(f"poses: file not found: {str(p)!r}")
    rows: list[list[float]] = []
    for lineno, line in enumerate(read_text(p, what="poses").splitlines(), start=1):
        tokens = line.split()
        if not tokens:
            continue
        if len(tokens) != 12:
            raise InputDataError(
                f"{p}:{lineno}: expected 12 numbers (a 3x4 pose), got {len(tokens)}: "
                f"{line.strip()!r:.100}"
            )
        try:
            rows.append([float(x) for x in tokens])
        except ValueError as exc:
            raise InputDataError(f"{p}:{lineno}: expected numbers, got {line.strip()!r:.100}") from exc
    if not rows:
        raise InputDataError(f"{p}: no poses in file")
    out = np.zeros((len(rows), 4, 4))
    out[:, :3, :] = np.array(rows).reshape(-1, 3, 4)
    out[:, 3, 3] = 1.0
    return out
