"""Readers for KITTI tracking sequences: calibration, labels, timestamps, images, ground truth.

Frames and units (DESIGN.md sections 1 and 7):

- ``rect0``: the rectified camera-0 frame of KITTI (x right, y down, z forward, metres). Label
  3-D positions ``(x, y, z)`` (bottom centre of the box) are in this frame.
- ``cam c``: the rectified frame of camera ``c`` (0..3). All rectified cameras share the rotation
  of ``rect0``; ``P_c = K [I | t_c]`` so a point is ``X_cam_c = X_rect0 + t_c`` with
  ``t_c = K^-1 P_c[:, 3]`` (:meth:`TrackingCalib.translation_m`). Projecting ``X_cam_c`` with the
  intrinsics of camera ``c`` equals projecting ``X_rect0`` with ``P_c`` exactly.
- Pixels: full-resolution KITTI pixels unless the name says otherwise; :class:`KittiSequence`
  reports everything in the pixels of the images it found (e.g. 621x187 = full resolution halved).

The on-disk layout :meth:`KittiSequence.open` understands (the one of ``../shared/data``)::

    SEQ/image_0C/*.png                       rectified images of camera C (or image_0C/data/*.png)
    SEQ/calib/SSSS.txt                       tracking-format calibration
    SEQ/label_02/SSSS.txt                    tracking labels (optional)
    SEQ/raw_*_meta/**/image_0C/timestamps.txt   KITTI raw timestamps (image_02 as a fallback)
    SEQ/raw_*_meta/**/image_0C/data/*.png       a full-resolution frame (optional: gives the scale)
    SEQ/ego_poses_orbslam3/CameraTrajectory.txt camera-0 poses (optional)
"""

from __future__ import annotations

import logging
import math
import re
import struct
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike, NDArray

from frontal3d.camera import CameraIntrinsics
from frontal3d.errors import CalibrationError, InputDataError
from frontal3d.models.cuboid import box_corners, lowest_corner, near_edge_midpoint
from frontal3d.validation import as_array, read_text, readonly_copy

__all__ = [
    "LABEL_COLUMNS",
    "DONTCARE_TRACK_ID",
    "VEHICLE_CLASSES",
    "FULL_RES_SIZE_PX",
    "NEAR_PLANE_M",
    "BOX2D_XYXY_COLUMNS",
    "BOX3D_XYXY_COLUMNS",
    "CONTACT_UV_COLUMNS",
    "NEAR_UV_COLUMNS",
    "TrackingCalib",
    "KittiSequence",
    "read_tracking_calib",
    "read_labels",
    "select_labels",
    "read_timestamps",
    "read_timestamps_ns",
    "box_corners",
    "ground_truth",
]

#: Columns of a KITTI tracking label file, in file order.
LABEL_COLUMNS: tuple[str, ...] = (
    "frame",
    "track_id",
    "type",
    "truncated",
    "occluded",
    "alpha",
    "x1",
    "y1",
    "x2",
    "y2",
    "h",
    "w",
    "l",
    "x",
    "y",
    "z",
    "rotation_y",
)
_INT_COLUMNS = ("frame", "track_id", "occluded")

log = logging.getLogger(__name__)

#: Track id of the ``DontCare`` regions in KITTI tracking labels.
DONTCARE_TRACK_ID = -1
#: The classes scored as vehicles by default.
VEHICLE_CLASSES: tuple[str, ...] = ("Car", "Van")
#: Nominal full-resolution KITTI image size ``(width, height)`` (px).
FULL_RES_SIZE_PX: tuple[int, int] = (1242, 375)
#: Near clipping plane (m) used when projecting 3-D boxes that reach behind the camera.
NEAR_PLANE_M = 0.1

#: Ground-truth column groups (see :func:`ground_truth`); ``df[list(...)].to_numpy()`` gives arrays.
BOX2D_XYXY_COLUMNS: tuple[str, ...] = ("box2d_x1_px", "box2d_y1_px", "box2d_x2_px", "box2d_y2_px")
BOX3D_XYXY_COLUMNS: tuple[str, ...] = ("box3d_x1_px", "box3d_y1_px", "box3d_x2_px", "box3d_y2_px")
CONTACT_UV_COLUMNS: tuple[str, ...] = ("contact_u_px", "contact_v_px")
NEAR_UV_COLUMNS: tuple[str, ...] = ("near_u_px", "near_v_px")

