"""Camera ego-motion (twist) from poses, GPS/IMU (KITTI oxts) or a CSV file (DESIGN.md section 6).

Frames and units: the camera frame is x right, y down, z forward (m). The camera twist is its own
linear velocity ``v_cam_mps`` (m/s) and angular velocity ``omega_cam_radps`` (rad/s), both
expressed in the camera frame. The KITTI IMU frame (oxts) is x forward, y left, z up.

Sample convention: sample ``k`` of an :class:`EgoMotion` holds over ``[t_s[k], t_s[k+1])``; from a
pose sequence it is the motion from pose ``k`` to pose ``k + 1``, expressed in the camera frame of
step ``k``.
"""

from __future__ import annotations

import math
from dataclasses import InitVar, dataclass, fields
from pathlib import Path
from typing import TYPE_CHECKING, Literal

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from frontal3d.errors import InputDataError, ShapeError
from frontal3d.validation import as_array, read_text, readonly_copy

if TYPE_CHECKING:
    from frontal3d.io.kitti import KittiSequence, TrackingCalib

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

#: Columns of a twist CSV file, in this order (camera frame, SI units).
TWIST_CSV_COLUMNS: tuple[str, ...] = (
    "t_s",
    "vx_mps",
    "vy_mps",
    "vz_mps",
    "wx_radps",
    "wy_radps",
    "wz_radps",
)

OnBad = Literal["raise", "interpolate"]


def _check_on_bad(on_bad: str) -> None:
    if on_bad not in ("raise", "interpolate"):
        raise InputDataError(f"on_bad: expected 'raise' or 'interpolate', got {on_bad!r}")


def _check_times(t: NDArray, name: str) -> None:
    d = np.diff(t)
    if np.any(~(d > 0)):
        k = int(np.argmax(~(d > 0)))
        raise InputDataError(
            f"{name}: times must strictly increase; {name}[{k + 1}] = {float(t[k + 1])!r} s is not after "
            f"{name}[{k}] = {float(t[k])!r} s"
        )


