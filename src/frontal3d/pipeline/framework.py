"""The concurrent framework: frames -> observations -> batched estimation -> outputs.

Two stages joined by one bounded :class:`queue.Queue` (paper §V, "a main thread responsible for
producing observations"; Remarks 16-17):

* the **producer** thread iterates an observation source -- the perception front end
  (:func:`perception_observations`: decode a frame, run the detector every ``n`` frames and
  Median-flow in between) or any external iterator of :class:`ObservationBatch` (KITTI oracle
  boxes, :func:`kitti_oracle_observations`; a synthetic drive) -- and puts one batch per frame
  into the queue;
* the **estimation** stage runs in the calling thread: it holds the
  :class:`~frontal3d.pipeline.estimation.TrackEstimatorBank`, steps every track of a frame in one
  batched call with the ego-motion input of that frame's time (``EgoMotion.at(t_s)``), finalises
  the tracks the batch reports as ended (``bank.remove``) and hands a :class:`FrameResult` to each
  sink (CSV, Parquet, MP4, plots: :mod:`frontal3d.pipeline.outputs`).

Where the paper starts one thread per object, the bank steps all objects in one vectorised call:
the cost of a frame grows with the number of objects, the number of threads does not.

Shutdown. :func:`run_pipeline` ends when the source is exhausted, when ``stop_event`` is set, on
Ctrl-C, or on an exception in either stage. In every case it stops the producer (an internal stop
event it checks before each frame and while waiting on the full queue), drains the queue, joins
the thread and closes every sink, so the CSV holds exactly the frames estimated so far and the MP4
is closed playable. A first Ctrl-C while :func:`run_pipeline` runs in the main thread finishes the
frame being estimated and stops (status ``"interrupted"``); a second one raises
:class:`KeyboardInterrupt` in the estimation stage at once, which ends the run the same way (a
KeyboardInterrupt raised by a callback too); only one arriving while the sinks close aborts that.
Batches already queued but not yet estimated at a stop are discarded; batches queued before a
producer error are estimated first, then :class:`PipelineError` is raised.

Frames and units: pixels of the image the observations come from; ``t_s`` in seconds on the
ego-motion's clock; estimates in the camera frame (x right, y down, z forward, m).
"""

from __future__ import annotations

import logging
import math
import queue
import signal
import threading
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from types import FrameType
from typing import TYPE_CHECKING, Any, Literal, Protocol

import numpy as np
from numpy.typing import NDArray

from frontal3d.camera import CameraIntrinsics
from frontal3d.egomotion import EgoMotion
from frontal3d.errors import CalibrationError, Frontal3dError, InputDataError
from frontal3d.io.video import Frame
from frontal3d.models.observation import GroundPlane, VerticalModel
from frontal3d.pipeline.estimation import EstimatorConfig, TrackEstimates, TrackEstimatorBank
from frontal3d.validation import readonly_copy

if TYPE_CHECKING:
    from frontal3d.io.camera_file import CameraFile
    from frontal3d.io.kitti import KittiSequence
    from frontal3d.perception.tracking import MultiObjectTracker

__all__ = [
    "ObservationBatch",
    "FrameResult",
    "ResultSink",
    "RunSummary",
    "PipelineError",
    "Status",
    "run_pipeline",
    "make_bank",
    "ego_input",
    "perception_observations",
    "kitti_oracle_observations",
    "read_calib_json",
    "OpenedSource",
    "open_source",
    "resolve_ego",
    "run_source",
    "is_kitti_sequence_dir",
    "describe_vertical",
]

log = logging.getLogger(__name__)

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
        Ground-contact point ``(u, v)`` of each track, bottom centre of its box (px).
    box_height_px : array_like, shape (N,)
        Box height (px), the height cue; NaN leaves the track out of this frame's update when the
        estimator uses the height cue.
    box_xyxy : array_like, shape (N, 4), optional
        Boxes (px), only for drawing.
    ended_track_ids : array_like of int, shape (M,), optional
        Tracks that ended at or before this frame (not among ``track_ids``); their estimator state
        is dropped after this frame's update.
    image_bgr : numpy.ndarray of uint8, shape (H, W, 3), optional
        The frame image, only when an annotated video is written (kept by reference, not copied).
    sources : sequence of str, length N, optional
        Where each box came from (``"detector"``, ``"tracker"``, ``"oracle"``...).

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
        """Observation rows ``[u_px, v_px?, h_px?]`` in the order the estimator's ``cues`` ask.

        Parameters
        ----------
        cues : sequence of {"contact", "height"}
            ``model.cues`` of the estimator bank.

        Returns
        -------
        numpy.ndarray, shape (N, 1 + len(cues))
        """
        cols = [self.contact_uv_px[:, 0]]
        if "contact" in cues:
            cols.append(self.contact_uv_px[:, 1])
        if "height" in cues:
            cols.append(self.box_height_px)
        return np.stack(cols, axis=1)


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
        (asynchronous detection, :func:`run_source`); None otherwise.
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

    @property
    def estimator_us_per_object_step(self) -> float:
        """Mean estimator cost per object and frame (µs); NaN without object steps."""
        return 1e6 * self.estimator_s / self.n_object_steps if self.n_object_steps else math.nan


