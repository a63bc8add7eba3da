from __future__ import annotations

import cv2
import numpy as np
import pytest

from frontal3d.errors import InputDataError, ShapeError
from frontal3d.perception.detections import Detections
from frontal3d.perception.tracking import MultiObjectTracker, TrackState, TrackStates, transfer_box

W, H = 320, 200
BLANK = np.zeros((H, W, 3), np.uint8)


class StubBoxTracker:
    """Holds its box still; fails on demand (a shared switch)."""

    fail_next: list[bool] = []

    def init(self, frame_bgr, box_xyxy):
        self.box = np.asarray(box_xyxy, float).copy()

    def update(self, frame_bgr):
        if StubBoxTracker.fail_next and StubBoxTracker.fail_next.pop(0):
            return False, self.box.copy()
        return True, self.box.copy()


def stub_mot(**kw) -> MultiObjectTracker:
    StubBoxTracker.fail_next = []
    return MultiObjectTracker(box_tracker_factory=StubBoxTracker, **kw)


def dets(*boxes, score=0.8, cls=3) -> Detections:
    if not boxes:
        return Detections.empty({3: "car"})
    return Detections(np.array(boxes, float), [score] * len(boxes), [cls] * len(boxes), {3: "car"})


def run(mot: MultiObjectTracker, feed: dict[int, Detections], n_frames: int) -> list[TrackStates]:
    return [mot.update(BLANK, k, 0.1 * k, detections=feed.get(k)) for k in range(n_frames)]


BOX_A = (50, 60, 90, 90)
BOX_B = (200, 70, 240, 100)


def test_birth_tentative_then_confirmed_after_k_hits():
    mot = stub_mot(detect_every=5, confirm_hits=2)
    out = run(mot, {0: dets(BOX_A), 5: dets(BOX_A)}, 7)
    assert [len(s) for s in out] == [1] * 7
    assert not any(s.confirmed[0] for s in out[:5])
    assert all(s.confirmed[0] for s in out[5:])
    assert [str(s.source[0]) for s in out] == ["detector"] + ["tracker"] * 4 + ["detector", "tracker"]
    assert {int(s.track_id[0]) for s in out} == {0}


@pytest.mark.parametrize("k", [1, 3])
def test_confirm_hits_parameter(k):
    mot = stub_mot(confirm_hits=k)
    out = run(mot, {i: dets(BOX_A) for i in range(4)}, 4)
    assert [bool(s.confirmed[0]) for s in out] == [i + 1 >= k for i in range(4)]


def test_confirmed_track_ends_after_m_misses():
    mot = stub_mot(max_misses=2)
    feed = {0: dets(BOX_A), 5: dets(BOX_A), 10: dets(), 15: dets()}
    out = run(mot, feed, 17)
    assert all(len(s) == 1 for s in out[:15])  # one miss at 10: still alive, from the tracker
    assert str(out[10].source[0]) == "tracker"
    assert len(out[15]) == 0 and len(out[16]) == 0
    assert mot.n_tracks == 0


def test_tentative_track_dropped_at_first_miss():
    mot = stub_mot()
    out = run(mot, {0: dets(BOX_A), 5: dets()}, 6)
    assert len(out[4]) == 1 and len(out[5]) == 0


def test_ids_stable_unique_and_not_reused():
    mot = stub_mot(max_misses=1, reid_max_age=0)
    feed = {}
    for k in range(0, 30, 5):
        shift = k * 0.8  # slow drift, associated by IoU
        boxes = [(BOX_A[0] + shift, BOX_A[1], BOX_A[2] + shift, BOX_A[3])]
        if k < 15:
            boxes.append(BOX_B)
        feed[k] = dets(*boxes)
    feed[20] = dets(feed[20].boxes_xyxy[0], BOX_B)  # B comes back after ending: a new id
    out = run(mot, feed, 30)
    ids_a = {int(s.track_id[np.argmin(s.box_xyxy[:, 0])]) for s in out}
    assert ids_a == {0}
    assert {int(i) for i in out[10].track_id} == {0, 1}
    assert {int(i) for i in out[20].track_id} == {0, 2}


def test_id_counters_belong_to_the_instance():
    a, b = stub_mot(), stub_mot()
    run(a, {0: dets(BOX_A, BOX_B)}, 1)
    s = run(b, {0: dets(BOX_B)}, 1)[0]
    assert s.track_id.tolist() == [0]


