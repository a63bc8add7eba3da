"""Calibration of the KITTI tracking format (``calib/SSSS.txt``): :class:`TrackingCalib`.

Frames (DESIGN.md sections 1 and 7): ``rect0`` is the rectified camera-0 frame (x right, y down,
z forward, m); all rectified cameras share its rotation, and ``P_c = K [I | t_c]``, so a point is
``X_cam_c = X_rect0 + t_c`` with ``t_c = K^-1 P_c[:, 3]`` (:meth:`TrackingCalib.translation_m`).
Pixels are full-resolution KITTI pixels unless a ``scale`` says otherwise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from frontal3d.camera import CameraIntrinsics
from frontal3d.errors import CalibrationError, InputDataError
from frontal3d.io.kitti._checks import _check_camera, _check_file
from frontal3d.validation import as_array, read_text, readonly_copy

__all__ = ["FULL_RES_SIZE_PX", "TrackingCalib", "read_tracking_calib"]

#: Nominal full-resolution KITTI image size ``(width, height)`` (px).
FULL_RES_SIZE_PX: tuple[int, int] = (1242, 375)

_CALIB_KEYS = {
    "P0": ("P0",),
    "P1": ("P1",),
    "P2": ("P2",),
    "P3": ("P3",),
    "R0_rect": ("R0_rect", "R_rect"),
    "Tr_velo_to_cam": ("Tr_velo_to_cam", "Tr_velo_cam"),
    "Tr_imu_to_velo": ("Tr_imu_to_velo", "Tr_imu_velo"),
}


def _rigid4(a: NDArray) -> NDArray:
    """(3,4) or (4,4) to (4,4)."""
    out = np.eye(4)
    out[: a.shape[0], :] = a
    return out


@dataclass(frozen=True, eq=False)
class TrackingCalib:
    """Calibration of one KITTI tracking sequence (full-resolution pixels).

    Parameters
    ----------
    P : tuple of four numpy.ndarray, shape (3, 4)
        Rectified projection matrices ``P0..P3`` (px), mapping homogeneous ``rect0`` points to
        homogeneous full-resolution pixels of camera ``i``.
    R0_rect : numpy.ndarray, shape (3, 3)
        Rectifying rotation of camera 0 (unrectified camera 0 -> ``rect0``).
    Tr_velo_to_cam : numpy.ndarray, shape (4, 4)
        Velodyne -> unrectified camera 0 (m).
    Tr_imu_to_velo : numpy.ndarray, shape (4, 4)
        IMU (x forward, y left, z up) -> Velodyne (m).
    image_size_px : tuple of int, default (1242, 375)
        Full-resolution image size ``(width, height)`` the matrices refer to.

    Notes
    -----
    The arrays are read-only copies; the dataclass compares by identity.
    """

    P: tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]
    R0_rect: NDArray[np.float64]
    Tr_velo_to_cam: NDArray[np.float64]
    Tr_imu_to_velo: NDArray[np.float64]
    image_size_px: tuple[int, int] = FULL_RES_SIZE_PX

    def __post_init__(self) -> None:
        if len(self.P) != 4:
            raise CalibrationError(f"P: expected four (3, 4) matrices P0..P3, got {len(self.P)}")
        Ps = tuple(
            readonly_copy(as_array(p, name=f"P{i}", shape=(3, 4)), np.float64) for i, p in enumerate(self.P)
        )
        for i, p in enumerate(Ps):
            # K = [[fx, 0, cx], [0, fy, cy], [0, 0, 1]] (the tolerance of CameraIntrinsics.from_matrix),
            # so translation_m's solve is always defined
            off = np.abs(p[[0, 1, 2, 2], [1, 0, 0, 1]]).max()
            tol = 1e-9 * max(1.0, float(np.abs(p[:, :3]).max()))
            if not (p[0, 0] > 0 and p[1, 1] > 0 and abs(p[2, 2] - 1.0) < 1e-9 and off <= tol):
                raise CalibrationError(
                    f"P{i}: expected K [I | t] with K = [[fx, 0, cx], [0, fy, cy], [0, 0, 1]], "
                    f"fx, fy > 0, got {np.array2string(p, precision=4)}"
                )
        object.__setattr__(self, "P", Ps)
        R0 = as_array(self.R0_rect, name="R0_rect", shape=(3, 3))
        object.__setattr__(self, "R0_rect", readonly_copy(R0, np.float64))
        for name in ("Tr_velo_to_cam", "Tr_imu_to_velo"):
            m = as_array(getattr(self, name), name=name, shape=(None, 4))
            if m.shape[0] not in (3, 4):
                raise CalibrationError(f"{name}: expected shape (3, 4) or (4, 4), got {m.shape}")
            m4 = _rigid4(m)
            if not np.allclose(m4[3], [0.0, 0.0, 0.0, 1.0]):
                raise CalibrationError(f"{name}: expected last row [0, 0, 0, 1], got {m4[3]}")
            object.__setattr__(self, name, readonly_copy(m4, np.float64))
        w, h = self.image_size_px
        if int(w) != w or int(h) != h or w <= 0 or h <= 0:
            raise CalibrationError(
                f"image_size_px: expected positive integers (width, height), got "
                f"{self.image_size_px!r}"
            )
        object.__setattr__(self, "image_size_px", (int(w), int(h)))

    def projection(self, camera: int, scale: float = 1.0) -> NDArray[np.float64]:
        """``P_camera`` for an image resized by ``scale`` (first two rows multiplied by it).

        Parameters
        ----------
        camera : int
            Camera index 0..3.
        scale : float, default 1.0
            Image resize factor (0.5 for the 621x187 images).

        Returns
        -------
        numpy.ndarray, shape (3, 4)
            A new writable array mapping homogeneous ``rect0`` points (m) to pixels.
        """
        c = _check_camera(camera)
        if not (math.isfinite(scale) and scale > 0):
            raise InputDataError(f"scale: expected a positive finite number, got {scale!r}")
        out = np.array(self.P[c], dtype=np.float64)
        out[:2] *= scale
        return out

    def translation_m(self, camera: int) -> NDArray[np.float64]:
        """Translation ``t_c`` with ``X_cam_c = X_rect0 + t_c`` (m), exact: ``K^-1 P_c[:, 3]``.

        Parameters
        ----------
        camera : int
            Camera index 0..3.

        Returns
        -------
        numpy.ndarray, shape (3,)
            For KITTI camera 3 about ``(-0.473, 0.002, 0.003)``: camera 3 sits 0.473 m to the right
            of camera 0. Minus this vector is the centre of camera ``c`` in ``rect0``.
        """
        c = _check_camera(camera)
        P = self.P[c]
        return np.linalg.solve(P[:, :3], P[:, 3])

    def baseline_m(self, camera: int) -> float:
        """X offset (m) of camera ``camera``'s centre from camera 0, positive to the right.

        Computed exactly as ``-translation_m(camera)[0]``. The textbook shortcut
        ``P_c[0,3] / -P_c[0,0]`` (DESIGN.md section 7) neglects the ``cx * t_z`` term of
        ``P_c[0,3]`` and is 2.3 mm smaller for KITTI camera 3 (0.4706 m instead of 0.4729 m).

        Parameters
        ----------
        camera : int
            Camera index 0..3.

        Returns
        -------
        float
            Offset (m); 0 for camera 0.
        """
        return float(-self.translation_m(camera)[0])

    def intrinsics(self, camera: int, scale: float = 1.0) -> CameraIntrinsics:
        """Intrinsics of camera ``camera`` for an image resized by ``scale``.

        Parameters
        ----------
        camera : int
            Camera index 0..3.
        scale : float, default 1.0
            Image resize factor; the image size is ``floor(image_size_px * scale)``.

        Returns
        -------
        CameraIntrinsics
        """
        full = CameraIntrinsics.from_matrix(
            self.P[_check_camera(camera)],
            width_px=self.image_size_px[0],
            height_px=self.image_size_px[1],
        )
        return full if scale == 1.0 else full.scaled(scale)

    def to_camera(self, points_rect0_m: ArrayLike, camera: int) -> NDArray[np.float64]:
        """Move ``rect0`` points (m) into the rectified frame of camera ``camera``.

        Parameters
        ----------
        points_rect0_m : array_like, shape (..., 3)
            Points in the rectified camera-0 frame (m).
        camera : int
            Camera index 0..3.

        Returns
        -------
        numpy.ndarray, shape (..., 3)
            ``points + translation_m(camera)`` (m).
        """
        p = as_array(points_rect0_m, name="points_rect0_m", shape=("...", 3))
        return p + self.translation_m(camera)

    def T_cam_velo(self, camera: int = 0) -> NDArray[np.float64]:
        """Rigid transform Velodyne -> rectified camera ``camera``, shape (4, 4) (m)."""
        T = np.eye(4)
        T[:3, :3] = self.R0_rect
        T = T @ self.Tr_velo_to_cam
        T[:3, 3] += self.translation_m(camera)
        return T

    def T_cam_imu(self, camera: int = 0) -> NDArray[np.float64]:
        """Rigid transform IMU -> rectified camera ``camera``, shape (4, 4) (m).

        The chain IMU -> Velodyne -> camera 0 -> ``rect0`` (``R0_rect``) -> camera ``camera``.
        ``T[:3, :3]`` rotates IMU-frame vectors (x forward, y left, z up) into the camera frame.
        """
        return self.T_cam_velo(camera) @ self.Tr_imu_to_velo


def read_tracking_calib(
    path: str | Path, *, image_size_px: tuple[int, int] = FULL_RES_SIZE_PX
) -> TrackingCalib:
    """Read a KITTI tracking-format calibration file (``calib/SSSS.txt``).

    Lines are ``KEY[:] v1 v2 ...``. Accepted keys: ``P0 P1 P2 P3`` (12 values), ``R0_rect`` or
    ``R_rect`` (9), ``Tr_velo_to_cam`` or ``Tr_velo_cam`` (12), ``Tr_imu_to_velo`` or
    ``Tr_imu_velo`` (12); other keys are ignored.

    Parameters
    ----------
    path : str or pathlib.Path
        The file.
    image_size_px : tuple of int, keyword-only
        Full-resolution image size ``(width, height)`` the matrices refer to.

    Returns
    -------
    TrackingCalib

    Raises
    ------
    InputDataError
        If the file does not exist.
    CalibrationError
        On a missing key, a non-numeric value or a wrong number of values.
    """
    p = _check_file(path, "calibration")
    raw: dict[str, tuple[int, list[str]]] = {}
    text = read_text(p, what="calibration", error=CalibrationError)
    for lineno, line in enumerate(text.splitlines(), start=1):
        tokens = line.split()
        if not tokens:
            continue
        key = tokens[0].rstrip(":")
        raw[key] = (lineno, tokens[1:])
    values: dict[str, NDArray] = {}
    for canon, aliases in _CALIB_KEYS.items():
        found = [a for a in aliases if a in raw]
        if not found:
            raise CalibrationError(
                f"{p}: missing key {' or '.join(aliases)}; found keys {sorted(raw)}"
            )
        lineno, toks = raw[found[0]]
        try:
            nums = np.array([float(t) for t in toks])
        except ValueError as exc:
            raise CalibrationError(
                f"{p}:{lineno}: {found[0]}: expected numbers, got {' '.join(toks)!r:.120}"
            ) from exc
        want = 9 if canon == "R0_rect" else 12
        allowed = (want, 16) if canon.startswith("Tr_") else (want,)
        if nums.size not in allowed:
            raise CalibrationError(
                f"{p}:{lineno}: {found[0]}: expected {' or '.join(map(str, allowed))} values, "
                f"got {nums.size}"
            )
        if not np.all(np.isfinite(nums)):
            raise CalibrationError(f"{p}:{lineno}: {found[0]}: non-finite value in {toks}")
        values[canon] = nums.reshape(-1, 3 if canon == "R0_rect" else 4)
    try:
        return TrackingCalib(
            P=(values["P0"], values["P1"], values["P2"], values["P3"]),
            R0_rect=values["R0_rect"],
            Tr_velo_to_cam=values["Tr_velo_to_cam"],
            Tr_imu_to_velo=values["Tr_imu_to_velo"],
            image_size_px=image_size_px,
        )
    except CalibrationError as exc:
        raise CalibrationError(f"{p}: {exc}") from exc