_CALIB_KEYS = {
    "P0": ("P0",),
    "P1": ("P1",),
    "P2": ("P2",),
    "P3": ("P3",),
    "R0_rect": ("R0_rect", "R_rect"),
    "Tr_velo_to_cam": ("Tr_velo_to_cam", "Tr_velo_cam"),
    "Tr_imu_to_velo": ("Tr_imu_to_velo", "Tr_imu_velo"),
}


def _check_camera(camera: int) -> int:
    if isinstance(camera, bool) or not isinstance(camera, int | np.integer) or not 0 <= camera <= 3:
        raise InputDataError(f"camera: expected an integer 0..3, got {camera!r}")
    return int(camera)


def _check_file(path: str | Path, what: str) -> Path:
    p = Path(path)
    if not p.is_file():
        raise InputDataError(f"{what}: file not found: {str(p)!r}")
    return p


def _rigid4(a: NDArray) -> NDArray:
    """(3,4) or (4,4) to (4,4)."""
    out = np.eye(4)
    out[: a.shape[0], :] = a
    return out


# ====================================================================== calibration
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


# ====================================================================== labels
def _empty_labels() -> pd.DataFrame:
    data = {}
    for col in LABEL_COLUMNS:
        if col in _INT_COLUMNS:
            data[col] = pd.Series([], dtype=np.int64)
        elif col == "type":
            data[col] = pd.Series([], dtype=object)
        else:
            data[col] = pd.Series([], dtype=np.float64)
    return pd.DataFrame(data)


def read_labels(path: str | Path) -> pd.DataFrame:
    """Read a KITTI tracking label file (``label_02/SSSS.txt``).

    Parameters
    ----------
    path : str or pathlib.Path
        The file: one object per line, 17 whitespace-separated fields (DESIGN.md section 7).

    Returns
    -------
    pandas.DataFrame
        Columns :data:`LABEL_COLUMNS`: ``frame, track_id, occluded`` int64, ``type`` str, the rest
        float64. ``x1 y1 x2 y2`` are full-resolution image_02 pixels; ``h w l`` (m) the box size;
        ``x y z`` (m) the bottom centre of the 3-D box in ``rect0``; ``rotation_y``, ``alpha`` (rad).
        ``DontCare`` regions are kept with ``track_id == -1``; use :func:`select_labels`.

    Raises
    ------
    InputDataError
        If the file is missing or not text, or a line does not have 17 valid fields (integers
        that fit int64, finite numbers).
    """
    p = _check_file(path, "labels")
    rows: list[list[object]] = []
    for lineno, line in enumerate(read_text(p, what="labels").splitlines(), start=1):
        tokens = line.split()
        if not tokens:
            continue
        if len(tokens) != len(LABEL_COLUMNS):
            raise InputDataError(
                f"{p}:{lineno}: expected {len(LABEL_COLUMNS)} fields ({' '.join(LABEL_COLUMNS)}), "
                f"got {len(tokens)}: {line.strip()!r:.120}"
            )
        row: list[object] = []
        for col, tok in zip(LABEL_COLUMNS, tokens, strict=True):
            if col == "type":
                row.append(tok)
                continue
            integer = col in _INT_COLUMNS
            try:
                value: float = int(tok) if integer else float(tok)
            except ValueError:
                value = math.nan
            if not (-(2**63) <= value < 2**63 if integer else math.isfinite(value)):
                kind = "an integer" if integer else "a finite number"
                beyond = " (outside int64)" if integer and value == value else ""
                raise InputDataError(
                    f"{p}:{lineno}: field {col!r}: expected {kind}, got {tok!r:.40}{beyond}"
                )
            row.append(value)
        rows.append(row)
    if not rows:
        return _empty_labels()
    df = pd.DataFrame(rows, columns=list(LABEL_COLUMNS))
    for col in _INT_COLUMNS:
        df[col] = df[col].astype(np.int64)
    return df