def test_failed_tracker_hidden_then_ended_unless_redetected():
    mot = stub_mot(max_misses=3)
    run(mot, {0: dets(BOX_A, BOX_B), 5: dets(BOX_A, BOX_B)}, 6)  # both confirmed
    # frame 6: the first track's box tracker fails, the second's succeeds
    StubBoxTracker.fail_next = [True, False]
    s6 = mot.update(BLANK, 6, 0.6)
    assert s6.track_id.tolist() == [1]  # the failed track has no box: not output
    for k in range(7, 10):
        assert mot.update(BLANK, k, 0.1 * k).track_id.tolist() == [1]
    s10 = mot.update(BLANK, 10, 1.0, detections=dets(BOX_B))  # A not confirmed: ended
    assert s10.track_id.tolist() == [1] and mot.n_tracks == 1


def test_failed_tracker_revived_by_detection_keeps_id():
    mot = stub_mot()
    run(mot, {0: dets(BOX_A), 5: dets(BOX_A)}, 6)
    StubBoxTracker.fail_next = [True]
    assert len(mot.update(BLANK, 6, 0.6)) == 0
    s = mot.update(BLANK, 7, 0.7, detections=dets(BOX_A))
    assert s.track_id.tolist() == [0] and bool(s.confirmed[0]) and str(s.source[0]) == "detector"


def _coloured(boxes_colours) -> np.ndarray:
    img = np.full((H, W, 3), 90, np.uint8)
    for (x1, y1, x2, y2), bgr in boxes_colours:
        img[int(y1) : int(y2), int(x1) : int(x2)] = bgr
    return img


RED, BLUE = (40, 40, 220), (220, 60, 30)


def _occlusion_run(mot, *, back_box, back_colour, gap_frames=10):
    """A red object confirmed at frames 0 and 5, hidden (no detection) until it comes back."""
    states = []
    for k in range(11):  # detector frames 0, 5, 10: hit, hit, miss -> misses 1
        d = dets(BOX_A) if k in (0, 5) else (dets() if k == 10 else None)
        states.append(mot.update(_coloured([(BOX_A, RED)]), k, 0.1 * k, detections=d))
    k0 = 15  # second miss at 15: the track ends
    states.append(mot.update(_coloured([]), k0, 0.1 * k0, detections=dets()))
    k1 = k0 + gap_frames
    states.append(mot.update(_coloured([(back_box, back_colour)]), k1, 0.1 * k1, detections=dets(back_box)))
    return states


BACK = (BOX_A[0] + 15, BOX_A[1] + 2, BOX_A[2] + 15, BOX_A[3] + 2)


def test_reid_revives_the_id_of_a_hidden_object():
    states = _occlusion_run(stub_mot(), back_box=BACK, back_colour=RED)
    assert len(states[-2]) == 0  # ended while hidden
    last = states[-1]
    assert last.track_id.tolist() == [0] and bool(last.confirmed[0])  # back, same id, confirmed


@pytest.mark.parametrize(
    ("kw", "colour", "gap"),
    [({"reid_max_age": 0}, RED, 10), ({}, BLUE, 10), ({"reid_max_age": 20}, RED, 40)],
    ids=["disabled", "other-colour", "too-old"],
)
def test_reid_gates(kw, colour, gap):
    states = _occlusion_run(stub_mot(**kw), back_box=BACK, back_colour=colour, gap_frames=gap)
    last = states[-1]
    assert last.track_id.tolist() == [1] and not bool(last.confirmed[0])


def test_reid_rejects_far_or_rescaled_boxes():
    far = (BOX_A[0] + 200, BOX_A[1], BOX_A[2] + 200, BOX_A[3])
    big = (BOX_A[0], BOX_A[1] - 40, BOX_A[2] + 60, BOX_A[3] + 40)  # 2.5x taller
    for box in (far, big):
        last = _occlusion_run(stub_mot(), back_box=box, back_colour=RED)[-1]
        assert last.track_id.tolist() == [1]


class CountingDetector:
    class_names = {3: "car"}

    def __init__(self):
        self.calls = 0

    def detect(self, frame_bgr):
        self.calls += 1
        return dets(BOX_A)