# ====================================================================== helpers
def ego_input(ego: EgoMotion, t_s: float) -> NDArray[np.float64]:
    """The estimator input ``u = [v_cam (m/s), omega_cam (rad/s), 1]`` at time ``t_s`` (s).

    Zero-order hold: the ego-motion sample whose interval contains ``t_s`` (the motion from this
    frame to the next one for pose-derived samples), camera frame.

    Returns
    -------
    numpy.ndarray, shape (7,)
    """
    v, w = ego.at(t_s)
    return np.concatenate([np.asarray(v, float).reshape(3), np.asarray(w, float).reshape(3), [1.0]])


def make_bank(
    intrinsics: CameraIntrinsics,
    *,
    dt_s: float,
    camera_height_m: float = 1.65,
    pitch_rad: float = 0.0,
    config: EstimatorConfig | None = None,
    vertical: VerticalModel | None = None,
) -> TrackEstimatorBank:
    """An estimator bank on the pinhole ground plane of a camera (or another contact-row model).

    Parameters
    ----------
    intrinsics : CameraIntrinsics
        Of the image the observations come from (px).
    dt_s : float, keyword-only
        Nominal frame interval (s).
    camera_height_m : float, default 1.65, keyword-only
        Height of the optical centre above the road (m).
    pitch_rad : float, default 0, keyword-only
        Camera pitch, positive looking down (rad).
    config : EstimatorConfig, optional, keyword-only
        Filter and noise settings (default :class:`EstimatorConfig`).
    vertical : VerticalModel, optional, keyword-only
        The contact-row model (e.g. :meth:`OpenedSource.vertical_model`); when given,
        ``camera_height_m`` and ``pitch_rad`` are not used.

    Returns
    -------
    TrackEstimatorBank
    """
    if not (math.isfinite(dt_s) and dt_s > 0):
        raise InputDataError(f"dt_s: expected a positive frame interval in s, got {dt_s!r}")
    if vertical is None:
        vertical = GroundPlane(
            fy_px=intrinsics.fy, cy_px=intrinsics.cy, camera_height_m=camera_height_m, pitch_rad=pitch_rad
        )
    return TrackEstimatorBank(
        fx_px=intrinsics.fx, fy_px=intrinsics.fy, cx_px=intrinsics.cx, vertical=vertical,
        dt_s=dt_s, config=config,
    )  # fmt: skip


# ====================================================================== the two stages
class _End:
    """Queue sentinel: the producer is done (``error`` set when it failed)."""

    def __init__(self, error: BaseException | None = None, at_frame: int | None = None) -> None:
        self.error = error
        self.at_frame = at_frame


@dataclass
class _ProducerState:
    error: BaseException | None = None
    error_after_frame: int | None = None
    n_put: int = 0


def _put(q: queue.Queue, item: object, stop: threading.Event, poll_s: float) -> bool:
    """Put ``item``, waiting while the queue is full; give up (False) once ``stop`` is set."""
    while not stop.is_set():
        try:
            q.put(item, timeout=poll_s)
            return True
        except queue.Full:
            continue
    return False


def _produce(
    source: Iterable[ObservationBatch],
    q: queue.Queue,
    stop: threading.Event,
    state: _ProducerState,
    poll_s: float,
) -> None:
    last: int | None = None
    it: Iterator[ObservationBatch] | None = None
    try:
        it = iter(source)
        while not stop.is_set():
            try:
                batch = next(it)
            except StopIteration:
                break
            if not isinstance(batch, ObservationBatch):
                raise InputDataError(
                    f"observation source: expected ObservationBatch items, got {type(batch).__name__}"
                )
            if last is not None and batch.frame_index <= last:
                raise InputDataError(
                    f"observation source: frame_index must increase, got {batch.frame_index} after {last}"
                )
            if not _put(q, batch, stop, poll_s):
                break
            last = batch.frame_index
            state.n_put += 1
    except BaseException as exc:  # noqa: BLE001 - handed to the estimation stage, re-raised there
        state.error, state.error_after_frame = exc, last
    finally:
        close = getattr(it, "close", None)
        if callable(close):
            try:
                close()  # a generator's finally: releases a VideoCapture
            except Exception as exc:  # noqa: BLE001
                log.warning("observation source did not close cleanly: %s", exc)
        end = _End(state.error, last)
        if stop.is_set():
            try:
                q.put_nowait(end)
            except queue.Full:
                pass
        else:
            _put(q, end, stop, poll_s)


class _SigintFlag:
    """While active in the main thread: the first Ctrl-C sets a flag, the next one raises."""

    def __init__(self, enabled: bool) -> None:
        self.hit = threading.Event()
        self._old: Any = None
        self._installed = False
        self._enabled = enabled

    def __enter__(self) -> _SigintFlag:
        if self._enabled and threading.current_thread() is threading.main_thread():
            try:
                self._old = signal.signal(signal.SIGINT, self._handle)
                self._installed = True
            except ValueError:  # not the main interpreter
                self._installed = False
        return self

    def _handle(self, signum: int, frame: FrameType | None) -> None:
        if self.hit.is_set():
            raise KeyboardInterrupt
        self.hit.set()
        log.warning("interrupt: finishing the current frame and closing the outputs "
                    "(press Ctrl-C again to abort at once)")

    def __exit__(self, *exc: object) -> None:
        if self._installed:
            signal.signal(signal.SIGINT, self._old)
            self._installed = False


