"""The value types the framework passes between its stages.

:class:`ObservationBatch` (one frame's observations, what every observation source yields),
:class:`FrameResult` (one frame's estimates, what every output sink takes), the
:class:`ResultSink` protocol, :class:`RunSummary` (what a run did) and :class:`PipelineError`.

Frames and units: pixels of the image the observations come from; ``t_s`` in seconds on the
ego-motion's clock; estimates in the camera frame (x right, y down, z forward, m).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Literal, Protocol

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from frontal3d.errors import Frontal3dError, InputDataError
from frontal3d.models.planar import CUES, measurement_rows
from frontal3d.pipeline.estimation import TrackEstimates
from frontal3d.pipeline.visibility import HIDDEN_BOTTOM, truncated_labels, valid_rows
from frontal3d.validation import readonly_copy

__all__ = ["Status", "PipelineError", "ObservationBatch", "FrameResult", "ResultSink", "RunSummary"]

log = logging.getLogger(__name__)

#: The intervals, covariance and time to collision of a :class:`FrameResult` (NaN when not given).
_OPTIONAL_COLUMNS = ("z_lo_m", "z_hi_m", "x_lo_m", "x_hi_m", "cov_zx_m2", "ttc_s", "ttc_lo_s", "ttc_hi_s")

Status = Literal["completed", "stopped", "interrupted", "failed"]


class PipelineError(Frontal3dError, RuntimeError):
    """The producer (perception) stage failed; the outputs hold every frame estimated before.

    Attributes
    ----------
    summary : RunSummary
        What was estimated and written before the failure.
    """

    def __init__(self, message: str, summary: RunSummary) -> None:
        super().__init__(message)
        self.summary = summary


# ====================================================================== value types
@dataclass(frozen=True, eq=False)
class ObservationBatch:
    """The observations of one frame: a checked struct of arrays over ``N`` tracks.

    Parameters
    ----------
    frame_index : int
        Frame index (increasing from batch to batch; gaps get open-loop predictions).
    t_s : float
        Frame time (s), on the ego-motion's clock.
    track_ids : array_like of int, shape (N,)
        Unique ids of the tracks observed in this frame.
    class_names : sequence of str, length N
        Class of each track (``"car"``, ``"van"``, ``"truck"``...: selects the height prior).
    contact_uv_px : array_like, shape (N, 2)
        Ground-contact point ``(u, v)`` of each track, bottom centre of its box (px), undistorted
        when the camera has lens distortion (:func:`~frontal3d.pipeline.observations.observation_batch`).
    box_height_px : array_like, shape (N,)
        Box height (px), the height cue (undistorted likewise); NaN leaves the track out of this
        frame's update when the estimator uses the height cue.
    box_xyxy : array_like, shape (N, 4), optional
        Boxes (px) as measured in the recorded frame, for drawing and matching.
    ended_track_ids : array_like of int, shape (M,), optional
        Tracks that ended at or before this frame (not among ``track_ids``); their estimator state
        is dropped after this frame's update.
    image_bgr : numpy.ndarray of uint8, shape (H, W, 3), optional
        The frame image, only when an annotated video is written (kept by reference, not copied).
    sources : sequence of str, length N, optional
        Where each box came from (``"detector"``, ``"tracker"``, ``"oracle"``...).
    confirmed : array_like of bool, shape (N,), optional
        Which tracks the tracker has confirmed; ``False`` marks a tentative track reported before
        its confirmation (``tentative_min_score``). Default: all confirmed.
    scores : array_like, shape (N,), optional
        Confidence of each track's box, 0..1: the score of the detection that last updated the
        track (the tracker's), or the one a file of 2-D tracks gives; NaN where unknown (the
        default: all unknown).
    edges_px : array_like, shape (N, 4), optional
        The box's side columns and rows ``[u_left, v_top, u_right, v_bottom]`` in the undistorted
        image (px), for the width and edge cues; default from ``box_xyxy`` (NaN without it).
    visibility : array_like of int, shape (N,), optional
        Visibility flags of each box (:func:`frontal3d.pipeline.visibility.box_visibility`: cut by
        the image border, bottom hidden by a nearer box), which decide the valid cues
        (:meth:`cue_validity`). Default 0: every cue valid.

    Raises
    ------
    InputDataError
        On inconsistent lengths, duplicate ids, ended ids among the observed ones, or a
        non-finite contact point.
    """

    frame_index: int
    t_s: float
    track_ids: NDArray[np.int64]
    class_names: tuple[str, ...]
    contact_uv_px: NDArray[np.float64]
    box_height_px: NDArray[np.float64]
    box_xyxy: NDArray[np.float64] | None = None
    ended_track_ids: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, np.int64))
    image_bgr: NDArray[np.uint8] | None = None
    sources: tuple[str, ...] | None = None
    confirmed: NDArray[np.bool_] | None = None
    scores: NDArray[np.float64] | None = None
    edges_px: NDArray[np.float64] | None = None
    visibility: NDArray[np.uint8] | None = None

    def __post_init__(self) -> None:
        ids = np.asarray(self.track_ids)
        if ids.size and not np.issubdtype(ids.dtype, np.integer):
            if not np.all(np.isfinite(ids)) or not np.all(ids == np.round(ids)):
                raise InputDataError(f"track_ids: expected integers, got {ids.tolist()!r:.120}")
        ids = readonly_copy(ids, np.int64, (-1,))
        n = ids.size
        names = tuple(str(c) for c in self.class_names)
        uv = np.asarray(self.contact_uv_px, dtype=np.float64)
        if uv.size == 0:
            uv = uv.reshape(0, 2)
        h = np.asarray(self.box_height_px, dtype=np.float64).reshape(-1)
        if uv.shape != (n, 2) or h.shape != (n,) or len(names) != n:
            raise InputDataError(
                f"ObservationBatch (frame {self.frame_index}): expected one row per track: "
                f"{n} track_ids, {len(names)} class_names, contact_uv_px of shape {uv.shape} "
                f"(expected ({n}, 2)), box_height_px of shape {h.shape} (expected ({n},))"
            )
        if np.unique(ids).size != n:
            raise InputDataError(
                f"ObservationBatch (frame {self.frame_index}): track_ids must be unique, got "
                f"{ids.tolist()}"
            )
        if not np.all(np.isfinite(uv)):
            k = int(np.flatnonzero(~np.isfinite(uv).all(axis=1))[0])
            raise InputDataError(
                f"ObservationBatch (frame {self.frame_index}): contact_uv_px of track "
                f"{int(ids[k])} is not finite: {uv[k].tolist()}"
            )
        if not (isinstance(self.t_s, int | float | np.floating | np.integer) and math.isfinite(self.t_s)):
            raise InputDataError(f"ObservationBatch: t_s must be a finite number of s, got {self.t_s!r}")
        ended = readonly_copy(self.ended_track_ids, np.int64, (-1,))
        both = np.intersect1d(ended, ids)
        if both.size:
            raise InputDataError(
                f"ObservationBatch (frame {self.frame_index}): tracks {both.tolist()} are both "
                "observed and ended"
            )
        object.__setattr__(self, "frame_index", int(self.frame_index))
        object.__setattr__(self, "t_s", float(self.t_s))
        object.__setattr__(self, "track_ids", ids)
        object.__setattr__(self, "class_names", names)
        object.__setattr__(self, "contact_uv_px", readonly_copy(uv, np.float64))
        object.__setattr__(self, "box_height_px", readonly_copy(h, np.float64))
        object.__setattr__(self, "ended_track_ids", ended)
        if self.box_xyxy is not None:
            b = np.asarray(self.box_xyxy, dtype=np.float64)
            if b.size == 0:
                b = b.reshape(0, 4)
            if b.shape != (n, 4):
                raise InputDataError(
                    f"ObservationBatch (frame {self.frame_index}): box_xyxy of shape {b.shape}, "
                    f"expected ({n}, 4)"
                )
            object.__setattr__(self, "box_xyxy", readonly_copy(b, np.float64))
        if self.sources is not None:
            src = tuple(str(s) for s in self.sources)
            if len(src) != n:
                raise InputDataError(
                    f"ObservationBatch (frame {self.frame_index}): {len(src)} sources for {n} tracks"
                )
            object.__setattr__(self, "sources", src)
        conf = np.ones(n, dtype=bool) if self.confirmed is None else np.asarray(self.confirmed)
        if conf.shape != (n,) or conf.dtype != bool:
            raise InputDataError(
                f"ObservationBatch (frame {self.frame_index}): confirmed must be {n} booleans, got "
                f"{conf.dtype} of shape {conf.shape}"
            )
        object.__setattr__(self, "confirmed", readonly_copy(conf, bool))
        sc = np.full(n, np.nan) if self.scores is None else np.asarray(self.scores, np.float64).reshape(-1)
        if sc.shape != (n,):
            raise InputDataError(
                f"ObservationBatch (frame {self.frame_index}): {sc.size} scores for {n} tracks"
            )
        object.__setattr__(self, "scores", readonly_copy(sc, np.float64))
        if self.edges_px is None:
            e = (self.box_xyxy if self.box_xyxy is not None else np.full((n, 4), np.nan))
        else:
            e = np.asarray(self.edges_px, dtype=np.float64)
            if e.size == 0:
                e = e.reshape(0, 4)
        if e.shape != (n, 4):
            raise InputDataError(
                f"ObservationBatch (frame {self.frame_index}): edges_px of shape {e.shape}, expected ({n}, 4)"
            )
        object.__setattr__(self, "edges_px", readonly_copy(e, np.float64))
        vis = np.zeros(n, np.uint8) if self.visibility is None else np.asarray(self.visibility)
        flags_ok = np.issubdtype(vis.dtype, np.integer) and bool(((vis >= 0) & (vis < 32)).all())
        if vis.shape != (n,) or not flags_ok:
            raise InputDataError(
                f"ObservationBatch (frame {self.frame_index}): visibility must be {n} flags 0..31, got "
                f"{vis.dtype} of shape {vis.shape}"
            )
        object.__setattr__(self, "visibility", readonly_copy(vis, np.uint8))
        if self.image_bgr is not None:
            img = self.image_bgr
            if not (isinstance(img, np.ndarray) and img.ndim == 3 and img.shape[2] == 3
                    and img.dtype == np.uint8):  # fmt: skip
                raise InputDataError(
                    f"ObservationBatch (frame {self.frame_index}): image_bgr must be a uint8 "
                    f"(H, W, 3) array, got {getattr(img, 'shape', type(img).__name__)}"
                )

    def __len__(self) -> int:
        return int(self.track_ids.size)

    def measurements(self, cues: Sequence[str]) -> NDArray[np.float64]:
        """The measurement rows of the planar car model with these ``cues``, one column each.

        ``u`` the contact column, ``v`` the contact row, ``h`` the box height, ``vt`` the top row
        ``v − h``, ``w`` the box width, ``ul``/``ur`` the side columns (undistorted, px); the
        columns of :func:`frontal3d.models.planar.measurement_rows`, whether valid or not
        (:meth:`cue_validity` says which).

        Parameters
        ----------
        cues : sequence of {"contact", "height", "width"}
            ``model.cues`` of the estimator bank.

        Returns
        -------
        numpy.ndarray, shape (N, len(measurement_rows(cues)))
        """
        rows = self._rows(cues)
        e = self.edges_px
        u, v, h = self.contact_uv_px[:, 0], self.contact_uv_px[:, 1], self.box_height_px
        vals = {"u": u, "v": v, "h": h, "vt": v - h, "w": e[:, 2] - e[:, 0], "ul": e[:, 0], "ur": e[:, 2]}
        return np.stack([vals[r] for r in rows], axis=1).reshape(len(self), len(rows))

    def cue_validity(self, cues: Sequence[str]) -> NDArray[np.bool_]:
        """Which columns of :meth:`measurements` each observation shows (from :attr:`visibility`).

        Returns
        -------
        numpy.ndarray of bool, shape (N, len(measurement_rows(cues)))
        """
        return valid_rows(self.visibility, self._rows(cues))

    @staticmethod
    def _rows(cues: Sequence[str]) -> tuple[str, ...]:
        bad = [c for c in cues if c not in CUES]
        if bad:
            raise InputDataError(f"cues: expected names of {CUES}, got {list(cues)!r}")
        return measurement_rows(tuple(cues))


@dataclass(frozen=True, eq=False)
class FrameResult:
    """The estimates of one frame, one row per estimated track (struct of arrays over ``K``).

    Attributes
    ----------
    batch : ObservationBatch
        The observations the estimates come from (image, boxes, ended tracks).
    filter : str
        Estimator name (``EstimatorConfig.filter``).
    track_ids : numpy.ndarray of int, shape (K,)
    class_names : tuple of str, length K
    rows : numpy.ndarray of int, shape (K,)
        Row of each estimate in ``batch`` (``batch.track_ids[rows] == track_ids``).
    u_px, v_px : numpy.ndarray, shape (K,)
        Observed contact point (px).
    z_long_m, x_lat_m : numpy.ndarray, shape (K,)
        Longitudinal and lateral distance of the contact point (m, camera frame), finite.
    vz_mps, vx_mps : numpy.ndarray, shape (K,)
        Object velocity relative to the camera (m/s, camera frame); NaN when the estimator has
        none (``"geometry"``).
    std_z_m, std_x_m : numpy.ndarray, shape (K,)
        One-sigma uncertainties (m); NaN when unknown.
    reinit : numpy.ndarray of bool, shape (K,)
        The track's estimator was (re)initialised in this frame.
    z_lo_m, z_hi_m, x_lo_m, x_hi_m : numpy.ndarray, shape (K,)
        95 % intervals of ``z_long_m`` and ``x_lat_m`` (m; ``z_hi_m`` may be ``inf``: not bounded
        above); NaN when unknown. See :class:`~frontal3d.pipeline.estimation.TrackEstimates`.
    cov_zx_m2 : numpy.ndarray, shape (K,)
        Covariance of ``z`` and ``x`` (m²); NaN when unknown.
    ttc_s, ttc_lo_s, ttc_hi_s : numpy.ndarray, shape (K,)
        Time to collision of a closing object in the host's lane and its 95 % interval (s); NaN
        for the others.
    confirmed : numpy.ndarray of bool, shape (K,)
        The track is confirmed (``False``: a tentative track reported early); default all true.
    cues : numpy.ndarray of str, shape (K,)
        The cues that entered each estimate (``"contact+height"``, ``"top+width"``,
        ``"contact+height+edge"``...; :func:`frontal3d.pipeline.visibility.cue_labels`); default empty.
    occluded : numpy.ndarray of bool, shape (K,)
        The box's bottom is hidden by a nearer box (no contact cue).
    truncated : numpy.ndarray of str, shape (K,)
        The image borders that cut the box (``"bottom"``, ``"left+bottom"``...; empty: none).
    """

    batch: ObservationBatch
    filter: str
    track_ids: NDArray[np.int64]
    class_names: tuple[str, ...]
    rows: NDArray[np.int64]
    u_px: NDArray[np.float64]
    v_px: NDArray[np.float64]
    z_long_m: NDArray[np.float64]
    x_lat_m: NDArray[np.float64]
    vz_mps: NDArray[np.float64]
    vx_mps: NDArray[np.float64]
    std_z_m: NDArray[np.float64]
    std_x_m: NDArray[np.float64]
    reinit: NDArray[np.bool_]
    z_lo_m: NDArray[np.float64] | None = None
    z_hi_m: NDArray[np.float64] | None = None
    x_lo_m: NDArray[np.float64] | None = None
    x_hi_m: NDArray[np.float64] | None = None
    cov_zx_m2: NDArray[np.float64] | None = None
    ttc_s: NDArray[np.float64] | None = None
    ttc_lo_s: NDArray[np.float64] | None = None
    ttc_hi_s: NDArray[np.float64] | None = None
    confirmed: NDArray[np.bool_] | None = None
    cues: NDArray[np.object_] | None = None
    occluded: NDArray[np.bool_] | None = None
    truncated: NDArray[np.object_] | None = None

    def __post_init__(self) -> None:
        k = int(np.asarray(self.track_ids).size)
        for name in _OPTIONAL_COLUMNS:
            if getattr(self, name) is None:
                object.__setattr__(self, name, np.full(k, np.nan))
        if self.confirmed is None:
            object.__setattr__(self, "confirmed", np.ones(k, dtype=bool))
        for name in ("cues", "truncated"):
            if getattr(self, name) is None:
                object.__setattr__(self, name, np.full(k, "", dtype=object))
        if self.occluded is None:
            object.__setattr__(self, "occluded", np.zeros(k, dtype=bool))

    @property
    def frame_index(self) -> int:
        """Frame index of the batch."""
        return self.batch.frame_index

    @property
    def t_s(self) -> float:
        """Frame time (s)."""
        return self.batch.t_s

    def __len__(self) -> int:
        return int(self.track_ids.size)

    def columns(self) -> dict[str, NDArray]:
        """The rows as columns, those of ``tracks.csv`` (NaN marks a missing value).

        ``frame, t_s, track_id, class, u_px, v_px, z_long_m, x_lat_m, vz_mps, vx_mps, std_z_m,
        std_x_m, z_lo_m, z_hi_m, x_lo_m, x_hi_m, ttc_s, ttc_lo_s, ttc_hi_s, filter, confirmed,
        box_x1_px, box_y1_px, box_x2_px, box_y2_px, score``: the box is the batch's ``box_xyxy``
        as recorded (px; NaN when the batch has none), the score its ``scores``;
        ``cues, occluded, truncated``.
        """
        k = len(self)
        b = self.batch
        box = b.box_xyxy[self.rows] if b.box_xyxy is not None else np.full((k, 4), np.nan)
        return {
            "frame": np.full(k, self.frame_index, dtype=np.int64),
            "t_s": np.full(k, self.t_s, dtype=np.float64),
            "track_id": self.track_ids.astype(np.int64),
            "class": np.array(self.class_names, dtype=object),
            "u_px": self.u_px,
            "v_px": self.v_px,
            "z_long_m": self.z_long_m,
            "x_lat_m": self.x_lat_m,
            "vz_mps": self.vz_mps,
            "vx_mps": self.vx_mps,
            "std_z_m": self.std_z_m,
            "std_x_m": self.std_x_m,
            "z_lo_m": self.z_lo_m,
            "z_hi_m": self.z_hi_m,
            "x_lo_m": self.x_lo_m,
            "x_hi_m": self.x_hi_m,
            "ttc_s": self.ttc_s,
            "ttc_lo_s": self.ttc_lo_s,
            "ttc_hi_s": self.ttc_hi_s,
            "filter": np.full(k, self.filter, dtype=object),
            "confirmed": np.asarray(self.confirmed, dtype=bool),
            "box_x1_px": box[:, 0],
            "box_y1_px": box[:, 1],
            "box_x2_px": box[:, 2],
            "box_y2_px": box[:, 3],
            "score": np.asarray(b.scores, dtype=np.float64)[self.rows],
            "cues": np.asarray(self.cues, dtype=object),
            "occluded": np.asarray(self.occluded, dtype=bool),
            "truncated": np.asarray(self.truncated, dtype=object),
        }

    def to_dataframe(self) -> pd.DataFrame:
        """The rows as a :class:`pandas.DataFrame` (:meth:`columns`)."""
        return pd.DataFrame(self.columns())

    @classmethod
    def from_estimates(cls, batch: ObservationBatch, est: TrackEstimates, filter_name: str) -> FrameResult:
        """Align the bank's estimates with the batch rows; drop estimates with non-finite z or x."""
        pos = {int(t): i for i, t in enumerate(batch.track_ids)}
        ids = np.asarray(est.track_ids, dtype=np.int64)
        rows = np.array([pos[int(t)] for t in ids], dtype=np.int64)
        z = np.asarray(est.z_long_m, dtype=np.float64)
        x = np.asarray(est.x_lat_m, dtype=np.float64)
        ok = np.isfinite(z) & np.isfinite(x)
        if not ok.all():
            log.warning("frame %d: %d estimate(s) with non-finite distance left out (tracks %s)",
                        batch.frame_index, int((~ok).sum()), ids[~ok].tolist())
        r = rows[ok]
        return cls(
            batch=batch,
            filter=filter_name,
            track_ids=ids[ok],
            class_names=tuple(batch.class_names[i] for i in r),
            rows=r,
            u_px=batch.contact_uv_px[r, 0],
            v_px=batch.contact_uv_px[r, 1],
            z_long_m=z[ok],
            x_lat_m=x[ok],
            vz_mps=np.asarray(est.vz_mps, dtype=np.float64)[ok],
            vx_mps=np.asarray(est.vx_mps, dtype=np.float64)[ok],
            std_z_m=np.asarray(est.std_z_m, dtype=np.float64)[ok],
            std_x_m=np.asarray(est.std_x_m, dtype=np.float64)[ok],
            reinit=np.asarray(est.reinit, dtype=bool)[ok],
            **{name: np.asarray(getattr(est, name), dtype=np.float64)[ok] for name in _OPTIONAL_COLUMNS},
            confirmed=np.asarray(batch.confirmed, dtype=bool)[r],
            cues=np.asarray(est.cues, dtype=object)[ok],
            occluded=(np.asarray(batch.visibility)[r] & HIDDEN_BOTTOM) > 0,
            truncated=truncated_labels(np.asarray(batch.visibility)[r]),
        )