def select_labels(
    labels: pd.DataFrame,
    *,
    classes: Iterable[str] | None = VEHICLE_CLASSES,
    frames: Iterable[int] | None = None,
    include_dontcare: bool = False,
) -> pd.DataFrame:
    """Filter labels by class and frame; ``DontCare`` rows are dropped unless asked for.

    Parameters
    ----------
    labels : pandas.DataFrame
        As returned by :func:`read_labels`.
    classes : iterable of str or None, keyword-only
        Types to keep (default ``("Car", "Van")``); None keeps every type.
    frames : iterable of int or None, keyword-only
        Frames to keep; None keeps all.
    include_dontcare : bool, keyword-only
        Keep ``DontCare`` rows (``track_id == -1``) whatever ``classes`` says.

    Returns
    -------
    pandas.DataFrame
        A new frame with a fresh index; ``labels`` is not modified.
    """
    missing = [c for c in ("frame", "track_id", "type") if c not in labels.columns]
    if missing:
        raise InputDataError(f"labels: missing columns {missing}; found {list(labels.columns)}")
    dontcare = labels["track_id"] == DONTCARE_TRACK_ID
    keep = ~dontcare
    if classes is not None:
        if isinstance(classes, str):
            classes = (classes,)
        keep &= labels["type"].isin(list(classes))
    if include_dontcare:
        keep |= dontcare
    if frames is not None:
        keep &= labels["frame"].isin(list(frames))
    return labels.loc[keep].reset_index(drop=True)


# ====================================================================== timestamps
_TS_RE = re.compile(r"^(\d{4}-\d{2}-\d{2})[ T](\d{2}):(\d{2}):(\d{2})(?:\.(\d{1,9}))?$")


def read_timestamps_ns(path: str | Path) -> NDArray[np.int64]:
    """Read a KITTI raw ``timestamps.txt`` as integer nanoseconds since the Unix epoch.

    Parameters
    ----------
    path : str or pathlib.Path
        One ``YYYY-MM-DD HH:MM:SS.fffffffff`` per line (time zone ignored).

    Returns
    -------
    numpy.ndarray of int64, shape (N,)
        Exact to the nanosecond (no float or microsecond rounding); non-negative, so differences
        of two values never overflow.

    Raises
    ------
    InputDataError
        If the file is missing, empty or not text, a line does not match the format, or a time
        is outside 1970-01-01 .. 2262-04-11 (int64 nanoseconds since the epoch).
    """
    p = _check_file(path, "timestamps")
    out: list[int] = []
    for lineno, line in enumerate(read_text(p, what="timestamps").splitlines(), start=1):
        s = line.strip()
        if not s:
            continue
        m = _TS_RE.match(s)
        if m is None:
            raise InputDataError(
                f"{p}:{lineno}: expected a timestamp like '2011-09-26 13:02:25.594360375', "
                f"got {s!r:.80}"
            )
        date, hh, mm, ss, frac = m.groups()
        try:
            days = int(np.datetime64(date, "D").astype(np.int64))
        except ValueError as exc:
            raise InputDataError(f"{p}:{lineno}: invalid date {date!r}") from exc
        if int(hh) > 23 or int(mm) > 59 or int(ss) > 60:
            raise InputDataError(f"{p}:{lineno}: invalid time of day in {s!r}")
        ns = int((frac or "").ljust(9, "0"))
        t_ns = ((days * 24 + int(hh)) * 60 + int(mm)) * 60 * 10**9 + int(ss) * 10**9 + ns
        if not 0 <= t_ns < 2**63:
            raise InputDataError(
                f"{p}:{lineno}: {s!r} is outside 1970-01-01 .. 2262-04-11, the range of int64 "
                "nanoseconds since the Unix epoch"
            )
        out.append(t_ns)
    if not out:
        raise InputDataError(f"{p}: no timestamps in file")
    return np.array(out, dtype=np.int64)


