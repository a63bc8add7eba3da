"""Observation models of an object's ground-contact point and box height (DESIGN.md §5).

All rows and columns are pixels of the image the observations come from; depth ``Z`` (m) is along
the camera's optical axis (camera frame: x right, y down, z forward) and ``s3 = 1/Z``.

* Lateral (paper eq. 77): ``u = fx s1 + cx``.
* Vertical, ground plane (intercept theorem): a road point at camera height ``H`` below a camera
  pitched down by ``theta`` satisfies ``n · r = H`` with ``n = [0, cos θ, sin θ]``, which gives
  exactly ``v = g s3 + v_h`` with ``g = fy H / cos θ`` and the horizon row
  ``v_h = cy − fy tan θ``. The relation is affine in ``s3`` for every pitch; the horizon row may be
  estimated online by the filter (a state) instead of fixed.
* Vertical, fitted (paper eq. 76): ``v = c0 + a1 exp(−b1 Z) + a2 exp(−b2 Z)``, fitted by
  :func:`fit_double_exponential` to (contact row, true distance) pairs; it absorbs pitch, lens and
  road shape. The paper's form has ``c0 = 0`` (its rows are counted from a different origin).
* Box height: a vertical object of height ``H_obj`` at depth ``Z`` spans ``h = fy H_obj s3`` rows.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import curve_fit

from frontal3d.errors import CalibrationError

__all__ = [
    "VerticalModel",
    "GroundPlane",
    "DoubleExponential",
    "fit_double_exponential",
    "FitReport",
]


class VerticalModel(Protocol):
    """Row of the contact point as a function of inverse depth ``s3`` (1/m)."""

    def row(self, s3: NDArray) -> NDArray:
        """Contact row ``v`` (px) at inverse depth ``s3``."""
        ...

    def row_slope(self, s3: NDArray) -> NDArray:
        """``dv / ds3`` (px·m)."""
        ...

    def inverse_depth(self, v_px: NDArray) -> NDArray:
        """Inverse depth ``s3`` (1/m) of contact row ``v``; NaN where ``v`` is above the horizon."""
        ...


@dataclass(frozen=True)
class GroundPlane:
    """Flat road under a pinhole camera: ``v = g s3 + v_h`` (exact for any pitch).

    Parameters
    ----------
    fy_px, cy_px : float
        Vertical focal length and principal-point row (px).
    camera_height_m : float
        Height of the optical centre above the road (m), > 0.
    pitch_rad : float, default 0
        Camera pitch, positive looking down (rad).
    """

    fy_px: float
    cy_px: float
    camera_height_m: float
    pitch_rad: float = 0.0

    def __post_init__(self) -> None:
        if not (np.isfinite(self.camera_height_m) and self.camera_height_m > 0):
            raise CalibrationError(
                f"camera_height_m: expected a positive height in m, got {self.camera_height_m!r}"
            )
        if not (np.isfinite(self.fy_px) and self.fy_px > 0):
            raise CalibrationError(f"fy_px: expected a positive focal length in px, got {self.fy_px!r}")
        if not (np.isfinite(self.pitch_rad) and abs(self.pitch_rad) < 0.5):
            raise CalibrationError(f"pitch_rad: expected |pitch| < 0.5 rad, got {self.pitch_rad!r}")

    @property
    def gain_px_m(self) -> float:
        """``g = fy H / cos θ`` (px·m)."""
        return self.fy_px * self.camera_height_m / np.cos(self.pitch_rad)

    @property
    def horizon_row_px(self) -> float:
        """Row of the horizon ``cy − fy tan θ`` (px)."""
        return self.cy_px - self.fy_px * np.tan(self.pitch_rad)

    def row(self, s3: NDArray) -> NDArray:  # noqa: D102
        return self.gain_px_m * np.asarray(s3) + self.horizon_row_px

    def row_slope(self, s3: NDArray) -> NDArray:  # noqa: D102
        return np.full(np.shape(s3), self.gain_px_m)

    def inverse_depth(self, v_px: NDArray, horizon_row_px: ArrayLike | None = None) -> NDArray:
        """``s3 = (v − v_h) / g``; NaN at or above the horizon."""
        vh = self.horizon_row_px if horizon_row_px is None else np.asarray(horizon_row_px)
        s3 = (np.asarray(v_px, dtype=float) - vh) / self.gain_px_m
        return np.where(s3 > 0, s3, np.nan)


@dataclass(frozen=True)
class DoubleExponential:
    """Fitted contact-row model ``v = c0 + a1 exp(−b1 Z) + a2 exp(−b2 Z)`` with ``Z = 1/s3``.

    Parameters are in px (``c0``, ``a1``, ``a2``) and 1/m (``b1``, ``b2``). The paper's camera gave
    ``a1 = 588, b1 = 0.161, a2 = 382.6, b2 = 0.002547`` with ``c0 = 0`` in its own row origin.
    """

    a1: float
    b1: float
    a2: float
    b2: float
    c0: float = 0.0

    def row_at_depth(self, z_m: NDArray) -> NDArray:
        """Contact row (px) at depth ``z_m`` (m)."""
        z = np.asarray(z_m, dtype=float)
        return self.c0 + self.a1 * np.exp(-self.b1 * z) + self.a2 * np.exp(-self.b2 * z)

    def row(self, s3: NDArray) -> NDArray:  # noqa: D102
        s3 = np.asarray(s3, dtype=float)
        with np.errstate(divide="ignore"):
            z = np.where(s3 > 0, 1.0 / np.maximum(s3, 1e-12), np.inf)
        return self.row_at_depth(z)

    def row_slope(self, s3: NDArray) -> NDArray:  # noqa: D102
        s3 = np.maximum(np.asarray(s3, dtype=float), 1e-12)
        z = 1.0 / s3
        dv_dz = -self.a1 * self.b1 * np.exp(-self.b1 * z) - self.a2 * self.b2 * np.exp(-self.b2 * z)
        return dv_dz * (-(z**2))

    def inverse_depth(self, v_px: NDArray, horizon_row_px: ArrayLike | None = None) -> NDArray:
        """Invert the monotone fit by bisection on ``Z`` in [0.5, 300] m; NaN outside its range."""
        v = np.asarray(v_px, dtype=float)
        lo = np.full(v.shape, 0.5)
        hi = np.full(v.shape, 300.0)
        f_lo = self.row_at_depth(lo) - v
        f_hi = self.row_at_depth(hi) - v
        valid = np.sign(f_lo) != np.sign(f_hi)
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            f_mid = self.row_at_depth(mid) - v
            left = np.sign(f_mid) == np.sign(f_lo)
            lo = np.where(left, mid, lo)
            f_lo = np.where(left, f_mid, f_lo)
            hi = np.where(left, hi, mid)
        z = 0.5 * (lo + hi)
        return np.where(valid & np.isfinite(v), 1.0 / z, np.nan)


@dataclass(frozen=True)
class FitReport:
    """Result of :func:`fit_double_exponential`: the model and its residuals (px)."""

    model: DoubleExponential
    residuals_px: NDArray
    rmse_px: float
    n_points: int


def fit_double_exponential(
    v_px: ArrayLike, z_m: ArrayLike, *, initial: DoubleExponential | None = None
) -> FitReport:
    """Fit ``v = c0 + a1 exp(−b1 Z) + a2 exp(−b2 Z)`` to (contact row, true depth) pairs.

    Parameters
    ----------
    v_px : array_like, shape (N,)
        Contact rows (px).
    z_m : array_like, shape (N,)
        True depths (m) of the same contact points.
    initial : DoubleExponential, optional
        Starting guess; by default one derived from the data (a near and a far exponential).

    Returns
    -------
    FitReport

    Raises
    ------
    CalibrationError
        Fewer than 8 finite pairs, or the least-squares fit does not converge.
    """
    v = np.asarray(v_px, dtype=float).ravel()
    z = np.asarray(z_m, dtype=float).ravel()
    if v.shape != z.shape:
        raise CalibrationError(f"v_px and z_m must pair up, got {v.shape} and {z.shape}")
    good = np.isfinite(v) & np.isfinite(z) & (z > 0)
    v, z = v[good], z[good]
    if v.size < 8:
        raise CalibrationError(f"need at least 8 finite (row, depth) pairs to fit, got {v.size}")
    if initial is None:
        c0 = float(np.min(v)) - 1.0
        span = float(np.max(v) - c0)
        initial = DoubleExponential(a1=0.7 * span, b1=3.0 / max(np.median(z), 1.0),
                                    a2=0.3 * span, b2=0.3 / max(np.max(z), 1.0), c0=c0)

    def f(zz: NDArray, a1: float, b1: float, a2: float, b2: float, c0: float) -> NDArray:
        return c0 + a1 * np.exp(-b1 * zz) + a2 * np.exp(-b2 * zz)

    p0 = [initial.a1, initial.b1, initial.a2, initial.b2, initial.c0]
    try:
        popt, _ = curve_fit(f, z, v, p0=p0, maxfev=20000,
                            bounds=([0, 0, 0, 0, -np.inf], [np.inf, 10, np.inf, 10, np.inf]))
    except (RuntimeError, ValueError) as exc:
        raise CalibrationError(f"double-exponential fit did not converge on {v.size} points: {exc}") from exc
    model = DoubleExponential(*map(float, popt[:4]), c0=float(popt[4]))
    res = v - model.row_at_depth(z)
    return FitReport(model, res, float(np.sqrt(np.mean(res**2))), int(v.size))