class ResultSink(Protocol):
    """Anything the estimation stage hands results to (CSV, Parquet, MP4, plots)."""

    def write(self, result: FrameResult) -> None:
        """Take the estimates of one frame (called once per frame, in frame order)."""
        ...

    def close(self) -> None:
        """Finish the output; called exactly once, also after an interruption or an error."""
        ...


@dataclass(frozen=True)
class RunSummary:
    """What one :func:`run_pipeline` call did.

    Attributes
    ----------
    status : {"completed", "stopped", "interrupted", "failed"}
        Source exhausted; ``stop_event`` set; Ctrl-C / KeyboardInterrupt; the producer failed
        (then :class:`PipelineError` carries this summary).
    n_frames : int
        Frames estimated and handed to the sinks.
    last_frame_index : int or None
        Index of the last such frame.
    n_rows : int
        Estimates (rows) written.
    n_tracks : int
        Distinct track ids among the rows.
    wall_s : float
        Wall time from the producer's start to the end of the last frame (s), sinks' close not
        included.
    fps : float
        ``n_frames / wall_s``.
    estimator_s : float
        Time spent in ``bank.update`` and ``bank.remove`` (s).
    n_object_steps : int
        Sum over frames of the tracks passed to ``bank.update``.
    sink_s : float
        Time spent in the sinks' ``write`` (s).
    close_s : float
        Time spent closing the sinks (Parquet, plots, MP4 trailer) (s).
    producer_wait_s : float
        Time the estimation stage waited for the producer (s).
    max_live_tracks : int
        Largest number of estimator states held at once.
    thread_joined : bool
        The producer thread had ended when :func:`run_pipeline` returned.
    error : str or None
        The producer's error, if any (then :class:`PipelineError` is raised with this summary).
    detection_latency_frames : float or None
        Median frames between a detector frame and the frame its detections were applied to
        (asynchronous detection, :func:`~frontal3d.pipeline.run.run_source`); None otherwise.
    n_reinit : int
        Tracks the bank re-initialised after a failed filter step.
    n_dropped : int
        Tracks the bank dropped after ``max_coast_s`` without an observation.
    n_detector_frames : int or None
        Frames the detector ran on (its detections applied to the tracker); None when the boxes
        came from elsewhere (``tracks``) or the run did not go through
        :func:`~frontal3d.pipeline.run.run_source`.
    n_frames_with_detections : int or None
        Of those, the frames with at least one detection.
    warnings : tuple of str
        What the run found suspicious: no track, or detections in under 5 % of the detector frames
        (:func:`~frontal3d.pipeline.diagnostics.perception_warnings`, also logged as warnings).
    """

    status: Status
    n_frames: int
    last_frame_index: int | None
    n_rows: int
    n_tracks: int
    wall_s: float
    fps: float
    estimator_s: float
    n_object_steps: int
    sink_s: float
    close_s: float
    producer_wait_s: float
    max_live_tracks: int
    thread_joined: bool
    error: str | None = None
    detection_latency_frames: float | None = None
    n_reinit: int = 0
    n_dropped: int = 0
    n_detector_frames: int | None = None
    n_frames_with_detections: int | None = None
    warnings: tuple[str, ...] = ()

    @property
    def estimator_us_per_object_step(self) -> float:
        """Mean estimator cost per object and frame (µs); NaN without object steps."""
        return 1e6 * self.estimator_s / self.n_object_steps if self.n_object_steps else math.nan


