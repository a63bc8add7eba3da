"""The concurrent framework: synthetic observation sources, shutdown paths, sources and readers."""

from __future__ import annotations

import json
import signal
import threading
import time
from pathlib import Path

import cv2
import numpy as np
import pytest

from frontal3d.camera import CameraIntrinsics
from frontal3d.egomotion import none_egomotion
from frontal3d.errors import CalibrationError, InputDataError
from frontal3d.io.camera_file import load_camera_file
from frontal3d.io.video import Frame
from frontal3d.perception.tracking import TrackStates
from frontal3d.pipeline import (
    FrameResult,
    ObservationBatch,
    PipelineError,
    make_bank,
    open_source,
    perception_observations,
    resolve_ego,
    run_pipeline,
    tracked_box_observations,
)
from frontal3d.pipeline.estimation import EstimatorConfig
from frontal3d.pipeline.outputs import TRACK_COLUMNS, make_output_sinks, read_tracks_csv

INTR = CameraIntrinsics(fx=360.0, fy=360.0, cx=310.0, cy=90.0, width_px=620, height_px=188)
H_CAM = 1.65
DT = 0.1
CAR_H = 1.52


def _no_producer_thread() -> bool:
    return not any(t.name == "frontal3d-producer" and t.is_alive() for t in threading.enumerate())