@pytest.mark.parametrize("n", [1, 3, 5])
def test_internal_detector_runs_every_n_frames(n):
    det = CountingDetector()
    mot = MultiObjectTracker(det, detect_every=n, box_tracker_factory=StubBoxTracker)
    out = [mot.update(BLANK, k, 0.1 * k) for k in range(12)]
    assert det.calls == len(range(0, 12, n))
    srcs = [str(s.source[0]) for s in out]
    assert [i for i, v in enumerate(srcs) if v == "detector"] == list(range(0, 12, n))
    assert out[0].class_names[3] == "car"


def test_state_fields_truncation_and_records():
    mot = stub_mot(border_margin_px=2.0)
    s = run(mot, {0: dets((0, 50, 40, 80), (100, 50, 140, 199), (150, 40, 200, 90))}, 1)[0]
    assert s.truncated.tolist() == [True, True, False]
    np.testing.assert_allclose(s.contact_uv_px, [[20, 80], [120, 199], [175, 90]])
    recs = list(s)
    assert isinstance(recs[0], TrackState) and recs[2].track_id == 2 and recs[2].score == 0.8
    assert s.frame_index == 0 and s.t_s == 0.0
    sub = s.select(s.truncated)
    assert len(sub) == 2 and sub.track_id.tolist() == [0, 1]


def test_errors():
    with pytest.raises(InputDataError, match="detect_every: expected an integer >= 1"):
        MultiObjectTracker(detect_every=0)
    with pytest.raises(InputDataError, match="flow: expected"):
        MultiObjectTracker(flow="sift")  # type: ignore[arg-type]
    mot = stub_mot()
    mot.update(BLANK, 3, 0.3)
    with pytest.raises(InputDataError, match="frame_index: expected more than the previous 3"):
        mot.update(BLANK, 3, 0.3)
    with pytest.raises(ShapeError, match=r"uint8 BGR image of shape \(H, W, 3\)"):
        mot.update(np.zeros((H, W)), 4, 0.4)
    with pytest.raises(InputDataError, match="expected a Detections value"):
        mot.update(BLANK, 5, 0.5, detections=[[0, 0, 1, 1]])  # type: ignore[arg-type]


# --------------------------------------------------------------- real box trackers, rendered scene
def _textured_scene(x: float) -> np.ndarray:
    rng = np.random.default_rng(11)
    tex = cv2.GaussianBlur(rng.integers(0, 256, (40, 60, 3), dtype=np.uint8), (3, 3), 0)
    img = np.full((H, W, 3), 80, np.uint8)
    x0 = int(round(x))
    a, b = max(0, x0), min(W, x0 + 60)
    if b > a:
        img[80:120, a:b] = tex[:, a - x0 : b - x0]
    return img


@pytest.mark.parametrize("flow", ["klt", "medianflow"])
def test_object_leaving_image_ends_cleanly(flow):
    if flow == "medianflow":
        from frontal3d.perception.box_trackers import has_median_flow

        if not has_median_flow():
            pytest.skip("cv2.legacy absent")
    mot = MultiObjectTracker(detect_every=100, flow=flow, confirm_hits=1)
    x, v = 200.0, 6.0
    seen_until = None
    for k in range(40):
        d = dets((x, 80, x + 60, 120)) if k == 0 else None
        s = mot.update(_textured_scene(x), k, 0.1 * k, detections=d)
        assert np.all(s.box_xyxy[:, [0, 2]] >= 0) and np.all(s.box_xyxy[:, [0, 2]] <= W)
        if len(s):
            seen_until = k
            assert s.track_id.tolist() == [0]
            if x + 60 <= W - 3:  # fully inside: tracked within 1.5 px, not truncated
                assert abs(s.box_xyxy[0, 0] - x) < 1.5 and not s.truncated[0]
        x += v
    # the box leaves at x = 320 (k = 20); the track must end before the object is gone
    assert seen_until is not None and 12 <= seen_until < 20
    assert mot.n_tracks == 0


# --------------------------------------------------------------- ended tracks
def _ended(states: list[TrackStates]) -> dict[int, list[int]]:
    return {s.frame_index: s.ended_track_ids.tolist() for s in states if s.ended_track_ids.size}


def test_tentative_track_is_reported_ended_at_its_miss():
    out = run(stub_mot(), {0: dets(BOX_A), 5: dets()}, 6)
    assert _ended(out) == {5: [0]}