def run_pipeline(
    source: Iterable[ObservationBatch],
    *,
    bank: TrackEstimatorBank,
    ego: EgoMotion,
    sinks: Sequence[ResultSink] = (),
    queue_size: int = 8,
    stop_event: threading.Event | None = None,
    progress: Callable[[FrameResult], None] | None = None,
    handle_sigint: bool = True,
    poll_s: float = 0.05,
    join_timeout_s: float = 30.0,
) -> RunSummary:
    """Run the producer thread over ``source`` and estimate every frame in the calling thread.

    Parameters
    ----------
    source : iterable of ObservationBatch
        One batch per frame, frame indices increasing: :func:`perception_observations`,
        :func:`kitti_oracle_observations` or any external iterator. It is iterated (and closed, if
        it has ``close``) in the producer thread only.
    bank : TrackEstimatorBank, keyword-only
        The estimation stage; stepped once per frame with all the frame's tracks.
    ego : EgoMotion, keyword-only
        Camera twist; the frame at ``t_s`` uses ``ego.at(t_s)`` (camera frame).
    sinks : sequence of ResultSink, keyword-only
        Outputs; each gets every :class:`FrameResult` in order and is closed exactly once.
    queue_size : int, default 8, keyword-only
        Capacity of the queue between the stages (batches; each may hold a frame image).
    stop_event : threading.Event, optional, keyword-only
        Set it (from any thread) to stop after the frame being estimated (status ``"stopped"``).
    progress : callable, optional, keyword-only
        Called with each :class:`FrameResult` after the sinks wrote it.
    handle_sigint : bool, default True, keyword-only
        In the main thread, turn the first Ctrl-C into a clean stop (status ``"interrupted"``).
    poll_s : float, default 0.05, keyword-only
        How often a waiting stage checks the stop events (s).
    join_timeout_s : float, default 30, keyword-only
        How long to wait for the producer to finish its current item at shutdown (s).

    Returns
    -------
    RunSummary

    Raises
    ------
    PipelineError
        When the producer failed (the original exception is its ``__cause__``); every batch it
        produced before was estimated and written, the sinks are closed.
    Exception
        An error of the estimation stage or of a sink, after the same clean shutdown.
    KeyboardInterrupt
        On a second Ctrl-C, or a KeyboardInterrupt raised while closing; outputs closed as far
        as possible.
    """
    if int(queue_size) != queue_size or queue_size < 1:
        raise InputDataError(f"queue_size: expected an integer >= 1, got {queue_size!r}")
    q: queue.Queue = queue.Queue(maxsize=int(queue_size))
    halt = threading.Event()
    state = _ProducerState()
    thread = threading.Thread(
        target=_produce, args=(source, q, halt, state, poll_s), name="frontal3d-producer", daemon=True
    )
    ext_stop = stop_event if stop_event is not None else threading.Event()
    filter_name = bank.config.filter
    cues = bank.model.cues

    status: Status = "completed"
    n_frames = n_rows = n_steps = max_live = 0
    last_frame: int | None = None
    seen: set[int] = set()
    est_s = sink_s = wait_s = 0.0
    failure: BaseException | None = None
    producer_end: _End | None = None
    t0 = time.perf_counter()
    t_last = t0
    with _SigintFlag(handle_sigint) as sigint:
        try:
            thread.start()
            while True:
                if ext_stop.is_set():
                    status = "stopped"
                    break
                if sigint.hit.is_set():
                    status = "interrupted"
                    break
                tw = time.perf_counter()
                try:
                    item = q.get(timeout=poll_s)
                except queue.Empty:
                    wait_s += time.perf_counter() - tw
                    if not thread.is_alive() and q.empty():
                        break
                    continue
                wait_s += time.perf_counter() - tw
                if isinstance(item, _End):
                    producer_end = item
                    break
                batch: ObservationBatch = item
                te = time.perf_counter()
                u = ego_input(ego, batch.t_s)
                est = bank.update(batch.frame_index, batch.track_ids, batch.measurements(cues),
                                  list(batch.class_names), u)  # fmt: skip
                max_live = max(max_live, len(bank))
                if batch.ended_track_ids.size:
                    bank.remove(batch.ended_track_ids)
                est_s += time.perf_counter() - te
                n_steps += len(batch)
                result = FrameResult.from_estimates(batch, est, filter_name)
                ts = time.perf_counter()
                for sink in sinks:
                    sink.write(result)
                sink_s += time.perf_counter() - ts
                n_frames += 1
                n_rows += len(result)
                seen.update(int(t) for t in result.track_ids)
                last_frame = batch.frame_index
                t_last = time.perf_counter()
                if progress is not None:
                    progress(result)
        except KeyboardInterrupt:
            status = "interrupted"
        except BaseException as exc:  # noqa: BLE001 - re-raised after the clean shutdown
            failure = exc
        finally:
            halt.set()
            _drain(q)
            thread.join(timeout=join_timeout_s)
            if thread.is_alive():
                log.warning("producer thread still busy after %.1f s; left as a daemon", join_timeout_s)
            tc = time.perf_counter()
            close_error = _close_all(sinks)
            close_s = time.perf_counter() - tc
        if producer_end is None and state.error is not None and failure is None and status == "completed":
            producer_end = _End(state.error, state.error_after_frame)
    wall = t_last - t0
    perr = producer_end.error if producer_end is not None else None
    if perr is not None:
        status = "failed"
    summary = RunSummary(
        status=status,
        n_frames=n_frames,
        last_frame_index=last_frame,
        n_rows=n_rows,
        n_tracks=len(seen),
        wall_s=wall,
        fps=n_frames / wall if wall > 0 else math.nan,
        estimator_s=est_s,
        n_object_steps=n_steps,
        sink_s=sink_s,
        close_s=close_s,
        producer_wait_s=wait_s,
        max_live_tracks=max_live,
        thread_joined=not thread.is_alive(),
        error=None if perr is None else f"{type(perr).__name__}: {perr}",
    )
    if failure is not None:
        raise failure
    if close_error is not None:
        raise close_error
    if perr is not None:
        after = producer_end.at_frame if producer_end is not None else None
        where = "before the first frame" if after is None else f"after frame {after}"
        raise PipelineError(
            f"the observation stage failed {where}: {type(perr).__name__}: {perr}; outputs hold the "
            f"{n_frames} frame(s) estimated before"
            + ("" if last_frame is None else f" (up to frame {last_frame})"),
            summary,
        ) from perr
    return summary


