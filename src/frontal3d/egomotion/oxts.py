"""Camera twist from KITTI GPS/IMU (oxts) records: the records, their readers, :func:`from_oxts`.

The KITTI IMU frame (oxts) is x forward, y left, z up; the camera frame x right, y down,
z forward (m).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from pathlib import Path
from typing import TYPE_CHECKING, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from frontal3d.egomotion.twist import EgoMotion, OnBad
from frontal3d.errors import InputDataError, ShapeError
from frontal3d.validation import as_array, read_text

if TYPE_CHECKING:
    from frontal3d.io.kitti import TrackingCalib

__all__ = [
    "OXTS_FIELDS",
    "OxtsRecords",
    "read_oxts_file",
    "read_oxts_dir",
    "from_oxts",
    "T_cam_imu_from_calib",
]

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