def test_track_ended_by_misses_without_reid_is_reported_at_once():
    out = run(stub_mot(max_misses=2, reid_max_age=0), {0: dets(BOX_A), 5: dets(BOX_A), 10: dets(),
                                                         15: dets()}, 17)  # fmt: skip
    assert _ended(out) == {15: [0]}


def test_track_in_the_reid_memory_is_ended_only_when_forgotten():
    """Last detected at frame 5, ended by misses at 15, remembered 30 frames: reported at 36."""
    mot = stub_mot(max_misses=2, reid_max_age=30)
    out = run(mot, {0: dets(BOX_A), 5: dets(BOX_A), 10: dets(), 15: dets()}, 40)
    assert len(out[15]) == 0 and mot.n_tracks == 0
    assert _ended(out) == {36: [0]}


def test_track_too_old_for_the_memory_is_reported_at_once_even_with_new_tracks():
    """Regression: re-identification with other objects in the frame used to forget it silently."""
    mot = stub_mot(max_misses=2, reid_max_age=3)
    out = run(mot, {0: dets(BOX_A), 5: dets(BOX_A), 10: dets(), 15: dets(BOX_B)}, 17)
    assert _ended(out) == {15: [0]}


def test_revived_track_is_never_reported_ended():
    states = _occlusion_run(stub_mot(), back_box=BACK, back_colour=RED)
    assert states[-1].track_id.tolist() == [0]
    assert _ended(states) == {}


def test_provisional_id_of_a_revived_tentative_track_is_reported_ended():
    """Born too far from the remembered box at frame 20 (allowance 100 px at age 15, shift 110 px),
    revived at its second hit (allowance 120 px at age 20): its provisional id 1 ends at frame 25."""
    mot = stub_mot()
    red_a = _coloured([(BOX_A, RED)])
    out = [mot.update(red_a, k, 0.1 * k, detections={0: dets(BOX_A), 5: dets(BOX_A)}.get(k, None))
           for k in range(10)]  # fmt: skip
    out += [mot.update(_coloured([]), k, 0.1 * k, detections=dets()) for k in (10, 15)]
    far = (BOX_A[0] + 110, BOX_A[1], BOX_A[2] + 110, BOX_A[3])
    img = _coloured([(far, RED)])
    out.append(mot.update(img, 20, 2.0, detections=dets(far)))
    assert out[-1].track_id.tolist() == [1] and not out[-1].confirmed[0]
    out.append(mot.update(img, 25, 2.5, detections=dets(far)))
    assert out[-1].track_id.tolist() == [0] and bool(out[-1].confirmed[0])
    assert _ended(out) == {25: [1]}


def test_failed_box_tracker_ends_through_the_memory_or_at_once():
    for age, when in ((0, 10), (30, 36)):
        mot = stub_mot(max_misses=3, reid_max_age=age)
        out = run(mot, {0: dets(BOX_A, BOX_B), 5: dets(BOX_A, BOX_B)}, 6)
        StubBoxTracker.fail_next = [True, False]  # frame 6: track 0 fails (hidden)
        out += [mot.update(BLANK, k, 0.1 * k, detections=dets(BOX_B) if k % 5 == 0 else None)
                for k in range(6, 40)]  # fmt: skip
        assert _ended(out) == {when: [0]}, age


def test_states_check_and_keep_ended_ids():
    s = run(stub_mot(), {0: dets(BOX_A, BOX_B)}, 1)[0]
    assert s.ended_track_ids.dtype == np.int64 and s.ended_track_ids.size == 0
    with pytest.raises(InputDataError, match=r"tracks \[1\] are both output and ended"):
        TrackStates(s.frame_index, s.t_s, s.track_id, s.class_id, s.box_xyxy, s.contact_uv_px, s.score,
                    s.truncated, s.source, s.confirmed, {}, np.array([1, 7]))  # fmt: skip
    t = TrackStates(s.frame_index, s.t_s, s.track_id, s.class_id, s.box_xyxy, s.contact_uv_px, s.score,
                    s.truncated, s.source, s.confirmed, {}, np.array([9, 7, 9]))  # fmt: skip
    assert t.ended_track_ids.tolist() == [7, 9]
    assert t.select(t.track_id == 0).ended_track_ids.tolist() == [7, 9]