def _drain(q: queue.Queue) -> None:
    while True:
        try:
            q.get_nowait()
        except queue.Empty:
            return


def _close_all(sinks: Sequence[ResultSink]) -> BaseException | None:
    first: BaseException | None = None
    for sink in sinks:
        try:
            sink.close()
        except Exception as exc:  # noqa: BLE001 - close the others, report the first
            log.error("closing %s failed: %s", type(sink).__name__, exc)
            first = first or exc
    return first


# ====================================================================== observation sources
def perception_observations(
    frames: Iterable[Frame],
    tracker: MultiObjectTracker,
    *,
    keep_images: bool = False,
    include_tentative: bool = False,
    bottom_margin_px: float = 2.0,
    detect_ahead: bool = False,
) -> Iterator[ObservationBatch]:
    """The perception front end: frames -> 2-D tracks -> observation batches.

    Parameters
    ----------
    frames : iterable of frontal3d.io.video.Frame
        Decoded frames (a reader of :mod:`frontal3d.io.video`); ``frame.index`` becomes the
        batch's ``frame_index``.
    tracker : MultiObjectTracker
        Detector every ``detect_every`` frames, Median-flow in between.
    keep_images : bool, default False, keyword-only
        Put the frame image into each batch (needed for the annotated video).
    include_tentative : bool, default False, keyword-only
        Also observe tracks that are not confirmed yet (default: confirmed tracks only).
    bottom_margin_px : float, default 2, keyword-only
        A box whose bottom is this close to the image's lower border has no visible ground contact;
        it is left out of that frame (the estimator predicts it open loop).
    detect_ahead : bool, default False, keyword-only
        Run the tracker's detector in a worker thread on the detector frames ahead of the
        tracking (:func:`frontal3d.perception.lookahead.detections_ahead`) and hand each frame's
        detections to the tracker with it: the same tracks as the tracker running its detector
        itself, with the detector overlapping decoding and Median-flow. Needs a tracker with a
        detector and no update yet.

    Yields
    ------
    ObservationBatch
        One per frame; ``sources`` are the tracker's (``"detector"`` or ``"tracker"``);
        ``ended_track_ids`` are the tracker's
        (:attr:`~frontal3d.perception.tracking.TrackStates.ended_track_ids`: an id reported ended
        never comes back; a track that may still be re-identified is not ended yet).
    """
    feed: Iterator[tuple[Frame, Any]]
    if detect_ahead:
        from frontal3d.perception.lookahead import detections_ahead

        if tracker.detector is None:
            raise InputDataError("detect_ahead: the tracker has no detector to run ahead")
        feed = detections_ahead(frames, tracker.detector, detect_every=tracker.detect_every)
    else:
        feed = ((f, None) for f in frames)  # a generator, to be closed alike
    try:
        for frame, dets in feed:
            if detect_ahead and (dets is not None) != tracker.is_detector_frame():
                raise InputDataError(
                    f"detect_ahead: frame {frame.index} is {'' if dets is not None else 'not '}a detector "
                    "frame ahead but the tracker's schedule says otherwise (a tracker updated before?)"
                )
            if detect_ahead:
                st = tracker.update(frame.image_bgr, frame.index, frame.t_s, detections=dets)
            else:
                st = tracker.update(frame.image_bgr, frame.index, frame.t_s)
            h_img = frame.image_bgr.shape[0]
            keep = st.box_xyxy[:, 3] < h_img - bottom_margin_px
            if not include_tentative:
                keep = keep & st.confirmed
            boxes = st.box_xyxy[keep]
            names = st.class_names
            yield ObservationBatch(
                frame_index=frame.index,
                t_s=frame.t_s,
                track_ids=st.track_id[keep],
                class_names=tuple(names.get(int(c), "vehicle") for c in st.class_id[keep]),
                contact_uv_px=st.contact_uv_px[keep],
                box_height_px=boxes[:, 3] - boxes[:, 1],
                box_xyxy=boxes,
                ended_track_ids=st.ended_track_ids,
                image_bgr=frame.image_bgr if keep_images else None,
                sources=tuple(str(s) for s in st.source[keep]),
            )
    finally:
        feed.close()  # a detector thread ahead ends with it


