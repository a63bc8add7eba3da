"""Pinhole camera intrinsics: projection and normalisation in the camera frame.

Frames and units (DESIGN.md section 1): the camera frame is right-handed with ``x`` right,
``y`` down, ``z`` forward (optical axis), in metres. Image coordinates ``(u, v)`` are pixels,
``u`` to the right and ``v`` down, with the KITTI/OpenCV convention that integer coordinates are
pixel centres (so scaling an image by ``factor`` scales ``fx, fy, cx, cy`` by ``factor``, exactly
as KITTI's "multiply the first two rows of P by the factor" does).

Lens distortion (:class:`Distortion`, OpenCV's two models) travels with the intrinsics
(:attr:`CameraIntrinsics.distortion`): the pinhole maps of :class:`CameraIntrinsics` are those of
the *undistorted* image, and :meth:`CameraIntrinsics.undistort_points` maps pixels measured in the
recorded (distorted) image onto it -- what the observation builder does with every box
(:func:`frontal3d.pipeline.observations.observation_batch`); the frames themselves are never
undistorted.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from frontal3d.errors import CalibrationError, InputDataError
from frontal3d.validation import as_array

__all__ = ["CameraIntrinsics", "DEFAULT_CAMERA_HEIGHT_M", "Distortion", "DistortionModel"]

#: Height of the camera above the road (m) when the user gives none: KITTI's, whose setup page
#: (https://www.cvlibs.net/datasets/kitti/setup.php) puts the cameras 1.65 m above the road.
DEFAULT_CAMERA_HEIGHT_M: float = 1.65

#: The lens models :class:`Distortion` takes: OpenCV's radial-tangential (``cv2.undistortPoints``,
#: ROS ``plumb_bob`` / ``rational_polynomial``) and its fisheye model (``cv2.fisheye``, ROS
#: ``equidistant``, Kannala-Brandt).
DistortionModel = Literal["radtan", "fisheye"]
#: Coefficient counts OpenCV accepts per model (radtan: k1 k2 p1 p2 [k3 [k4 k5 k6 [s1..s4 [tx ty]]]]).
_N_COEFFS: dict[str, tuple[int, ...]] = {"radtan": (4, 5, 8, 12, 14), "fisheye": (4,)}
#: Iterations and tolerance of the undistortion (OpenCV's default 5 iterations leave pixels of error
#: at a strong barrel distortion; these converge to 1e-9 px).
_UNDISTORT_CRITERIA = (3, 100, 1e-12)  # cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS


@dataclass(frozen=True)
class Distortion:
    """Lens distortion of a camera, in OpenCV's conventions (normalised image coordinates).

    Parameters
    ----------
    model : {"radtan", "fisheye"}
        ``"radtan"``: radial-tangential (Brown-Conrady), OpenCV's ``distCoeffs``; ``"fisheye"``:
        OpenCV's fisheye (equidistant) model ``cv2.fisheye``.
    coefficients : sequence of float
        ``radtan``: 4, 5, 8, 12 or 14 numbers ``k1 k2 p1 p2 [k3 [k4 k5 k6 [s1 s2 s3 s4 [tx ty]]]]``;
        ``fisheye``: 4 numbers ``k1 k2 k3 k4``. Dimensionless (they act on ``X/Z, Y/Z``), so they
        do not change when the image is resized.

    Raises
    ------
    CalibrationError
        An unknown model, a count of coefficients the model does not take, a non-finite one.
    """

    model: DistortionModel
    coefficients: tuple[float, ...]

    def __post_init__(self) -> None:
        if self.model not in _N_COEFFS:
            raise CalibrationError(
                f"distortion model: expected 'radtan' or 'fisheye', got {self.model!r}"
            )
        try:
            c = tuple(float(v) for v in np.asarray(self.coefficients, dtype=np.float64).reshape(-1))
        except (TypeError, ValueError) as exc:
            raise CalibrationError(
                f"distortion coefficients: expected numbers, got {self.coefficients!r:.120}"
            ) from exc
        if len(c) not in _N_COEFFS[self.model]:
            raise CalibrationError(
                f"distortion coefficients: the {self.model} model takes "
                f"{' or '.join(map(str, _N_COEFFS[self.model]))} numbers, got {len(c)}"
            )
        if not all(math.isfinite(v) for v in c):
            raise CalibrationError(f"distortion coefficients: expected finite numbers, got {c!r}")
        object.__setattr__(self, "coefficients", c)

    @property
    def is_zero(self) -> bool:
        """Whether every coefficient is 0 (no distortion at all)."""
        return not any(self.coefficients)

    @property
    def array(self) -> NDArray[np.float64]:
        """The coefficients as OpenCV takes them, shape (n,); a new array."""
        return np.array(self.coefficients, dtype=np.float64)

    def describe(self) -> str:
        """One line: the model and its coefficients."""
        names = "k1 k2 k3 k4" if self.model == "fisheye" else "k1 k2 p1 p2 k3 k4 k5 k6 s1 s2 s3 s4 tx ty"
        pairs = zip(names.split(), self.coefficients, strict=False)
        return f"{self.model} " + " ".join(f"{n}={v:.6g}" for n, v in pairs)


@dataclass(frozen=True)
class CameraIntrinsics:
    """Intrinsics of a pinhole camera, with the lens distortion of its recorded images if any.

    Parameters
    ----------
    fx, fy : float
        Focal lengths (px), positive.
    cx, cy : float
        Principal point (px).
    width_px, height_px : int
        Image size (px), positive.
    distortion : Distortion, optional
        Lens distortion of the recorded images (None: undistorted or rectified images). A
        distortion whose coefficients are all 0 is stored as None.

    Notes
    -----
    ``u = fx * X / Z + cx`` and ``v = fy * Y / Z + cy`` for a point ``(X, Y, Z)`` in the camera
    frame; the normalised coordinates are ``s1 = X / Z``, ``s2 = Y / Z`` (DESIGN.md section 2).
    :meth:`project`, :meth:`normalise` and the other maps are those of the undistorted image (the
    pinhole part, ``K``); :meth:`undistort_points` and :meth:`distort_points` move pixels between
    the recorded image and the undistorted one.
    """

    fx: float
    fy: float
    cx: float
    cy: float
    width_px: int
    height_px: int
    distortion: Distortion | None = None

    def __post_init__(self) -> None:
        for name in ("fx", "fy", "cx", "cy"):
            value = getattr(self, name)
            try:
                fval = float(value)
            except (TypeError, ValueError) as exc:
                raise CalibrationError(f"{name}: expected a number, got {value!r}") from exc
            if not math.isfinite(fval):
                raise CalibrationError(f"{name}: expected a finite number, got {value!r}")
            object.__setattr__(self, name, fval)
        for name in ("fx", "fy"):
            if getattr(self, name) <= 0.0:
                raise CalibrationError(
                    f"{name}: expected a positive focal length in px, got {getattr(self, name)!r}"
                )
        for name in ("width_px", "height_px"):
            value = getattr(self, name)
            if isinstance(value, bool) or int(value) != value or int(value) <= 0:
                raise CalibrationError(f"{name}: expected a positive integer, got {value!r}")
            object.__setattr__(self, name, int(value))
        if self.distortion is not None:
            if not isinstance(self.distortion, Distortion):
                raise CalibrationError(
                    f"distortion: expected a Distortion or None, got {type(self.distortion).__name__}"
                )
            if self.distortion.is_zero:
                object.__setattr__(self, "distortion", None)

    # ------------------------------------------------------------------ constructors
    @classmethod
    def from_matrix(
        cls, K: ArrayLike, *, width_px: int, height_px: int, distortion: Distortion | None = None
    ) -> CameraIntrinsics:
        """Build from a ``(3, 3)`` camera matrix, or the left ``(3, 3)`` block of a ``(3, 4)`` P.

        Parameters
        ----------
        K : array_like, shape (3, 3) or (3, 4)
            ``[[fx, s, cx], [0, fy, cy], [0, 0, 1]]`` (px). A skew ``s`` other than 0 is rejected.
        width_px, height_px : int
            Image size (px).
        distortion : Distortion, optional, keyword-only
            Lens distortion of the recorded images.

        Raises
        ------
        CalibrationError
            If the matrix is not of the upper-triangular pinhole form without skew.
        """
        M = as_array(K, name="K", shape=(3, None))
        if M.shape[1] not in (3, 4):
            raise CalibrationError(f"K: expected shape (3, 3) or (3, 4), got {M.shape}")
        A = M[:, :3]
        tol = 1e-9 * max(1.0, float(abs(A).max()))
        if abs(A[0, 1]) > tol or abs(A[1, 0]) > tol or abs(A[2, 0]) > tol or abs(A[2, 1]) > tol:
            raise CalibrationError(
                f"K: expected a pinhole matrix without skew [[fx,0,cx],[0,fy,cy],[0,0,1]], got "
                f"{np.array2string(A, precision=4)}"
            )
        if abs(A[2, 2] - 1.0) > 1e-9:
            raise CalibrationError(f"K: expected K[2,2] == 1, got {A[2, 2]!r}")
        return cls(
            fx=float(A[0, 0]),
            fy=float(A[1, 1]),
            cx=float(A[0, 2]),
            cy=float(A[1, 2]),
            width_px=width_px,
            height_px=height_px,
            distortion=distortion,
        )

    # ------------------------------------------------------------------ properties
    @property
    def K(self) -> NDArray[np.float64]:
        """The ``(3, 3)`` camera matrix (px); a new array on every call."""
        return np.array(
            [[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]], dtype=np.float64
        )

    @property
    def image_size(self) -> tuple[int, int]:
        """``(width_px, height_px)``."""
        return (self.width_px, self.height_px)

    # ------------------------------------------------------------------ maps
    def project(
        self, points_cam: ArrayLike, *, behind: Literal["raise", "nan"] = "raise"
    ) -> NDArray[np.float64]:
        """Project camera-frame points to pixels.

        Parameters
        ----------
        points_cam : array_like, shape (..., 3)
            Points ``(X, Y, Z)`` in the camera frame (m).
        behind : {"raise", "nan"}, keyword-only
            What to do with points with ``Z <= 0`` (behind or on the camera plane): raise an
            :class:`~frontal3d.errors.InputDataError`, or return NaN pixels for them.

        Returns
        -------
        numpy.ndarray, shape (..., 2)
            Pixel coordinates ``(u, v)`` (px).
        """
        if behind not in ("raise", "nan"):
            raise InputDataError(f"behind: expected 'raise' or 'nan', got {behind!r}")
        p = as_array(points_cam, name="points_cam", shape=("...", 3))
        z = p[..., 2]
        bad = ~(z > 0.0)
        if np.any(bad):
            if behind == "raise":
                idx = tuple(int(i) for i in np.argwhere(bad)[0])
                raise InputDataError(
                    f"points_cam: expected Z > 0 m (in front of the camera), got Z = "
                    f"{float(z[idx])!r} at index {idx}; pass behind='nan' to get NaN pixels"
                )
            z = np.where(bad, np.nan, z)
        out = np.empty(p.shape[:-1] + (2,), dtype=np.float64)
        out[..., 0] = self.fx * p[..., 0] / z + self.cx
        out[..., 1] = self.fy * p[..., 1] / z + self.cy
        return out

    def normalise(self, uv_px: ArrayLike) -> NDArray[np.float64]:
        """Pixels to normalised image coordinates ``(s1, s2) = (X/Z, Y/Z)``.

        Parameters
        ----------
        uv_px : array_like, shape (..., 2)
            Pixel coordinates (px).

        Returns
        -------
        numpy.ndarray, shape (..., 2)
            ``s1 = (u - cx) / fx``, ``s2 = (v - cy) / fy`` (dimensionless).
        """
        uv = as_array(uv_px, name="uv_px", shape=("...", 2))
        out = np.empty_like(uv)
        out[..., 0] = (uv[..., 0] - self.cx) / self.fx
        out[..., 1] = (uv[..., 1] - self.cy) / self.fy
        return out

    def denormalise(self, s: ArrayLike) -> NDArray[np.float64]:
        """Normalised image coordinates ``(s1, s2)`` to pixels; the inverse of :meth:`normalise`.

        Parameters
        ----------
        s : array_like, shape (..., 2)
            ``(X/Z, Y/Z)`` (dimensionless).

        Returns
        -------
        numpy.ndarray, shape (..., 2)
            ``(u, v)`` (px).
        """
        sv = as_array(s, name="s", shape=("...", 2))
        out = np.empty_like(sv)
        out[..., 0] = self.fx * sv[..., 0] + self.cx
        out[..., 1] = self.fy * sv[..., 1] + self.cy
        return out

    def back_project(self, uv_px: ArrayLike, z_m: ArrayLike) -> NDArray[np.float64]:
        """Pixels and depths to camera-frame points; the inverse of :meth:`project`.

        Parameters
        ----------
        uv_px : array_like, shape (..., 2)
            Pixel coordinates (px).
        z_m : array_like, shape (...)
            Depth ``Z`` (m) of each point, broadcast against ``uv_px[..., 0]``.

        Returns
        -------
        numpy.ndarray, shape (..., 3)
            ``(X, Y, Z)`` in the camera frame (m).
        """
        s = self.normalise(uv_px)
        z = as_array(z_m, name="z_m")
        try:
            z = np.broadcast_to(z, s.shape[:-1])
        except ValueError as exc:
            raise InputDataError(
                f"z_m: expected a shape broadcastable to {s.shape[:-1]}, got {z.shape}"
            ) from exc
        return np.stack([s[..., 0] * z, s[..., 1] * z, z], axis=-1)

    def contains(self, uv_px: ArrayLike) -> NDArray[np.bool_]:
        """Whether pixels lie inside the image, ``-0.5 <= u < width - 0.5`` (same for ``v``).

        Parameters
        ----------
        uv_px : array_like, shape (..., 2)
            Pixel coordinates (px); NaN is outside.

        Returns
        -------
        numpy.ndarray of bool, shape (...)
        """
        uv = as_array(uv_px, name="uv_px", shape=("...", 2), finite=False)
        with np.errstate(invalid="ignore"):
            return (
                (uv[..., 0] >= -0.5)
                & (uv[..., 0] < self.width_px - 0.5)
                & (uv[..., 1] >= -0.5)
                & (uv[..., 1] < self.height_px - 0.5)
            )

    def scaled(
        self, factor: float, *, image_size_px: tuple[int, int] | None = None
    ) -> CameraIntrinsics:
        """Intrinsics of the same camera for an image resized by ``factor``.

        Parameters
        ----------
        factor : float
            Resize factor, > 0 (0.5 for KITTI images halved to 621x187).
        image_size_px : tuple of int, optional, keyword-only
            ``(width, height)`` of the resized image. Default ``floor(size * factor)`` (with a
            1e-6 px tolerance), which is what halving 1242x375 to 621x187 gives.

        Returns
        -------
        CameraIntrinsics
            ``fx, fy, cx, cy`` multiplied by ``factor``, the same distortion (its coefficients act on
            normalised coordinates); ``self`` is unchanged.
        """
        try:
            f = float(factor)
        except (TypeError, ValueError) as exc:
            raise InputDataError(f"factor: expected a positive number, got {factor!r}") from exc
        if not (math.isfinite(f) and f > 0.0):
            raise InputDataError(f"factor: expected a positive finite number, got {factor!r}")
        if image_size_px is None:
            w = int(math.floor(self.width_px * f + 1e-6))
            h = int(math.floor(self.height_px * f + 1e-6))
        else:
            w, h = image_size_px
        return CameraIntrinsics(
            fx=self.fx * f,
            fy=self.fy * f,
            cx=self.cx * f,
            cy=self.cy * f,
            width_px=w,
            height_px=h,
            distortion=self.distortion,
        )

    # ------------------------------------------------------------------ distortion
    def undistort_points(self, uv_px: ArrayLike) -> NDArray[np.float64]:
        """Pixels of the recorded (distorted) image to pixels of the undistorted one (same ``K``).

        OpenCV's ``cv2.undistortPointsIter`` (radtan) or ``cv2.fisheye.undistortPoints`` with
        ``P = K``, iterated to 1e-9 px.

        Parameters
        ----------
        uv_px : array_like, shape (..., 2)
            Pixels measured in the recorded image (px).

        Returns
        -------
        numpy.ndarray, shape (..., 2)
            Where the pinhole camera :attr:`K` would have imaged the same rays (px); a copy of the
            input without distortion. Non-finite inputs stay non-finite.
        """
        uv = as_array(uv_px, name="uv_px", shape=("...", 2), finite=False)
        if self.distortion is None or uv.size == 0:
            return uv.copy()
        import cv2

        pts = uv.reshape(-1, 1, 2)
        ok = np.isfinite(pts).all(axis=2).reshape(-1)
        out = np.full_like(pts, np.nan)
        K, D = self.K, self.distortion.array
        if ok.any():
            src = np.ascontiguousarray(pts[ok])
            if self.distortion.model == "fisheye":
                res = cv2.fisheye.undistortPoints(src, K, D, R=np.eye(3), P=K, criteria=_UNDISTORT_CRITERIA)
            else:
                res = cv2.undistortPointsIter(src, K, D, np.eye(3), K, _UNDISTORT_CRITERIA)
            out[ok] = res.reshape(-1, 1, 2)
        return out.reshape(uv.shape)

    def distort_points(self, uv_px: ArrayLike) -> NDArray[np.float64]:
        """Pixels of the undistorted image to pixels of the recorded one.

        The inverse of :meth:`undistort_points` (``cv2.projectPoints`` / ``cv2.fisheye.projectPoints``).

        Parameters
        ----------
        uv_px : array_like, shape (..., 2)
            Pixels of the pinhole camera :attr:`K` (px).

        Returns
        -------
        numpy.ndarray, shape (..., 2)
            Where the recorded image shows them (px); a copy without distortion.
        """
        uv = as_array(uv_px, name="uv_px", shape=("...", 2))
        if self.distortion is None or uv.size == 0:
            return uv.copy()
        import cv2

        s = self.normalise(uv).reshape(-1, 2)
        rays = np.concatenate([s, np.ones((s.shape[0], 1))], axis=1).reshape(-1, 1, 3)
        zero = np.zeros(3)
        if self.distortion.model == "fisheye":
            res, _ = cv2.fisheye.projectPoints(rays, zero, zero, self.K, self.distortion.array)
        else:
            res, _ = cv2.projectPoints(rays, zero, zero, self.K, self.distortion.array)
        return np.asarray(res, dtype=np.float64).reshape(uv.shape)
