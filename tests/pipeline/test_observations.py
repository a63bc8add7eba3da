"""The one observation builder and border rule, the tracked-box source and the perception front end."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from pipeline_helpers import DT

from frontal3d.errors import InputDataError
from frontal3d.io.video import Frame
from frontal3d.perception.tracked_boxes import TrackedBoxes
from frontal3d.perception.tracking import TrackStates
from frontal3d.pipeline import (
    BOTTOM_MARGIN_PX,
    contact_visible,
    make_bank,
    observation_batch,
    perception_observations,
    run_pipeline,
    tracked_box_observations,
)
from frontal3d.pipeline.outputs import TTC_COLUMNS, make_output_sinks, read_tracks_csv
from frontal3d.pipeline.visibility import CUT_BOTTOM, CUT_LEFT, CUT_RIGHT, CUT_TOP


def test_observation_batch_flags_the_border_and_keeps_every_box():
    boxes = [[10, 20, 30, 60], [0, 30, 20, 97.9], [80, 10, 100, 98.1], [40, 0, 60, 50]]
    b = observation_batch(
        3,
        0.3,
        track_ids=[1, 2, 3, 4],
        box_xyxy=boxes,
        class_names=["Car", "van", "car", "Bus"],
        image_size=(100, 100),
        ended_track_ids=[9],
        sources=["a", "b", "c", "d"],
    )
    assert BOTTOM_MARGIN_PX == 2.0
    assert b.track_ids.tolist() == [1, 2, 3, 4]  # every box is observed, with its visibility
    # 2 touches the left border, 3 the right one and its bottom is within 2 px of the lower one, 4 the top
    assert b.visibility.tolist() == [0, CUT_LEFT, CUT_BOTTOM | CUT_RIGHT, CUT_TOP]
    assert b.class_names == ("car", "van", "car", "bus") and b.sources == ("a", "b", "c", "d")
    assert b.contact_uv_px.tolist() == [[20.0, 60.0], [10.0, 97.9], [90.0, 98.1], [50.0, 50.0]]
    assert b.box_height_px.tolist() == [40.0, 67.9, 88.1, 50.0]
    assert b.edges_px.tolist() == [list(map(float, x)) for x in boxes]
    assert b.ended_track_ids.tolist() == [9]
    assert contact_visible(np.array(boxes), 100).tolist() == [True, True, False, True]
    with pytest.raises(InputDataError, match="expected one box"):
        observation_batch(
            0, 0.0, track_ids=[1, 2], box_xyxy=[[0, 0, 1, 1]], class_names=["car"] * 2, image_size=(10, 10)
        )


def test_tracked_box_observations_yield_every_frame_with_ends_and_images():
    tb = TrackedBoxes(
        [0, 0, 1, 3], [1, 2, 1, 1], [[0, 0, 5, 5], [5, 5, 9, 9.5], [1, 1, 5, 6], [2, 2, 6, 7]], ["car"] * 4
    )
    frames = [Frame(k, 0.1 * k, np.full((10, 10, 3), k, np.uint8)) for k in (0, 2, 3)]  # frame 1 undecodable
    out = list(tracked_box_observations(tb, t_s=0.1 * np.arange(5), image_size=(10, 10), frames=frames))
    assert [b.frame_index for b in out] == [0, 1, 2, 3, 4]
    assert [b.track_ids.tolist() for b in out] == [[1, 2], [1], [], [1], []]
    # track 2 touches the bottom (and the right border)
    assert out[0].visibility.tolist() == [CUT_LEFT | CUT_TOP, CUT_BOTTOM | CUT_RIGHT]
    assert [b.ended_track_ids.tolist() for b in out] == [[], [2], [], [], [1]]
    assert [None if b.image_bgr is None else int(b.image_bgr[0, 0, 0]) for b in out] == [0, None, 2, 3, None]
    assert out[0].sources == ("external", "external")
    with pytest.raises(InputDataError, match="rows for frame 3 but the source has 2 frames"):
        list(tracked_box_observations(tb, t_s=[0.0, 0.1], image_size=(10, 10)))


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
    assert out[1].track_ids.tolist() == [0, 1, 2]
    assert (out[1].visibility[2] & CUT_BOTTOM) and not (out[1].visibility[:2] & CUT_BOTTOM).any()
    assert out[1].class_names == ("car",) * 3 and out[1].sources == ("detector",) * 3
    np.testing.assert_allclose(out[1].box_height_px[:2], [30.0, 30.0])
    assert out[0].image_bgr is frames[0].image_bgr
    ended = {k: b.ended_track_ids.tolist() for k, b in enumerate(out) if b.ended_track_ids.size}
    assert ended == {3: [0, 2]}  # exactly when the tracker says so (no timeout of its own)
    incl = list(perception_observations(frames[:1], StubTracker(states), include_tentative=True))
    assert incl[0].track_ids.tolist() == [0, 1] and incl[0].image_bgr is None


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
    # every box observed; those whose bottom is within 2 px of the lower border flagged as cut
    assert sum(len(b) for b in batches) == len(tracks)
    for b in batches:
        np.testing.assert_array_equal((b.visibility & CUT_BOTTOM) > 0, b.box_xyxy[:, 3] >= size[1] - 2.0)
    n_cut = sum(int(((b.visibility & CUT_BOTTOM) > 0).sum()) for b in batches)
    assert n_cut > 0
    sinks, paths = make_output_sinks(tmp_path, video_fps=None, plots=False, parquet=False)
    b = make_bank(seq.intrinsics, dt_s=0.1036, camera_height_m=1.65)
    s = run_pipeline(batches, bank=b, ego=from_kitti_sequence(seq), sinks=sinks)
    assert s.n_frames == seq.n_frames and s.n_rows == sum(len(x) for x in batches)  # cut ones too
    assert len(b) < s.max_live_tracks  # ended tracks were removed
    df = read_tracks_csv(paths.csv)
    assert df.drop(columns=[*TTC_COLUMNS, "score"]).notna().all().all() and (df.z_long_m > 0).all()
    assert df["score"].isna().all()  # truth boxes carry no score
    # the box columns are the boxes fed, row by row
    fed = pd.DataFrame({"frame": tracks.frame, "track_id": tracks.track_id, "x1": tracks.box_xyxy[:, 0],
                        "y2": tracks.box_xyxy[:, 3]})  # fmt: skip
    j = df.merge(fed, on=["frame", "track_id"], how="left")
    assert np.allclose(j["box_x1_px"], j["x1"], atol=0.006)  # 2 decimals written
    assert np.allclose(j["box_y2_px"], j["y2"], atol=0.006)