def kitti_oracle_observations(
    seq: KittiSequence,
    *,
    classes: Iterable[str] | None = ("Car", "Van", "Truck"),
    max_frames: int | None = None,
    keep_images: bool = False,
    bottom_margin_px: float = 2.0,
) -> Iterator[ObservationBatch]:
    """Observation batches from KITTI label boxes (an oracle detector and tracker).

    Boxes are the label 2-D boxes moved to the sequence's camera
    (:func:`frontal3d.io.kitti.ground_truth`, ``box2d_*`` columns), contact point their bottom
    centre; a track ends after the last frame it is labelled in. Boxes whose bottom touches the
    lower image border are left out (no visible ground contact).

    Parameters
    ----------
    seq : KittiSequence
        With labels.
    classes : iterable of str or None, keyword-only
        Label types to use (None: all but DontCare).
    max_frames : int, optional, keyword-only
        Only the first frames.
    keep_images : bool, default False, keyword-only
        Load each frame image into its batch (for the annotated video).
    bottom_margin_px : float, default 2, keyword-only

    Yields
    ------
    ObservationBatch
        One per frame, ``t_s`` from the sequence's timestamps, ``sources`` ``"oracle"``.
    """
    from frontal3d.io.kitti import BOX2D_XYXY_COLUMNS, ground_truth

    n = seq.n_frames if max_frames is None else min(seq.n_frames, int(max_frames))
    gt = ground_truth(seq, classes=classes, frames=range(n))
    last = gt.groupby("track_id")["frame"].max()
    ends_at: dict[int, list[int]] = {}
    for tid, f in last.items():
        ends_at.setdefault(int(f) + 1, []).append(int(tid))
    by_frame = {int(f): g for f, g in gt.groupby("frame")}
    h_img = seq.image_size[1]
    for k in range(n):
        g = by_frame.get(k)
        if g is None:
            ids = np.zeros(0, np.int64)
            boxes = np.zeros((0, 4))
            names: tuple[str, ...] = ()
        else:
            boxes = g[list(BOX2D_XYXY_COLUMNS)].to_numpy(np.float64)
            ok = boxes[:, 3] < h_img - bottom_margin_px
            boxes = boxes[ok]
            ids = g["track_id"].to_numpy(np.int64)[ok]
            names = tuple(str(t).lower() for t in g["type"].to_numpy()[ok])
        yield ObservationBatch(
            frame_index=k,
            t_s=float(seq.timestamps_s[k]),
            track_ids=ids,
            class_names=names,
            contact_uv_px=np.stack([0.5 * (boxes[:, 0] + boxes[:, 2]), boxes[:, 3]], axis=1),
            box_height_px=boxes[:, 3] - boxes[:, 1],
            box_xyxy=boxes,
            ended_track_ids=np.array(sorted(ends_at.get(k, [])), dtype=np.int64),
            image_bgr=seq.image(k) if keep_images else None,
            sources=("oracle",) * ids.size,
        )


# ====================================================================== calibration file
def read_calib_json(path: str | Path) -> dict[str, Any]:
    """The intrinsics and mounting of a camera file, as a dict of floats.

    A thin view of :func:`frontal3d.calibration.load_camera_file` (the one reader; both formats:
    a ``frontal3d calibrate`` file or a plain intrinsics JSON such as
    ``{"fx": 721.5, "fy": 721.5, "cx": 609.6, "cy": 172.9, "camera_height_m": 1.65}``).

    Returns
    -------
    dict
        ``fx, fy, cx, cy`` (px) and those of ``width_px, height_px`` (px), ``camera_height_m`` (m),
        ``pitch_rad`` (rad, positive down) and ``fps`` the file gives, as floats.

    Raises
    ------
    InputDataError
        Missing file.
    CalibrationError
        Malformed JSON, missing or non-numeric intrinsics.
    """
    from frontal3d.io.camera_file import load_camera_file

    cam = load_camera_file(path)
    out: dict[str, Any] = {"fx": cam.fx_px, "fy": cam.fy_px, "cx": cam.cx_px, "cy": cam.cy_px}
    for key in ("width_px", "height_px", "camera_height_m", "pitch_rad", "fps"):
        val = getattr(cam, key)
        if val is not None:
            out[key] = float(val)
    return out


# ====================================================================== sources of the run command
SourceKind = Literal["kitti", "video", "images"]