def read_timestamps(path: str | Path, *, require_increasing: bool = True) -> NDArray[np.float64]:
    """Read a KITTI raw ``timestamps.txt`` as seconds since its first line.

    Parameters
    ----------
    path : str or pathlib.Path
        The file (see :func:`read_timestamps_ns`).
    require_increasing : bool, default True, keyword-only
        Raise if the times are not strictly increasing.

    Returns
    -------
    numpy.ndarray of float64, shape (N,)
        ``t[0] == 0`` (s); differences are computed in integer nanoseconds, then converted.

    Raises
    ------
    InputDataError
        As :func:`read_timestamps_ns`, or on a non-increasing time.
    """
    ns = read_timestamps_ns(path)
    d = np.diff(ns)
    if require_increasing and np.any(d <= 0):
        k = int(np.argmax(d <= 0))
        raise InputDataError(
            f"{path}: timestamps must increase; line {k + 2} ({ns[k + 1]} ns) is not after "
            f"line {k + 1} ({ns[k]} ns)"
        )
    return (ns - ns[0]).astype(np.float64) / 1e9


# ====================================================================== images
def _png_size(path: Path) -> tuple[int, int]:
    """``(width, height)`` from a PNG header, without decoding the image."""
    try:
        with path.open("rb") as fh:
            head = fh.read(24)
    except OSError as exc:
        raise InputDataError(f"{str(path)!r}: cannot read ({exc.strerror or exc})") from exc
    if len(head) < 24 or head[:8] != b"\x89PNG\r\n\x1a\n" or head[12:16] != b"IHDR":
        raise InputDataError(f"{str(path)!r}: not a PNG file")
    w, h = struct.unpack(">II", head[16:24])
    return int(w), int(h)


def _list_images(img_dir: Path) -> list[Path]:
    paths = sorted(img_dir.glob("*.png"))
    if not paths:
        paths = sorted((img_dir / "data").glob("*.png"))
    return paths


def _pick_one(candidates: Sequence[Path], what: str, where: Path) -> Path:
    if len(candidates) != 1:
        names = [str(c.relative_to(where)) for c in candidates]
        raise InputDataError(
            f"{where}: expected exactly one {what}, found {len(candidates)}: {names}; "
            f"pass sequence='SSSS' to choose"
        )
    return candidates[0]