@pytest.mark.parametrize("seed", range(12))
def test_ended_ids_never_come_back_and_every_id_ends(seed):
    """Random objects appearing, hiding and coming back (colours, misses, box-tracker failures)."""
    rng = np.random.default_rng(seed)
    mot = stub_mot(max_misses=2, reid_max_age=int(rng.integers(0, 25)))
    objs = [(float(rng.uniform(0, 260)), float(rng.uniform(20, 150)),
             tuple(int(c) for c in rng.integers(0, 256, 3))) for _ in range(4)]  # fmt: skip
    ended: dict[int, int] = {}
    seen: set[int] = set()
    n = 120
    tail = 25 + 5 * 2 + 6  # longer than any memory + the misses that end a track
    for k in range(n + tail):
        visible = [o for o in objs if k < n and rng.random() < 0.7]
        boxes = [(x, y, x + 40, y + 30) for x, y, _ in visible]
        img = _coloured([(b, o[2]) for b, o in zip(boxes, visible, strict=True)])
        StubBoxTracker.fail_next = [bool(f) for f in rng.random(8) < 0.05]
        s = mot.update(img, k, 0.1 * k, detections=dets(*boxes) if k % 5 == 0 else None)
        ids = set(s.track_id.tolist())
        assert not ids & set(ended), f"frame {k}: ended ids {ids & set(ended)} came back"
        for t in s.ended_track_ids.tolist():
            assert t not in ended, f"id {t} reported ended twice"
            ended[t] = k
        seen |= ids
    assert mot.n_tracks == 0
    assert seen <= set(ended), f"ids never reported ended: {sorted(seen - set(ended))}"


# --------------------------------------------------------------- asynchronous detection
def test_transfer_box_follows_shift_and_scale():
    det = np.array([12.0, 22.0, 32.0, 42.0])
    then = np.array([10.0, 20.0, 30.0, 40.0])
    np.testing.assert_allclose(transfer_box(det, then, then + [5, -3, 5, -3]), det + [5, -3, 5, -3])
    # the track doubled in size about its centre (20, 30): the detection's offset and size double
    now = np.array([0.0, 10.0, 40.0, 50.0])
    np.testing.assert_allclose(transfer_box(det, then, now), [4.0, 14.0, 44.0, 54.0])
    np.testing.assert_allclose(transfer_box(then, then, now), now)


