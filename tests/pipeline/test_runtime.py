"""run_pipeline: synthetic observation sources, every filter, shutdown paths and error handling."""

from __future__ import annotations

import signal
import threading
import time

import cv2
import numpy as np
import pytest
from pipeline_helpers import DT, H_CAM, INTR, observe

from frontal3d.egomotion import none_egomotion
from frontal3d.errors import InputDataError
from frontal3d.io.video import Frame
from frontal3d.pipeline import (
    FrameResult,
    ObservationBatch,
    PipelineError,
    make_bank,
    perception_observations,
    run_pipeline,
)
from frontal3d.pipeline.estimation import EstimatorConfig
from frontal3d.pipeline.outputs import TRACK_COLUMNS, TTC_COLUMNS, make_output_sinks, read_tracks_csv


def _no_producer_thread() -> bool:
    return not any(t.name == "frontal3d-producer" and t.is_alive() for t in threading.enumerate())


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
            scores=0.5 + 0.1 * ids,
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
    assert "nan" not in text.lower()
    df = read_tracks_csv(paths.csv)
    # "inf" only as the unbounded end of an interval; empty only in the time to collision
    finite = df.drop(columns=["z_hi_m", *TTC_COLUMNS]).select_dtypes("number")
    assert np.isfinite(finite.to_numpy()).all()
    assert len(df) == expected_rows(20) and not df.drop(columns=list(TTC_COLUMNS)).isna().any().any()
    assert (df.z_lo_m <= df.z_long_m).all() and (df.z_long_m <= df.z_hi_m).all()
    assert (df.x_lo_m <= df.x_lat_m).all() and (df.x_lat_m <= df.x_hi_m).all()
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
    # the box and score columns are the batches' boxes and scores
    np.testing.assert_allclose(df["score"], 0.5 + 0.1 * df["track_id"], atol=1e-9)
    np.testing.assert_allclose(0.5 * (df["box_x1_px"] + df["box_x2_px"]), df["u_px"], atol=0.011)
    np.testing.assert_allclose(df["box_y2_px"], df["v_px"], atol=0.006)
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
        assert df.drop(columns=list(TTC_COLUMNS)).notna().all().all()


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

        def update(self, frame_index, ids, y, names, u, valid=None):
            seen.append(float(u[2]))
            return self.inner.update(frame_index, ids, y, names, u, valid)

        def remove(self, ids):
            self.inner.remove(ids)

        def __len__(self):
            return len(self.inner)

    run_pipeline(synthetic_source(8), bank=Spy(bank()), ego=ego)
    assert seen == [5.0] * 5 + [10.0] * 3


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