# ====================================================================== value type
@dataclass(frozen=True, eq=False)
class EgoMotion:
    """A sampled camera twist in the camera frame.

    Parameters
    ----------
    t_s : array_like, shape (N,)
        Sample times (s), strictly increasing; sample ``k`` holds over ``[t_s[k], t_s[k+1])``.
    v_cam_mps : array_like, shape (N, 3)
        Camera linear velocity (m/s), camera frame (x right, y down, z forward).
    omega_cam_radps : array_like, shape (N, 3)
        Camera angular velocity (rad/s), camera frame.
    source : str
        Where it came from (``"poses"``, ``"oxts"``, ``"csv:..."``, ``"none"``...).
    on_bad : {"raise", "interpolate"}, default "raise", keyword-only (init only)
        Rows with NaN or infinite values raise an :class:`~frontal3d.errors.InputDataError`
        naming the row, or are replaced by linear interpolation in time between the nearest
        finite rows (the end rows by the nearest finite row).

    Notes
    -----
    Arrays are stored as read-only copies; the caller's arrays are never modified.
    """

    t_s: NDArray[np.float64]
    v_cam_mps: NDArray[np.float64]
    omega_cam_radps: NDArray[np.float64]
    source: str
    on_bad: InitVar[OnBad] = "raise"

    def __post_init__(self, on_bad: OnBad) -> None:
        _check_on_bad(on_bad)
        t = as_array(self.t_s, name="t_s", shape=("N",))
        v = as_array(self.v_cam_mps, name="v_cam_mps", shape=("N", 3), finite=False)
        w = as_array(self.omega_cam_radps, name="omega_cam_radps", shape=("N", 3), finite=False)
        if not (t.shape[0] == v.shape[0] == w.shape[0]):
            raise ShapeError(
                f"EgoMotion: t_s, v_cam_mps and omega_cam_radps must have the same length, got "
                f"{t.shape[0]}, {v.shape[0]}, {w.shape[0]}"
            )
        if t.shape[0] == 0:
            raise InputDataError("EgoMotion: expected at least one sample, got 0")
        _check_times(t, "t_s")
        bad = ~(np.isfinite(v).all(axis=1) & np.isfinite(w).all(axis=1))
        if bad.any():
            if on_bad == "raise":
                k = int(np.argmax(bad))
                raise InputDataError(
                    f"EgoMotion ({self.source}): non-finite twist in row {k} (t = {float(t[k])!r} s): "
                    f"v = {v[k].tolist()}, omega = {w[k].tolist()}; {int(bad.sum())} bad row(s) "
                    "in all; pass on_bad='interpolate' to fill them"
                )
            good = ~bad
            if not good.any():
                raise InputDataError(
                    f"EgoMotion ({self.source}): all {t.shape[0]} rows are non-finite; nothing "
                    "to interpolate from"
                )
            v = v.copy()
            w = w.copy()
            for arr in (v, w):
                for j in range(3):
                    arr[bad, j] = np.interp(t[bad], t[good], arr[good, j])
        object.__setattr__(self, "t_s", readonly_copy(t, np.float64))
        object.__setattr__(self, "v_cam_mps", readonly_copy(v, np.float64))
        object.__setattr__(self, "omega_cam_radps", readonly_copy(w, np.float64))

    def __len__(self) -> int:
        return int(self.t_s.shape[0])

    def at(
        self, t_s: ArrayLike, *, mode: Literal["hold", "linear"] = "hold"
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The twist at time(s) ``t_s``.

        Parameters
        ----------
        t_s : array_like, shape (...)
            Query times (s), not before ``self.t_s[0]``.
        mode : {"hold", "linear"}, keyword-only
            ``"hold"`` (default): zero-order hold, the sample whose interval
            ``[t_s[k], t_s[k+1])`` contains the time (the last sample after the last time) --
            right for pose-derived samples, which are averages over their interval.
            ``"linear"``: linear interpolation between the samples at their times, constant after
            the last one.

        Returns
        -------
        v_cam_mps, omega_cam_radps : numpy.ndarray, shape (..., 3)
            Linear (m/s) and angular (rad/s) velocity, camera frame.

        Raises
        ------
        InputDataError
            For a time before the first sample or an unknown mode.
        """
        if mode not in ("hold", "linear"):
            raise InputDataError(f"mode: expected 'hold' or 'linear', got {mode!r}")
        tq = as_array(t_s, name="t_s")
        early = tq < self.t_s[0]
        if np.any(early):
            first = float(tq[early].ravel()[0])
            raise InputDataError(
                f"t_s: {first!r} s is before the first ego-motion sample at {float(self.t_s[0])!r} s"
            )
        if mode == "hold":
            idx = np.searchsorted(self.t_s, tq, side="right") - 1
            return self.v_cam_mps[idx], self.omega_cam_radps[idx]
        flat = tq.ravel()
        v = np.stack([np.interp(flat, self.t_s, self.v_cam_mps[:, j]) for j in range(3)], -1)
        w = np.stack([np.interp(flat, self.t_s, self.omega_cam_radps[:, j]) for j in range(3)], -1)
        return v.reshape(tq.shape + (3,)), w.reshape(tq.shape + (3,))

    def to_camera(self, offset_m: ArrayLike) -> EgoMotion:
        """The twist of another camera rigidly mounted with the same orientation.

        Parameters
        ----------
        offset_m : array_like, shape (3,)
            Centre of the other camera relative to this one, in this camera's frame (m). For KITTI
            camera 3 from camera-0 poses: ``-calib.translation_m(3)``, about (0.473, -0.002,
            -0.003) m.

        Returns
        -------
        EgoMotion
            ``omega`` unchanged, ``v' = v + omega x offset``; same times and source.
        """
        r = as_array(offset_m, name="offset_m", shape=(3,))
        v = self.v_cam_mps + np.cross(self.omega_cam_radps, r)
        return EgoMotion(
            t_s=self.t_s, v_cam_mps=v, omega_cam_radps=self.omega_cam_radps, source=self.source
        )

    def to_dataframe(self) -> pd.DataFrame:
        """The samples as a table with columns :data:`TWIST_CSV_COLUMNS`."""
        data = np.column_stack([self.t_s, self.v_cam_mps, self.omega_cam_radps])
        return pd.DataFrame(data, columns=list(TWIST_CSV_COLUMNS))


def none_egomotion(t_s: ArrayLike) -> EgoMotion:
    """Zero twist at times ``t_s`` (s), ``source="none"``.

    Without ego-motion the object-velocity states of a filter carry the relative motion (object
    minus camera); callers should say so in their output.
    """
    t = as_array(t_s, name="t_s", shape=("N",))
    z = np.zeros((t.shape[0], 3))
    return EgoMotion(t_s=t, v_cam_mps=z, omega_cam_radps=z, source="none")


# ====================================================================== poses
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


# ====================================================================== oxts
#: The 30 fields of a KITTI oxts line, in file order (see oxts/dataformat.txt).
OXTS_FIELDS: tuple[str, ...] = (
    "lat", "lon", "alt", "roll", "pitch", "yaw", "vn", "ve", "vf", "vl", "vu",
    "ax", "ay", "az", "af", "al", "au", "wx", "wy", "wz", "wf", "wl", "wu",
    "pos_accuracy", "vel_accuracy", "navstat", "numsats", "posmode", "velmode", "orimode",
)  # fmt: skip
_OXTS_INT = ("navstat", "numsats", "posmode", "velmode", "orimode")


@dataclass(frozen=True, eq=False)
class OxtsRecords:
    """KITTI oxts (GPS/IMU) records, one array entry per line/frame.

    Attributes
    ----------
    lat, lon : numpy.ndarray, shape (N,)
        Latitude, longitude (deg).
    alt : numpy.ndarray
        Altitude (m).
    roll, pitch, yaw : numpy.ndarray
        Attitude (rad): roll positive left side up, pitch positive front down, yaw 0 = east,
        counter-clockwise.
    vn, ve : numpy.ndarray
        Velocity north, east (m/s).
    vf, vl, vu : numpy.ndarray
        Velocity forward, left (parallel to the earth surface), up (m/s).
    ax, ay, az : numpy.ndarray
        Acceleration along the body x (front), y (left), z (top) (m/s^2).
    af, al, au : numpy.ndarray
        Acceleration forward, left, up (level frame) (m/s^2).
    wx, wy, wz : numpy.ndarray
        Angular rate about the body x, y, z (rad/s).
    wf, wl, wu : numpy.ndarray
        Angular rate about the forward, left, up axes (level frame) (rad/s).
    pos_accuracy, vel_accuracy : numpy.ndarray
        Position (m) and velocity (m/s) accuracy (north/east).
    navstat, numsats, posmode, velmode, orimode : numpy.ndarray of int64
        Navigation status, satellites tracked, GPS position/velocity/orientation modes.
    """

    lat: NDArray[np.float64]
    lon: NDArray[np.float64]
    alt: NDArray[np.float64]
    roll: NDArray[np.float64]
    pitch: NDArray[np.float64]
    yaw: NDArray[np.float64]
    vn: NDArray[np.float64]
    ve: NDArray[np.float64]
    vf: NDArray[np.float64]
    vl: NDArray[np.float64]
    vu: NDArray[np.float64]
    ax: NDArray[np.float64]
    ay: NDArray[np.float64]
    az: NDArray[np.float64]
    af: NDArray[np.float64]
    al: NDArray[np.float64]
    au: NDArray[np.float64]
    wx: NDArray[np.float64]
    wy: NDArray[np.float64]
    wz: NDArray[np.float64]
    wf: NDArray[np.float64]
    wl: NDArray[np.float64]
    wu: NDArray[np.float64]
    pos_accuracy: NDArray[np.float64]
    vel_accuracy: NDArray[np.float64]
    navstat: NDArray[np.int64]
    numsats: NDArray[np.int64]
    posmode: NDArray[np.int64]
    velmode: NDArray[np.int64]
    orimode: NDArray[np.int64]

    def __len__(self) -> int:
        return int(self.lat.shape[0])

    @classmethod
    def from_array(cls, values: ArrayLike) -> OxtsRecords:
        """Build from an ``(N, 30)`` array in :data:`OXTS_FIELDS` order."""
        a = as_array(values, name="oxts values", shape=(None, len(OXTS_FIELDS)), finite=False)
        kw: dict[str, NDArray] = {}
        for j, name in enumerate(OXTS_FIELDS):
            col = a[:, j].astype(np.int64) if name in _OXTS_INT else a[:, j].copy()
            col.setflags(write=False)
            kw[name] = col
        return cls(**kw)

    def concat(self, other: OxtsRecords) -> OxtsRecords:
        """Records of ``self`` followed by those of ``other``."""
        kw = {f.name: np.concatenate([getattr(self, f.name), getattr(other, f.name)])
              for f in fields(self)}
        return OxtsRecords(**kw)


def read_oxts_file(path: str | Path) -> OxtsRecords:
    """Read a KITTI oxts text file (``oxts/data/NNNNNNNNNN.txt``: one 30-field line per frame).

    Parameters
    ----------
    path : str or pathlib.Path
        The file; several lines give several records.

    Returns
    -------
    OxtsRecords

    Raises
    ------
    InputDataError
        Missing, empty or non-text file, a line without 30 numbers, or a status/mode field that
        is not an integer.
    """
    p = Path(path)
    if not p.is_file():
        raise InputDataError(f"oxts: file not found: {str(p)!r}")
    rows: list[list[float]] = []
    for lineno, line in enumerate(read_text(p, what="oxts").splitlines(), start=1):
        tokens = line.split()
        if not tokens:
            continue
        if len(tokens) != len(OXTS_FIELDS):
            raise InputDataError(
                f"{p}:{lineno}: expected {len(OXTS_FIELDS)} oxts fields "
                f"({' '.join(OXTS_FIELDS)}), got {len(tokens)}"
            )
        try:
            row = [float(x) for x in tokens]
        except ValueError as exc:
            raise InputDataError(f"{p}:{lineno}: expected numbers, got {line.strip()!r:.100}") from exc
        for name in _OXTS_INT:
            x = row[OXTS_FIELDS.index(name)]
            if not (math.isfinite(x) and x == int(x) and -(2**63) <= x < 2**63):
                raise InputDataError(f"{p}:{lineno}: field {name!r}: expected an integer, got {x}")
        rows.append(row)
    if not rows:
        raise InputDataError(f"{p}: no oxts records in file")
    return OxtsRecords.from_array(np.array(rows))


def read_oxts_dir(data_dir: str | Path) -> OxtsRecords:
    """Read every ``*.txt`` of a KITTI ``oxts/data`` folder, in file-name order."""
    d = Path(data_dir)
    files = sorted(d.glob("*.txt"))
    if not files:
        raise InputDataError(f"oxts: no *.txt files in {str(d)!r}")
    rec = read_oxts_file(files[0])
    for f in files[1:]:
        rec = rec.concat(read_oxts_file(f))
    return rec


def T_cam_imu_from_calib(calib: TrackingCalib, camera: int = 0) -> NDArray[np.float64]:
    """IMU -> rectified camera ``camera`` transform (4, 4) of a KITTI calibration (m).

    The chain ``R0_rect @ Tr_velo_to_cam @ Tr_imu_to_velo``, moved to camera ``camera`` by its
    rectified offset; see :meth:`frontal3d.io.kitti.TrackingCalib.T_cam_imu`.
    """
    return calib.T_cam_imu(camera)


def _rot_x(a: NDArray) -> NDArray:
    c, s = np.cos(a), np.sin(a)
    R = np.zeros(a.shape + (3, 3))
    R[..., 0, 0] = 1.0
    R[..., 1, 1], R[..., 1, 2], R[..., 2, 1], R[..., 2, 2] = c, -s, s, c
    return R


def _rot_y(a: NDArray) -> NDArray:
    c, s = np.cos(a), np.sin(a)
    R = np.zeros(a.shape + (3, 3))
    R[..., 1, 1] = 1.0
    R[..., 0, 0], R[..., 0, 2], R[..., 2, 0], R[..., 2, 2] = c, s, -s, c
    return R


def from_oxts(
    records: OxtsRecords,
    t_s: ArrayLike,
    T_cam_imu: ArrayLike,
    *,
    axes: Literal["level", "body"] = "level",
    on_bad: OnBad = "raise",
) -> EgoMotion:
    """Camera twist from KITTI oxts velocities and rates.

    The IMU twist is ``v_imu = (vf, vl, vu)``, ``omega_imu = (wf, wl, wu)`` (x forward, y left,
    z up). The camera is rigidly mounted, so its velocity is ``v_imu + omega_imu x p`` with ``p``
    the camera centre in the IMU frame (the lever arm, about 1.1 m forward for KITTI: 0.16 m/s
    sideways at 0.15 rad/s of yaw rate); both are then rotated into the camera frame by
    ``T_cam_imu[:3, :3]``. A yaw rate ``wu`` becomes ``omega_y ~ -wu`` (camera y points down) and
    ``vf`` becomes ``v_z ~ vf``.

    Parameters
    ----------
    records : OxtsRecords
        ``N`` records.
    t_s : array_like, shape (N,)
        Their times (s), strictly increasing.
    T_cam_imu : array_like, shape (4, 4)
        IMU -> camera transform (m), e.g. :func:`T_cam_imu_from_calib`.
    axes : {"level", "body"}, keyword-only
        ``"level"`` (default) uses the f/l/u values as given, i.e. treats the earth-level,
        yaw-aligned frame they are expressed in as the IMU frame (neglects roll and pitch);
        ``"body"`` rotates ``(vf, vl, vu)`` by roll and pitch into the IMU body frame and uses
        the body rates ``(wx, wy, wz)``.
    on_bad : {"raise", "interpolate"}, keyword-only
        Passed to :class:`EgoMotion`.

    Returns
    -------
    EgoMotion
        ``source="oxts"``.
    """
    if axes not in ("level", "body"):
        raise InputDataError(f"axes: expected 'level' or 'body', got {axes!r}")
    T = as_array(T_cam_imu, name="T_cam_imu", shape=(4, 4))
    R = T[:3, :3]
    if np.abs(R.T @ R - np.eye(3)).max() > 1e-5 or np.linalg.det(R) <= 0:
        raise InputDataError(f"T_cam_imu: rotation block is not a rotation: {R.tolist()}")
    t = as_array(t_s, name="t_s", shape=("N",))
    if t.shape[0] != len(records):
        raise ShapeError(f"t_s has {t.shape[0]} times for {len(records)} oxts records")
    v = np.column_stack([records.vf, records.vl, records.vu]).astype(np.float64)
    if axes == "level":
        w = np.column_stack([records.wf, records.wl, records.wu]).astype(np.float64)
    else:
        # level -> body: body = R_level_body^T level, R_level_body = Ry(pitch) Rx(roll)
        R_lb = _rot_y(np.asarray(records.pitch, float)) @ _rot_x(np.asarray(records.roll, float))
        v = np.einsum("nji,nj->ni", R_lb, v)
        w = np.column_stack([records.wx, records.wy, records.wz]).astype(np.float64)
    p_cam_in_imu = -R.T @ T[:3, 3]
    v = v + np.cross(w, p_cam_in_imu)
    return EgoMotion(
        t_s=t, v_cam_mps=v @ R.T, omega_cam_radps=w @ R.T, source="oxts", on_bad=on_bad
    )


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


# ====================================================================== CSV
def read_twist_csv(path: str | Path, *, on_bad: OnBad = "raise") -> EgoMotion:
    """Read a twist CSV with the header :data:`TWIST_CSV_COLUMNS` (camera frame, SI units).

    Columns: ``t_s`` (s, strictly increasing), ``vx_mps, vy_mps, vz_mps`` (m/s) and
    ``wx_radps, wy_radps, wz_radps`` (rad/s) in the camera frame (x right, y down, z forward);
    any order, no other columns.

    Parameters
    ----------
    path : str or pathlib.Path
        The file.
    on_bad : {"raise", "interpolate"}, keyword-only
        Passed to :class:`EgoMotion` (empty cells are NaN).

    Returns
    -------
    EgoMotion
        ``source="csv:<file name>"``.

    Raises
    ------
    InputDataError
        Missing file, wrong columns (expected and found are listed), non-numeric cells, bad rows.
    """
    p = Path(path)
    if not p.is_file():
        raise InputDataError(f"twist CSV: file not found: {str(p)!r}")
    try:
        df = pd.read_csv(p)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise InputDataError(f"{p}: cannot parse as CSV: {exc}") from exc
    except OSError as exc:
        raise InputDataError(f"twist CSV: cannot read {str(p)!r} ({exc.strerror or exc})") from exc
    found = [str(c) for c in df.columns]
    if sorted(found) != sorted(TWIST_CSV_COLUMNS):
        raise InputDataError(
            f"{p}: expected columns {list(TWIST_CSV_COLUMNS)}, found {found} (missing "
            f"{[c for c in TWIST_CSV_COLUMNS if c not in found]}, unexpected "
            f"{[c for c in found if c not in TWIST_CSV_COLUMNS]})"
        )
    try:
        a = df[list(TWIST_CSV_COLUMNS)].apply(pd.to_numeric, errors="raise").to_numpy(float)
    except (ValueError, TypeError) as exc:
        raise InputDataError(f"{p}: non-numeric value: {exc}") from exc
    if a.shape[0] == 0:
        raise InputDataError(f"{p}: no rows")
    if not np.isfinite(a[:, 0]).all():
        k = int(np.argmax(~np.isfinite(a[:, 0])))
        raise InputDataError(f"{p}: data row {k}: t_s must be a finite number, got {a[k, 0]}")
    try:
        return EgoMotion(
            t_s=a[:, 0], v_cam_mps=a[:, 1:4], omega_cam_radps=a[:, 4:7],
            source=f"csv:{p.name}", on_bad=on_bad,
        )
    except InputDataError as exc:
        raise InputDataError(f"{p}: {exc}") from exc


def write_twist_csv(ego: EgoMotion, path: str | Path) -> None:
    """Write ``ego`` as a twist CSV (:data:`TWIST_CSV_COLUMNS`, full float precision)."""
    ego.to_dataframe().to_csv(Path(path), index=False, float_format="%.17g")