@dataclass(frozen=True, eq=False)
class KittiSequence:
    """One KITTI tracking sequence seen through one camera, at the resolution found on disk.

    Build with :meth:`open`. All pixel quantities (``intrinsics``, :meth:`projection`,
    :func:`ground_truth`) refer to the images in ``image_paths`` (``scale`` times full resolution).

    Attributes
    ----------
    root : pathlib.Path
        The sequence folder.
    camera : int
        Camera index 0..3.
    image_paths : tuple of pathlib.Path
        One image per frame, sorted.
    timestamps_s : numpy.ndarray, shape (n_frames,)
        Frame times (s) since the first frame.
    calib : TrackingCalib
        Full-resolution calibration.
    labels : pandas.DataFrame or None
        Tracking labels (:func:`read_labels`), None when the sequence has none.
    intrinsics : CameraIntrinsics
        Intrinsics of ``camera`` at ``scale``, sized like the images.
    scale : float
        Image width / full-resolution width (0.5 for the 621x187 images).
    image_size : tuple of int
        ``(width, height)`` of the images (px).
    calib_path, label_path, timestamps_path, pose_path : pathlib.Path or None
        The files used; ``pose_path`` is the ORB-SLAM3 camera-0 trajectory if present.
    timestamps_source : str
        ``"file"`` or ``"nominal"`` (evenly spaced at ``nominal_fps``).
    """

    root: Path
    camera: int
    image_paths: tuple[Path, ...]
    timestamps_s: NDArray[np.float64]
    calib: TrackingCalib
    labels: pd.DataFrame | None
    intrinsics: CameraIntrinsics
    scale: float
    image_size: tuple[int, int]
    calib_path: Path
    label_path: Path | None = None
    timestamps_path: Path | None = None
    pose_path: Path | None = None
    timestamps_source: str = field(default="file")

    @classmethod
    def open(
        cls,
        seq_dir: str | Path,
        camera: int = 3,
        *,
        sequence: str | None = None,
        nominal_fps: float | None = None,
    ) -> KittiSequence:
        """Find images, calibration, labels, timestamps and poses of a sequence folder.

        Parameters
        ----------
        seq_dir : str or pathlib.Path
            E.g. ``../shared/data/kitti_tracking_0000``.
        camera : int, default 3
            Camera index 0..3 (images ``image_0{camera}``).
        sequence : str, optional, keyword-only
            Sequence id ``SSSS`` selecting ``calib/SSSS.txt`` and ``label_02/SSSS.txt`` when the
            folders hold several.
        nominal_fps : float, optional, keyword-only
            Frame rate to assume when no ``timestamps.txt`` is found; without it a missing file
            is an error.

        Returns
        -------
        KittiSequence

        Raises
        ------
        InputDataError
            Missing folder, images, calibration or timestamps; a frame count that differs between
            images and timestamps; images of different sizes or of an aspect ratio that does not
            match full resolution; no image with a PNG header (files without one are kept in
            ``image_paths``, with one warning, and skipped by the readers).
        CalibrationError
            A malformed calibration file.
        """
        root = Path(seq_dir)
        if not root.is_dir():
            raise InputDataError(f"KITTI sequence folder not found: {str(root)!r}")
        c = _check_camera(camera)

        img_dir = root / f"image_0{c}"
        image_paths = _list_images(img_dir)
        if not image_paths:
            raise InputDataError(f"no images: {str(img_dir)!r} has no *.png (nor data/*.png)")
        sizes: set[tuple[int, int]] = set()
        unreadable: list[Path] = []
        for pth in image_paths:
            try:
                sizes.add(_png_size(pth))
            except InputDataError:
                unreadable.append(pth)
        if not sizes:
            raise InputDataError(
                f"{img_dir}: no readable image: none of the {len(image_paths)} *.png files has a PNG "
                f"header (e.g. {unreadable[0].name!r})"
            )
        if unreadable:  # kept, so indices and timestamps stay aligned; the readers skip them
            log.warning("%s: %d image(s) are not PNG files (first %s); they are skipped when read",
                        img_dir, len(unreadable), unreadable[0].name)  # fmt: skip
        if len(sizes) != 1:
            raise InputDataError(f"{img_dir}: images of different sizes {sorted(sizes)}")
        (w, h) = sizes.pop()

        calib_dir = root / "calib"
        if sequence is not None:
            calib_path = _check_file(calib_dir / f"{sequence}.txt", "calibration")
        else:
            cands = sorted(q for q in calib_dir.glob("*.txt") if re.fullmatch(r"\d+", q.stem))
            if not cands:
                raise InputDataError(
                    f"no tracking calibration: {str(calib_dir)!r} has no SSSS.txt file"
                )
            calib_path = _pick_one(cands, "calibration calib/SSSS.txt", root)

        full_frames = sorted(root.glob(f"raw_*_meta/**/image_0{c}/data/*.png"))
        full_size = _png_size(full_frames[0]) if full_frames else FULL_RES_SIZE_PX
        calib = read_tracking_calib(calib_path, image_size_px=full_size)
        scale = w / full_size[0]
        if abs(h - full_size[1] * scale) > 1.0:
            raise InputDataError(
                f"{img_dir}: image size {w}x{h} is not full resolution {full_size[0]}x"
                f"{full_size[1]} scaled by {scale:.4f} (expected height "
                f"{full_size[1] * scale:.1f} px)"
            )
        intr = calib.intrinsics(c).scaled(scale, image_size_px=(w, h))

        label_path: Path | None = calib_dir.parent / "label_02" / f"{calib_path.stem}.txt"
        if sequence is None and not label_path.is_file():
            cands = sorted((root / "label_02").glob("*.txt"))
            label_path = cands[0] if len(cands) == 1 else None
        labels = read_labels(label_path) if label_path is not None and label_path.is_file() \
            else None
        if labels is None:
            label_path = None

        ts_path: Path | None = None
        for cam_dir in dict.fromkeys((f"image_0{c}", "image_02")):
            found = sorted(root.glob(f"raw_*_meta/**/{cam_dir}/timestamps.txt"))
            if found:
                ts_path = found[0]
                break
        n = len(image_paths)
        if ts_path is not None:
            t_s = read_timestamps(ts_path)
            source = "file"
            if t_s.shape[0] != n:
                raise InputDataError(
                    f"{ts_path}: {t_s.shape[0]} timestamps for {n} images in {img_dir}"
                )
        elif nominal_fps is not None:
            if not (math.isfinite(nominal_fps) and nominal_fps > 0):
                raise InputDataError(f"nominal_fps: expected > 0, got {nominal_fps!r}")
            t_s = np.arange(n, dtype=np.float64) / float(nominal_fps)
            source = "nominal"
        else:
            raise InputDataError(
                f"no timestamps: nothing matches {root}/raw_*_meta/**/image_0{c}/timestamps.txt "
                "(nor image_02); pass nominal_fps= to assume even spacing"
            )
        t_s.setflags(write=False)

        pose_path = root / "ego_poses_orbslam3" / "CameraTrajectory.txt"
        return cls(
            root=root,
            camera=c,
            image_paths=tuple(image_paths),
            timestamps_s=t_s,
            calib=calib,
            labels=labels,
            intrinsics=intr,
            scale=scale,
            image_size=(w, h),
            calib_path=calib_path,
            label_path=label_path,
            timestamps_path=ts_path,
            pose_path=pose_path if pose_path.is_file() else None,
            timestamps_source=source,
        )

    @property
    def n_frames(self) -> int:
        """Number of frames (images)."""
        return len(self.image_paths)

    def projection(self) -> NDArray[np.float64]:
        """``P_camera`` at this sequence's image scale, shape (3, 4): ``rect0`` (m) -> px."""
        return self.calib.projection(self.camera, self.scale)

    def image(self, frame: int) -> NDArray[np.uint8]:
        """Load frame ``frame`` as an ``(H, W, 3)`` BGR uint8 array (OpenCV order)."""
        if not 0 <= frame < self.n_frames:
            raise InputDataError(f"frame: expected 0..{self.n_frames - 1}, got {frame!r}")
        import cv2

        img = cv2.imread(str(self.image_paths[frame]), cv2.IMREAD_COLOR)
        if img is None:
            raise InputDataError(f"cannot decode image {str(self.image_paths[frame])!r}")
        return img

    def gt_objects(
        self, frame: int, *, classes: Iterable[str] | None = VEHICLE_CLASSES
    ) -> pd.DataFrame:
        """Ground truth of one frame; see :func:`ground_truth`."""
        if not 0 <= frame < self.n_frames:
            raise InputDataError(f"frame: expected 0..{self.n_frames - 1}, got {frame!r}")
        return ground_truth(self, classes=classes, frames=(frame,))