@dataclass(frozen=True, eq=False)
class OpenedSource:
    """A frame source resolved for a run: frames, their times, the camera.

    Frames are read by the readers of :mod:`frontal3d.io.video` (undecodable frames are skipped
    with a warning and keep their index and time).

    Attributes
    ----------
    kind : {"kitti", "video", "images"}
    path : pathlib.Path
    intrinsics : CameraIntrinsics
        Of the frames as decoded (px).
    t_s : numpy.ndarray, shape (n_frames,)
        Nominal frame times (s): KITTI or folder timestamps, else ``k / fps``.
    dt_s : float
        Nominal frame interval (s): the median of the time steps.
    camera_height_m, pitch_rad : float or None
        From the camera file (``--calib``), when it gives them.
    kitti : KittiSequence or None
        The sequence, for a KITTI source.
    camera : int or None
        KITTI camera.
    fps : float or None
        Frame rate imposed on the frames (``--fps``): a video's frame ``k`` is then at ``k / fps``
        instead of the container's time; an image folder's rate.
    camera_file : frontal3d.calibration.CameraFile or None
        The ``--calib`` file (a ``frontal3d calibrate`` calibration or plain intrinsics).
    """

    kind: SourceKind
    path: Path
    intrinsics: CameraIntrinsics
    t_s: NDArray[np.float64]
    dt_s: float
    camera_height_m: float | None = None
    pitch_rad: float | None = None
    kitti: KittiSequence | None = None
    camera: int | None = None
    fps: float | None = None
    camera_file: CameraFile | None = None

    def vertical_model(
        self,
        kind: Literal["ground_plane", "fitted"] = "ground_plane",
        *,
        camera_height_m: float | None = None,
    ) -> VerticalModel:
        """The contact-row model of a run on this source.

        Parameters
        ----------
        kind : {"ground_plane", "fitted"}, default "ground_plane"
            The pinhole ground plane -- with the camera file's pitch when it gives one, level
            otherwise -- or the double exponential fitted by ``frontal3d calibrate`` (needs such a
            file).
        camera_height_m : float, optional, keyword-only
            Overrides the file's camera height (default: the file's, else 1.65 m). With a
            ``frontal3d calibrate`` file it must agree with the height the pitch was fitted for.

        Raises
        ------
        CalibrationError
            ``"fitted"`` without a fitted model; a camera height that disagrees with a calibration.
        """
        cam = self.camera_file
        if camera_height_m is not None and not (math.isfinite(camera_height_m) and camera_height_m > 0):
            raise InputDataError(f"camera_height_m: expected a positive height in m, got {camera_height_m!r}")
        if (cam is not None and cam.kind == "calibration" and camera_height_m is not None
                and abs(camera_height_m - float(cam.camera_height_m or 0.0)) > 1e-9):  # fmt: skip
            raise CalibrationError(
                f"--camera-height {camera_height_m} m disagrees with the calibration's "
                f"{cam.camera_height_m} m ({cam.path}): its pitch was fitted for that height; leave "
                "--camera-height out, or calibrate again with it"
            )
        height = camera_height_m if camera_height_m is not None else (self.camera_height_m or 1.65)
        if kind not in ("ground_plane", "fitted"):
            raise InputDataError(f"vertical: expected 'ground_plane' or 'fitted', got {kind!r}")
        if cam is None:
            if kind == "fitted":
                raise CalibrationError(
                    "--vertical fitted needs --calib FILE written by `frontal3d calibrate`"
                )
            return GroundPlane(fy_px=self.intrinsics.fy, cy_px=self.intrinsics.cy, camera_height_m=height,
                               pitch_rad=self.pitch_rad or 0.0)  # fmt: skip
        return cam.vertical_model(kind, intrinsics=self.intrinsics, camera_height_m=height)

    @property
    def n_frames(self) -> int:
        """Frames the source announces (a video may end earlier than its container says)."""
        return int(self.t_s.size)

    def frames(self, *, max_frames: int | None = None) -> Iterator[Frame]:
        """A fresh iterator over the decoded frames (:class:`frontal3d.io.video.Frame`, BGR)."""
        from frontal3d.io.video import ImageFolderReader, KittiSequenceReader, VideoFileReader

        if self.kind == "kitti":
            return iter(KittiSequenceReader(self.path, camera=self.camera or 3, max_frames=max_frames))
        if self.kind == "images":
            return iter(ImageFolderReader(self.path, fps=self.fps, max_frames=max_frames))
        reader = VideoFileReader(self.path, max_frames=max_frames)
        if self.fps is None:
            return iter(reader)
        rate = self.fps
        return (Frame(index=f.index, t_s=f.index / rate, image_bgr=f.image_bgr) for f in reader)


def describe_vertical(model: VerticalModel) -> str:
    """One line naming a contact-row model and its parameters (for run summaries)."""
    from frontal3d.models.observation import DoubleExponential

    if isinstance(model, GroundPlane):
        return (f"ground plane, H {model.camera_height_m:g} m, pitch {math.degrees(model.pitch_rad):+.3f}° "
                f"(horizon row {float(model.horizon_row_px):.2f} px)")  # fmt: skip
    if isinstance(model, DoubleExponential):
        return (f"double exponential a1={model.a1:.4g} b1={model.b1:.4g} a2={model.a2:.4g} "
                f"b2={model.b2:.4g} c0={model.c0:.4g}")  # fmt: skip
    return type(model).__name__


def is_kitti_sequence_dir(path: str | Path) -> bool:
    """Whether ``path`` looks like a KITTI tracking sequence folder (``calib/`` and ``image_0C/``)."""
    p = Path(path)
    return p.is_dir() and (p / "calib").is_dir() and any((p / f"image_0{c}").is_dir() for c in range(4))


