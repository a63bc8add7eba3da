"""Tentative tracks reported early (``tentative_min_score``): the ``confirmed`` column end to end."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from frontal3d.errors import InputDataError
from frontal3d.io.video import Frame
from frontal3d.perception.detections import Detections
from frontal3d.perception.tracking import MultiObjectTracker
from frontal3d.pipeline import FrameResult, ObservationBatch
from frontal3d.pipeline.observations import perception_observations
from frontal3d.pipeline.outputs import TRACK_COLUMNS, TracksCsvWriter, TracksParquetWriter, read_tracks_csv

IMG = np.random.default_rng(1).integers(0, 255, (120, 200, 3), dtype=np.uint8)
NAMES = {3: "car"}


class _Feed:
    """A high-score box at frame 0, a low-score one at frame 0 too, both again at frame 5."""

    class_names = NAMES

    def detect(self, frame_bgr):
        b = np.array([[20.0, 40.0, 70.0, 90.0], [120.0, 50.0, 160.0, 80.0]])
        return Detections(b, [0.9, 0.5], [3, 3], NAMES)


def _batches(**kw):
    mot = MultiObjectTracker(_Feed(), detect_every=5, reid_max_age=0)
    frames = (Frame(k, 0.1 * k, IMG) for k in range(7))
    return list(perception_observations(frames, mot, **kw))


def test_high_score_tentative_tracks_are_reported_with_confirmed_false():
    plain = _batches()
    assert [len(b) for b in plain] == [0, 0, 0, 0, 0, 2, 2]  # confirmed at the 2nd detector frame
    early = _batches(tentative_min_score=0.7)
    assert [len(b) for b in early] == [1, 1, 1, 1, 1, 2, 2]  # the 0.9 box from frame 0, not the 0.5
    assert [b.confirmed.tolist() for b in early[:2]] == [[False], [False]]
    assert early[5].confirmed.tolist() == [True, True] and early[0].track_ids[0] in early[5].track_ids
    assert all(b.confirmed.all() for b in plain)
    # each batch carries the tracker's score: its last detection's, also on the Median-flow frames
    assert [b.scores.tolist() for b in early[:2]] == [[0.9], [0.9]]
    assert sorted(plain[6].scores.tolist()) == [0.5, 0.9]


def _result(confirmed) -> FrameResult:
    n = len(confirmed)
    box = np.array([[10.0 + 40 * i, 20.0, 40.0 + 40 * i, 60.0] for i in range(n)])
    uv = np.stack([0.5 * (box[:, 0] + box[:, 2]), box[:, 3]], axis=1)
    batch = ObservationBatch(0, 0.0, list(range(n)), ("car",) * n, uv, box[:, 3] - box[:, 1], box_xyxy=box,
                             confirmed=np.array(confirmed))  # fmt: skip
    one = np.ones(n)
    return FrameResult(batch=batch, filter="geometry", track_ids=np.arange(n), class_names=("car",) * n,
                       rows=np.arange(n), u_px=uv[:, 0], v_px=uv[:, 1], z_long_m=10 * one, x_lat_m=one,
                       vz_mps=one * np.nan, vx_mps=one * np.nan, std_z_m=one, std_x_m=one,
                       reinit=np.zeros(n, bool), confirmed=np.array(confirmed))  # fmt: skip


def test_csv_and_parquet_carry_the_flag_after_filter(tmp_path):
    import pyarrow.parquet as pq

    # confirmed after filter, then the box and score columns added later (readers by name keep working)
    assert TRACK_COLUMNS[TRACK_COLUMNS.index("filter") + 1] == "confirmed"
    assert TRACK_COLUMNS[-8:] == ("box_x1_px", "box_y1_px", "box_x2_px", "box_y2_px", "score",
                                  "cues", "occluded", "truncated")
    csv, pqt = TracksCsvWriter(tmp_path / "t.csv"), TracksParquetWriter(tmp_path / "t.parquet")
    for w in (csv, pqt):
        w.write(_result([True, False]))
        w.close()
    lines = (tmp_path / "t.csv").read_text().splitlines()
    assert ",filter,confirmed," in lines[0] and ",true," in lines[1] and ",false," in lines[2]
    df = read_tracks_csv(tmp_path / "t.csv")
    assert df["confirmed"].dtype == bool and df["confirmed"].tolist() == [True, False]
    assert df[["box_x1_px", "box_y1_px", "box_x2_px", "box_y2_px"]].to_numpy().tolist() == [
        [10.0, 20.0, 40.0, 60.0], [50.0, 20.0, 80.0, 60.0]]
    assert df["score"].isna().all()  # the batch gave none
    # a file written before the box and score columns is read, those columns NaN
    n_old = TRACK_COLUMNS.index("confirmed") + 1
    old = tmp_path / "old.csv"
    old.write_text("\n".join(",".join(line.split(",")[:n_old]) for line in lines) + "\n")
    df_old = read_tracks_csv(old)
    assert tuple(df_old.columns) == TRACK_COLUMNS and df_old["box_x1_px"].isna().all()
    pd.testing.assert_frame_equal(df_old.iloc[:, :n_old], df.iloc[:, :n_old])
    t = pq.read_table(tmp_path / "t.parquet")
    assert str(t.schema.field("confirmed").type) == "bool" and t.column("confirmed").to_pylist() == [
        True,
        False,
    ]
    bad = tmp_path / "bad.csv"
    bad.write_text("\n".join([lines[0], lines[1].replace(",true,", ",maybe,")]) + "\n")
    with pytest.raises(InputDataError, match="data row 1: confirmed: expected true or false, got 'maybe'"):
        read_tracks_csv(bad)
    with pytest.raises(InputDataError, match="confirmed must be 2 booleans"):
        ObservationBatch(0, 0.0, [0, 1], ("car", "car"), np.zeros((2, 2)), np.ones(2), confirmed=np.ones(2))


def test_run_source_checks_the_option(tmp_path):
    from frontal3d.perception.tracked_boxes import TrackedBoxes
    from frontal3d.pipeline.run import run_source

    tracks = TrackedBoxes(np.array([0]), np.array([1]), np.array([[40.0, 40.0, 80.0, 70.0]]), ("car",))
    with pytest.raises(
        InputDataError, match="tentative_min_score: the tracker's option, not used with tracks"
    ):
        run_source(None, ego=None, out_dir=None, tracks=tracks, tentative_min_score=0.7)  # type: ignore[arg-type]
    with pytest.raises(InputDataError, match=r"tentative_min_score: expected a score in \[0, 1\], got 2"):
        run_source(None, ego=None, out_dir=None, tentative_min_score=2)  # type: ignore[arg-type]
    with pytest.raises(InputDataError, match="schedule: expected 'adaptive' or 'fixed', got 'often'"):
        run_source(None, ego=None, out_dir=None, schedule="often")  # type: ignore[arg-type]
    with pytest.raises(InputDataError, match="start_score: for a built detector"):
        run_source(None, ego=None, out_dir=None, start_score=0.5)  # type: ignore[arg-type]
    with pytest.raises(InputDataError, match="extend_score: options of a detector spec, not used with"):
        run_source(None, ego=None, out_dir=None, tracks=tracks, extend_score=0.2)  # type: ignore[arg-type]


@pytest.mark.data
def test_kitti_run_reports_from_frame_0(kitti_dir, tmp_path):
    from frontal3d.pipeline.ego import resolve_ego
    from frontal3d.pipeline.run import run_source
    from frontal3d.pipeline.sources import open_source

    src = open_source(kitti_dir)
    ego, _ = resolve_ego(src)
    s, paths = run_source(src, ego=ego, out_dir=tmp_path / "o", max_frames=12, video=False, plots=False,
                          tentative_min_score=0.7, handle_sigint=False)  # fmt: skip
    df = read_tracks_csv(paths.csv)
    first = df[df.frame == 0]
    assert len(first) >= 1 and not first.confirmed.any()  # measured: output from frame 0
    later = df[df.track_id.isin(first.track_id) & (df.frame >= 1)]
    assert later.confirmed.all() and len(later) > 0  # the same ids, confirmed at frame 1 (adaptive)
    assert isinstance(pd.read_parquet(paths.parquet)["confirmed"].iloc[0], np.bool_ | bool)
    fixed, paths = run_source(src, ego=ego, out_dir=tmp_path / "f", max_frames=12, video=False, plots=False,
                              tentative_min_score=0.7, handle_sigint=False, schedule="fixed")  # fmt: skip
    df = read_tracks_csv(paths.csv)
    assert not df[df.frame < 5].confirmed.any() and df[df.frame == 5].confirmed.any()
    assert fixed.n_detector_frames == 3 and s.n_detector_frames > 3  # frames 0, 5, 10; more when adaptive