# ====================================================================== ground truth
_BOX_EDGES = np.array(
    [[0, 1], [1, 2], [2, 3], [3, 0], [4, 5], [5, 6], [6, 7], [7, 4], [0, 4], [1, 5], [2, 6],
     [3, 7]]
)


def _clip_xyxy(
    xyxy: NDArray, width: int, height: int
) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    lo = np.array([0.0, 0.0, 0.0, 0.0])
    hi = np.array([width - 1.0, height - 1.0, width - 1.0, height - 1.0])
    with np.errstate(invalid="ignore"):
        clipped = np.clip(xyxy, lo, hi)
        was = np.any(np.abs(clipped - xyxy) > 1e-9, axis=-1) | np.any(np.isnan(xyxy), axis=-1)
    return clipped, was


def ground_truth(
    seq: KittiSequence,
    *,
    classes: Iterable[str] | None = VEHICLE_CLASSES,
    frames: Iterable[int] | None = None,
) -> pd.DataFrame:
    """Per-object ground truth in the frame and pixels of the sequence's camera.

    Parameters
    ----------
    seq : KittiSequence
        With labels.
    classes : iterable of str or None, keyword-only
        Types to keep (default ``("Car", "Van")``); None keeps all but ``DontCare``.
    frames : iterable of int or None, keyword-only
        Frames to keep; None keeps all.

    Returns
    -------
    pandas.DataFrame
        One row per (frame, track_id), sorted, with columns:

        - ``frame, track_id, type, truncated, occluded`` from the labels;
          ``height_m, width_m, length_m, rotation_y`` (m, rad).
        - ``x_center_m, y_center_m, z_center_m``: bottom centre of the 3-D box in camera ``c``.
        - ``x_near_m, y_near_m, z_near_m``: midpoint of the footprint edge nearest the camera
          (the edge whose midpoint is closest to the camera centre), camera ``c``.
        - ``x_low_m, z_low_m``: the footprint corner of smallest depth, which the bottom row of the
          box shows (:func:`frontal3d.models.cuboid.lowest_corner`), camera ``c``.
        - :data:`BOX2D_XYXY_COLUMNS`: the hand-drawn label box (image_02), moved to camera ``c``
          by the stereo disparity at full resolution (``v`` unchanged), then scaled and clipped to
          the image. Each side ``x1``, ``x2`` moves by as much as the same side of the projected
          3-D box moves from image_02 to camera ``c`` (the disparity ``(P2[0,3] - Pc[0,3]) / z``
          at the depth of the corner that defines the side; at the bottom-centre depth for
          boxes reaching behind the camera); ``box2d_clipped`` is True when it touched the image_02 border or
          was clipped in camera ``c`` (its edge there is then the border, not the object);
          ``h_px`` its height.
        - :data:`BOX3D_XYXY_COLUMNS`: the bounding box of the projected 3-D box (8 corners, cut at
          the near plane :data:`NEAR_PLANE_M`), clipped; ``box3d_truncated`` when clipping
          changed it (or part of the box is behind the camera); ``box3d_visible`` when any of it
          is in the image.
        - :data:`CONTACT_UV_COLUMNS`: projection of the bottom centre; :data:`NEAR_UV_COLUMNS`:
          projection of the near-edge midpoint (px, unclipped, NaN when behind the camera).

        Pixels are those of ``seq.image_paths`` (scale ``seq.scale``).

    Raises
    ------
    InputDataError
        If the sequence has no labels.
    """
    if seq.labels is None:
        raise InputDataError(f"{seq.root}: sequence has no labels (label_02/SSSS.txt)")
    lab = select_labels(seq.labels, classes=classes, frames=frames)
    lab = lab.sort_values(["frame", "track_id"], kind="stable").reset_index(drop=True)
    c = seq.camera
    intr = seq.intrinsics
    W, H = seq.image_size
    t_c = seq.calib.translation_m(c)

    hwl = lab[["h", "w", "l"]].to_numpy(dtype=np.float64).reshape(-1, 3)
    xyz0 = lab[["x", "y", "z"]].to_numpy(dtype=np.float64).reshape(-1, 3)
    ry = lab["rotation_y"].to_numpy(dtype=np.float64)
    center = xyz0 + t_c
    corners = box_corners(hwl, center, ry)  # (N, 8, 3) camera c

    near = near_edge_midpoint(corners[:, :4]) if len(lab) else np.zeros((0, 3))
    low = lowest_corner(corners[:, :4]) if len(lab) else np.zeros((0, 3))

    # 3-D box projection, cut at the near plane.
    a = corners[:, _BOX_EDGES[:, 0]]
    b = corners[:, _BOX_EDGES[:, 1]]
    za, zb = a[..., 2] - NEAR_PLANE_M, b[..., 2] - NEAR_PLANE_M
    crosses = za * zb < 0
    with np.errstate(divide="ignore", invalid="ignore"):
        f = np.where(crosses, za / (za - zb), np.nan)
    cut = a + f[..., None] * (b - a)
    pts = np.concatenate([corners, cut], axis=1)  # (N, 20, 3)
    ok = np.concatenate([corners[..., 2] >= NEAR_PLANE_M, crosses], axis=1)
    pts = np.where(ok[..., None], pts, np.nan)
    uv = intr.project(np.where(ok[..., None], pts, 1.0), behind="nan")
    uv = np.where(ok[..., None], uv, np.nan)
    any_ok = ok.any(axis=1)
    raw3 = np.full((len(lab), 4), np.nan)
    if any_ok.any():
        sel = uv[any_ok]
        raw3[any_ok] = np.column_stack(
            [np.nanmin(sel[..., 0], axis=1), np.nanmin(sel[..., 1], axis=1),
             np.nanmax(sel[..., 0], axis=1), np.nanmax(sel[..., 1], axis=1)]
        )
    box3, trunc3 = _clip_xyxy(raw3, W, H)
    trunc3 |= ~ok[:, :8].all(axis=1)
    visible3 = any_ok & (raw3[:, 2] >= 0) & (raw3[:, 0] <= W - 1) & (raw3[:, 3] >= 0) & (
        raw3[:, 1] <= H - 1
    )

    # Hand-drawn 2-D box, image_02 -> camera c by disparity.
    P2, Pc = seq.calib.P[2], seq.calib.P[c]
    box2_full = lab[["x1", "y1", "x2", "y2"]].to_numpy(dtype=np.float64).reshape(-1, 4)
    W2, H2 = seq.calib.image_size_px
    at_border2 = (box2_full[:, 0] <= 0.5) | (box2_full[:, 1] <= 0.5) | (
        box2_full[:, 2] >= W2 - 1.5) | (box2_full[:, 3] >= H2 - 1.5)
    # Each vertical side moves as the same side of the projected 3-D box moves between image_02
    # and camera c: for a point at depth z that is the disparity (P2[0,3] - Pc[0,3]) / z, and it
    # follows the box corner that defines the side in each image (one depth for the whole box is
    # up to 7 px off at half scale for a car 8 m ahead seen at an angle). Boxes reaching behind
    # the camera use the disparity at the bottom-centre depth.
    corners0 = corners - t_c
    with np.errstate(divide="ignore", invalid="ignore"):
        d0 = (P2[0, 3] - Pc[0, 3]) / xyz0[:, 2]
    du = np.column_stack([d0, d0])  # shift of (x1, x2), full-res px
    front = np.all(corners0[..., 2] >= NEAR_PLANE_M, axis=1)
    if front.any():
        sides = []
        for P in (P2, Pc):
            hom = corners0[front] @ P[:, :3].T + P[:, 3]
            u = hom[..., 0] / hom[..., 2]
            sides.append(np.column_stack([u.min(axis=1), u.max(axis=1)]))
        du[front] = sides[0] - sides[1]
    box2 = box2_full.copy()
    box2[:, 0] -= du[:, 0]
    box2[:, 2] -= du[:, 1]
    box2 *= seq.scale
    box2, clipped2 = _clip_xyxy(box2, W, H)

    with np.errstate(invalid="ignore"):
        contact_uv = intr.project(np.where(center[:, 2:3] > 0, center, 1.0), behind="nan")
        contact_uv[center[:, 2] <= 0] = np.nan
        near_uv = intr.project(np.where(near[:, 2:3] > 0, near, 1.0), behind="nan")
        near_uv[near[:, 2] <= 0] = np.nan

    out = pd.DataFrame(
        {
            "frame": lab["frame"].to_numpy(),
            "track_id": lab["track_id"].to_numpy(),
            "type": lab["type"].to_numpy(),
            "truncated": lab["truncated"].to_numpy(),
            "occluded": lab["occluded"].to_numpy(),
            "height_m": hwl[:, 0],
            "width_m": hwl[:, 1],
            "length_m": hwl[:, 2],
            "rotation_y": ry,
            "x_center_m": center[:, 0],
            "y_center_m": center[:, 1],
            "z_center_m": center[:, 2],
            "x_near_m": near[:, 0],
            "y_near_m": near[:, 1],
            "z_near_m": near[:, 2],
            "x_low_m": low[:, 0],
            "z_low_m": low[:, 2],
        }
    )
    for i, col in enumerate(BOX2D_XYXY_COLUMNS):
        out[col] = box2[:, i]
    out["box2d_clipped"] = clipped2 | at_border2
    out["h_px"] = box2[:, 3] - box2[:, 1]
    for i, col in enumerate(BOX3D_XYXY_COLUMNS):
        out[col] = box3[:, i]
    out["box3d_truncated"] = trunc3
    out["box3d_visible"] = visible3
    for i, col in enumerate(CONTACT_UV_COLUMNS):
        out[col] = contact_uv[:, i]
    for i, col in enumerate(NEAR_UV_COLUMNS):
        out[col] = near_uv[:, i]
    return out

