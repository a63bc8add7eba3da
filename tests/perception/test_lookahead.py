"""Detection ahead of tracking: the schedule, the overlap, errors, and equality with the sync run."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from frontal3d.errors import InputDataError
from frontal3d.io.video import Frame
from frontal3d.perception.detections import Detections
from frontal3d.perception.lookahead import detections_ahead
from frontal3d.perception.tracking import MultiObjectTracker

W, H = 320, 200


def _frames(n: int) -> list[Frame]:
    out = []
    for k in range(n):
        img = np.full((H, W, 3), 80, np.uint8)
        x = 40 + 4 * k
        img[80:120, x : x + 60] = np.random.default_rng(3).integers(0, 256, (40, 60, 3), dtype=np.uint8)
        img[0, 0, 0] = k
        out.append(Frame(k, 0.1 * k, img))
    return out


class IndexDetector:
    """Detects the textured box; records which frame it saw and when."""

    class_names = {3: "car"}

    def __init__(self, *, delay_s: float = 0.0, fail_at: int | None = None):
        self.delay_s, self.fail_at = delay_s, fail_at
        self.calls: list[tuple[int, float, str]] = []

    def detect(self, frame_bgr):
        k = int(frame_bgr[0, 0, 0])
        self.calls.append((k, time.perf_counter(), threading.current_thread().name))
        if self.delay_s:
            time.sleep(self.delay_s)
        if k == self.fail_at:
            raise RuntimeError(f"detector failed on frame {k}")
        x = 40 + 4 * k
        return Detections([[x, 80, x + 60, 120]], [0.9], [3], self.class_names)


def _detector_threads() -> list[threading.Thread]:
    return [t for t in threading.enumerate() if t.name.startswith("frontal3d-detector") and t.is_alive()]


@pytest.mark.parametrize("n", [1, 3, 5])
def test_schedule_follows_the_trackers(n):
    det = IndexDetector()
    out = list(detections_ahead(_frames(12), det, detect_every=n))
    assert [f.index for f, _ in out] == list(range(12))
    assert [k for k, (_, d) in enumerate(out) if d is not None] == list(range(0, 12, n))
    assert all(isinstance(d, Detections) for _, d in out if d is not None)
    assert sorted(c[0] for c in det.calls) == list(range(0, 12, n))
    assert {c[2] for c in det.calls} and all(c[2].startswith("frontal3d-detector") for c in det.calls)


def test_the_detector_works_ahead_of_the_consumer():
    """Frame 5's detection starts when frame 0 is handed out, not when the consumer reaches it."""
    det = IndexDetector(delay_s=0.05)
    taken: dict[int, float] = {}
    for f, _ in detections_ahead(_frames(11), det, detect_every=5):
        taken[f.index] = time.perf_counter()
        time.sleep(0.02)  # the consumer's tracking
    started = {c[0]: c[1] for c in det.calls}
    assert started[5] < taken[3] and started[10] < taken[8]


def test_errors_and_early_close():
    with pytest.raises(InputDataError, match="detect_every"):
        next(detections_ahead(_frames(2), IndexDetector(), detect_every=0))
    with pytest.raises(InputDataError, match="depth"):
        next(detections_ahead(_frames(2), IndexDetector(), detect_every=2, depth=0))
    gen = detections_ahead(_frames(12), IndexDetector(fail_at=5), detect_every=5)
    got = [next(gen)[0].index for _ in range(5)]
    assert got == [0, 1, 2, 3, 4]
    with pytest.raises(RuntimeError, match="detector failed on frame 5"):
        next(gen)
    gen = detections_ahead(_frames(30), IndexDetector(delay_s=0.02), detect_every=2)
    next(gen)
    gen.close()
    assert not _detector_threads()  # closing the generator ended its worker
    assert list(detections_ahead([], IndexDetector(), detect_every=3)) == []


@pytest.mark.parametrize("schedule", ["fixed", "adaptive"])
def test_a_tracker_fed_ahead_equals_the_tracker_running_its_detector(schedule):
    frames = _frames(23)
    sync_det = IndexDetector()
    sync = MultiObjectTracker(sync_det, detect_every=5, flow="klt", schedule=schedule)
    ref = [sync.update(f.image_bgr, f.index, f.t_s) for f in frames]
    det = IndexDetector(delay_s=0.01)
    fed = MultiObjectTracker(det, detect_every=5, flow="klt", schedule=schedule)
    got = []
    for f, d in detections_ahead(frames, det, detect_every=5, due=fed.is_detector_frame):
        assert fed.is_detector_frame() == (d is not None)
        got.append(fed.update(f.image_bgr, f.index, f.t_s, detections=d))
    for a, b in zip(ref, got, strict=True):
        assert a.track_id.tolist() == b.track_id.tolist()
        np.testing.assert_array_equal(a.box_xyxy, b.box_xyxy)
        assert a.source.tolist() == b.source.tolist() and a.confirmed.tolist() == b.confirmed.tolist()
    assert sorted(c[0] for c in det.calls) == sorted(c[0] for c in sync_det.calls)
    # adaptive: frame 1 too (the track born at 0 is confirmed there)
    assert sorted(c[0] for c in det.calls)[:2] == ([0, 5] if schedule == "fixed" else [0, 1])


def test_due_adds_frames_off_the_grid():
    det = IndexDetector()
    out = list(detections_ahead(_frames(12), det, detect_every=5, due=lambda: True))
    assert all(d is not None for _, d in out)
    assert sorted(c[0] for c in det.calls) == list(range(12))