def open_source(
    path: str | Path,
    *,
    calib: str | Path | None = None,
    fps: float | None = None,
    camera: int | None = None,
) -> OpenedSource:
    """Resolve a ``frontal3d run`` source: a KITTI sequence folder, a video file or an image folder.

    Parameters
    ----------
    path : path
        KITTI sequence folder (intrinsics from its ``calib/``, times from its ``raw_*_meta``
        timestamps), a video file, or a folder of images (natural sort order).
    calib : path, optional, keyword-only
        Camera file (:func:`frontal3d.calibration.load_camera_file`: a ``frontal3d calibrate``
        JSON or a plain intrinsics JSON); required for a video or an image folder. For a KITTI
        folder the intrinsics come from the sequence, and the file -- which must be for the same
        intrinsics -- gives the camera height, pitch and fitted contact-row model.
    fps : float, optional, keyword-only
        Frame rate of a video (default the container's times) or an image folder (default the
        JSON's ``fps``, else a ``timestamps.txt`` beside the images).
    camera : int, optional, keyword-only
        KITTI camera 0..3; default the first of 3, 2, 0, 1 with images.

    Returns
    -------
    OpenedSource

    Raises
    ------
    InputDataError
        A missing source, an unreadable video, no frame timing for an image folder.
    CalibrationError
        No ``calib`` for a video or an image folder, a malformed one, an image size that does
        not match it, or (KITTI) a file for other intrinsics.
    """
    from frontal3d.io.camera_file import load_camera_file
    from frontal3d.io.video import ImageFolderReader, VideoFileReader

    p = Path(path)
    if not p.exists():
        raise InputDataError(f"source not found: {str(p)!r}")
    if fps is not None and not (math.isfinite(fps) and fps > 0):
        raise InputDataError(f"fps: expected a positive frame rate, got {fps!r}")
    if is_kitti_sequence_dir(p):
        from frontal3d.io.kitti import KittiSequence

        if camera is None:
            camera = next(c for c in (3, 2, 0, 1) if (p / f"image_0{c}").is_dir())
        seq = KittiSequence.open(p, camera=camera)
        t = np.asarray(seq.timestamps_s, dtype=np.float64)
        dt = float(np.median(np.diff(t))) if t.size > 1 else 0.1
        cam = None
        if calib is not None:
            cam = load_camera_file(calib)
            cam.check_intrinsics(seq.intrinsics)
        return OpenedSource("kitti", p, seq.intrinsics, t, dt, kitti=seq, camera=camera,
                            camera_height_m=None if cam is None else cam.camera_height_m,
                            pitch_rad=None if cam is None else cam.pitch_rad, camera_file=cam)  # fmt: skip
    kind: SourceKind = "images" if p.is_dir() else "video"
    if calib is None:
        raise CalibrationError(
            f"{str(p)!r} is a {'folder of images' if kind == 'images' else 'video'}, not a KITTI "
            "sequence: pass --calib FILE, a JSON with the intrinsics, e.g. "
            '{"fx": 721.5, "fy": 721.5, "cx": 609.6, "cy": 172.9}'
        )
    cam = load_camera_file(calib)
    rate: float | None
    if kind == "images":
        rate = fps if fps is not None else cam.fps
        images = ImageFolderReader(p, fps=rate)
        t = np.asarray(images.times_s, dtype=np.float64)
        first = next(iter(images), None)
    else:
        video = VideoFileReader(p)
        rate = fps
        nominal = fps if fps is not None else video.fps
        if nominal is None:
            raise InputDataError(f"{str(p)!r}: the video gives no frame rate; pass --fps")
        t = np.arange(video.n_frames or 0, dtype=np.float64) / nominal
        first = next(iter(video), None)
    if first is None:
        raise InputDataError(f"{str(p)!r}: no decodable frame")
    intr = cam.intrinsics(first.image_bgr.shape[1], first.image_bgr.shape[0])
    dt = float(np.median(np.diff(t))) if t.size > 1 else (1.0 / rate if rate else 0.1)
    return OpenedSource(kind, p, intr, t, dt, cam.camera_height_m, cam.pitch_rad, None, None, rate,
                        camera_file=cam)  # fmt: skip


def resolve_ego(
    source: OpenedSource,
    *,
    twist_csv: str | Path | None = None,
    kitti_poses: str | Path | None = None,
    no_ego: bool = False,
) -> tuple[EgoMotion, str | None]:
    """The camera ego-motion of a run, and a warning to show (or None).

    At most one of ``twist_csv`` (:func:`~frontal3d.egomotion.read_twist_csv`), ``kitti_poses``
    (a pose file in the KITTI odometry format, one pose per frame, differentiated at the frame
    times; for a KITTI source, camera-0 poses moved to its camera) and ``no_ego``. By default a
    KITTI source uses its ORB-SLAM3 poses; any other source, or ``no_ego``, runs without
    ego-motion, with a warning that the object-velocity states then carry the relative motion.
    """
    from frontal3d.egomotion import (
        from_kitti_sequence,
        from_poses,
        none_egomotion,
        read_pose_file,
        read_twist_csv,
    )

    if sum((twist_csv is not None, kitti_poses is not None, bool(no_ego))) > 1:
        raise InputDataError("give at most one of --ego, --ego-kitti-poses and --no-ego")
    relative = ("without ego-motion the object-velocity states carry the relative motion "
                "(object minus camera) and the camera's rotation is not compensated")  # fmt: skip
    t0 = float(source.t_s[0]) if source.n_frames else 0.0
    if no_ego:
        return none_egomotion([t0]), f"--no-ego: {relative}"
    if twist_csv is not None:
        ego = read_twist_csv(twist_csv)
        if not source.n_frames:
            return ego, None
        t_first, t_last = float(source.t_s[0]), float(source.t_s[-1])
        tol = 1e-6
        if float(ego.t_s[0]) > t_first + tol:
            raise InputDataError(
                f"{twist_csv}: ego-motion starts at {float(ego.t_s[0]):.3f} s, after the first frame at "
                f"{t_first:.3f} s; it must start at or before the first frame"
            )
        if float(ego.t_s[-1]) < t_last - tol:
            return ego, (f"{twist_csv}: ego-motion ends at {float(ego.t_s[-1]):.3f} s, before the last "
                         f"frame at {t_last:.3f} s; the last twist is held after it")  # fmt: skip
        return ego, None
    if kitti_poses is not None:
        T = read_pose_file(kitti_poses)
        n = min(T.shape[0], source.n_frames)
        if n < 2:
            raise InputDataError(f"{kitti_poses}: need at least 2 poses matching frames, got {n}")
        ego = from_poses(T[:n], source.t_s[:n], source=f"poses:{Path(kitti_poses).name}")
        if source.kitti is not None:
            ego = ego.to_camera(-source.kitti.calib.translation_m(source.kitti.camera))
        note = None
        if T.shape[0] != source.n_frames:
            note = (f"{kitti_poses}: {T.shape[0]} poses for {source.n_frames} frames; the last twist is "
                    "held after the last pose")  # fmt: skip
        return ego, note
    if source.kitti is not None and source.kitti.pose_path is not None:
        return from_kitti_sequence(source.kitti), None
    return none_egomotion([t0]), f"no ego-motion given (--ego, --ego-kitti-poses): {relative}"


