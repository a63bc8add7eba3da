"""The estimation stage of the framework: one estimator state per live track, stepped in one call.

A :class:`TrackEstimatorBank` keeps, for every live track, the state of the planar car model
(:mod:`frontal3d.models.planar`) and its covariance in stacked arrays, and steps all tracks observed
in a frame with one batched filter call (switched SDRE, SDRE or EKF), or inverts the observation
model per frame (``"geometry"``, the no-filter baseline). New tracks are initialised by inverting the
observation model at their first observation (not born when it inverts outside the physical range).
A track whose filter step fails -- singular or non-finite innovation covariance, a non-finite
estimate, a covariance no longer positive definite, an inverse depth <= 0 or a depth outside
``[min_depth_m, max_depth_m]`` -- is re-initialised from its current observation, or ended when that
observation cannot re-initialise it; an unobserved track whose open-loop prediction fails the same
checks is ended. Each reset or end is logged with its reason and counted (``n_reinit``,
``n_ended``); the other tracks of the batch are not affected.

The filters are the registered ones (:data:`frontal3d.filters.registry.FILTERS`: each name's one
step function, the same the simulation study calls), run in predictor form on the nominal frame
interval ``dt_s``; the estimate reported at frame ``k`` is the filtered one,
``x(k|k) = x̂(k|k−1) + P Cᵀ S⁻¹ (y − C x̂ − D u)``, from the same solve. A live track missing in a
frame gets the filter's open-loop step with that frame's input (its covariance grows; the switched
filter's reset schedule runs on). A track unobserved for longer than ``max_coast_s`` is dropped
(logged): it is re-initialised if it comes back. The bank's step count ``k`` counts both kinds of
step since the track's (re)initialisation.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from frontal3d.errors import InputDataError
from frontal3d.filters.registry import FILTERS as REGISTERED_FILTERS
from frontal3d.filters.riccati import FilterStep, cholesky_diagonal
from frontal3d.filters.step import StepResult
from frontal3d.models.footprint import placed_nearest_point
from frontal3d.models.masked import MaskedRows, masked_measurement
from frontal3d.models.observation import GroundPlane, VerticalModel
from frontal3d.models.planar import PlanarCarModel
from frontal3d.models.priors import FALLBACK_CLASS, HEIGHT_PRIORS_M, LENGTH_PRIORS_M, WIDTH_PRIORS_M
from frontal3d.pipeline.heading import HeadingConfig, HeadingEstimator
from frontal3d.pipeline.visibility import cue_labels, depth_observed, valid_rows

__all__ = ["FILTERS", "LATERAL_POINTS", "Z95", "EstimatorConfig", "TrackEstimates", "TrackEstimatorBank",
           "HEIGHT_PRIORS_M"]

log = logging.getLogger(__name__)

FILTERS = ("switched_sdre", "sdre", "ekf", "geometry")

#: Values of :attr:`EstimatorConfig.lateral_point`.
LATERAL_POINTS = ("bottom_centre", "nearest")

#: The two-sided 95 % quantile of the normal distribution (the intervals of :class:`TrackEstimates`).
Z95 = 1.959963984540054


@dataclass(frozen=True)
class EstimatorConfig:
    """Parameters of the estimation stage (units in the names; pixels are the image's own).

    Attributes
    ----------
    filter : {"switched_sdre", "sdre", "ekf", "geometry"}
    cues : tuple of {"contact", "height", "width"}
        Cues fused with the box-centre column (the measurement rows of
        :mod:`frontal3d.models.planar`); which of them enter a given observation is decided per
        observation (``valid`` of :meth:`TrackEstimatorBank.update`,
        :mod:`frontal3d.pipeline.visibility`). Default all three.
    estimate_horizon : bool
        Estimate the horizon row online (ground-plane observation only).
    scene_horizon : bool
        With ``estimate_horizon`` and both cues: one horizon line for the whole scene (its row at
        the principal column and its slope: the camera's pitch and roll over the road), a small
        random-walk filter fed each frame by every track's contact row against its box height
        through its class's height prior, instead of an independent horizon state in each track.
        Each observed track's horizon state is set to the line at its column, with the line's
        variance there, before its step (the track conditions on the scene).
    roll_prior_std_rad : float
        Prior std of the camera's roll over the road (rad), for the scene horizon's slope.
        Default 0.035 rad (2°: a mounting not levelled, or a road with camber).
    switch_period_frames : int
        ``N_s`` of the switched SDRE filter, in frames.
    pixel_std_px : tuple of 3 float
        Measurement noise of the contact column, contact row and box height (px). The top row
        takes the contact row's; the box width twice the column's and each edge column ``√2``
        times it (the centre is the mean of two edges, the width their difference).
    accel_std_mps2 : tuple of 2 float
        Random-walk intensity of the object's lateral and forward velocity (m/s² ~ per √s).
    height_walk_std_m : float
        Random walk of the object height per √s (m).
    width_walk_std_m : float
        Random walk of the width state per √s (m). The state is the object's *apparent* width, the
        lateral extent its box shows (the width and length seen at its yaw to the line of sight):
        it changes as the object turns or the camera passes it. Default 0.05 m/√s. The state starts
        from the class prior (:attr:`width_priors_m`) and is learned in the frames whose box shows
        its contact and both sides (:meth:`TrackEstimatorBank.update`), for the frames that need it.
    pitch_walk_std_radps : float
        Random walk of the camera's pitch relative to the road, per √s (rad/√s): body pitch on
        braking and bumps plus changes of road slope. The horizon-row state walks by
        ``fy · pitch_walk_std_radps`` px/√s. Default 0.008 rad/√s (≈ 0.46°/√s; passenger-car body
        pitch is a few tenths of a degree in normal driving).
    pitch_prior_std_rad : float
        Prior std of the pitch around the calibrated value (rad); the horizon row's prior std is
        ``fy · pitch_prior_std_rad`` px. Default 0.0175 rad (1°: an uncalibrated mounting).
    velocity_prior_std_mps : tuple of 2 float
        Prior std of the object's lateral and forward velocity at a track's start (relative
        velocity assumed 0: moving with the traffic).
    oncoming_prior_fraction : float
        The forward prior std is at least this fraction of the camera's measured forward speed
        (``|v3|`` of ``u`` at the start). Default 1: an oncoming car at the host's speed, which
        closes at twice it, lies at 2σ instead of being ruled out (at 15 m/s, 15 m/s instead of
        4). 0: the fixed prior only. Without ego-motion ``v3 = 0`` and the fixed prior applies.
    min_depth_m, max_depth_m : float
        Physical range; an estimate outside it re-initialises the track.
    max_coast_s : float
        A track unobserved for longer than this (s) is dropped and re-initialised on its return:
        half a second bridges a brief occlusion or a few missed detections, while the open-loop
        error it accumulates stays small (2 m/s of unmodelled relative speed move a car 1 m, i.e.
        5 % at 20 m). ``inf``: never dropped.
    height_priors_m : mapping of str to (float, float)
        Class -> (mean, std) of the object height (m), for the box-height cue; default
        :data:`frontal3d.models.priors.HEIGHT_PRIORS_M` (with its sources). A class not in it takes
        the ``"vehicle"`` entry.
    width_priors_m : mapping of str to (float, float)
        Class -> (mean, std) of the object width (m), the width state's start; default
        :data:`frontal3d.models.priors.WIDTH_PRIORS_M`.
    lateral_point : {"bottom_centre", "nearest"}
        The point whose lateral position ``x_lat_m`` reports. ``"bottom_centre"`` (default): the
        box's bottom-centre column at the estimated depth. ``"nearest"``: the footprint point
        nearest the camera, placed from the box's side columns, the estimated depth (that of the
        corner the bottom row shows), the class's width and length priors and the vehicle's
        heading (:mod:`frontal3d.models.footprint`), the heading from the track's own motion or,
        for a parked vehicle, from the parallax of its boxes over the frames so far
        (:mod:`frontal3d.pipeline.heading`); where the heading is not yet observable, or a side of
        the box is cut, the bottom centre. Only models with the width cue (the side columns).
    heading : HeadingConfig
        Thresholds of the heading estimate (``lateral_point="nearest"``).
    length_priors_m : mapping of str to (float, float)
        Class -> (mean, std) of the object length (m), for ``lateral_point="nearest"``; default
        :data:`frontal3d.models.priors.LENGTH_PRIORS_M`.
    lane_half_width_m : float
        Half the width of the host's lane (m): a time to collision is reported for closing objects
        whose lateral 95 % interval overlaps ``[−w, w]``. Default 1.75 m: half of the 3.5 m lane of
        the European and US road design guides (3.5-3.7 m).
    """

    filter: str = "switched_sdre"
    cues: tuple[str, ...] = ("contact", "height", "width")
    estimate_horizon: bool = True
    scene_horizon: bool = False
    roll_prior_std_rad: float = 0.035
    switch_period_frames: int = 30
    pixel_std_px: tuple[float, float, float] = (1.5, 1.5, 1.5)
    accel_std_mps2: tuple[float, float] = (1.0, 2.0)
    height_walk_std_m: float = 0.005
    width_walk_std_m: float = 0.05
    pitch_walk_std_radps: float = 0.008
    pitch_prior_std_rad: float = 0.0175
    velocity_prior_std_mps: tuple[float, float] = (1.0, 4.0)
    oncoming_prior_fraction: float = 1.0
    min_depth_m: float = 0.5
    max_depth_m: float = 200.0
    max_coast_s: float = 0.5
    lane_half_width_m: float = 1.75
    lateral_point: str = "bottom_centre"
    heading: HeadingConfig = field(default_factory=HeadingConfig)
    length_priors_m: Mapping[str, tuple[float, float]] = field(
        default_factory=lambda: LENGTH_PRIORS_M)
    height_priors_m: Mapping[str, tuple[float, float]] = field(default_factory=lambda: HEIGHT_PRIORS_M)
    width_priors_m: Mapping[str, tuple[float, float]] = field(default_factory=lambda: WIDTH_PRIORS_M)

    def __post_init__(self) -> None:
        if self.filter == "uio":
            raise InputDataError(
                "filter 'uio': the unknown input observer is designed for the 3-D SFM model of the "
                "simulation study (frontal3d simulate / montecarlo); the framework's planar car model "
                f"carries the object velocity as states instead: choose one of {FILTERS}"
            )
        if self.filter not in FILTERS:
            raise InputDataError(f"filter: expected one of {FILTERS}, got {self.filter!r}")
        if self.switch_period_frames < 1:
            raise InputDataError(
                f"switch_period_frames: expected a positive number of frames, got {self.switch_period_frames}"
            )
        if not (self.lane_half_width_m > 0 and np.isfinite(self.lane_half_width_m)):
            raise InputDataError(
                f"lane_half_width_m: expected a positive width in m, got {self.lane_half_width_m!r}"
            )
        if not (np.isfinite(self.oncoming_prior_fraction) and self.oncoming_prior_fraction >= 0):
            raise InputDataError(
                f"oncoming_prior_fraction: expected a number >= 0, got {self.oncoming_prior_fraction!r}"
            )
        if self.lateral_point not in LATERAL_POINTS:
            raise InputDataError(
                f"lateral_point: expected one of {LATERAL_POINTS}, got {self.lateral_point!r}"
            )
        if not self.max_coast_s >= 0:  # also refuses NaN; inf: never dropped
            raise InputDataError(f"max_coast_s: expected a number of s >= 0, got {self.max_coast_s!r}")
        for name in ("height_priors_m", "width_priors_m", "length_priors_m"):
            if FALLBACK_CLASS not in getattr(self, name):
                raise InputDataError(
                    f"{name}: expected an entry {FALLBACK_CLASS!r} (the prior of any other class), got "
                    f"the classes {sorted(getattr(self, name))}"
                )


@dataclass(frozen=True)
class TrackEstimates:
    """Per-track estimates of one frame (struct of arrays, all shape ``(N,)``).

    ``z_long_m``/``x_lat_m``: contact point depth and lateral offset (camera frame, m);
    ``vz_mps``/``vx_mps``: the object's velocity relative to the camera (m/s, camera frame);
    ``std_z_m``/``std_x_m``: one-sigma uncertainties (m); ``reinit``: the track was (re)initialised
    in this frame; ``height_m``: the object-height state (m; NaN without one).

    ``z_lo_m``/``z_hi_m``, ``x_lo_m``/``x_hi_m``: 95 % intervals, the filter's covariance of the
    inverse depth ``s3`` and the ratio ``s1`` carried through the observation model: ``z = 1/s3`` is
    monotonic, so ``[1/(s3 + 1.96σ), 1/(s3 − 1.96σ)]`` (``inf`` when the lower end of ``s3`` reaches 0:
    the depth is not bounded above), ``x = s1/s3`` by the delta method ``x ± 1.96 σ_x``.
    ``cov_zx_m2``: covariance of ``z`` and ``x`` (delta method; with the variances, the 2x2 covariance
    for a NEES). ``ttc_s``: time to collision ``z / −vz`` (s) of a closing object (the 95 % interval
    of ``vz`` below 0: a speed that may be 0 gives an unbounded TTC, none is reported) whose lateral
    interval overlaps the host's lane ``[−w, w]`` (``EstimatorConfig.lane_half_width_m``), NaN
    otherwise; ``ttc_lo_s``/``ttc_hi_s`` its 95 % interval (delta method on ``z`` and ``vz``, the
    lower end at least 0). Distances are from the camera. ``cues``: the cues that entered each
    estimate (:func:`frontal3d.pipeline.visibility.cue_labels`, e.g. ``"contact+height"``, ``"top+width"``).
    """

    track_ids: NDArray
    z_long_m: NDArray
    x_lat_m: NDArray
    vz_mps: NDArray
    vx_mps: NDArray
    std_z_m: NDArray
    std_x_m: NDArray
    reinit: NDArray
    height_m: NDArray
    z_lo_m: NDArray
    z_hi_m: NDArray
    x_lo_m: NDArray
    x_hi_m: NDArray
    cov_zx_m2: NDArray
    ttc_s: NDArray
    ttc_lo_s: NDArray
    ttc_hi_s: NDArray
    cues: NDArray | None = None

    def __post_init__(self) -> None:
        if self.cues is None:
            object.__setattr__(self, "cues", np.full(np.shape(self.track_ids), "", dtype=object))


def _every(b: NDArray[np.bool_]) -> bool:
    """``b.all()`` (count_nonzero: a fraction of the reduction's per-call cost on a few elements)."""
    return np.count_nonzero(b) == b.size


def _positive_definite(P: NDArray, finite: NDArray[np.bool_] | None = None) -> NDArray[np.bool_]:
    """Per matrix of ``P (N, n, n)``: finite and numerically positive definite (Cholesky).

    ``finite``: ``np.isfinite(P).all(axis=(-2, -1))`` when the caller has it.
    """
    if finite is None:
        finite = np.isfinite(P).all(axis=(-2, -1))
    safe = P if finite.all() else np.where(finite[:, None, None], P, np.eye(P.shape[-1]))
    if cholesky_diagonal(safe) is None:  # at least one is not: find which
        return finite & (np.linalg.eigvalsh(safe)[:, 0] > 0)
    return finite


#: Classes whose box is not their footprint's cuboid seen from the camera (limbs, riders): the
#: width bound of :meth:`TrackEstimatorBank._plausible_contact` does not hold for them.
_NOT_CUBOIDS = frozenset({"person", "bicycle", "motorcycle"})


class TrackEstimatorBank:
    """One estimator state per live track, all stepped in one batched call per frame.

    Parameters
    ----------
    fx_px, fy_px, cx_px : float
        Intrinsics of the image the observations come from (px).
    vertical : VerticalModel
        Contact-row model (ground plane from intrinsics and camera height, or a fitted one).
    dt_s : float
        Nominal frame interval (s).
    config : EstimatorConfig
    """

    def __init__(
        self,
        *,
        fx_px: float,
        fy_px: float,
        cx_px: float,
        vertical: VerticalModel,
        dt_s: float,
        config: EstimatorConfig | None = None,
    ) -> None:
        self.config = config or EstimatorConfig()
        self.model = PlanarCarModel(
            dt_s=dt_s, fx_px=fx_px, cx_px=cx_px, fy_px=fy_px, vertical=vertical,
            cues=self.config.cues, estimate_horizon=self.config.estimate_horizon,
        )
        self._scene = (self.config.scene_horizon and self.model.has_horizon_state
                       and "height" in self.config.cues)  # fmt: skip
        # the scene's horizon line: [row at the principal column (px), slope (px/px)] and covariance
        self.scene_line = np.array([float(getattr(vertical, "horizon_row_px", np.nan)), 0.0])
        self.scene_line_P = np.diag([(fy_px * self.config.pitch_prior_std_rad) ** 2,
                                     np.tan(self.config.roll_prior_std_rad) ** 2])  # fmt: skip
        self._scene_frame = -1
        nearest = self.config.lateral_point == "nearest" and "ul" in self.model.rows
        col_std = np.sqrt(2.0) * self.config.pixel_std_px[0] / fx_px  # a side column's, normalised
        self._heading = (HeadingEstimator(dt_s=dt_s, column_std=col_std, config=self.config.heading)
                         if nearest else None)  # fmt: skip
        self._n_scene = np.zeros(0, dtype=np.int64)
        self._label_of: dict[tuple[bool, ...], str] = {}  # valid-row pattern -> its cue label
        # the rows of the contact's plausibility check (_plausible_contact), None without the width cue
        rows_ = self.model.rows
        self._gate_rows = (tuple(rows_.index(k) for k in ("v", "h", "vt", "w", "u"))
                           if {"v", "h", "vt", "w", "u"} <= set(rows_) else None)  # fmt: skip
        self._bounds: dict[str, tuple[float, float]] = {}  # class name -> its _contact_bound
        m, c = self.model, self.config
        n = m.n_x
        self.ids = np.zeros(0, dtype=np.int64)
        self.x = np.zeros((0, n))
        self.P = np.zeros((0, n, n))
        self.P0 = np.zeros((0, n, n))
        self.k = np.zeros(0, dtype=np.int64)
        self.last_frame = np.zeros(0, dtype=np.int64)  # frame the state has been stepped through
        self.last_seen = np.zeros(0, dtype=np.int64)  # frame of the last observation
        self.n_reinit = 0
        self.n_ended = 0
        self.n_dropped = 0
        q = np.zeros(n)
        q[m.index["q1"]] = c.accel_std_mps2[0] ** 2 * dt_s
        q[m.index["q3"]] = c.accel_std_mps2[1] ** 2 * dt_s
        q[m.index["s1"]] = (0.002**2) * dt_s
        q[m.index["s3"]] = (0.0005**2) * dt_s
        if "h_obj" in m.index:
            q[m.index["h_obj"]] = c.height_walk_std_m**2 * dt_s
        if "w_obj" in m.index:
            q[m.index["w_obj"]] = c.width_walk_std_m**2 * dt_s
        if "v_h" in m.index and not self._scene:  # with a scene horizon the line walks instead
            q[m.index["v_h"]] = (fy_px * c.pitch_walk_std_radps) ** 2 * dt_s
        self.Q = np.diag(q)
        su, sv, sh = c.pixel_std_px
        std = {"u": su, "v": sv, "h": sh, "vt": sv, "w": 2.0 * su, "ul": np.sqrt(2.0) * su,
               "ur": np.sqrt(2.0) * su}  # fmt: skip
        self.R = np.diag([std[k] ** 2 for k in m.rows])  # diagonal: masking rows is exact

    def __len__(self) -> int:
        return int(self.ids.size)

    @property
    def horizon_prior_std_px(self) -> float:
        """Prior std of the horizon row (px), from the pitch prior and ``fy``."""
        return float(self.model.fy_px * self.config.pitch_prior_std_rad)

    # -- observation-model inversion ----------------------------------------------------------
    def clear_rows(self, n: int) -> NDArray[np.bool_]:
        """The valid rows of ``n`` observations that show every cue (no border, no occluder)."""
        return valid_rows(np.zeros(n, dtype=np.uint8), self.model.rows)

    def _priors(self, table: Mapping[str, tuple[float, float]], class_names: list[str]) -> NDArray:
        return np.array([table.get(name.lower(), table[FALLBACK_CLASS]) for name in class_names],
                        dtype=float).reshape(-1, 2)  # fmt: skip

    def invert(
        self, y: NDArray, class_names: list[str], horizon_row_px: NDArray | None = None,
        horizon_var_px2: NDArray | float = 0.0, valid: NDArray | None = None,
    ) -> tuple:
        """Per-frame inversion: ``(s1, s3, s3_var, prior_h, prior_h_std)`` for observations ``y``.

        Each valid depth row gives an inverse depth with its variance (the class priors of height
        and width for the box height, the top row and the width), fused by inverse variance: the
        contact row ``s3 = (v − v_h) / g``; the box height ``h / (fy H_obj)``; the box width
        ``w / (fx W_obj)``; the top row (ground plane only) ``(v_t − v_h) / (g − fy H_obj)``. The
        lateral ratio is the centre column's, or with a side cut the visible edge's minus half the
        prior width at that depth.

        ``horizon_row_px`` (and its variance ``horizon_var_px2``): the horizon row per observation;
        default the contact-row model's own, with the pitch prior's variance. ``valid`` (N, n_y):
        the rows each observation shows (default :meth:`clear_rows`).
        """
        m, c = self.model, self.config
        y = np.asarray(y, dtype=float)
        n = y.shape[0]
        valid = self.clear_rows(n) if valid is None else np.asarray(valid, dtype=bool)
        r = {name: i for i, name in enumerate(m.rows)}

        def row(name: str) -> NDArray:
            return np.where(valid[:, r[name]], y[:, r[name]], np.nan) if name in r else np.full(n, np.nan)

        prior = self._priors(c.height_priors_m, class_names)
        wprior = self._priors(c.width_priors_m, class_names)
        su, sv, sh = c.pixel_std_px
        vert = m.vertical
        plane = isinstance(vert, GroundPlane)
        extra = self.horizon_prior_std_px**2 if horizon_row_px is None else horizon_var_px2
        est, var = [], []
        with np.errstate(invalid="ignore", divide="ignore"):
            v = row("v")
            if plane:
                s3c = vert.inverse_depth(v, horizon_row_px)
                var_c = (sv**2 + extra) / vert.gain_px_m**2
            else:
                s3c = vert.inverse_depth(v)
                var_c = sv**2 / vert.row_slope(np.where(np.isfinite(s3c), s3c, 0.05)) ** 2
            est.append(s3c)
            var.append(np.broadcast_to(var_c, s3c.shape))
            h = row("h")
            s3h = h / (m.fy_px * prior[:, 0])
            est.append(np.where(h > 0, s3h, np.nan))
            var.append((sh / (m.fy_px * prior[:, 0])) ** 2 + (s3h * prior[:, 1] / prior[:, 0]) ** 2)
            w = row("w")
            s3w = w / (m.fx_px * wprior[:, 0])
            est.append(np.where(w > 0, s3w, np.nan))
            var.append((2 * su / (m.fx_px * wprior[:, 0])) ** 2 + (s3w * wprior[:, 1] / wprior[:, 0]) ** 2)
            if plane:  # the top row: v_t = v_h + (g − fy H_obj) s3
                vh = vert.horizon_row_px if horizon_row_px is None else np.asarray(horizon_row_px)
                k = vert.gain_px_m - m.fy_px * prior[:, 0]
                s3t = (row("vt") - vh) / k
                far = np.abs(k) > 0.05 * vert.gain_px_m  # a roof near the camera's height: no depth
                est.append(np.where(far & (s3t > 0), s3t, np.nan))
                var.append((sv**2 + extra) / k**2 + (s3t * m.fy_px * prior[:, 1] / k) ** 2)
            est_a, var_a = np.array(est), np.array(var)
            w_ = np.where(np.isfinite(est_a) & np.isfinite(var_a), 1.0 / var_a, 0.0)
            wsum = w_.sum(axis=0)
            s3 = np.where(wsum > 0, np.sum(np.where(w_ > 0, est_a, 0.0) * w_, axis=0) / wsum, np.nan)
            s3_var = np.where(wsum > 0, 1.0 / wsum, np.nan)
            s1 = (row("u") - m.cx_px) / m.fx_px
            for name, sign in (("ul", 1.0), ("ur", -1.0)):  # the visible edge, half a width inwards
                s1e = (row(name) - m.cx_px) / m.fx_px + sign * 0.5 * wprior[:, 0] * s3
                s1 = np.where(np.isfinite(s1), s1, s1e)
        return s1, s3, s3_var, prior[:, 0], prior[:, 1]

    def _init_states(
        self, y: NDArray, u: NDArray, class_names: list[str], valid: NDArray | None = None
    ) -> tuple[NDArray, NDArray]:
        m, c = self.model, self.config
        if self._scene:  # the scene's horizon line at each column, with its variance
            hz, hz_var = self._scene_rows(np.asarray(y, dtype=float)[:, 0])
            s1, s3, s3_var, h0, h_std = self.invert(y, class_names, hz, hz_var, valid=valid)
        else:
            s1, s3, s3_var, h0, h_std = self.invert(y, class_names, valid=valid)
        n = m.n_x
        x = np.zeros((len(s1), n))
        x[:, 0], x[:, 1] = s1, s3
        x[:, m.index["q1"]] = u[0]
        x[:, m.index["q3"]] = u[2]
        P = np.zeros((len(s1), n, n))
        P[:, 0, 0] = (c.pixel_std_px[0] / m.fx_px) ** 2 + 1e-6
        if valid is not None and "u" in m.rows:  # lateral from an edge: the prior width's spread
            wp = self._priors(c.width_priors_m, class_names)
            edge = ~valid[:, m.rows.index("u")]
            P[:, 0, 0] += np.where(edge, (0.5 * wp[:, 1] * s3) ** 2 + (0.5 * wp[:, 0]) ** 2 * s3_var, 0.0)
        P[:, 1, 1] = np.maximum(s3_var, (0.02 * s3) ** 2)
        P[:, 2, 2] = c.velocity_prior_std_mps[0] ** 2
        P[:, 3, 3] = max(c.velocity_prior_std_mps[1], c.oncoming_prior_fraction * abs(float(u[2]))) ** 2
        if "h_obj" in m.index:
            i = m.index["h_obj"]
            x[:, i], P[:, i, i] = h0, h_std**2
        if "w_obj" in m.index:
            i = m.index["w_obj"]
            wp = self._priors(c.width_priors_m, class_names)
            x[:, i], P[:, i, i] = wp[:, 0], wp[:, 1] ** 2
        if "v_h" in m.index:
            i = m.index["v_h"]
            if not self._scene:
                hz, hz_var = m.vertical.horizon_row_px, self.horizon_prior_std_px**2
            x[:, i], P[:, i, i] = hz, hz_var
        return x, P

    # -- one frame ----------------------------------------------------------------------------
    def update(
        self,
        frame_index: int,
        track_ids: ArrayLike,
        y: ArrayLike,
        class_names: list[str],
        u: ArrayLike,
        valid: ArrayLike | None = None,
    ) -> TrackEstimates:
        """Fuse one frame's observations of the live tracks; step the unobserved ones open loop.

        Parameters
        ----------
        frame_index : int
            Index of this frame (frames are ``dt_s`` apart). Call once per frame: a live track not
            observed in it gets the filter's open-loop step with this frame's ``u``; frames skipped
            between two calls are caught up with the later call's ``u``.
        track_ids : array_like of int, shape (N,)
            Ids of the tracks observed in this frame (unique).
        y : array_like, shape (N, n_y)
            Observations, one column per row of the model (:attr:`observation_columns`: ``u_px``,
            ``v_px``, ``h_px``, ``vt_px``, ``w_px``, ``ul_px``, ``ur_px`` of the enabled cues); an
            entry not in ``valid`` is not read (it may be NaN).
        class_names : list of str, length N
            Class of each track (selects the height prior).
        u : array_like, shape (7,)
            Model input ``[v_cam (m/s), omega_cam (rad/s), 1]`` in the camera frame for this frame.
        valid : array_like of bool, shape (N, n_y), optional
            Which rows each observation shows (:func:`frontal3d.pipeline.visibility.valid_rows`);
            default every observation clear (:meth:`clear_rows`). Only the valid rows enter the
            update (exactly: the others get zero rows of ``C``, :class:`~frontal3d.models.masked.MaskedRows`),
            the inversion of a new track and the geometry baseline; an observation without a valid
            depth row (contact, height, top or width) is not an observation of its track this frame.

        Returns
        -------
        TrackEstimates
            Estimates of the observed tracks, in the order of ``track_ids``; tracks whose
            observation is unusable (a valid entry non-finite, no valid depth row, above the
            horizon, inverting outside the depth range) and tracks ended in this frame are left
            out. ``cues`` names the cues that entered each.

        Raises
        ------
        InputDataError
            Inconsistent lengths, duplicate ids, ``y`` or ``valid`` of the wrong shape, a
            non-finite ``u``.
        """
        m, c = self.model, self.config
        ids = np.asarray(track_ids, dtype=np.int64).reshape(-1)
        y = np.asarray(y, dtype=float)
        if y.size == 0:
            y = y.reshape(0, m.n_y)
        if y.ndim != 2 or y.shape[1] != m.n_y:
            raise InputDataError(
                f"y: expected shape (N, {m.n_y}), one row [{', '.join(self.observation_columns)}] per "
                f"track (cues {'+'.join(m.cues)}), got {y.shape}"
            )
        u = np.asarray(u, dtype=float)
        if u.shape not in ((m.n_u,), (1, m.n_u)):
            raise InputDataError(
                f"u: expected shape ({m.n_u},) [v_cam m/s, omega_cam rad/s, 1], got {u.shape}"
            )
        u = u.reshape(m.n_u)
        names = list(class_names)
        if not (ids.size == y.shape[0] == len(names)):
            raise InputDataError(
                f"track_ids, y and class_names must have one row per track, got {ids.size}, "
                f"{y.shape[0]} and {len(names)}"
            )
        if ids.size > 1 and len(set(ids.tolist())) != ids.size:
            raise InputDataError(f"track_ids must be unique within a frame, got {ids.tolist()}")
        if not np.isfinite(u).all():
            raise InputDataError(f"ego-motion input must be finite, got {u.tolist()}")
        if valid is None:
            valid = self.clear_rows(ids.size)
        valid = np.asarray(valid, dtype=bool)
        if valid.shape != y.shape:
            raise InputDataError(
                f"valid: expected shape {y.shape}, one flag per observation and row "
                f"[{', '.join(self.observation_columns)}], got {valid.shape}"
            )
        valid = self._plausible_contact(ids, y, names, valid)
        usable = (np.isfinite(y) | ~valid).all(axis=1) & depth_observed(valid, m.rows)
        if not usable.all():
            ids, y, valid = ids[usable], y[usable], valid[usable]
            names = [n for n, ok in zip(names, usable, strict=True) if ok]
        if self._heading is not None:
            self._heading.advance(frame_index, u)

        if c.filter == "geometry":
            return self._geometry(ids, y, names, u, valid)

        if self._scene:
            self._scene_predict(frame_index)
        # Frames no call was made for: open-loop steps with this frame's input (ends those that diverge).
        self._catch_up(frame_index, u)
        self._drop_stale(frame_index)
        pos = {t: i for i, t in enumerate(self.ids.tolist())}
        id_list = ids.tolist()
        reinit = np.zeros(ids.size, dtype=bool)
        if not all(t in pos for t in id_list):  # new tracks
            new = np.array([t not in pos for t in id_list], dtype=bool)
            x0, P0 = self._init_states(y[new], u, [n for n, f in zip(names, new, strict=True) if f],
                                       valid[new])  # fmt: skip
            ok0 = self._failure(x0, P0) == 0
            sel = np.flatnonzero(new)[ok0]
            self._append(ids[sel], x0[ok0], P0[ok0], frame_index)
            reinit[sel] = True
            pos = {t: i for i, t in enumerate(self.ids.tolist())}
        rows = np.array([pos.get(t, -1) for t in id_list], dtype=np.int64)
        have = rows >= 0
        if not have.all():
            ids, y, rows, reinit, valid = ids[have], y[have], rows[have], reinit[have], valid[have]
            names = [n for n, h in zip(names, have, strict=True) if h]

        labels = self._cue_labels(valid)
        seen = valid  # the rows the boxes show (the width is learned where both sides are seen)
        x_rows = self.x[rows]
        y, valid = self._edge_centre(x_rows, y, valid)
        if self._scene:
            self._scene_anchor(rows, y[:, 0])
            x_rows = self.x[rows]
        res = self._step(x_rows, self.P[rows], y, u, self.k[rows], self.P0[rows], valid)
        xf, Pf = res.x_now, res.P_now
        # Failed steps: re-initialise from this observation, or end the track when it cannot.
        why = self._failure(xf, Pf, res)
        bad = (why > 0) & ~reinit
        keep = np.ones(ids.size, dtype=bool)
        x_next, P_next = res.x, res.P
        if np.count_nonzero(bad):
            b_idx = np.flatnonzero(bad)
            x0, P0 = self._init_states(y[bad], u, [names[i] for i in b_idx], valid[bad])
            step0 = self._open_loop(x0, P0, u, np.zeros(b_idx.size, dtype=np.int64), P0)
            why0 = np.maximum(self._failure(x0, P0), self._failure(step0.x, step0.P))
            for j, i in enumerate(b_idx):
                if why0[j] == 0:
                    log.info("track %d re-initialised from its observation: %s", ids[i], self._why(why[i]))
                else:
                    log.info("track %d ended: %s; its observation cannot re-initialise it (%s)",
                             ids[i], self._why(why[i]), self._why(why0[j]))  # fmt: skip
            ok0 = why0 == 0
            sel = b_idx[ok0]
            self.n_reinit += int(ok0.sum())
            xf, Pf, x_next, P_next = xf.copy(), Pf.copy(), x_next.copy(), P_next.copy()
            xf[sel], Pf[sel] = x0[ok0], P0[ok0]
            x_next[sel], P_next[sel] = step0.x[ok0], step0.P[ok0]
            self.P0[rows[sel]] = P0[ok0]
            self.k[rows[sel]] = 0
            reinit[sel] = True
            keep[b_idx[~ok0]] = False
        r_ = m.rows
        if "w_obj" in m.index and np.count_nonzero(seen[:, r_.index("v")] & seen[:, r_.index("u")]
                                                   & np.isfinite(y[:, r_.index("w")])):  # fmt: skip
            # the predicted and the filtered state learn alike: one stacked pass
            n_obs = ids.size
            x2, P2 = self._learn_width(np.concatenate([x_next, xf]), np.concatenate([P_next, Pf]),
                                       np.concatenate([y, y]), np.concatenate([seen, seen]))  # fmt: skip
            x_next, xf, P_next, Pf = x2[:n_obs], x2[n_obs:], P2[:n_obs], P2[n_obs:]
        self.x[rows], self.P[rows] = x_next, P_next
        self.k[rows] += 1
        self.last_frame[rows] = frame_index
        self.last_seen[rows] = frame_index
        all_kept = _every(keep)
        if not all_kept:
            self.n_ended += int((~keep).sum())
            self.remove(ids[~keep])
        # Live tracks not observed in this frame: the open-loop step with this frame's input.
        self._coast(frame_index, u)
        if self._scene:
            pos = {int(t): i for i, t in enumerate(self.ids)}  # rows moved if tracks ended
            live = np.array([pos.get(int(t), -1) for t in ids[keep]], dtype=np.int64)
            kept = [n for n, k in zip(names, keep, strict=True) if k]
            r = m.rows
            fed = (live >= 0) & valid[keep][:, r.index("v")] & valid[keep][:, r.index("h")]
            self._scene_update(live[fed], y[keep][fed], [n for n, f in zip(kept, fed, strict=True) if f])
        if all_kept:
            dx = self._lateral_offset(ids, xf, y, seen, names)
            return self._estimates(ids.copy(), xf, Pf, u, reinit, labels, dx)  # ids: maybe the caller's
        kept = [n for n, k in zip(names, keep, strict=True) if k]
        dx = self._lateral_offset(ids[keep], xf[keep], y[keep], seen[keep], kept)
        return self._estimates(ids[keep], xf[keep], Pf[keep], u, reinit[keep], labels[keep], dx)

    def _contact_bound(self, name: str) -> tuple[float, float]:
        """``(fx √(W² + L²), fy H)`` of a class at its priors + 3σ (px·m); NaN for :data:`_NOT_CUBOIDS`."""
        got = self._bounds.get(name)
        if got is None:
            c, m = self.config, self.model
            key = name.lower()
            if key in _NOT_CUBOIDS:
                got = (np.nan, np.nan)
            else:
                (wm, ws), (lm, ls), (hm, hs) = (t.get(key, t[FALLBACK_CLASS]) for t in (
                    c.width_priors_m, c.length_priors_m, c.height_priors_m))  # fmt: skip
                got = (m.fx_px * float(np.hypot(wm + 3 * ws, lm + 3 * ls)), m.fy_px * (hm + 3 * hs))
            self._bounds[name] = got
        return got

    def _plausible_contact(self, ids: NDArray, y: NDArray, names: list[str], valid: NDArray) -> NDArray:
        """``valid`` with the contact of an observation its box width rules out taken as hidden.

        A box's width ``w`` is at most what the class's largest footprint shows at any yaw, its
        diagonal ``√(W² + L²)`` (the width and length priors, each at its mean plus three standard
        deviations), so the object is at most ``fx √(W² + L²) / w`` away. A contact row that puts it
        farther, or above the horizon, is not on the road under it, and a box height that puts it
        farther even at the class's height plus three standard deviations is not the object's: both
        are the bottom of a visible part (a van seen over a nearer car's roof whose occluder was not
        detected in that frame: its bottom above the horizon, its 32 px of box height read 4.3x too
        far, and a track started there learned its width from it). Such an observation is used as
        a hidden bottom: no contact, no height, the roof row and the width (``top+width``).
        The contact row is inverted with the track's horizon state (the model's row for a new
        track). Without the width cue's rows nothing changes. Not for people and two-wheelers
        (:data:`_NOT_CUBOIDS`): their silhouette (a stride, a rider's arms) is not their footprint's
        box, and on KITTI 0000 the rule read its pedestrians and cyclists from their width
        (detector boxes, geometry 6.6 -> 8.0 %).
        """
        m = self.model
        if self._gate_rows is None or ids.size == 0:
            return valid
        iv, ih, it, iw, iu = self._gate_rows
        bound = np.array([self._contact_bound(n) for n in names]).reshape(-1, 2)
        w = y[:, iw]
        with np.errstate(invalid="ignore", divide="ignore"):
            has = valid[:, iv] & valid[:, iu] & np.isfinite(w) & (w > 0) & (bound[:, 0] > 0)  # NaN: no cuboid
            if not has.any():
                return valid
            vert = m.vertical
            if isinstance(vert, GroundPlane):
                hz = np.full(ids.size, vert.horizon_row_px)
                if "v_h" in m.index and self.ids.size:
                    pos = {int(t): i for i, t in enumerate(self.ids.tolist())}
                    rows = np.array([pos.get(int(t), -1) for t in ids.tolist()])
                    known = rows >= 0
                    hz[known] = self.x[rows[known], m.index["v_h"]]
                s3c = vert.inverse_depth(y[:, iv], hz)
            else:
                s3c = vert.inverse_depth(y[:, iv])
            near_bound = w / bound[:, 0]  # the least inverse depth the box width allows
            s3h = y[:, ih] / bound[:, 1]  # the nearest the box height allows
            far = has & (~(s3c > 0) | (s3c < near_bound))  # above the horizon, or beyond the width
            far |= has & valid[:, ih] & (s3h < near_bound)
        if not far.any():
            return valid
        valid = valid.copy()
        valid[far, iv] = False
        valid[far, iw] = True
        valid[far, it] = valid[far, ih]  # the roof row where the top is not cut (the height was valid)
        valid[far, ih] = False
        for i in np.flatnonzero(far):
            log.debug("track %d: its contact row is farther than its box width allows: hidden", ids[i])
        return valid

    def _lateral_offset(
        self, ids: NDArray, x: NDArray, y: NDArray, seen: NDArray, names: list[str]
    ) -> NDArray:
        """Per track, the shift (m) from the bottom centre to the placed nearest footprint point.

        Zero unless :attr:`EstimatorConfig.lateral_point` is ``"nearest"``, the box shows both sides
        (``seen``: its rows as the box shows them) and the track's heading is observable; the
        observation is recorded for the heading estimate either way. The shift is the placed
        point's ``x`` minus the bottom-centre column's at the estimated depth ``1 / s3``, both from
        this frame's side columns, so the filter's own lateral ratio is kept and moved by it.
        """
        dx = np.zeros(ids.size)
        if self._heading is None or ids.size == 0:
            return dx
        m, c = self.model, self.config
        r = m.rows
        with np.errstate(divide="ignore", invalid="ignore"):
            z = 1.0 / x[:, 1]
        both = seen[:, r.index("u")]
        sl = np.where(both, (y[:, r.index("ul")] - m.cx_px) / m.fx_px, np.nan)
        sr = np.where(both, (y[:, r.index("ur")] - m.cx_px) / m.fx_px, np.nan)
        self._heading.record(ids, sl, sr, x[:, 0] * z, z)
        wl = self._priors(c.width_priors_m, names)[:, 0]
        ll = self._priors(c.length_priors_m, names)[:, 0]
        psi, _ = self._heading.headings(ids, wl, ll)
        place = np.isfinite(psi) & both & np.isfinite(z)
        if not place.any():
            return dx
        near = placed_nearest_point(sl[place], sr[place], z[place], psi[place], wl[place], ll[place],
                                    max_mismatch_m=self._heading.config.max_mismatch_m)
        shift = near[:, 0] - 0.5 * (sl[place] + sr[place]) * z[place]
        # seen end on, which corners make the columns flips with a small heading error: fade the shift
        delta = np.abs(np.angle(np.exp(2j * (psi[place] - np.arctan(0.5 * (sl[place] + sr[place])))))) / 2
        shift *= np.clip(delta / self._heading.config.end_on_rad, 0.0, 1.0)
        dx[place] = np.where(np.isfinite(shift), shift, 0.0)
        return dx

    def _cue_labels(self, valid: NDArray) -> NDArray:
        """:func:`~frontal3d.pipeline.visibility.cue_labels` of ``valid``, each pattern of rows named once."""
        names = self._label_of
        out = []
        for row in valid.tolist():
            key = tuple(row)
            label = names.get(key)
            if label is None:
                label = names[key] = str(cue_labels(np.array([row], dtype=bool), self.model.rows)[0])
            out.append(label)
        labels = np.empty(len(out), dtype=object)
        labels[:] = out
        return labels

    def _edge_centre(self, x: NDArray, y: NDArray, valid: NDArray) -> tuple[NDArray, NDArray]:
        """A box cut at one side: its centre column from the visible edge and the width state.

        ``u = u_r − fx ŵ ŝ3 / 2`` (left side cut) or ``u_l + fx ŵ ŝ3 / 2`` (right side cut), at the
        track's predicted width and depth, replaces the edge row: the edge informs the lateral
        position only, not the depth (the edge's depth dependence through the half width is left
        out: a box cut by the border cannot tell an object moving aside from one coming nearer,
        and on the demo drive letting the edge move the depth costs the SDRE up to 3.7 pp per bin).
        """
        m = self.model
        r = m.rows
        if "ul" not in r:
            return y, valid
        iu, il, ir = r.index("u"), r.index("ul"), r.index("ur")
        edge = ~valid[:, iu] & (valid[:, il] | valid[:, ir])
        if not edge.any():
            return y, valid
        y, valid = y.copy(), valid.copy()
        half = 0.5 * m.fx_px * x[:, m.index["w_obj"]] * x[:, 1]
        y[:, iu] = np.where(edge, np.where(valid[:, ir], y[:, ir] - half, y[:, il] + half), y[:, iu])
        valid[:, iu] |= edge
        valid[:, il] &= ~edge
        valid[:, ir] &= ~edge
        return y, valid

    def _learn_width(self, x: NDArray, P: NDArray, y: NDArray, valid: NDArray) -> tuple[NDArray, NDArray]:
        """The width state learned from the box width where the contact and both sides are seen.

        There the width does not enter the filter's update (an oblique object's box is wider than
        the object: it would bias the depth), so the box width ``w`` at the estimated depth measures
        the apparent width, ``W = w / (fx s3)`` with variance ``(2 σ_u / (fx s3))² + W² σ²(s3) / s3²``,
        in one scalar Kalman update of the width state alone (its cross-covariances are the ones the
        frames without contact built; the depth is not updated from it).
        """
        m, c = self.model, self.config
        r = m.rows
        learn = valid[:, r.index("v")] & valid[:, r.index("u")]
        if not learn.any():
            return x, P
        iw = m.index["w_obj"]
        s3 = x[:, 1]
        with np.errstate(invalid="ignore", divide="ignore"):
            wm = y[:, r.index("w")] / (m.fx_px * s3)
            var = (2.0 * c.pixel_std_px[0] / (m.fx_px * s3)) ** 2 + wm**2 * P[:, 1, 1] / s3**2
        learn &= np.isfinite(wm) & (wm > 0) & np.isfinite(var) & (s3 > 0)
        if not learn.any():
            return x, P
        x, P = x.copy(), P.copy()
        i = np.flatnonzero(learn)
        S = P[i, iw, iw] + var[i]
        K = P[i, :, iw] / S[:, None]  # (k, n): the gain of H = e_w
        x[i] += K * (wm[i] - x[i, iw])[:, None]
        P[i] -= K[:, :, None] * P[i, iw, :][:, None, :]
        P[i] = 0.5 * (P[i] + np.swapaxes(P[i], -1, -2))
        return x, P

    @property
    def observation_columns(self) -> tuple[str, ...]:
        """Names of the columns of ``y`` the bank expects, in order (``u_px``, ``v_px``...: the rows)."""
        return tuple(f"{r}_px" for r in self.model.rows)

    #: Reasons a step fails, by code (0: none); the first that applies is reported.
    _REASONS = ("", "singular or non-finite innovation covariance", "non-finite estimate",
                "covariance lost positive definiteness", "inverse depth <= 0 (behind the camera)",
                "beyond max_depth_m = {max} m", "nearer than min_depth_m = {min} m")  # fmt: skip

    def _why(self, code: int) -> str:
        c = self.config
        return self._REASONS[int(code)].format(max=f"{c.max_depth_m:g}", min=f"{c.min_depth_m:g}")

    def _failure(self, x: NDArray, P: NDArray, res: StepResult | FilterStep | None = None) -> NDArray:
        """Per track, the code (index into ``_REASONS``) of the first check it fails, 0 if none.

        ``x``, ``P`` are the estimate and its covariance; ``res`` the filter step (its ``ok`` and
        the predicted state and covariance it stores), when there was one. One pass: the
        covariances of both are tested by one Cholesky of the two stacks together (each stack on
        its own only when that one finds a matrix that is not positive definite).
        """
        c = self.config
        n = x.shape[0]
        s3 = x[:, 1]
        inside = (s3 > 0) & (s3 > 1 / c.max_depth_m) & (s3 < 1 / c.min_depth_m)
        if res is not None and _every(res.ok) and _every(inside):
            # the usual frame: one test of every number and one Cholesky of every covariance
            Ps = np.concatenate([P, res.P])
            if (_every(np.isfinite(x)) and _every(np.isfinite(res.x)) and _every(np.isfinite(Ps))
                    and cholesky_diagonal(Ps) is not None):  # fmt: skip
                return np.zeros(n, dtype=np.int64)
        if res is None:
            finite = np.isfinite(x).all(axis=1)
            finite_P = np.isfinite(P).all(axis=(1, 2))
            pd = _positive_definite(P, finite_P)
        else:
            Ps = np.concatenate([P, res.P])
            finite = np.isfinite(x).all(axis=1) & np.isfinite(res.x).all(axis=1)
            finite_P = np.isfinite(Ps).all(axis=(1, 2))
            safe = Ps if finite_P.all() else np.where(finite_P[:, None, None], Ps, np.eye(Ps.shape[-1]))
            if cholesky_diagonal(safe) is not None:
                pd = finite_P[:n] & finite_P[n:]
            else:  # as the two stacks were tested on their own
                pd = _positive_definite(P, finite_P[:n]) & _positive_definite(res.P, finite_P[n:])
            finite_P = finite_P[:n] & finite_P[n:]
        fails = np.stack([
            np.zeros(n, dtype=bool) if res is None else ~res.ok,
            ~(finite & finite_P),
            ~pd,
            s3 <= 0,
            s3 < 1 / c.max_depth_m,
            s3 > 1 / c.min_depth_m,
        ])  # fmt: skip
        return np.where(fails.any(axis=0), fails.argmax(axis=0) + 1, 0)

    def _step(
        self, x: NDArray, P: NDArray, y: NDArray, u: NDArray, k: NDArray, P0: NDArray, valid: NDArray
    ) -> StepResult:
        """The registered filter's step on the valid rows, with the filtered estimate (one solve of ``S``)."""
        m, c = self.model, self.config
        uu = np.broadcast_to(u, x.shape[:-1] + (m.n_u,))
        model = m if _every(valid) else MaskedRows(m, valid)
        return REGISTERED_FILTERS[c.filter].step(
            model, x, P, masked_measurement(y, valid), uu, Q=self.Q, R=self.R, k=k, P0=P0,
            period=c.switch_period_frames, filtered=True,
        )

    def _scene_rows(self, u_px: NDArray) -> tuple[NDArray, NDArray]:
        """The scene horizon line's row (px) and its variance (px²) at columns ``u_px``."""
        a = np.stack([np.ones_like(u_px), u_px - self.model.cx_px], axis=-1)
        return a @ self.scene_line, np.einsum("ni,ij,nj->n", a, self.scene_line_P, a)

    def _scene_predict(self, frame_index: int) -> None:
        """The scene horizon line's random walk up to ``frame_index``: pitch and roll walk alike."""
        m, c = self.model, self.config
        steps = max(frame_index - self._scene_frame, 0) if self._scene_frame >= 0 else 0
        self._scene_frame = frame_index
        q = (c.pitch_walk_std_radps**2) * m.dt_s * steps
        self.scene_line_P = self.scene_line_P + np.diag([m.fy_px**2 * q, q])

    def _scene_anchor(self, rows: NDArray, u_px: NDArray) -> None:
        """Set the horizon state of ``rows`` to the scene line at their columns (conditioning on it)."""
        iv = self.model.index["v_h"]
        h, var = self._scene_rows(u_px)
        self.x[rows, iv] = h
        self.P[rows, iv, :] = 0.0
        self.P[rows, :, iv] = 0.0
        self.P[rows, iv, iv] = var

    def _scene_update(self, rows: NDArray, y: NDArray, class_names: list[str]) -> None:
        """Fuse this frame's horizon measurements of the observed tracks into the scene line.

        A track with the contact point ``(u, v)`` and box height ``b`` of a class of height prior
        ``(μ, σ)`` measures the horizon row at its column as ``v − (g / fy) b / μ`` (``g`` the
        ground plane's gain); its variance carries the pixel noise and the height prior, the latter
        times the number of frames the track has contributed (an object's height deviation is one
        draw, not one per frame). Measurements beyond 3σ of the prediction are left out (a clipped
        or occluded box).
        """
        m, c = self.model, self.config
        if rows.size == 0:
            return
        prior = np.array([c.height_priors_m.get(n.lower(), c.height_priors_m[FALLBACK_CLASS])
                          for n in class_names]).reshape(-1, 2)  # fmt: skip
        u, v, b = y[:, 0], y[:, 1], y[:, 2]
        k = m.vertical.gain_px_m / m.fy_px
        z = v - k * b / prior[:, 0]
        self._n_scene[rows] += 1
        n = self._n_scene[rows]
        sv, sb = c.pixel_std_px[1], c.pixel_std_px[2]
        var = sv**2 + (k * sb / prior[:, 0]) ** 2 + n * (k * b * prior[:, 1] / prior[:, 0] ** 2) ** 2
        pred, pvar = self._scene_rows(u)
        ok = np.isfinite(z) & (b > 0) & ((z - pred) ** 2 <= 9.0 * (var + pvar))
        if not ok.any():
            return
        a = np.stack([np.ones(int(ok.sum())), u[ok] - m.cx_px], axis=-1)
        w = 1.0 / var[ok]
        info = np.linalg.inv(self.scene_line_P) + (a.T * w) @ a
        P_new = np.linalg.inv(info)
        self.scene_line = P_new @ (np.linalg.solve(self.scene_line_P, self.scene_line) + (a.T * w) @ z[ok])
        self.scene_line_P = 0.5 * (P_new + P_new.T)

    def _open_loop(self, x: NDArray, P: NDArray, u: NDArray, k: NDArray, P0: NDArray) -> FilterStep:
        """The registered filter's open-loop step (a frame without a measurement)."""
        m, c = self.model, self.config
        uu = np.broadcast_to(u, x.shape[:-1] + (m.n_u,))
        predict = REGISTERED_FILTERS[c.filter].predict
        assert predict is not None  # every filter of the bank is a Riccati filter
        return predict(m, x, P, uu, Q=self.Q, k=k, P0=P0, period=c.switch_period_frames)

    def _advance_open_loop(self, rows: NDArray, u: NDArray, what: str) -> tuple[list[int], NDArray]:
        """One open-loop step of ``rows``: the ids whose prediction failed (not advanced), and ``ok``."""
        res = self._open_loop(self.x[rows], self.P[rows], u, self.k[rows], self.P0[rows])
        why = np.where(res.ok, self._failure(res.x, res.P), 2)
        failed: list[int] = []
        for r, code in zip(rows[why > 0], why[why > 0], strict=True):
            log.info("track %d ended: its open-loop prediction %s failed: %s",
                     self.ids[r], what, self._why(code))  # fmt: skip
            failed.append(int(self.ids[r]))
        ok = why == 0
        adv = rows[ok]
        self.x[adv], self.P[adv] = res.x[ok], res.P[ok]
        self.last_frame[adv] += 1
        self.k[adv] += 1
        return failed, ok

    def _catch_up(self, frame_index: int, u: NDArray) -> None:
        """Frames between two calls (none when called every frame): open-loop steps with ``u``."""
        behind = frame_index - self.last_frame - 1 > 0
        if not np.count_nonzero(behind):
            return
        rows = np.flatnonzero(behind)
        failed: list[int] = []
        while rows.size:
            f, ok = self._advance_open_loop(rows, u, "over a frame with no update call")
            failed += f
            rows = rows[ok]
            rows = rows[frame_index - self.last_frame[rows] - 1 > 0]
        if failed:
            self.n_ended += len(failed)
            self.remove(failed)

    def _coast(self, frame_index: int, u: NDArray) -> None:
        """Live tracks not observed in ``frame_index``: their open-loop step with this frame's input."""
        rows = np.flatnonzero(self.last_frame == frame_index - 1)
        if rows.size == 0:
            return
        failed, _ = self._advance_open_loop(rows, u, "over a frame without an observation")
        if failed:
            self.n_ended += len(failed)
            self.remove(failed)

    def _drop_stale(self, frame_index: int) -> None:
        """Drop tracks unobserved for longer than ``max_coast_s`` (re-initialised if they return)."""
        unseen_s = (frame_index - self.last_seen) * self.model.dt_s
        stale = unseen_s > self.config.max_coast_s + 1e-9
        if np.count_nonzero(stale):
            for t, s_ in zip(self.ids[stale], unseen_s[stale], strict=True):
                log.info("track %d dropped: unobserved for %.2f s (max_coast_s %g s)", t, s_,
                         self.config.max_coast_s)  # fmt: skip
            self.n_dropped += int(stale.sum())
            self.remove(self.ids[stale])

    def _append(self, ids: NDArray, x0: NDArray, P0: NDArray, frame_index: int) -> None:
        self.ids = np.concatenate([self.ids, ids])
        self.x = np.concatenate([self.x, x0])
        self.P = np.concatenate([self.P, P0])
        self.P0 = np.concatenate([self.P0, P0])
        self.k = np.concatenate([self.k, np.zeros(ids.size, dtype=np.int64)])
        self.last_frame = np.concatenate([self.last_frame, np.full(ids.size, frame_index - 1)])
        self.last_seen = np.concatenate([self.last_seen, np.full(ids.size, frame_index)])
        self._n_scene = np.concatenate([self._n_scene, np.zeros(ids.size, dtype=np.int64)])

    def remove(self, track_ids: ArrayLike) -> None:
        """Finalise ended tracks: drop their states."""
        keep = ~np.isin(self.ids, np.asarray(track_ids, dtype=np.int64))
        for name in ("ids", "x", "P", "P0", "k", "last_frame", "last_seen", "_n_scene"):
            setattr(self, name, getattr(self, name)[keep])
        if self._heading is not None:
            self._heading.remove(track_ids)

    # -- outputs ------------------------------------------------------------------------------
    def _estimates(
        self, ids: NDArray, x: NDArray, P: NDArray, u: NDArray, reinit: NDArray, cues: NDArray,
        x_offset_m: NDArray | None = None,
    ) -> TrackEstimates:
        m = self.model
        s1, s3 = x[:, 0], x[:, 1]
        z = 1.0 / s3
        xl = s1 * z if x_offset_m is None else s1 * z + x_offset_m
        # Delta method: z = 1/s3, x = s1/s3; the Jacobians (0, jz1) of z and (jx0, jx1) of x with
        # respect to (s1, s3), the quadratic forms written out over the 2x2 block of P.
        s3sq = s3**2
        jz1 = -1.0 / s3sq
        jx0, jx1 = 1.0 / s3, -s1 / s3sq
        P00, P01, P10, P11 = P[:, 0, 0], P[:, 0, 1], P[:, 1, 0], P[:, 1, 1]
        var_z = P11 / s3**4
        var_x = ((jx0 * P00 * jx0 + jx0 * P01 * jx1) + jx1 * P10 * jx0) + jx1 * P11 * jx1
        cov_zx = jz1 * P10 * jx0 + jz1 * P11 * jx1
        std_x = np.sqrt(np.maximum(var_x, 0))
        # 95 % intervals: z through the monotonic 1/s3, x by the delta method
        sd3 = np.sqrt(np.maximum(P11, 0))
        lo3, hi3 = s3 - Z95 * sd3, s3 + Z95 * sd3
        with np.errstate(divide="ignore"):
            z_lo, z_hi = 1.0 / hi3, np.where(lo3 > 0, 1.0 / np.where(lo3 > 0, lo3, 1.0), np.inf)
        iq3 = m.index["q3"]
        vz = x[:, iq3] - u[2]
        vx = x[:, m.index["q1"]] - u[0]
        # time to collision of a closing object in the host's lane
        var_vz = P[:, iq3, iq3]
        w = self.config.lane_half_width_m
        x_lo, x_hi = xl - Z95 * std_x, xl + Z95 * std_x
        in_lane = (x_lo <= w) & (x_hi >= -w)
        # closing: the 95 % interval of the closing speed excludes 0 (else z / -vz is unbounded)
        closing = (vz + Z95 * np.sqrt(np.maximum(var_vz, 0)) < 0) & in_lane
        if closing.any():
            cov_z_vz = -P[:, 1, iq3] / s3sq
            with np.errstate(divide="ignore", invalid="ignore"):
                ttc = np.where(closing, z / -vz, np.nan)
                var_ttc = var_z / vz**2 + z**2 * var_vz / vz**4 - 2.0 * z * cov_z_vz / vz**3
                sd_ttc = np.sqrt(np.maximum(var_ttc, 0))
                ttc_lo = np.where(closing, np.maximum(ttc - Z95 * sd_ttc, 0.0), np.nan)
                ttc_hi = np.where(closing, ttc + Z95 * sd_ttc, np.nan)
        else:
            ttc = np.full(ids.size, np.nan)
            ttc_lo, ttc_hi = ttc.copy(), ttc.copy()
        hgt = x[:, m.index["h_obj"]] if "h_obj" in m.index else np.full(ids.size, np.nan)
        return TrackEstimates(ids, z, xl, vz, vx, np.sqrt(np.maximum(var_z, 0)), std_x, reinit, hgt,
                              z_lo, z_hi, x_lo, x_hi, cov_zx, ttc, ttc_lo, ttc_hi, cues)  # fmt: skip

    def _geometry(
        self, ids: NDArray, y: NDArray, names: list[str], u: NDArray, valid: NDArray
    ) -> TrackEstimates:
        s1, s3, s3_var, h0, _ = self.invert(y, names, valid=valid)
        ok = np.isfinite(s3) & (s3 > 1 / self.config.max_depth_m) & (s3 < 1 / self.config.min_depth_m)
        ok &= np.isfinite(s1)
        ids, s1, s3, s3_var, h0, valid = ids[ok], s1[ok], s3[ok], s3_var[ok], h0[ok], valid[ok]
        n = ids.size
        x = np.zeros((n, self.model.n_x))
        x[:, 0], x[:, 1] = s1, s3
        x[:, self.model.index["q1"]] = np.nan + u[0]
        x[:, self.model.index["q3"]] = np.nan + u[2]
        P = np.zeros((n, self.model.n_x, self.model.n_x))
        P[:, 0, 0] = (self.config.pixel_std_px[0] / self.model.fx_px) ** 2
        P[:, 1, 1] = s3_var
        dx = self._lateral_offset(ids, x, y[ok], valid, [nm for nm, k in zip(names, ok, strict=True) if k])
        return self._estimates(ids, x, P, u, np.ones(n, dtype=bool), cue_labels(valid, self.model.rows), dx)
