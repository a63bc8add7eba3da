"""Self-calibration of the ground-plane mounting from a drive, without truth: horizon, pitch, height.

The two vertical cues of the observation model (DESIGN.md §5, :mod:`frontal3d.models.observation`)
tie the camera's mounting to what every drive shows. A vehicle of height ``h`` whose ground contact
is at depth ``Z`` (``s3 = 1/Z``; camera frame x right, y down, z forward) on a flat road under a
camera at height ``H`` pitched down by ``θ`` has

* its contact row ``v = g s3 + v_h``, ``g = fy H / cos θ``, ``v_h = cy − fy tan θ`` (the horizon row);
* its box height ``b = fy h s3``;

so ``v − v_h = k b`` with ``k = H / (h cos θ)``: in the ``(b, v)`` plane every track is a line
through the common point ``(0, v_h)``, its slope the ratio of the camera height to the vehicle's.
:func:`fit_horizon_pencil` fits that pencil of lines -- one horizon for the drive, one slope per
track -- robustly (Huber M-estimate of the contact row, px). A camera rolled over the road (or a
road with camber) tilts the horizon; ``fit_roll`` fits it as the line ``v_h(u) = v_h + r (u − cx)``
at the contact column ``u``, but vehicles driving parallel to the lane barely show it: such a
track's contact point runs along a straight image line through the vanishing point, ``u − cx``
proportional to ``s3`` and so to ``b``, and the tilt only changes its slope. The roll is then held
by the tracks' lateral motion alone, and ``fit_roll`` is off by default; the horizon row at the
principal column is unbiased by a roll either way. The horizon row and the pitch need no
prior; the scale does: each track's camera height ``H_i = k_i h̄ cos θ`` takes its class's mean
height ``h̄`` (:mod:`frontal3d.models.priors`), and the drive's height is a robust mean of
``log H_i`` weighted by the prior's relative spread and the slope's standard error.

The confidence (:func:`self_calibrate`) is a bootstrap over tracks: tracks are drawn with
replacement and the whole fit repeated, which carries every source of scatter between vehicles
(their heights, their boxes, the road under them). The camera height's standard error is at least
the **prior floor** -- what the class height priors alone allow with that many tracks (a drive of
one car many times over cannot know its height better than that car's class does) -- and its 95 %
interval is the log-normal one of that error.

Assumptions, and what breaks them: a flat road (a slope between the host and a vehicle moves its
contact row as a pitch does; the fit gives the mean over the drive); the box bottom on the road
and its top at the vehicle's height (the box of a vehicle lower than the camera reaches the top
edge of its far end, a box a little taller than ``fy h s3`` near the camera; on the synthetic drive
this moves the horizon by up to 0.5 px); ``cos θ ≈ 1`` in the box height; and
vehicles whose heights are those of their classes on average: **the height scales with the priors'
means**, so a van the detector calls a car (prior 1.52 m) makes the camera look lower by the ratio
of their heights. Boxes of a partly occluded vehicle are too short and become outliers of the
robust fit; boxes cut by the image border are left out by the caller
(:mod:`frontal3d.pipeline.cue_samples`).

The module is pure numerics over arrays (no camera, no video): the caller gives the focal length
and principal point, and writes the result as a camera file (:mod:`frontal3d.io.camera_file`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import NDArray
from scipy.optimize import minimize_scalar
from scipy.special import huber

from frontal3d.errors import CalibrationError
from frontal3d.models.observation import GroundPlane
from frontal3d.models.priors import FALLBACK_CLASS, HEIGHT_PRIORS_M

__all__ = [
    "CueSamples",
    "SelfCalibrationOptions",
    "PencilFit",
    "SelfCalibration",
    "fit_horizon_pencil",
    "self_calibrate",
]

#: The two-sided 95 % quantile of the normal distribution.
_Z95 = 1.959963984540054
#: Huber scale of the per-track camera heights about their mean, in standard deviations of a track.
_TRACK_HUBER = 2.0
#: Largest |pitch| of a result (rad): the range :class:`~frontal3d.models.observation.GroundPlane` takes.
_MAX_PITCH_RAD = 0.5


# ====================================================================== the samples
@dataclass(frozen=True, eq=False)
class CueSamples:
    """Contact point and box height of every usable observed box (struct of arrays over ``N`` boxes).

    Attributes
    ----------
    frame, track_id : numpy.ndarray of int, shape (N,)
    class_name : tuple of str, length N
        The track's class (selects its height prior).
    contact_u_px, contact_v_px : numpy.ndarray, shape (N,)
        Column and row of the ground-contact point (px, image rows counted down; undistorted).
    box_height_px : numpy.ndarray, shape (N,)
        Box height (px; undistorted), > 0.
    source : str
        What made the boxes (for reports).
    n_boxes_seen : int
        Observed boxes before the caller's selection (e.g. boxes cut by the border left out).
    """

    frame: NDArray[np.int64]
    track_id: NDArray[np.int64]
    class_name: tuple[str, ...]
    contact_u_px: NDArray[np.float64]
    contact_v_px: NDArray[np.float64]
    box_height_px: NDArray[np.float64]
    source: str = ""
    n_boxes_seen: int = 0

    def __post_init__(self) -> None:
        n = int(np.asarray(self.track_id).size)
        for name in ("frame", "track_id", "contact_u_px", "contact_v_px", "box_height_px"):
            shape = np.asarray(getattr(self, name)).shape
            if shape != (n,):
                raise CalibrationError(f"CueSamples.{name}: expected shape ({n},), got {shape}")
        if len(self.class_name) != n:
            raise CalibrationError(f"CueSamples.class_name: expected {n} names, got {len(self.class_name)}")
        for name in ("contact_u_px", "contact_v_px", "box_height_px"):
            if not np.all(np.isfinite(getattr(self, name))):
                raise CalibrationError(f"CueSamples.{name}: expected finite values (px)")
        if np.any(np.asarray(self.box_height_px) <= 0):
            raise CalibrationError("CueSamples.box_height_px: expected box heights > 0 px")

    def __len__(self) -> int:
        return int(np.asarray(self.track_id).size)

    @property
    def n_tracks(self) -> int:
        """Distinct tracks."""
        return int(np.unique(self.track_id).size)

    def select(self, mask: NDArray[np.bool_]) -> CueSamples:
        """The samples where ``mask`` is true."""
        m = np.asarray(mask, dtype=bool)
        names = tuple(n for n, k in zip(self.class_name, m, strict=True) if k)
        return CueSamples(self.frame[m], self.track_id[m], names, self.contact_u_px[m], self.contact_v_px[m],
                          self.box_height_px[m], self.source, self.n_boxes_seen)  # fmt: skip


# ====================================================================== options
@dataclass(frozen=True)
class SelfCalibrationOptions:
    """Settings of :func:`self_calibrate`.

    Attributes
    ----------
    min_boxes_per_track : int
        A track with fewer usable boxes is left out (default 5: half a second at 10 Hz).
    min_tracks : int
        Fewer usable tracks is an error (default 3: a bootstrap over fewer says nothing).
    fit_roll : bool
        Fit the horizon as a line across the image (its slope: the camera's roll over the road);
        default False (tracks parallel to the lane do not show it; module docstring). The pitch is
        the horizon's row at the principal column either way.
    huber_px : float
        Scale of the Huber loss (px of contact row): residuals beyond it count linearly (default
        2 px, about the noise of a box edge).
    n_bootstrap : int
        Bootstrap replicates over tracks (default 300; 0: no bootstrap, the prior floor and the
        linearised errors only).
    seed : int
        Seed of the bootstrap.
    height_priors_m : mapping of str to (float, float)
        Class -> (mean, std) of the vehicle height (m); default the estimator's
        (:data:`frontal3d.models.priors.HEIGHT_PRIORS_M`), with its ``"vehicle"`` fallback.
    """

    min_boxes_per_track: int = 5
    min_tracks: int = 3
    fit_roll: bool = False
    huber_px: float = 2.0
    n_bootstrap: int = 300
    seed: int = 0
    height_priors_m: Mapping[str, tuple[float, float]] = field(default_factory=lambda: HEIGHT_PRIORS_M)

    def __post_init__(self) -> None:
        if self.min_boxes_per_track < 2 or self.min_tracks < 2:
            raise CalibrationError(
                f"min_boxes_per_track, min_tracks: expected at least 2, got {self.min_boxes_per_track}, "
                f"{self.min_tracks}"
            )
        if not (math.isfinite(self.huber_px) and self.huber_px > 0):
            raise CalibrationError(f"huber_px: expected a positive scale in px, got {self.huber_px!r}")
        if self.n_bootstrap < 0:
            raise CalibrationError(f"n_bootstrap: expected a count >= 0, got {self.n_bootstrap}")
        if FALLBACK_CLASS not in self.height_priors_m:
            raise CalibrationError(f"height_priors_m: expected an entry {FALLBACK_CLASS!r}")


# ====================================================================== the pencil fit
@dataclass(frozen=True)
class PencilFit:
    """Result of :func:`fit_horizon_pencil`: ``v = v_h + r (u − cx) + k[track] b``.

    Attributes
    ----------
    horizon_row_px : float
        The horizon's row ``v_h`` at the principal column (px).
    horizon_slope : float
        Its slope ``r`` across the image (px per px; 0 without ``fit_roll``); ``atan(r)`` is the
        camera's roll over the road, positive when the horizon falls to the right.
    slopes : numpy.ndarray, shape (T,)
        Per track ``k = H / (h cos θ)`` (dimensionless), in the order of the track index.
    horizon_se_px, horizon_slope_se : float
        Linearised standard errors of ``v_h`` (px) and ``r`` (residual scale from the MAD).
    slope_se : numpy.ndarray, shape (T,)
        Linearised standard errors of the slopes.
    residuals_px : numpy.ndarray, shape (N,)
        Observed minus fitted contact row (px).
    n_iterations : int
        Reweighting iterations used.
    """

    horizon_row_px: float
    horizon_slope: float
    slopes: NDArray[np.float64]
    horizon_se_px: float
    horizon_slope_se: float
    slope_se: NDArray[np.float64]
    residuals_px: NDArray[np.float64]
    n_iterations: int


def fit_horizon_pencil(
    track_index: NDArray[np.int64],
    contact_u_px: NDArray[np.float64],
    contact_v_px: NDArray[np.float64],
    box_height_px: NDArray[np.float64],
    *,
    cx_px: float,
    fit_roll: bool = True,
    huber_px: float = 2.0,
    max_iterations: int = 200,
    tol_px: float = 1e-7,
) -> PencilFit:
    """Fit one horizon line and one slope per track: ``v = v_h + r (u − cx) + k[t] b`` (Huber loss).

    Iteratively reweighted least squares: each iteration solves the weighted normal equations
    exactly, the per-track slopes eliminated by their (diagonal) block, which leaves a 2x2 system
    in ``(v_h, r)``; the weights are Huber's, ``min(1, huber_px / |residual|)``. (A generic solver
    spends its time in an SVD of the whole ``N x (T + 2)`` Jacobian: too slow for a bootstrap.)

    Parameters
    ----------
    track_index : numpy.ndarray of int, shape (N,)
        Track of each box, ``0 .. T-1`` (each at least once).
    contact_u_px, contact_v_px : numpy.ndarray, shape (N,)
        Column and row of each box's ground-contact point (px).
    box_height_px : numpy.ndarray, shape (N,)
        Height of each box (px), > 0.
    cx_px : float, keyword-only
        Principal point column (px): the horizon row is given there.
    fit_roll : bool, keyword-only
        Fit the horizon's slope ``r`` (default True); else ``r = 0``.
    huber_px : float, keyword-only
        Scale of the Huber loss (px).
    max_iterations : int, keyword-only
        Reweighting iterations at most.
    tol_px : float, keyword-only
        Convergence: the largest change of a fitted contact row (px) in an iteration.

    Returns
    -------
    PencilFit

    Raises
    ------
    CalibrationError
        Inconsistent shapes, or a drive that does not constrain the horizon (no track whose box
        height changes: every track's line can pass through any horizon).
    """
    idx = np.asarray(track_index, dtype=np.int64)
    u = np.asarray(contact_u_px, dtype=float) - float(cx_px)
    v = np.asarray(contact_v_px, dtype=float)
    b = np.asarray(box_height_px, dtype=float)
    if not (idx.ndim == 1 and idx.shape == u.shape == v.shape == b.shape and idx.size):
        raise CalibrationError(
            f"fit_horizon_pencil: expected non-empty arrays of one shape (N,), got {idx.shape}, {u.shape}, "
            f"{v.shape}, {b.shape}"
        )
    n_t = int(idx.max()) + 1
    a_mat = np.stack([np.ones_like(u), u], axis=1) if fit_roll else np.ones((u.size, 1))
    n_a = a_mat.shape[1]
    w = np.ones_like(v)

    def solve(w: NDArray) -> tuple[NDArray, NDArray, NDArray, NDArray, NDArray]:
        d = np.bincount(idx, weights=w * b * b, minlength=n_t)  # per track: sum w b^2
        p = np.bincount(idx, weights=w * b * v, minlength=n_t)  # sum w b v
        q = np.stack([np.bincount(idx, weights=w * b * a_mat[:, j], minlength=n_t) for j in range(n_a)], 1)
        full = (a_mat.T * w) @ a_mat
        s = full - (q.T / d) @ q  # the Schur complement of the slopes' block
        g = (a_mat.T * w) @ v - (q.T / d) @ p
        # what the slopes leave of the information on (v_h, r): ~0 when no track's b changes
        if not (np.all(np.isfinite(s)) and np.min(np.linalg.eigvalsh(s)) > 1e-9 * np.max(np.diag(full))):
            raise CalibrationError(
                "self-calibration: the drive does not constrain the horizon (no track's box height "
                "changes enough): use a longer drive with vehicles at changing distances"
            )
        a = np.linalg.solve(s, g)
        k = (p - q @ a) / d
        return a, k, s, d, q

    fitted = np.zeros_like(v)
    n_iter = 0
    while n_iter < max_iterations:
        n_iter += 1
        a, k, s, d, q = solve(w)
        new = a_mat @ a + k[idx] * b
        r = v - new
        w = np.minimum(1.0, huber_px / np.maximum(np.abs(r), 1e-12))
        done = float(np.max(np.abs(new - fitted))) < tol_px
        fitted = new
        if done:
            break
    r = v - fitted
    sigma = max(1.4826 * float(np.median(np.abs(r - np.median(r)))), 1e-9)
    s_inv = np.linalg.inv(s)
    cov_a = sigma**2 * s_inv
    var_k = sigma**2 * (1.0 / d + np.einsum("ti,ij,tj->t", q, s_inv, q) / d**2)
    return PencilFit(
        horizon_row_px=float(a[0]), horizon_slope=float(a[1]) if fit_roll else 0.0, slopes=np.asarray(k),
        horizon_se_px=float(math.sqrt(cov_a[0, 0])),
        horizon_slope_se=float(math.sqrt(cov_a[1, 1])) if fit_roll else 0.0,
        slope_se=np.sqrt(np.maximum(var_k, 0.0)), residuals_px=r, n_iterations=n_iter,
    )  # fmt: skip


# ====================================================================== self-calibration
@dataclass(frozen=True, eq=False)
class SelfCalibration:
    """What :func:`self_calibrate` found (units in the names; pitch positive looking down).

    Attributes
    ----------
    horizon_row_px, horizon_se_px : float
        The horizon row at the principal column and its standard error (px; the bootstrap's, or
        the linearised one without).
    horizon_ci95_px : (float, float)
        Its 95 % interval (bootstrap percentiles; normal without a bootstrap).
    pitch_rad, pitch_se_rad : float
        ``atan((cy − v_h) / fy)`` and its standard error.
    pitch_ci95_rad : (float, float)
    roll_rad, roll_se_rad : float
        ``atan(r)`` of the horizon's slope across the image and its standard error (0 without
        ``fit_roll``): the camera's roll over the road, or the road's camber. Not part of the
        camera file (the ground plane has no roll).
    camera_height_m, camera_height_se_m : float
        The camera height and its standard error (at least the prior floor).
    camera_height_ci95_m : (float, float)
        Log-normal 95 % interval of that error.
    height_prior_floor_rel, height_bootstrap_se_rel : float
        Relative standard errors of the camera height: what the class priors allow with these
        tracks, and the bootstrap's spread (NaN without one).
    tracks : pandas.DataFrame
        Per track used: ``track_id, class, n_boxes, box_height_min_px, box_height_max_px, slope,
        slope_se, camera_height_m, weight``.
    residual_rms_px, residual_mad_px : float
        Of the contact rows about the fitted pencil (the MAD scaled to a normal std).
    n_boxes, n_tracks : int
        Used by the fit.
    n_boxes_seen, n_tracks_seen : int
        Observed boxes (before the caller's selection) and tracks with usable boxes.
    n_bootstrap : int
        Bootstrap replicates that gave a result.
    fy_px, cy_px : float
        The intrinsics the pitch refers to (px).
    samples : CueSamples
        The boxes used.
    track_index : numpy.ndarray of int
        Row of :attr:`tracks` of each sample.
    residuals_px : numpy.ndarray
    notes : tuple of str
        Warnings about the result (few tracks, a wide interval...).
    """

    horizon_row_px: float
    horizon_se_px: float
    horizon_ci95_px: tuple[float, float]
    pitch_rad: float
    pitch_se_rad: float
    pitch_ci95_rad: tuple[float, float]
    roll_rad: float
    roll_se_rad: float
    camera_height_m: float
    camera_height_se_m: float
    camera_height_ci95_m: tuple[float, float]
    height_prior_floor_rel: float
    height_bootstrap_se_rel: float
    tracks: pd.DataFrame
    residual_rms_px: float
    residual_mad_px: float
    n_boxes: int
    n_tracks: int
    n_boxes_seen: int
    n_tracks_seen: int
    n_bootstrap: int
    fy_px: float
    cy_px: float
    samples: CueSamples
    track_index: NDArray[np.int64]
    residuals_px: NDArray[np.float64]
    notes: tuple[str, ...]

    @property
    def ground_plane(self) -> GroundPlane:
        """The pinhole ground plane of this height and pitch."""
        return GroundPlane(fy_px=self.fy_px, cy_px=self.cy_px, camera_height_m=self.camera_height_m,
                           pitch_rad=self.pitch_rad)  # fmt: skip

    def summary_text(self) -> str:
        """One line: the mounting with its standard errors."""
        return (f"horizon row {self.horizon_row_px:.2f} ± {self.horizon_se_px:.2f} px, pitch "
                f"{math.degrees(self.pitch_rad):+.3f} ± {math.degrees(self.pitch_se_rad):.3f}°, roll "
                f"{math.degrees(self.roll_rad):+.2f} ± {math.degrees(self.roll_se_rad):.2f}°, camera height "
                f"{self.camera_height_m:.3f} ± {self.camera_height_se_m:.3f} m ({self.n_tracks} tracks, "
                f"{self.n_boxes} boxes)")  # fmt: skip

    def report(self) -> dict[str, Any]:
        """A JSON-ready summary (the ``report`` of the written camera file)."""
        deg = math.degrees
        return {
            "method": "self-calibration: pencil of contact-row vs box-height lines through the horizon "
                      "(Huber IRLS), camera height from the class height priors; bootstrap over tracks",
            "horizon_row_px": self.horizon_row_px, "horizon_se_px": self.horizon_se_px,
            "horizon_ci95_px": list(self.horizon_ci95_px),
            "pitch_deg": deg(self.pitch_rad), "pitch_se_deg": deg(self.pitch_se_rad),
            "pitch_ci95_deg": [deg(p) for p in self.pitch_ci95_rad],
            "roll_deg": deg(self.roll_rad), "roll_se_deg": deg(self.roll_se_rad),
            "camera_height_m": self.camera_height_m, "camera_height_se_m": self.camera_height_se_m,
            "camera_height_ci95_m": list(self.camera_height_ci95_m),
            "camera_height_prior_floor_rel": self.height_prior_floor_rel,
            "camera_height_bootstrap_se_rel": _finite_or_none(self.height_bootstrap_se_rel),
            "residual_rms_px": self.residual_rms_px, "residual_mad_px": self.residual_mad_px,
            "n_boxes": self.n_boxes, "n_tracks": self.n_tracks, "n_boxes_seen": self.n_boxes_seen,
            "n_tracks_seen": self.n_tracks_seen, "n_bootstrap": self.n_bootstrap,
            "boxes": self.samples.source,
            "tracks": [{k: (_finite_or_none(v) if isinstance(v, float) else v) for k, v in row.items()}
                       for row in self.tracks.to_dict(orient="records")],
            "notes": list(self.notes),
        }  # fmt: skip


def _finite_or_none(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def _priors(names: tuple[str, ...], priors: Mapping[str, tuple[float, float]]) -> tuple[NDArray, NDArray]:
    fallback = priors[FALLBACK_CLASS]
    got = [priors.get(str(n).lower(), fallback) for n in names]
    return np.array([g[0] for g in got], dtype=float), np.array([g[1] for g in got], dtype=float)


def _height(
    fit: PencilFit, prior_mean: NDArray, prior_rel: NDArray, fy: float, cy: float
) -> tuple[float, float, NDArray, NDArray]:
    """Camera height from the slopes: ``(H, prior floor (rel), H per track, weights)``; NaN if none."""
    cos = math.cos(math.atan((cy - fit.horizon_row_px) / fy))
    ok = fit.slopes > 0
    h_i = np.where(ok, fit.slopes * prior_mean * cos, np.nan)
    with np.errstate(divide="ignore", invalid="ignore"):
        rel_k = np.where(ok, fit.slope_se / fit.slopes, np.inf)
    w = np.where(ok, 1.0 / (prior_rel**2 + rel_k**2), 0.0)
    if not w.sum() > 0:
        return math.nan, math.nan, h_i, w
    log_i = np.log(h_i[ok])
    sw = np.sqrt(w[ok])
    # Huber M-estimate of the weighted mean: a track 2 sigmas off (a van taken for a car, a box on
    # half a vehicle) counts linearly, not quadratically
    fit_log = minimize_scalar(lambda m: float(np.sum(huber(_TRACK_HUBER, sw * (log_i - m)))),
                              bounds=(float(log_i.min()), float(log_i.max()) + 1e-12), method="bounded",
                              options={"xatol": 1e-10})  # fmt: skip
    log_h = float(fit_log.x)
    z = np.abs(log_i - log_h) * sw
    w_out = np.zeros_like(w)
    w_out[ok] = w[ok] * np.minimum(1.0, _TRACK_HUBER / np.maximum(z, 1e-12))
    return math.exp(log_h), float(1.0 / math.sqrt(w.sum())), h_i, w_out


def self_calibrate(
    samples: CueSamples,
    *,
    fy_px: float,
    cy_px: float,
    cx_px: float,
    options: SelfCalibrationOptions | None = None,
) -> SelfCalibration:
    """Estimate the horizon row, the pitch, the roll and the camera height of a drive from its boxes.

    Parameters
    ----------
    samples : CueSamples
        Contact points and box heights of the drive's tracks
        (:func:`frontal3d.pipeline.cue_samples.cue_samples`), in the pixels of the intrinsics below.
    fy_px, cy_px, cx_px : float, keyword-only
        Vertical focal length and principal point (px) of the frames.
    options : SelfCalibrationOptions, optional, keyword-only

    Returns
    -------
    SelfCalibration

    Raises
    ------
    CalibrationError
        Fewer than ``min_tracks`` tracks with ``min_boxes_per_track`` usable boxes; a drive that
        does not constrain the horizon (the vehicles' distances barely change) or gives no
        positive slope; a horizon implying a pitch beyond 0.5 rad.
    """
    opt = options or SelfCalibrationOptions()
    fy, cy = float(fy_px), float(cy_px)
    if not (math.isfinite(fy) and fy > 0 and math.isfinite(cy) and math.isfinite(float(cx_px))):
        raise CalibrationError(f"self_calibrate: expected fy > 0 and finite cy, cx (px), got {fy_px}, "
                               f"{cy_px}, {cx_px}")  # fmt: skip
    ids, counts = np.unique(samples.track_id, return_counts=True)
    keep_ids = ids[counts >= opt.min_boxes_per_track]
    if keep_ids.size < opt.min_tracks:
        raise CalibrationError(
            f"self-calibration needs at least {opt.min_tracks} tracks with {opt.min_boxes_per_track} or more "
            f"whole boxes (not cut by the image border); this drive has {keep_ids.size} of {ids.size} "
            f"({len(samples)} boxes): use a longer drive, --detect-every 1, or more --classes"
        )
    s = samples.select(np.isin(samples.track_id, keep_ids))
    tix = np.searchsorted(keep_ids, s.track_id)
    first = np.unique(tix, return_index=True)[1]
    names = tuple(s.class_name[i] for i in first)
    mean_h, std_h = _priors(names, opt.height_priors_m)
    rel_prior = std_h / mean_h
    u, v, b = s.contact_u_px, s.contact_v_px, s.box_height_px

    def fit_of(ix: NDArray, rows: NDArray | slice) -> PencilFit:
        return fit_horizon_pencil(ix, u[rows], v[rows], b[rows], cx_px=cx_px, fit_roll=opt.fit_roll,
                                  huber_px=opt.huber_px)  # fmt: skip

    fit = fit_of(tix, slice(None))
    image_h = float(np.ptp(v)) + float(np.max(b))
    if not (math.isfinite(fit.horizon_se_px) and fit.horizon_se_px < max(0.1 * image_h, 1.0)):
        raise CalibrationError(
            f"self-calibration: the drive does not constrain the horizon row (standard error "
            f"{fit.horizon_se_px:.3g} px): the vehicles' distances barely change within their tracks"
        )
    height, floor_rel, h_i, w = _height(fit, mean_h, rel_prior, fy, cy)
    if not math.isfinite(height):
        raise CalibrationError("self-calibration: no track gives a positive slope of contact row against "
                               "box height (rows that fall as boxes grow): not a road scene seen from above")

    notes: list[str] = []
    n_t = keep_ids.size
    boot_vh: list[float] = []
    boot_r: list[float] = []
    boot_logh: list[float] = []
    if opt.n_bootstrap:
        rng = np.random.default_rng([int(opt.seed), 15])
        rows_of = [np.flatnonzero(tix == t) for t in range(n_t)]
        for _ in range(opt.n_bootstrap):
            draw = rng.integers(0, n_t, size=n_t)
            rows = np.concatenate([rows_of[t] for t in draw])
            new_ix = np.repeat(np.arange(n_t), [rows_of[t].size for t in draw])
            try:
                bf = fit_of(new_ix, rows)
            except CalibrationError:  # a draw of tracks that does not constrain the horizon
                continue
            bh, _, _, _ = _height(bf, mean_h[draw], rel_prior[draw], fy, cy)
            if math.isfinite(bh):
                boot_vh.append(bf.horizon_row_px)
                boot_r.append(bf.horizon_slope)
                boot_logh.append(math.log(bh))
    if len(boot_vh) > 1:
        vh_se = float(np.std(boot_vh, ddof=1))
        vh_ci = (float(np.percentile(boot_vh, 2.5)), float(np.percentile(boot_vh, 97.5)))
        r_se = float(np.std(boot_r, ddof=1))
        boot_rel = float(np.std(boot_logh, ddof=1))
    else:
        vh_se = fit.horizon_se_px
        vh_ci = (fit.horizon_row_px - _Z95 * vh_se, fit.horizon_row_px + _Z95 * vh_se)
        r_se = fit.horizon_slope_se
        boot_rel = math.nan
    rel = max(floor_rel, boot_rel) if math.isfinite(boot_rel) else floor_rel
    if n_t < 8:
        notes.append(f"only {n_t} tracks: the bootstrap interval of so few is rough; a longer drive "
                     "with more vehicles narrows it")  # fmt: skip
    if math.isfinite(boot_rel) and boot_rel < floor_rel:
        notes.append(f"the camera height's spread over the bootstrap ({100 * boot_rel:.1f} %) is below what "
                     f"the class height priors allow with {n_t} tracks ({100 * floor_rel:.1f} %): the "
                     "latter is its standard error")  # fmt: skip
    notes.append("the camera height scales with the class height priors' means: a class taken for another "
                 "(a van called a car) biases it by the ratio of their heights")  # fmt: skip

    def pitch_of(vh: float) -> float:
        return math.atan((cy - vh) / fy)

    pitch = pitch_of(fit.horizon_row_px)
    if abs(pitch) >= _MAX_PITCH_RAD:
        raise CalibrationError(
            f"self-calibration: the horizon row {fit.horizon_row_px:.1f} px implies a pitch of "
            f"{math.degrees(pitch):.1f}°, beyond {math.degrees(_MAX_PITCH_RAD):.1f}°: not a forward road "
            "camera?"
        )
    pitch_se = float(vh_se / fy * math.cos(pitch) ** 2)
    roll = math.atan(fit.horizon_slope)
    tracks = pd.DataFrame({
        "track_id": keep_ids.astype(np.int64), "class": list(names),
        "n_boxes": np.bincount(tix, minlength=n_t).astype(np.int64),
        "box_height_min_px": [float(b[tix == t].min()) for t in range(n_t)],
        "box_height_max_px": [float(b[tix == t].max()) for t in range(n_t)],
        "slope": fit.slopes, "slope_se": fit.slope_se, "camera_height_m": h_i, "weight": w / w.sum(),
    })  # fmt: skip
    r = fit.residuals_px
    return SelfCalibration(
        horizon_row_px=fit.horizon_row_px, horizon_se_px=vh_se, horizon_ci95_px=vh_ci,
        pitch_rad=pitch, pitch_se_rad=pitch_se, pitch_ci95_rad=(pitch_of(vh_ci[1]), pitch_of(vh_ci[0])),
        roll_rad=roll, roll_se_rad=float(r_se / (1.0 + fit.horizon_slope**2)),
        camera_height_m=height, camera_height_se_m=height * rel,
        camera_height_ci95_m=(height * math.exp(-_Z95 * rel), height * math.exp(_Z95 * rel)),
        height_prior_floor_rel=floor_rel, height_bootstrap_se_rel=boot_rel, tracks=tracks,
        residual_rms_px=float(np.sqrt(np.mean(r**2))),
        residual_mad_px=float(1.4826 * np.median(np.abs(r - np.median(r)))),
        n_boxes=len(s), n_tracks=n_t, n_boxes_seen=samples.n_boxes_seen, n_tracks_seen=int(ids.size),
        n_bootstrap=len(boot_vh), fy_px=fy, cy_px=cy, samples=s, track_index=tix.astype(np.int64),
        residuals_px=r, notes=tuple(notes),
    )  # fmt: skip