def run_source(
    source: OpenedSource,
    *,
    ego: EgoMotion,
    out_dir: str | Path,
    config: EstimatorConfig | None = None,
    detect_every: int = 5,
    detect_mode: Literal["sync", "ahead", "async"] = "ahead",
    detect_latency_frames: int | None = None,
    camera_height_m: float | None = None,
    vertical: Literal["ground_plane", "fitted"] = "ground_plane",
    max_frames: int | None = None,
    video: bool = True,
    plots: bool = True,
    parquet: bool = True,
    queue_size: int = 8,
    detector: Any = None,
    stop_event: threading.Event | None = None,
    progress: Callable[[FrameResult], None] | None = None,
    handle_sigint: bool = True,
) -> tuple[RunSummary, Any]:
    """Detector + Median-flow front end, batched estimation and the standard outputs on a source.

    Parameters
    ----------
    source : OpenedSource
        From :func:`open_source`.
    ego : EgoMotion, keyword-only
        From :func:`resolve_ego`.
    out_dir : path, keyword-only
        Output folder (:func:`frontal3d.pipeline.outputs.make_output_sinks`).
    config : EstimatorConfig, optional, keyword-only
        Estimator (default switched SDRE).
    detect_every : int, default 5, keyword-only
        The detector runs every ``detect_every`` frames; Median-flow in between.
    detect_mode : {"ahead", "async", "sync"}, default "ahead", keyword-only
        ``"ahead"``: the detector runs in its own thread on the detector frames ahead of the
        tracking and its detections are applied on their own frame (:func:`perception_observations`
        ``detect_ahead``): the results of ``"sync"``, faster. ``"async"``: it runs in its own
        thread and its detections are applied a few frames later
        (:class:`~frontal3d.perception.tracking.MultiObjectTracker` ``detect_mode="async"``; what a
        live camera would need; less accurate). ``"sync"``: inside the producer, on its frame.
    detect_latency_frames : int, optional, keyword-only
        ``"async"`` only: apply each call's detections exactly this many frames after its frame
        (reproducible); default as soon as they are ready.
    camera_height_m : float, optional, keyword-only
        Default: the camera file's, else 1.65 m.
    vertical : {"ground_plane", "fitted"}, default "ground_plane", keyword-only
        Contact-row model (:meth:`OpenedSource.vertical_model`): the pinhole ground plane with the
        camera file's pitch (level without one), or the double exponential of a
        ``frontal3d calibrate`` file.
    max_frames : int, optional, keyword-only
    video, plots, parquet : bool, keyword-only
        Which outputs besides ``tracks.csv``.
    queue_size : int, default 8, keyword-only
    detector : Detector, optional, keyword-only
        Default :class:`~frontal3d.perception.detectors.ssd_mobilenet.SsdMobilenetDetector`.
    stop_event, progress, handle_sigint : keyword-only
        As :func:`run_pipeline`.

    Returns
    -------
    (RunSummary, frontal3d.pipeline.outputs.OutputPaths)

    Raises
    ------
    PipelineError
        When decoding, detection or tracking failed (outputs hold the frames estimated before).
    """
    from frontal3d.perception.tracking import MultiObjectTracker
    from frontal3d.pipeline.outputs import make_output_sinks

    if max_frames is not None and (int(max_frames) != max_frames or max_frames < 1):
        raise InputDataError(f"max_frames: expected an integer >= 1, got {max_frames!r}")
    model = source.vertical_model(vertical, camera_height_m=camera_height_m)
    if detector is None:
        from frontal3d.perception.detectors.ssd_mobilenet import SsdMobilenetDetector

        detector = SsdMobilenetDetector()
    bank = make_bank(source.intrinsics, dt_s=source.dt_s, config=config, vertical=model)
    if detect_mode not in ("sync", "ahead", "async"):
        raise InputDataError(f"detect_mode: expected 'ahead', 'async' or 'sync', got {detect_mode!r}")
    tracker = MultiObjectTracker(detector, detect_every=detect_every,
                                 detect_mode="async" if detect_mode == "async" else "sync",
                                 detect_latency_frames=detect_latency_frames)  # fmt: skip
    sinks, paths = make_output_sinks(out_dir, video_fps=1.0 / source.dt_s if video else None,
                                     parquet=parquet, plots=plots)  # fmt: skip
    try:
        obs = perception_observations(source.frames(max_frames=max_frames), tracker, keep_images=video,
                                      detect_ahead=detect_mode == "ahead")  # fmt: skip
    except BaseException:
        for s in sinks:
            s.close()
        tracker.close()
        raise
    try:
        summary = run_pipeline(obs, bank=bank, ego=ego, sinks=sinks, queue_size=queue_size,
                               stop_event=stop_event, progress=progress,
                               handle_sigint=handle_sigint)  # fmt: skip
    except PipelineError as exc:
        exc.summary = _with_latency(exc.summary, tracker)
        raise
    finally:
        tracker.close()
    return _with_latency(summary, tracker), paths


def _with_latency(summary: RunSummary, tracker: MultiObjectTracker) -> RunSummary:
    lat = tracker.detection_latencies_frames
    return replace(summary, detection_latency_frames=float(np.median(lat)) if lat else None)