def _indexed(img: np.ndarray, k: int) -> np.ndarray:
    """Write the frame index into the top-left pixel (a detector stand-in reads it back)."""
    out = img.copy()
    out[0, 0, :2] = (k % 256, k // 256)
    return out


class FeedDetector:
    """Returns the detections fed for the frame whose index is written in its top-left pixel."""

    class_names = {3: "car"}

    def __init__(self, feed, *, delay_s=0.0, gate=None):
        self.feed, self.delay_s, self.gate = feed, delay_s, gate
        self.seen: list[int] = []
        self.thread_names: set[str] = set()

    def detect(self, frame_bgr):
        import threading
        import time

        self.thread_names.add(threading.current_thread().name)
        if self.gate is not None:
            assert self.gate.wait(10.0)
        if self.delay_s:
            time.sleep(self.delay_s)
        k = int(frame_bgr[0, 0, 0]) + 256 * int(frame_bgr[0, 0, 1])
        self.seen.append(k)
        return self.feed(k) if callable(self.feed) else self.feed.get(k, dets())


def _moving_scene(k: int, v_px: float = 3.0) -> tuple[np.ndarray, tuple]:
    x = 60.0 + v_px * k
    return _indexed(_textured_scene(x), k), (x, 80.0, x + 60.0, 120.0)


@pytest.mark.parametrize("latency", [1, 3, 5])
def test_async_detections_are_carried_to_the_frame_they_arrive_in(latency):
    """A textured object at 3 px/frame, exact detections every 5 frames, applied `latency` frames
    late: the corrected box is where the object is now (within 1.5 px), the id is kept."""
    det = FeedDetector(lambda k: dets(_moving_scene(k)[1]), delay_s=0.01)
    mot = MultiObjectTracker(det, detect_every=5, flow="klt", detect_mode="async",
                             detect_latency_frames=latency)  # fmt: skip
    with mot:
        out = []
        for k in range(31):
            img, truth = _moving_scene(k)
            s = mot.update(img, k, 0.1 * k)
            out.append(s)
            if k >= latency:
                assert s.track_id.tolist() == [0], k
                assert np.max(np.abs(s.box_xyxy[0] - truth)) < 1.5, (k, s.box_xyxy[0], truth)
        assert det.seen[:6] == list(range(0, 26, 5))
        assert det.thread_names and all(n.startswith("frontal3d-detector") for n in det.thread_names)
    assert [len(s) for s in out[:latency]] == [0] * latency  # nothing until the first call is applied
    applied = [k for k, s in enumerate(out) if len(s) and str(s.source[0]) == "detector"]
    assert applied == list(range(latency, 31, 5))
    assert bool(out[5 + latency].confirmed[0]) and not bool(out[5 + latency - 1].confirmed[0])
    assert mot.detection_latencies_frames == [latency] * len(applied)


def test_async_with_a_fixed_latency_is_the_sync_run_shifted():
    """Stub box trackers (boxes stand still): the async run with latency L reports at frame k + L
    what the sync run reported at frame k, up to the ids' sources."""
    feed = {0: dets(BOX_A), 5: dets(BOX_A, BOX_B), 10: dets(BOX_B), 15: dets(BOX_B), 20: dets(), 25: dets()}

    def states(**kw):
        StubBoxTracker.fail_next = []
        mot = MultiObjectTracker(FeedDetector(feed), detect_every=5, box_tracker_factory=StubBoxTracker,
                                 reid_max_age=0, **kw)  # fmt: skip
        with mot:
            return [mot.update(_indexed(BLANK, k), k, 0.1 * k) for k in range(32)]

    sync, late = states(), states(detect_mode="async", detect_latency_frames=2)
    for k in range(30):
        a, b = sync[k], late[k + 2]
        assert a.track_id.tolist() == b.track_id.tolist(), k
        np.testing.assert_array_equal(a.box_xyxy, b.box_xyxy)
        assert a.confirmed.tolist() == b.confirmed.tolist()
        assert a.ended_track_ids.tolist() == b.ended_track_ids.tolist(), k


def test_async_applies_when_ready_and_waits_at_the_next_detector_frame():
    import threading
    import time

    gate = threading.Event()
    det = FeedDetector({0: dets(BOX_A), 5: dets(BOX_A)}, gate=gate)
    StubBoxTracker.fail_next = []
    mot = MultiObjectTracker(det, detect_every=5, box_tracker_factory=StubBoxTracker, detect_mode="async")
    with mot:
        for k in range(5):  # the detector is held back: nothing is applied
            assert len(mot.update(_indexed(BLANK, k), k, 0.1 * k)) == 0
        threading.Timer(0.3, gate.set).start()
        t0 = time.perf_counter()
        s5 = mot.update(_indexed(BLANK, 5), 5, 0.5)  # must wait for frame 0's detections
        assert time.perf_counter() - t0 >= 0.25
        assert s5.track_id.tolist() == [0] and str(s5.source[0]) == "detector"
        deadline = time.monotonic() + 5
        while len(det.seen) < 2 and time.monotonic() < deadline:  # frame 5's call has returned
            time.sleep(0.01)
        time.sleep(0.05)
        s6 = mot.update(_indexed(BLANK, 6), 6, 0.6)  # ready: applied at the next update
        assert bool(s6.confirmed[0]) and str(s6.source[0]) == "detector"
    assert mot.detection_latencies_frames == [5, 1]


def test_async_detector_reads_a_copy_of_the_frame():
    det = FeedDetector({0: dets(BOX_A)}, delay_s=0.05)
    buffer = _indexed(BLANK, 0)
    mot = MultiObjectTracker(det, detect_every=5, box_tracker_factory=StubBoxTracker, detect_mode="async",
                             detect_latency_frames=3)  # fmt: skip
    with mot:
        for k in range(4):
            buffer[:] = _indexed(BLANK, k)  # the caller reuses one buffer
            s = mot.update(buffer, k, 0.1 * k)
    assert det.seen == [0] and s.track_id.tolist() == [0]


def test_async_detector_error_surfaces_in_update_and_close_ends_the_worker():
    import threading

    class Broken:
        class_names = {3: "car"}

        def detect(self, frame_bgr):
            raise RuntimeError("no model")

    mot = MultiObjectTracker(Broken(), detect_mode="async", detect_latency_frames=1,
                             box_tracker_factory=StubBoxTracker)  # fmt: skip
    mot.update(BLANK, 0, 0.0)
    with pytest.raises(RuntimeError, match="no model"):
        mot.update(BLANK, 1, 0.1)
    mot.close()
    mot.close()
    assert not any(t.name.startswith("frontal3d-detector") and t.is_alive() for t in threading.enumerate())


def test_async_option_errors():
    with pytest.raises(InputDataError, match="detect_mode: expected 'sync' or 'async'"):
        MultiObjectTracker(detect_mode="thread")  # type: ignore[arg-type]
    with pytest.raises(InputDataError, match="only for detect_mode='async'"):
        MultiObjectTracker(detect_latency_frames=2)
    with pytest.raises(InputDataError, match=r"in 1\.\.detect_every \(5\), got 6"):
        MultiObjectTracker(detect_mode="async", detect_latency_frames=6)


@pytest.mark.parametrize("seed", range(6))
def test_async_ended_ids_never_come_back_and_every_id_ends(seed):
    rng = np.random.default_rng(100 + seed)
    objs = [(float(rng.uniform(0, 260)), float(rng.uniform(20, 150)),
             tuple(int(c) for c in rng.integers(0, 256, 3))) for _ in range(4)]  # fmt: skip
    n, tail = 120, 25 + 5 * 2 + 12
    visible = {k: [o for o in objs if k < n and rng.random() < 0.7] for k in range(n + tail)}
    boxes = {k: [(x, y, x + 40, y + 30) for x, y, _ in v] for k, v in visible.items()}
    det = FeedDetector(lambda k: dets(*boxes[k]))
    StubBoxTracker.fail_next = []
    mot = MultiObjectTracker(det, max_misses=2, reid_max_age=int(rng.integers(0, 25)), detect_mode="async",
                             detect_latency_frames=int(rng.integers(1, 6)),
                             box_tracker_factory=StubBoxTracker)  # fmt: skip
    ended: dict[int, int] = {}
    seen: set[int] = set()
    with mot:
        for k in range(n + tail):
            img = _indexed(_coloured([(b, o[2]) for b, o in zip(boxes[k], visible[k], strict=True)]), k)
            StubBoxTracker.fail_next = [bool(f) for f in rng.random(8) < 0.05]
            s = mot.update(img, k, 0.1 * k)
            ids = set(s.track_id.tolist())
            assert not ids & set(ended), f"frame {k}: ended ids {ids & set(ended)} came back"
            for t in s.ended_track_ids.tolist():
                assert t not in ended
                ended[t] = k
            seen |= ids
    assert mot.n_tracks == 0 and seen <= set(ended)


# -- the adaptive schedule and the two thresholds ------------------------------------------------
class ScriptedDetector:
    """Returns ``feed[k]`` (none found by default) for the frame the test says it is at."""

    class_names = {3: "car"}

    def __init__(self, feed):
        self.feed, self.k, self.called = feed, 0, []

    def detect(self, frame_bgr):
        self.called.append(self.k)
        return self.feed.get(self.k, dets())


def scripted_run(feed, n_frames, **kw):
    det = ScriptedDetector(feed)
    mot = MultiObjectTracker(det, box_tracker_factory=StubBoxTracker, **kw)
    StubBoxTracker.fail_next = []
    out = []
    for k in range(n_frames):
        det.k = k
        out.append(mot.update(BLANK, k, 0.1 * k))
    return det, mot, out


def test_adaptive_schedule_searches_then_confirms_at_the_next_frame():
    """Nothing in view: every frame is detected; a birth on frame 3 (off the grid, while
    searching) is confirmed at frame 4; then only the grid (5, 10)."""
    det, _, out = scripted_run({k: dets(BOX_A) for k in range(3, 12)}, 12, schedule="adaptive")
    assert det.called == [0, 1, 2, 3, 4, 5, 10]
    assert [bool(s.confirmed.any()) for s in out] == [False] * 4 + [True] * 8
    det, _, _ = scripted_run({k: dets(BOX_A) for k in range(3, 12)}, 12, schedule="fixed")
    assert det.called == [0, 5, 10]


def test_adaptive_schedule_a_tentative_of_the_grid_is_detected_at_the_next_frame():
    """A confirmed A; B born on grid frame 5 is confirmed at 6. C born at 6 (an extra frame)
    waits for the grid (10): the extra detections do not feed themselves."""
    feed = {k: dets(BOX_A) for k in range(12)}
    feed[5] = dets(BOX_A, BOX_B)
    feed[6] = dets(BOX_A, BOX_B, (120, 20, 150, 40))
    det, _, out = scripted_run(feed, 12, schedule="adaptive")
    assert det.called == [0, 1, 5, 6, 10]
    assert out[6].confirmed.sum() == 2 and len(out[6]) == 3  # A and B confirmed, C tentative
    assert len(out[10]) == 2  # C missed at 10: dropped


def test_adaptive_schedule_detects_after_a_loss():
    feed = {k: dets(BOX_A, BOX_B) for k in range(20)}
    det = ScriptedDetector(feed)
    mot = MultiObjectTracker(det, box_tracker_factory=StubBoxTracker, schedule="adaptive", redetect_frames=2)
    StubBoxTracker.fail_next = []
    for k in range(7):
        det.k = k
        mot.update(BLANK, k, 0.1 * k)
    assert det.called == [0, 1, 5]
    StubBoxTracker.fail_next = [True, False]  # frame 7: A's box tracker fails
    for k in range(7, 16):
        det.k = k
        mot.update(BLANK, k, 0.1 * k)
    assert det.called == [0, 1, 5, 8, 9, 10, 15]  # two frames after the loss, then the grid


def test_misses_count_in_frames_with_the_adaptive_schedule():
    """A confirmed track missed by max_misses detector calls close together is not ended before
    max_misses * detect_every frames (as with the fixed schedule)."""
    feed = {0: dets(BOX_A), 1: dets(BOX_A), 5: dets(BOX_B), 6: dets(BOX_B)}
    det, _, out = scripted_run(feed, 16, schedule="adaptive", max_misses=2, reid_max_age=0)
    assert det.called == [0, 1, 5, 6, 10, 15]  # A missed at 5, 6 and 10
    ids = [set(s.select(s.confirmed).track_id.tolist()) for s in out]
    assert 0 in ids[14] and 0 not in ids[15]  # last seen at 1: ended at the first miss >= 10 frames later


def test_low_score_detections_extend_but_never_start():
    feed = {0: dets(BOX_A), 1: dets(BOX_A)}
    feed.update({k: dets(BOX_A, score=0.2) for k in range(2, 30)})  # A's score falls
    feed.update({k: Detections(np.array([BOX_A, BOX_B], float), [0.2, 0.3], [3, 3], {3: "car"})
                 for k in range(10, 30)})  # B only ever scores low  # fmt: skip
    _, mot, out = scripted_run(feed, 30, schedule="adaptive", start_score=0.5, reid_max_age=0)
    assert all(s.track_id.tolist() == [0] for s in out)  # A kept by its low scores; B never born
    assert out[25].source.tolist() == ["detector"] and out[25].score[0] == pytest.approx(0.2)
    _, _, one = scripted_run(feed, 30, schedule="adaptive", reid_max_age=0)  # one threshold: B is a track
    assert {int(i) for s in one for i in s.track_id} == {0, 1}
    assert mot.n_frames_with_detections == 2  # frames with a detection that may start a track


def test_async_adaptive_schedule_queues_no_second_call():
    det = ScriptedDetector({k: dets(BOX_A) for k in range(12)})
    with MultiObjectTracker(det, box_tracker_factory=StubBoxTracker, schedule="adaptive",
                            detect_mode="async", detect_latency_frames=2) as mot:  # fmt: skip
        for k in range(12):
            det.k = k
            mot.update(BLANK, k, 0.1 * k)
            assert len(mot._pending) <= 1
        assert mot.n_detector_frames >= 3


def test_schedule_option_errors():
    with pytest.raises(InputDataError, match="schedule: expected 'adaptive' or 'fixed', got 'often'"):
        MultiObjectTracker(schedule="often")  # type: ignore[arg-type]
    with pytest.raises(InputDataError, match="redetect_frames: expected an integer >= 0"):
        MultiObjectTracker(redetect_frames=-1)
    with pytest.raises(InputDataError, match=r"start_score: expected a value in \[0, 1\]"):
        MultiObjectTracker(start_score=1.5)