def observe(x_m: np.ndarray, z_m: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Exact pinhole contact point and box of cars at (x, z) on flat ground (level camera)."""
    u = INTR.fx * x_m / z_m + INTR.cx
    v = INTR.fy * H_CAM / z_m + INTR.cy
    h = INTR.fy * CAR_H / z_m
    w = INTR.fx * 1.7 / z_m
    box = np.stack([u - w / 2, v - h, u + w / 2, v], axis=1)
    return np.stack([u, v], axis=1), h, box


# Fake tracks: (id, first frame, last frame, x (m), z0 (m), dz per frame (m))
TRACKS = ((0, 0, 19, -2.0, 20.0, -0.1), (1, 0, 9, 3.0, 35.0, 0.0), (2, 5, 19, 0.5, 15.0, 0.05))


def synthetic_source(
    n_frames: int = 20,
    *,
    images: bool = False,
    fail_after: int | None = None,
    tracks=TRACKS,
    endless: bool = False,
):
    """Batches of the fake tracks; a track ends (is reported) the frame after its last one."""
    k = 0
    while endless or k < n_frames:
        if fail_after is not None and k == fail_after:
            raise RuntimeError(f"boom at frame {k}")
        live = [t for t in tracks if t[1] <= k <= t[2]]
        ids = np.array([t[0] for t in live], dtype=np.int64)
        x = np.array([t[3] for t in live], dtype=float)
        z = np.array([t[4] + t[5] * (k - t[1]) for t in live], dtype=float)
        uv, h, box = observe(x, z) if live else (np.zeros((0, 2)), np.zeros(0), np.zeros((0, 4)))
        ended = [t[0] for t in tracks if t[2] == k - 1]
        img = np.full((INTR.height_px, INTR.width_px, 3), (k * 7) % 255, np.uint8) if images else None
        yield ObservationBatch(
            frame_index=k, t_s=k * DT, track_ids=ids, class_names=("car",) * len(live),
            contact_uv_px=uv, box_height_px=h, box_xyxy=box, ended_track_ids=ended, image_bgr=img,
        )  # fmt: skip
        k += 1


def expected_rows(n_frames: int) -> int:
    return sum(len([t for t in TRACKS if t[1] <= k <= t[2]]) for k in range(n_frames))


def bank(filter_name: str = "switched_sdre"):
    return make_bank(INTR, dt_s=DT, camera_height_m=H_CAM, config=EstimatorConfig(filter=filter_name))


EGO = none_egomotion([0.0])


class Recorder:
    def __init__(self) -> None:
        self.results: list[FrameResult] = []
        self.closed = 0

    def write(self, result: FrameResult) -> None:
        self.results.append(result)

    def close(self) -> None:
        self.closed += 1


# ---------------------------------------------------------------------------- ObservationBatch
def test_batch_measurements_follow_the_cues():
    uv, h, box = observe(np.array([1.0, -1.0]), np.array([10.0, 20.0]))
    b = ObservationBatch(0, 0.0, [4, 7], ("car", "van"), uv, h, box_xyxy=box)
    assert len(b) == 2
    np.testing.assert_array_equal(b.measurements(("contact", "height")), np.column_stack([uv, h]))
    np.testing.assert_array_equal(b.measurements(("contact",)), uv)
    np.testing.assert_array_equal(b.measurements(("height",)), np.column_stack([uv[:, 0], h]))
    assert not b.track_ids.flags.writeable


def test_empty_batch_is_valid():
    b = ObservationBatch(3, 0.3, [], (), np.zeros((0, 2)), [])
    assert len(b) == 0 and b.measurements(("contact", "height")).shape == (0, 3)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        (dict(track_ids=[1, 1]), "unique"),
        (dict(class_names=("car",)), "one row per track"),
        (dict(contact_uv_px=[[1.0, np.nan], [2.0, 3.0]]), "not finite"),
        (dict(ended_track_ids=[2]), "both observed and ended"),
        (dict(box_xyxy=np.zeros((2, 3))), "box_xyxy"),
        (dict(t_s=float("nan")), "t_s"),
        (dict(track_ids=[1.5, 2.0]), "integers"),
        (dict(image_bgr=np.zeros((4, 4), np.uint8)), "image_bgr"),
    ],
)
def test_batch_errors(kwargs, match):
    base = dict(frame_index=0, t_s=0.0, track_ids=[1, 2], class_names=("car", "car"),
                contact_uv_px=[[1.0, 2.0], [3.0, 4.0]], box_height_px=[5.0, 6.0])  # fmt: skip
    base.update(kwargs)
    with pytest.raises(InputDataError, match=match):
        ObservationBatch(**base)


# ---------------------------------------------------------------------------- runs
def test_synthetic_run_writes_every_row_without_nan(tmp_path):
    sinks, paths = make_output_sinks(tmp_path, video_fps=None, plots=False)
    rec = Recorder()
    b = bank()
    summary = run_pipeline(synthetic_source(20), bank=b, ego=EGO, sinks=[*sinks, rec])
    assert summary.status == "completed" and summary.thread_joined and _no_producer_thread()
    assert summary.n_frames == 20 and summary.last_frame_index == 19
    assert summary.n_rows == expected_rows(20) and summary.n_tracks == 3
    assert summary.n_object_steps == expected_rows(20) and summary.estimator_us_per_object_step > 0
    assert rec.closed == 1
    text = paths.csv.read_text()
    assert text.splitlines()[0] == ",".join(TRACK_COLUMNS)
    assert "nan" not in text.lower() and "inf" not in text.lower()
    df = read_tracks_csv(paths.csv)
    assert len(df) == expected_rows(20) and not df.isna().any().any()
    for k in range(20):
        want = sorted(t[0] for t in TRACKS if t[1] <= k <= t[2])
        assert sorted(df.loc[df.frame == k, "track_id"]) == want
    # track 1 ended after frame 9: the bank dropped it (never more than 3 live, 2 at the end)
    assert summary.max_live_tracks <= 3 and len(b) == 2
    # on exact observations the estimates are close to the truth
    last = df[df.frame == 19].set_index("track_id")
    assert last.loc[0, "z_long_m"] == pytest.approx(20.0 - 0.1 * 19, rel=0.05)
    assert last.loc[0, "x_lat_m"] == pytest.approx(-2.0, abs=0.2)
    assert last.loc[2, "z_long_m"] == pytest.approx(15.0 + 0.05 * 14, rel=0.05)
    np.testing.assert_allclose(df["u_px"], np.round(df["u_px"], 2))
    assert set(df["filter"]) == {"switched_sdre"} and set(df["class"]) == {"car"}
    pq = __import__("pandas").read_parquet(paths.parquet)
    assert list(pq.columns) == list(TRACK_COLUMNS) and len(pq) == len(df)
    np.testing.assert_allclose(pq["z_long_m"], df["z_long_m"], atol=1e-4)


@pytest.mark.parametrize("filter_name", ["sdre", "ekf", "geometry"])
def test_every_filter_runs_in_the_framework(tmp_path, filter_name):
    sinks, paths = make_output_sinks(tmp_path, video_fps=None, plots=False)
    summary = run_pipeline(synthetic_source(8), bank=bank(filter_name), ego=EGO, sinks=sinks)
    assert summary.n_rows == expected_rows(8)
    text = paths.csv.read_text()
    assert "nan" not in text.lower()
    df = read_tracks_csv(paths.csv)
    if filter_name == "geometry":
        # no velocity: empty fields in the CSV, nulls in Parquet
        line = text.splitlines()[1].split(",")
        assert line[TRACK_COLUMNS.index("vz_mps")] == "" and line[TRACK_COLUMNS.index("vx_mps")] == ""
        assert df["vz_mps"].isna().all() and df["z_long_m"].notna().all()
        import pyarrow.parquet as pq

        table = pq.read_table(paths.parquet)
        assert table.column("vz_mps").null_count == len(df)
        assert table.column("z_long_m").null_count == 0
    else:
        assert df.notna().all().all()


def test_hundred_objects_in_one_batched_call(tmp_path):
    tracks = tuple((i, 0, 9, -10.0 + 0.2 * i, 10.0 + 0.5 * i, 0.0) for i in range(100))
    rec = Recorder()
    s = run_pipeline(synthetic_source(10, tracks=tracks), bank=bank(), ego=EGO, sinks=[rec])
    assert s.n_rows == 1000 and s.max_live_tracks == 100
    assert all(len(r) == 100 for r in rec.results)


def test_interrupted_run_leaves_complete_csv_and_playable_mp4(tmp_path):
    sinks, paths = make_output_sinks(tmp_path, video_fps=10.0, plots=False)
    seen = []

    def progress(result):
        seen.append(result.frame_index)
        if result.frame_index == 6:
            raise KeyboardInterrupt  # Ctrl-C arriving in the main thread

    summary = run_pipeline(synthetic_source(endless=True, images=True), bank=bank(), ego=EGO,
                           sinks=sinks, progress=progress)  # fmt: skip
    assert summary.status == "interrupted" and summary.last_frame_index == 6
    assert summary.thread_joined and _no_producer_thread()
    df = read_tracks_csv(paths.csv)
    assert sorted(df.frame.unique()) == list(range(7)) and len(df) == expected_rows(7)
    cap = cv2.VideoCapture(str(paths.video))
    assert cap.isOpened()
    n = 0
    while cap.read()[0]:
        n += 1
    cap.release()
    assert n == 7
    assert paths.parquet.is_file()


def test_first_sigint_stops_cleanly_and_restores_the_handler(tmp_path):
    sinks, paths = make_output_sinks(tmp_path, video_fps=None, plots=False, parquet=False)
    before = signal.getsignal(signal.SIGINT)

    def progress(result):
        if result.frame_index == 3:
            signal.raise_signal(signal.SIGINT)

    summary = run_pipeline(synthetic_source(endless=True), bank=bank(), ego=EGO, sinks=sinks,
                           progress=progress)  # fmt: skip
    assert summary.status == "interrupted" and summary.last_frame_index == 3
    assert signal.getsignal(signal.SIGINT) is before
    assert sorted(read_tracks_csv(paths.csv).frame.unique()) == [0, 1, 2, 3]
    assert _no_producer_thread()


def test_stop_event_stops_after_the_current_frame(tmp_path):
    sinks, paths = make_output_sinks(tmp_path, video_fps=None, plots=False)
    stop = threading.Event()

    def progress(result):
        if result.frame_index == 4:
            stop.set()

    s = run_pipeline(synthetic_source(endless=True), bank=bank(), ego=EGO, sinks=sinks,
                     stop_event=stop, progress=progress, queue_size=2)  # fmt: skip
    assert s.status == "stopped" and s.n_frames == 5 and s.thread_joined
    assert sorted(read_tracks_csv(paths.csv).frame.unique()) == list(range(5))


def test_stop_from_another_thread_releases_a_producer_blocked_on_the_full_queue(tmp_path):
    class Slow(Recorder):
        def write(self, result):
            time.sleep(0.05)
            super().write(result)

    stop = threading.Event()
    threading.Timer(0.3, stop.set).start()
    t0 = time.perf_counter()
    s = run_pipeline(synthetic_source(endless=True), bank=bank(), ego=EGO, sinks=[Slow()],
                     stop_event=stop, queue_size=1, handle_sigint=False)  # fmt: skip
    assert time.perf_counter() - t0 < 5.0
    assert s.status == "stopped" and 1 <= s.n_frames < 20 and s.thread_joined and _no_producer_thread()


def test_producer_exception_surfaces_as_a_clean_error(tmp_path):
    sinks, paths = make_output_sinks(tmp_path, video_fps=10.0, plots=False)
    with pytest.raises(PipelineError, match="after frame 6: RuntimeError: boom at frame 7") as info:
        run_pipeline(synthetic_source(20, images=True, fail_after=7), bank=bank(), ego=EGO, sinks=sinks)
    assert isinstance(info.value.__cause__, RuntimeError)
    s = info.value.summary
    assert s.status == "failed" and s.n_frames == 7 and s.thread_joined and _no_producer_thread()
    df = read_tracks_csv(paths.csv)
    assert sorted(df.frame.unique()) == list(range(7)) and len(df) == expected_rows(7)
    cap = cv2.VideoCapture(str(paths.video))
    assert int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) == 7
    cap.release()


def test_exception_before_first_frame():
    def broken():
        raise OSError("camera unplugged")
        yield  # pragma: no cover

    rec = Recorder()
    with pytest.raises(PipelineError, match="before the first frame: OSError") as info:
        run_pipeline(broken(), bank=bank(), ego=EGO, sinks=[rec])
    assert info.value.summary.n_frames == 0 and rec.closed == 1


@pytest.mark.parametrize(
    ("items", "match"),
    [(["not a batch"], "expected ObservationBatch"), ("repeat", "frame_index must increase")],
)
def test_bad_sources(items, match):
    if items == "repeat":
        b = next(synthetic_source(1))
        items = [b, b]
    with pytest.raises(PipelineError, match=match) as info:
        run_pipeline(items, bank=bank(), ego=EGO)
    assert isinstance(info.value.__cause__, InputDataError)


def test_sink_error_propagates_after_a_clean_shutdown(tmp_path):
    class Broken(Recorder):
        def write(self, result):
            if result.frame_index == 2:
                raise OSError("disk full")

    rec, broken = Recorder(), Broken()
    with pytest.raises(OSError, match="disk full"):
        run_pipeline(synthetic_source(endless=True), bank=bank(), ego=EGO, sinks=[rec, broken])
    assert rec.closed == 1 and broken.closed == 1 and _no_producer_thread()


def test_queue_size_is_checked():
    with pytest.raises(InputDataError, match="queue_size"):
        run_pipeline([], bank=bank(), ego=EGO, queue_size=0)


def test_ego_input_of_each_frame_time_is_used():
    from frontal3d.egomotion import EgoMotion

    ego = EgoMotion(t_s=[0.0, 0.45], v_cam_mps=[[0, 0, 5.0], [0, 0, 10.0]],
                    omega_cam_radps=np.zeros((2, 3)), source="test")  # fmt: skip
    seen = []

    class Spy:
        def __init__(self, inner):
            self.inner = inner
            self.config, self.model = inner.config, inner.model

        def update(self, frame_index, ids, y, names, u):
            seen.append(float(u[2]))
            return self.inner.update(frame_index, ids, y, names, u)

        def remove(self, ids):
            self.inner.remove(ids)

        def __len__(self):
            return len(self.inner)

    run_pipeline(synthetic_source(8), bank=Spy(bank()), ego=ego)
    assert seen == [5.0] * 5 + [10.0] * 3


# ---------------------------------------------------------------------------- sources
class StubTracker:
    """Replays TrackStates; stands in for MultiObjectTracker."""

    detect_every, max_misses = 2, 2

    def __init__(self, states):
        self.states = states

    def update(self, frame_bgr, frame_index, t_s):
        return self.states[frame_index]


def _states(k, ids, confirmed, y2, ended=()):
    n = len(ids)
    box = np.array([[100.0, y - 30.0, 140.0, y] for y in y2]).reshape(-1, 4)
    return TrackStates(
        frame_index=k, t_s=k * DT, track_id=np.array(ids, np.int64), class_id=np.full(n, 3),
        box_xyxy=box, contact_uv_px=np.stack([0.5 * (box[:, 0] + box[:, 2]), box[:, 3]], 1),
        score=np.ones(n), truncated=np.zeros(n, bool), source=np.array(["detector"] * n),
        confirmed=np.array(confirmed, bool), class_names={3: "car"}, ended_track_ids=list(ended),
    )  # fmt: skip


def test_perception_front_end_filters_and_passes_the_trackers_ended_tracks():
    states = [_states(0, [0, 1], [True, False], [150, 150]),
              _states(1, [0, 1, 2], [True, True, True], [150, 150, 187.5])]  # fmt: skip
    states += [_states(k, [1], [True], [150], ended=[0, 2] if k == 3 else ()) for k in range(2, 8)]
    frames = [Frame(k, k * DT, np.zeros((188, 620, 3), np.uint8)) for k in range(8)]
    out = list(perception_observations(frames, StubTracker(states), keep_images=True))
    assert out[0].track_ids.tolist() == [0]  # tentative track 1 left out
    assert out[1].track_ids.tolist() == [0, 1]  # track 2 touches the bottom border: no contact
    assert out[1].class_names == ("car", "car") and out[1].sources == ("detector", "detector")
    np.testing.assert_allclose(out[1].box_height_px, [30.0, 30.0])
    assert out[0].image_bgr is frames[0].image_bgr
    ended = {k: b.ended_track_ids.tolist() for k, b in enumerate(out) if b.ended_track_ids.size}
    assert ended == {3: [0, 2]}  # exactly when the tracker says so (no timeout of its own)
    incl = list(perception_observations(frames[:1], StubTracker(states), include_tentative=True))
    assert incl[0].track_ids.tolist() == [0, 1] and incl[0].image_bgr is None


def test_tracker_ended_tracks_leave_the_bank():
    """A real MultiObjectTracker over a fed detection schedule: the bank holds only live tracks."""
    from frontal3d.perception.detections import Detections
    from frontal3d.perception.tracking import MultiObjectTracker

    class StillBox:
        def init(self, frame_bgr, box_xyxy):
            self.box = np.asarray(box_xyxy, float).copy()

        def update(self, frame_bgr):
            return True, self.box.copy()

    class FedTracker(MultiObjectTracker):
        def update(self, frame_bgr, frame_index, t_s, *, detections=None):
            boxes = [[100, 120, 140, 150]] + ([[300, 110, 350, 150]] if frame_index < 12 else [])
            d = Detections(np.array(boxes, float), [0.9] * len(boxes), [3] * len(boxes), {3: "car"})
            return super().update(frame_bgr, frame_index, t_s,
                                  detections=d if frame_index % 5 == 0 else None)  # fmt: skip

    tracker = FedTracker(box_tracker_factory=StillBox, reid_max_age=0, max_misses=1)
    frames = [Frame(k, k * DT, np.zeros((188, 620, 3), np.uint8)) for k in range(25)]
    batches = list(perception_observations(frames, tracker))
    ended = {b.frame_index: b.ended_track_ids.tolist() for b in batches if b.ended_track_ids.size}
    assert ended == {15: [1]}  # track 1 last detected at 10, missed at 15
    b = bank()
    s = run_pipeline(batches, bank=b, ego=EGO)
    assert s.max_live_tracks == 2 and len(b) == 1 and b.ids.tolist() == [0]


def _marked_frames(n: int) -> list[Frame]:
    rng = np.random.default_rng(9)
    tex = rng.integers(0, 256, (30, 40, 3), dtype=np.uint8)
    out = []
    for k in range(n):
        img = np.full((188, 620, 3), 70, np.uint8)
        x = 100 + 3 * k
        img[120:150, x : x + 40] = tex
        img[0, 0, 0] = k
        out.append(Frame(k, k * DT, img))
    return out


class MarkDetector:
    class_names = {3: "car"}

    def detect(self, frame_bgr):
        from frontal3d.perception.detections import Detections

        x = 100 + 3 * int(frame_bgr[0, 0, 0])
        return Detections([[x, 120, x + 40, 150]], [0.9], [3], self.class_names)


def test_detection_ahead_gives_the_batches_of_the_synchronous_front_end():
    from frontal3d.perception.tracking import MultiObjectTracker

    frames = _marked_frames(17)
    runs = []
    for ahead in (False, True):
        tracker = MultiObjectTracker(MarkDetector(), detect_every=4, flow="klt")
        runs.append(list(perception_observations(frames, tracker, detect_ahead=ahead)))
    assert sum(len(b) for b in runs[0]) > 10
    for a, b in zip(*runs, strict=True):
        assert a.track_ids.tolist() == b.track_ids.tolist() and a.sources == b.sources
        np.testing.assert_array_equal(a.contact_uv_px, b.contact_uv_px)
    used = MultiObjectTracker(MarkDetector(), detect_every=4, flow="klt")
    used.update(frames[0].image_bgr, 0, 0.0)
    with pytest.raises(InputDataError, match="detect_ahead: frame 1 is a detector frame ahead"):
        list(perception_observations(frames[1:], used, detect_ahead=True))
    with pytest.raises(InputDataError, match="no detector"):
        list(perception_observations(frames, MultiObjectTracker(flow="klt"), detect_ahead=True))


def test_kitti_truth_boxes_run_through_the_framework(kitti_dir, tmp_path):
    from frontal3d.egomotion import from_kitti_sequence
    from frontal3d.eval.truth import kitti_truth
    from frontal3d.io.kitti import KittiSequence

    seq = KittiSequence.open(kitti_dir)
    tracks = kitti_truth(seq).tracked_boxes()
    size = seq.image_size
    batches = list(tracked_box_observations(tracks, t_s=seq.timestamps_s, image_size=size))
    assert [b.frame_index for b in batches] == list(range(seq.n_frames))
    assert all(b.sources == ("truth",) * len(b) for b in batches)
    # label track 3 ends at frame 114 and track 4 at 120 (sequence 0000)
    assert 3 in batches[115].ended_track_ids.tolist() and 4 in batches[121].ended_track_ids.tolist()
    # the border rule: no box whose bottom is within 2 px of the lower border
    assert all((b.box_xyxy[:, 3] < size[1] - 2.0).all() for b in batches if len(b))
    assert sum(len(b) for b in batches) == int((tracks.box_xyxy[:, 3] < size[1] - 2.0).sum())
    sinks, paths = make_output_sinks(tmp_path, video_fps=None, plots=False, parquet=False)
    b = make_bank(seq.intrinsics, dt_s=0.1036, camera_height_m=1.65)
    s = run_pipeline(batches, bank=b, ego=from_kitti_sequence(seq), sinks=sinks)
    assert s.n_frames == seq.n_frames and s.n_rows == sum(len(x) for x in batches)
    assert len(b) < s.max_live_tracks  # ended tracks were removed
    df = read_tracks_csv(paths.csv)
    assert df.notna().all().all() and (df.z_long_m > 0).all()


def _image_folder(tmp_path: Path, n: int = 3) -> Path:
    d = tmp_path / "imgs"
    d.mkdir()
    for k in range(n):
        cv2.imwrite(str(d / f"{k:04d}.png"), np.zeros((48, 64, 3), np.uint8))
    return d


def test_open_source_needs_calib_for_images_and_video(tmp_path):
    d = _image_folder(tmp_path)
    with pytest.raises(CalibrationError, match="--calib"):
        open_source(d)
    cal = tmp_path / "cam.json"
    cal.write_text(json.dumps({"fx": 50.0, "fy": 50.0, "cx": 32.0, "cy": 24.0}))
    with pytest.raises(InputDataError, match="--fps"):
        open_source(d, calib=cal)
    src = open_source(d, calib=cal, fps=5.0)
    assert src.kind == "images" and src.n_frames == 3 and src.dt_s == pytest.approx(0.2)
    assert src.intrinsics.width_px == 64 and src.intrinsics.height_px == 48
    assert [f.index for f in src.frames(max_frames=2)] == [0, 1]
    cal.write_text(json.dumps({"fx": 50.0, "fy": 50.0, "cx": 32.0, "cy": 24.0, "width_px": 128}))
    with pytest.raises(CalibrationError, match="width_px = 128"):
        open_source(d, calib=cal, fps=5.0)
    with pytest.raises(InputDataError, match="source not found"):
        open_source(tmp_path / "nothing")


@pytest.mark.parametrize(
    ("content", "match"),
    [("{", "not valid JSON"), ('{"fx": 1, "fy": 1}', "missing intrinsics"),
     ('{"fx": "a", "fy": 1, "cx": 1, "cy": 1}', "fx: expected a number"), ("[1]", "JSON object")],
)
def test_camera_file_errors(tmp_path, content, match):
    p = tmp_path / "c.json"
    p.write_text(content)
    with pytest.raises(CalibrationError, match=match):
        load_camera_file(p)


def test_camera_file_accepts_K(tmp_path):
    p = tmp_path / "c.json"
    p.write_text(json.dumps({"K": [[700, 0, 600], [0, 710, 180], [0, 0, 1]], "camera_height_m": 1.4}))
    c = load_camera_file(p)
    assert (c.fx_px, c.fy_px, c.cx_px, c.cy_px, c.camera_height_m) == (700, 710, 600, 180, 1.4)


def _calibration_file(tmp_path: Path, intr: CameraIntrinsics, *, fitted: bool = True) -> Path:
    from frontal3d.io.camera_file import Calibration, save_calibration
    from frontal3d.models.observation import DoubleExponential

    de = DoubleExponential(a1=120.0, b1=0.12, a2=60.0, b2=0.01, c0=30.0) if fitted else None
    cal = Calibration(intrinsics=intr, camera_height_m=1.4, pitch_rad=-0.01, double_exponential=de,
                      depth_range_m=(5.0, 40.0), source="test")  # fmt: skip
    return save_calibration(cal, tmp_path / "calib.json")


def test_open_source_reads_a_calibration_file_and_its_vertical_models(tmp_path):
    from frontal3d.models.observation import DoubleExponential, GroundPlane

    d = _image_folder(tmp_path)
    intr = CameraIntrinsics(fx=50.0, fy=51.0, cx=32.0, cy=24.0, width_px=64, height_px=48)
    cal = _calibration_file(tmp_path, intr)
    src = open_source(d, calib=cal, fps=5.0)
    assert src.intrinsics == intr and src.camera_file is not None and src.camera_file.kind == "calibration"
    assert (src.camera_height_m, src.pitch_rad) == (1.4, -0.01)
    gp = src.vertical_model()
    assert isinstance(gp, GroundPlane) and (gp.camera_height_m, gp.pitch_rad, gp.fy_px) == (1.4, -0.01, 51.0)
    assert isinstance(src.vertical_model("fitted"), DoubleExponential)
    assert src.vertical_model(camera_height_m=1.4) == gp
    with pytest.raises(CalibrationError, match="--camera-height 1.6 m disagrees with the calibration's 1.4"):
        src.vertical_model(camera_height_m=1.6)
    with pytest.raises(InputDataError, match="vertical: expected"):
        src.vertical_model("spline")  # type: ignore[arg-type]
    b = make_bank(src.intrinsics, dt_s=0.2, vertical=src.vertical_model("fitted"))
    assert isinstance(b.model.vertical, DoubleExponential)
    c = load_camera_file(cal)
    assert (c.fx_px, c.fy_px, c.cx_px, c.cy_px, c.width_px, c.height_px, c.camera_height_m, c.pitch_rad) == (
        50.0, 51.0, 32.0, 24.0, 64, 48, 1.4, -0.01)
    wrong = _calibration_file(tmp_path, CameraIntrinsics(fx=50.0, fy=51.0, cx=32.0, cy=24.0, width_px=128,
                                                         height_px=96))  # fmt: skip
    with pytest.raises(CalibrationError, match="width_px = 128 but the frames are 64x48 px"):
        open_source(d, calib=wrong, fps=5.0)
    # a plain intrinsics file: the level (or its pitched) ground plane; no fitted model
    plain = tmp_path / "cam.json"
    plain.write_text(json.dumps({"fx": 50.0, "fy": 50.0, "cx": 32.0, "cy": 24.0, "camera_height_m": 1.2}))
    src = open_source(d, calib=plain, fps=5.0)
    assert src.vertical_model().pitch_rad == 0.0 and src.vertical_model().camera_height_m == 1.2
    assert src.vertical_model(camera_height_m=1.7).camera_height_m == 1.7  # overrides a plain file's
    with pytest.raises(CalibrationError, match="plain intrinsics file"):
        src.vertical_model("fitted")


def test_open_source_on_kitti_takes_a_calibration_for_its_own_camera(kitti_dir, tmp_path):
    from frontal3d.io.kitti import KittiSequence

    seq = KittiSequence.open(kitti_dir, camera=3)
    src = open_source(kitti_dir, calib=_calibration_file(tmp_path, seq.intrinsics))
    assert src.intrinsics == seq.intrinsics and src.camera_height_m == 1.4
    assert src.vertical_model().pitch_rad == -0.01
    i = seq.intrinsics
    other = CameraIntrinsics(fx=i.fx, fy=i.fy, cx=i.cx + 2.0, cy=i.cy, width_px=i.width_px,
                             height_px=i.height_px)  # e.g. another camera of the rig  # fmt: skip
    with pytest.raises(CalibrationError, match="another camera or image scale"):
        open_source(kitti_dir, calib=_calibration_file(tmp_path, other))
    with pytest.raises(CalibrationError, match="needs --calib"):
        open_source(kitti_dir).vertical_model("fitted")


def test_resolve_ego(tmp_path):
    d = _image_folder(tmp_path)
    cal = tmp_path / "cam.json"
    cal.write_text(json.dumps({"fx": 50.0, "fy": 50.0, "cx": 32.0, "cy": 24.0, "fps": 10}))
    src = open_source(d, calib=cal)
    ego, note = resolve_ego(src, no_ego=True)
    assert ego.source == "none" and "relative motion" in note
    ego, note = resolve_ego(src)
    assert ego.source == "none" and "no ego-motion given" in note
    with pytest.raises(InputDataError, match="at most one"):
        resolve_ego(src, no_ego=True, twist_csv=tmp_path / "x.csv")
    poses = tmp_path / "poses.txt"
    rows = [[1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0.5 * k] for k in range(3)]
    poses.write_text("\n".join(" ".join(map(str, r)) for r in rows))
    ego, note = resolve_ego(src, kitti_poses=poses)
    np.testing.assert_allclose(ego.at(0.05)[0], [0.0, 0.0, 5.0])
    assert note is None


def test_resolve_ego_kitti_defaults_to_its_poses(kitti_dir):
    src = open_source(kitti_dir)
    assert src.kind == "kitti" and src.dt_s == pytest.approx(0.1036, abs=0.002)
    ego, note = resolve_ego(src)
    assert ego.source.startswith("poses:") and note is None


def test_open_source_on_a_video(tmp_path):
    vid = tmp_path / "v.mp4"
    w = cv2.VideoWriter(str(vid), cv2.VideoWriter_fourcc(*"mp4v"), 25.0, (64, 48))
    for k in range(4):
        w.write(np.full((48, 64, 3), 30 * k, np.uint8))
    w.release()
    cal = tmp_path / "cam.json"
    cal.write_text(json.dumps({"fx": 50.0, "fy": 50.0, "cx": 32.0, "cy": 24.0, "camera_height_m": 1.3}))
    src = open_source(vid, calib=cal)
    assert src.kind == "video" and src.dt_s == pytest.approx(0.04) and src.camera_height_m == 1.3
    assert src.n_frames == 4 and (src.intrinsics.width_px, src.intrinsics.height_px) == (64, 48)
    frames = list(src.frames())
    assert [f.index for f in frames] == [0, 1, 2, 3] and frames[3].t_s == pytest.approx(0.12)
    # --fps re-times the frames: k / fps
    slow = open_source(vid, calib=cal, fps=10.0)
    assert slow.dt_s == pytest.approx(0.1) and list(slow.frames())[3].t_s == pytest.approx(0.3)
    with pytest.raises(CalibrationError, match="video"):
        open_source(vid)
    with pytest.raises(InputDataError, match="fps"):
        open_source(vid, calib=cal, fps=-1.0)


def test_open_source_on_an_empty_folder(tmp_path):
    cal = tmp_path / "cam.json"
    cal.write_text(json.dumps({"fx": 50.0, "fy": 50.0, "cx": 32.0, "cy": 24.0}))
    (tmp_path / "empty").mkdir()
    with pytest.raises(InputDataError, match="no images"):
        open_source(tmp_path / "empty", calib=cal, fps=10)
