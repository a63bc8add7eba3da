"""Calibration of the contact-row observation models from ground truth (DESIGN.md §5), and its score.

This module fits and scores; the result is a :class:`~frontal3d.io.camera_file.Calibration`,
written and read by :mod:`frontal3d.io.camera_file`. Two vertical models map the contact row
``v`` (px) of an object's ground-contact point to its depth ``Z`` (m, camera z axis; camera frame
x right, y down, z forward):

- the fitted double exponential ``v = c0 + a1 exp(−b1 Z) + a2 exp(−b2 Z)`` (paper eq. 76), fitted by
  :func:`~frontal3d.models.observation.fit_double_exponential`; it absorbs pitch, lens and road
  shape, but is only trustworthy inside the depth range of its data (it extrapolates freely);
- the pinhole ground plane ``v = g s3 + v_h`` with ``g = fy H / cos θ`` and ``v_h = cy − fy tan θ``
  (``s3 = 1/Z``), whose only free parameter given the camera height ``H`` is the pitch ``θ``
  (positive looking down), fitted by :func:`fit_ground_plane` to the same pairs.

The pairs come from ground truth (:func:`contact_pairs`): the bottom row of each object's 2-D box and
the depth of the midpoint of its footprint edge nearest the camera, over unoccluded, untruncated,
unclipped objects. :func:`calibrate_from_pairs` fits both models and scores the depth and lateral
errors each implies when inverted at the observed rows (:func:`implied_depth_metrics`);
:func:`calibrate_kitti` does it on a KITTI sequence's labels.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import minimize_scalar

from frontal3d.camera import CameraIntrinsics
from frontal3d.errors import CalibrationError, InputDataError
from frontal3d.eval.metrics import BinnedMetrics, binned_metrics
from frontal3d.io.camera_file import MAX_PITCH_RAD, Calibration
from frontal3d.models.observation import FitReport, GroundPlane, VerticalModel, fit_double_exponential

if TYPE_CHECKING:
    from frontal3d.io.kitti import KittiSequence

__all__ = [
    "ContactPairs",
    "GroundPlaneFit",
    "CalibrationResult",
    "contact_pairs",
    "fit_ground_plane",
    "implied_depth_metrics",
    "calibrate_from_pairs",
    "calibrate_kitti",
]


# ====================================================================== pairs
@dataclass(frozen=True)
class ContactPairs:
    """(contact point in the image, true position) pairs of ground-truth objects.

    Attributes
    ----------
    u_px, v_px : numpy.ndarray, shape (N,)
        Column of the box's bottom centre and row of its bottom edge (px of the image).
    z_m, x_m : numpy.ndarray, shape (N,)
        Depth and lateral offset of the midpoint of the footprint edge nearest the camera (m,
        camera frame).
    frame, track_id : numpy.ndarray of int, shape (N,)
        Where each pair comes from.
    """

    u_px: NDArray[np.float64]
    v_px: NDArray[np.float64]
    z_m: NDArray[np.float64]
    x_m: NDArray[np.float64]
    frame: NDArray[np.int64]
    track_id: NDArray[np.int64]

    def __len__(self) -> int:
        return int(self.v_px.shape[0])


def contact_pairs(gt: pd.DataFrame, *, max_occluded: int = 0) -> ContactPairs:
    """Calibration pairs from a ground-truth table (:func:`frontal3d.io.kitti.ground_truth`).

    Keeps rows with ``occluded <= max_occluded``, ``truncated == 0``, a 2-D box not clipped by the
    image border (``box2d_clipped`` False) and finite values; the class filter is the caller's
    (``ground_truth`` keeps vehicles by default).

    Parameters
    ----------
    gt : pandas.DataFrame
        Columns ``frame, track_id, occluded, truncated, box2d_clipped, box2d_x1_px, box2d_x2_px,
        box2d_y2_px, z_near_m, x_near_m``.
    max_occluded : int, default 0, keyword-only
        Largest occlusion level kept (KITTI: 0 fully visible, 1 partly occluded).

    Returns
    -------
    ContactPairs

    Raises
    ------
    InputDataError
        When a column is missing.
    """
    need = ("frame", "track_id", "occluded", "truncated", "box2d_clipped", "box2d_x1_px",
            "box2d_x2_px", "box2d_y2_px", "z_near_m", "x_near_m")  # fmt: skip
    missing = [c for c in need if c not in gt.columns]
    if missing:
        raise InputDataError(f"ground truth: missing columns {missing}; found {list(gt.columns)}")
    sel = gt[(gt["occluded"] <= max_occluded) & (gt["truncated"] == 0) & ~gt["box2d_clipped"].astype(bool)]
    u = 0.5 * (sel["box2d_x1_px"].to_numpy(float) + sel["box2d_x2_px"].to_numpy(float))
    v = sel["box2d_y2_px"].to_numpy(float)
    z = sel["z_near_m"].to_numpy(float)
    x = sel["x_near_m"].to_numpy(float)
    ok = np.isfinite(u) & np.isfinite(v) & np.isfinite(z) & np.isfinite(x) & (z > 0)
    return ContactPairs(
        u_px=u[ok], v_px=v[ok], z_m=z[ok], x_m=x[ok],
        frame=sel["frame"].to_numpy(np.int64)[ok], track_id=sel["track_id"].to_numpy(np.int64)[ok],
    )  # fmt: skip


# ====================================================================== ground-plane fit
@dataclass(frozen=True)
class GroundPlaneFit:
    """Result of :func:`fit_ground_plane`.

    Attributes
    ----------
    model : GroundPlane
        With the fitted pitch and the given camera height.
    residuals_px : numpy.ndarray, shape (N,)
        Observed minus modelled row (px).
    rmse_px : float
    n_points : int
    free_gain_px_m, free_horizon_row_px : float
        The unconstrained straight-line fit ``v = g s3 + v_h`` (px·m, px), a diagnostic.
    implied_camera_height_m : float
        ``g cos θ / fy`` of the free fit at the fitted pitch: the camera height (m) the rows
        imply; far from the given height means the height or the rows are off.
    """

    model: GroundPlane
    residuals_px: NDArray[np.float64]
    rmse_px: float
    n_points: int
    free_gain_px_m: float
    free_horizon_row_px: float
    implied_camera_height_m: float


def _finite_pairs(v_px: ArrayLike, z_m: ArrayLike) -> tuple[NDArray, NDArray]:
    v = np.asarray(v_px, dtype=float).ravel()
    z = np.asarray(z_m, dtype=float).ravel()
    if v.shape != z.shape:
        raise CalibrationError(f"v_px and z_m must pair up, got {v.shape} and {z.shape}")
    good = np.isfinite(v) & np.isfinite(z) & (z > 0)
    return v[good], z[good]


def fit_ground_plane(
    v_px: ArrayLike, z_m: ArrayLike, *, fy_px: float, cy_px: float, camera_height_m: float
) -> GroundPlaneFit:
    """Fit the camera pitch of the pinhole ground plane to (contact row, depth) pairs.

    Minimises ``sum (v − g(θ) / Z − v_h(θ))²`` over ``|θ| < 0.5`` rad with
    ``g = fy H / cos θ``, ``v_h = cy − fy tan θ`` (bounded scalar minimisation).

    Parameters
    ----------
    v_px : array_like, shape (N,)
        Contact rows (px).
    z_m : array_like, shape (N,)
        True depths (m), > 0.
    fy_px, cy_px : float, keyword-only
        Vertical focal length and principal-point row (px).
    camera_height_m : float, keyword-only
        Height of the optical centre above the road (m), > 0.

    Returns
    -------
    GroundPlaneFit

    Raises
    ------
    CalibrationError
        Fewer than 2 finite pairs, all at one depth, or a bad height or focal length.
    """
    GroundPlane(fy_px=fy_px, cy_px=cy_px, camera_height_m=camera_height_m)  # validates
    v, z = _finite_pairs(v_px, z_m)
    if v.size < 2 or np.ptp(z) <= 0:
        raise CalibrationError(
            f"ground-plane fit needs at least 2 finite pairs at different depths, got {v.size}"
        )
    s3 = 1.0 / z

    def cost(theta: float) -> float:
        g = fy_px * camera_height_m / math.cos(theta)
        return float(np.sum((v - g * s3 - (cy_px - fy_px * math.tan(theta))) ** 2))

    opt = minimize_scalar(cost, bounds=(-MAX_PITCH_RAD + 1e-6, MAX_PITCH_RAD - 1e-6),
                          method="bounded", options={"xatol": 1e-10})
    if not opt.success:
        raise CalibrationError(f"ground-plane pitch fit did not converge: {opt.message}")
    model = GroundPlane(fy_px=fy_px, cy_px=cy_px, camera_height_m=camera_height_m,
                        pitch_rad=float(opt.x))
    res = v - model.row(s3)
    g_free, vh_free = np.polyfit(s3, v, 1)
    return GroundPlaneFit(
        model=model,
        residuals_px=res,
        rmse_px=float(np.sqrt(np.mean(res**2))),
        n_points=int(v.size),
        free_gain_px_m=float(g_free),
        free_horizon_row_px=float(vh_free),
        implied_camera_height_m=float(g_free * math.cos(model.pitch_rad) / fy_px),
    )




# ====================================================================== fitting
@dataclass(frozen=True)
class CalibrationResult:
    """Everything :func:`calibrate_from_pairs` computes.

    Attributes
    ----------
    calibration : Calibration
    pairs : ContactPairs
    fitted : FitReport
        The double-exponential fit (residuals in px).
    ground_plane : GroundPlaneFit
        The pitch fit.
    level_residuals_px : numpy.ndarray, shape (N,)
        Residuals (px) of the level pinhole (pitch 0), the uncalibrated reference.
    depth_metrics : dict of str to BinnedMetrics
        Depth and lateral errors the models imply when inverted at the observed rows, keyed
        ``"fitted"``, ``"ground_plane"``, ``"level"``.
    n_invalid : dict of str to int
        Pairs whose row a model could not invert (above its horizon or out of its range).
    """

    calibration: Calibration
    pairs: ContactPairs
    fitted: FitReport
    ground_plane: GroundPlaneFit
    level_residuals_px: NDArray[np.float64]
    depth_metrics: dict[str, BinnedMetrics]
    n_invalid: dict[str, int]

    def report(self) -> dict[str, Any]:
        """A JSON-ready summary of the fits and their implied errors."""
        gp = self.ground_plane
        return {
            "n_pairs": len(self.pairs),
            "n_tracks": int(np.unique(self.pairs.track_id).size),
            "fitted_rmse_px": self.fitted.rmse_px,
            "ground_plane_rmse_px": gp.rmse_px,
            "level_rmse_px": float(np.sqrt(np.mean(self.level_residuals_px**2))),
            "free_line_gain_px_m": gp.free_gain_px_m,
            "free_line_horizon_row_px": gp.free_horizon_row_px,
            "implied_camera_height_m": gp.implied_camera_height_m,
            "n_invalid": dict(self.n_invalid),
            "implied_depth_errors": {k: m.to_dict() for k, m in self.depth_metrics.items()},
        }


def implied_depth_metrics(
    model: VerticalModel, pairs: ContactPairs, intrinsics: CameraIntrinsics
) -> tuple[BinnedMetrics, int]:
    """Errors of depth and lateral offset obtained by inverting ``model`` at the observed rows.

    ``Z = 1 / model.inverse_depth(v)`` and ``X = (u − cx) / fx · Z``, scored against the pairs'
    true ``z_m``, ``x_m`` per range bin.

    Returns
    -------
    (BinnedMetrics, int)
        The metrics over the invertible pairs and the number of pairs that were not invertible.
    """
    s3 = np.asarray(model.inverse_depth(pairs.v_px), dtype=float)
    ok = np.isfinite(s3) & (s3 > 0)
    z = 1.0 / s3[ok]
    x = (pairs.u_px[ok] - intrinsics.cx) / intrinsics.fx * z
    return binned_metrics(z, pairs.z_m[ok], x, pairs.x_m[ok]), int((~ok).sum())


def calibrate_from_pairs(
    pairs: ContactPairs,
    intrinsics: CameraIntrinsics,
    *,
    camera_height_m: float,
    source: str = "",
) -> CalibrationResult:
    """Fit both contact-row models to ground-truth pairs.

    Parameters
    ----------
    pairs : ContactPairs
        At least 8 pairs (the double exponential has 5 parameters).
    intrinsics : CameraIntrinsics
        Of the image the rows are in.
    camera_height_m : float, keyword-only
        Height of the optical centre above the road (m).
    source : str, keyword-only
        Stored in the calibration.

    Returns
    -------
    CalibrationResult

    Raises
    ------
    CalibrationError
        Too few pairs, a fit that does not converge, or a bad height.
    """
    fitted = fit_double_exponential(pairs.v_px, pairs.z_m)
    gp = fit_ground_plane(pairs.v_px, pairs.z_m, fy_px=intrinsics.fy, cy_px=intrinsics.cy,
                          camera_height_m=camera_height_m)
    level = GroundPlane(fy_px=intrinsics.fy, cy_px=intrinsics.cy, camera_height_m=camera_height_m)
    cal = Calibration(
        intrinsics=intrinsics,
        camera_height_m=float(camera_height_m),
        pitch_rad=gp.model.pitch_rad,
        double_exponential=fitted.model,
        depth_range_m=(float(pairs.z_m.min()), float(pairs.z_m.max())),
        source=source,
    )
    metrics: dict[str, BinnedMetrics] = {}
    invalid: dict[str, int] = {}
    for name, model in (("fitted", fitted.model), ("ground_plane", gp.model), ("level", level)):
        metrics[name], invalid[name] = implied_depth_metrics(model, pairs, intrinsics)
    return CalibrationResult(
        calibration=cal,
        pairs=pairs,
        fitted=fitted,
        ground_plane=gp,
        level_residuals_px=pairs.v_px - level.row(1.0 / pairs.z_m),
        depth_metrics=metrics,
        n_invalid=invalid,
    )


def calibrate_kitti(seq: KittiSequence, *, camera_height_m: float) -> CalibrationResult:
    """Calibrate from a KITTI tracking sequence's labels (vehicles, see :func:`contact_pairs`).

    Parameters
    ----------
    seq : frontal3d.io.kitti.KittiSequence
        With labels; rows are in the pixels of its images, depths in its camera's frame.
    camera_height_m : float, keyword-only
        Height of the camera above the road (m).

    Returns
    -------
    CalibrationResult
    """
    from frontal3d.io.kitti import ground_truth

    pairs = contact_pairs(ground_truth(seq))
    return calibrate_from_pairs(
        pairs, seq.intrinsics, camera_height_m=camera_height_m,
        source=f"kitti:{seq.root.name}:camera{seq.camera}:{len(pairs)} pairs",
    )  # fmt: skip

