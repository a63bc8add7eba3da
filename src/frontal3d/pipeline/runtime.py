"""The concurrent framework: a producer thread, a bounded queue, the estimation stage.

Two stages joined by one bounded :class:`queue.Queue` (paper §V, "a main thread responsible for
producing observations"; Remarks 16-17):

* the **producer** thread iterates an observation source -- the perception front end
  (:func:`~frontal3d.pipeline.observations.perception_observations`: decode a frame, run the
  detector every ``n`` frames and Median-flow in between), tracked boxes from elsewhere
  (:func:`~frontal3d.pipeline.observations.tracked_box_observations`: a user's tracker, or
  ground-truth label boxes) or any iterator of :class:`ObservationBatch` (a synthetic drive) --
  and puts one batch per frame into the queue;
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
"""

from __future__ import annotations

import logging
import math
import queue
import signal
import threading
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass
from types import FrameType
from typing import Any

from frontal3d.egomotion import EgoMotion
from frontal3d.errors import InputDataError
from frontal3d.pipeline.ego import ego_input
from frontal3d.pipeline.estimation import TrackEstimatorBank
from frontal3d.pipeline.types import (
    FrameResult,
    ObservationBatch,
    PipelineError,
    ResultSink,
    RunSummary,
    Status,
)

__all__ = ["run_pipeline"]

log = logging.getLogger(__name__)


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
        One batch per frame, frame indices increasing:
        :func:`~frontal3d.pipeline.observations.perception_observations`,
        :func:`~frontal3d.pipeline.observations.tracked_box_observations` or any external
        iterator. It is iterated (and closed, if it has ``close``) in the producer thread only.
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
                                  list(batch.class_names), u, batch.cue_validity(cues))  # fmt: skip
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
        n_reinit=int(getattr(bank, "n_reinit", 0)),
        n_dropped=int(getattr(bank, "n_dropped", 0)),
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


