"""Detection ahead of tracking: the detector runs in a worker thread on frames not tracked yet.

For a recorded source (a file, an image folder, a KITTI sequence) the frames a tracker will need
detections for are known in advance. :func:`detections_ahead` reads the frames up to
``detect_every`` ahead of its consumer and starts the detector on each detector frame as soon as
it is read, so that while the consumer tracks frames ``k+1 .. k+n-1`` the detector works on frame
``k+n``. The detections reach the consumer *with their own frame*: the tracker applies them there,
exactly as if it had run the detector itself (:meth:`MultiObjectTracker.update` with
``detections=``), so the results equal the synchronous run's, frame for frame, while the detector
(``cv2.dnn`` releases the GIL) overlaps with decoding and Median-flow.

With an adaptive schedule (:meth:`MultiObjectTracker.detection_due`: the tracker also asks for
detections on frames between, e.g. to confirm a new track at once) the frames of the grid are
still detected ahead, and a frame the tracker asks for besides (``due``) is detected when the
consumer reaches it: the worker then runs it after the grid frame it may be busy with.

A live camera cannot be read ahead; there the tracker's own ``detect_mode="async"`` applies
detections late instead (:class:`~frontal3d.perception.tracking.MultiObjectTracker`).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import Future, ThreadPoolExecutor

from frontal3d.errors import InputDataError
from frontal3d.io.video import Frame
from frontal3d.perception.detections import Detections
from frontal3d.perception.detectors.base import Detector

__all__ = ["detections_ahead"]


def detections_ahead(
    frames: Iterable[Frame],
    detector: Detector,
    *,
    detect_every: int,
    depth: int | None = None,
    due: Callable[[], bool] | None = None,
) -> Iterator[tuple[Frame, Detections | None]]:
    """Yield each frame with the detector's detections on detector frames (None on the others).

    The detector frames are the first frame and every ``detect_every``-th frame after it, counted
    over the frames yielded (the grid of :class:`~frontal3d.perception.tracking.MultiObjectTracker`
    with the same ``detect_every``), and, with ``due``, every other frame for which ``due()`` is
    true when the consumer asks for it. The detector runs in one worker thread, on the grid frames
    read up to ``depth`` frames ahead of the consumer; the generator waits for a detector frame's
    detections only when the consumer reaches that frame before they are done (for a frame of
    ``due``, always: it is detected only then).

    Parameters
    ----------
    frames : iterable of frontal3d.io.video.Frame
        The frames, in order, each its own array (as the readers of :mod:`frontal3d.io.video` make
        them); read ahead (``depth`` of them held at a time) in the consumer's thread.
    detector : Detector
        Called from the worker thread only (one call at a time); do not share it with another
        thread meanwhile.
    detect_every : int, keyword-only
        Detector period, frames (>= 1).
    depth : int, optional, keyword-only
        Frames read ahead (default ``detect_every``: the next detector frame is read, and its
        detection started, as soon as the current one is handed out).
    due : callable, optional, keyword-only
        Called (no argument) before each frame off the grid is handed out, after the consumer is
        done with the previous one: whether it needs detections too (a tracker's
        :meth:`~frontal3d.perception.tracking.MultiObjectTracker.is_detector_frame`). Default:
        the grid only.

    Yields
    ------
    (Frame, Detections or None)

    Raises
    ------
    Exception
        A detector error, when its frame is reached; a reader's error when it is read.
    """
    if int(detect_every) != detect_every or detect_every < 1:
        raise InputDataError(f"detect_every: expected an integer >= 1, got {detect_every!r}")
    ahead = int(detect_every) if depth is None else int(depth)
    if ahead < 1:
        raise InputDataError(f"depth: expected an integer >= 1, got {depth!r}")
    pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="frontal3d-detector")
    buffer: deque[tuple[Frame, Future[Detections] | None]] = deque()
    it = iter(frames)
    n_read = 0
    try:
        exhausted = False
        while True:
            while not exhausted and len(buffer) <= ahead:
                frame = next(it, None)
                if frame is None:
                    exhausted = True
                    break
                on_grid = n_read % int(detect_every) == 0
                buffer.append((frame, pool.submit(detector.detect, frame.image_bgr) if on_grid else None))
                n_read += 1
            if not buffer:
                return
            frame, future = buffer.popleft()
            if future is None and due is not None and due():
                future = pool.submit(detector.detect, frame.image_bgr)
            yield frame, (None if future is None else future.result())
    finally:
        for _, future in buffer:
            if future is not None:
                future.cancel()
        pool.shutdown(wait=True, cancel_futures=True)
