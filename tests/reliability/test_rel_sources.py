"""Reliability of the frame sources: missing, empty, unreadable, truncated; corrupt frames; times that
go backwards or repeat."""

from __future__ import annotations

import logging
from pathlib import Path

import cv2
import numpy as np
import pytest
from relhelpers import CAMERA_JSON, batches, camera_json, image_folder, kitti_sequence, video

from frontal3d.egomotion import none_egomotion, read_twist_csv
from frontal3d.errors import InputDataError
from frontal3d.io.kitti import KittiSequence, read_labels, read_timestamps
from frontal3d.io.video import ImageFolderReader, KittiSequenceReader, VideoFileReader, open_frames
from frontal3d.pipeline import PipelineError, make_bank, open_source, run_pipeline
from frontal3d.pipeline.outputs import TRACK_COLUMNS, TTC_COLUMNS, make_output_sinks, read_tracks_csv

VIDEO_LOG = "frontal3d.io.video"


# ------------------------------------------------------------------ missing, empty, unreadable
def test_missing_source_is_an_input_error(tmp_path):
    for opener in (open_frames, lambda p: open_source(p, calib=camera_json(tmp_path / "c.json"))):
        with pytest.raises(InputDataError, match="source not found"):
            opener(tmp_path / "absent.mp4")


@pytest.mark.parametrize("kind", ["empty_folder", "no_images", "zero_byte_video", "not_a_video"])
def test_empty_source_is_an_input_error(tmp_path, kind):
    p = tmp_path / "src"
    if kind in ("empty_folder", "no_images"):
        p.mkdir()
        if kind == "no_images":
            (p / "notes.txt").write_text("x")
    else:
        p = tmp_path / "src.mp4"
        p.write_bytes(b"" if kind == "zero_byte_video" else b"\x00\x01" * 500)
    with pytest.raises(InputDataError, match="no images|cannot open video|no decodable frame"):
        open_source(p, calib=camera_json(tmp_path / "c.json"))


def test_folder_of_unreadable_images_is_an_input_error(tmp_path):
    src = image_folder(tmp_path / "imgs", 4, spoiled={k: "garbage" for k in range(4)})
    with pytest.raises(InputDataError, match="no decodable frame"):
        open_source(src, calib=camera_json(tmp_path / "c.json"))


@pytest.mark.parametrize("reader", ["labels", "timestamps", "twist_csv"])
def test_unreadable_text_file_is_an_input_error(tmp_path, monkeypatch, reader):
    """No read permission (simulated: the tests may run as root, who reads anything)."""
    p = tmp_path / "f.txt"
    p.write_text("t_s,vx_mps,vy_mps,vz_mps,wx_radps,wy_radps,wz_radps\n0,0,0,0,0,0,0\n")

    def denied(*args, **kwargs):  # noqa: ANN002, ANN003
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(Path, "read_text", denied)
    monkeypatch.setattr("pandas.read_csv", denied)
    fn = {"labels": read_labels, "timestamps": read_timestamps, "twist_csv": read_twist_csv}[reader]
    with pytest.raises(InputDataError, match="Permission denied"):
        fn(p)


# ----------------------------------------------------------------------------- truncated video
def test_truncated_mp4_is_an_input_error(tmp_path):
    """MP4 keeps its index (moov) at the end: a file cut short cannot be opened at all."""
    full = video(tmp_path / "v.mp4", 30)
    cut = tmp_path / "cut.mp4"
    cut.write_bytes(full.read_bytes()[: full.stat().st_size // 2])
    with pytest.raises(InputDataError, match="cannot open video"):
        VideoFileReader(cut)


def test_truncated_avi_yields_the_frames_before_the_cut(tmp_path, caplog):
    """A stream format (MJPG AVI) cut at 50 %: the frames before the cut, with their own times; the
    missing tail is the end of the stream, not a skipped frame; the pipeline completes on them."""
    path = tmp_path / "v.avi"
    w = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 10.0, (621, 187))
    for k in range(30):
        w.write(np.full((187, 621, 3), 8 * k, np.uint8))
    w.release()
    cut = tmp_path / "cut.avi"
    cut.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    r = VideoFileReader(cut)
    assert r.n_frames == 30  # what the container announces
    with caplog.at_level(logging.WARNING, logger=VIDEO_LOG):
        frames = list(r)
    n = len(frames)
    assert 5 <= n < 30 and [f.index for f in frames] == list(range(n))
    np.testing.assert_allclose([f.t_s for f in frames], 0.1 * np.arange(n), atol=1e-6)
    assert r.n_skipped == 0 and not caplog.records
    src = open_source(cut, calib=camera_json(tmp_path / "c.json"))
    assert len(list(src.frames())) == n


# --------------------------------------------------------------------- a corrupt frame mid-run
@pytest.mark.parametrize("how", ["garbage", "truncated", "empty"])
def test_corrupt_image_mid_folder_with_timestamps(tmp_path, how, caplog):
    """Skipped with one warning; the others keep the index and the time of the timestamps file.
    (fps timing: tests/io/test_video.py::test_image_folder_corrupt_frames_skipped_warn_once.)"""
    src = image_folder(tmp_path / "imgs", 6, spoiled={2: how, 4: how})
    t = np.array([0.0, 0.11, 0.19, 0.32, 0.4, 0.53])
    (src / "timestamps.txt").write_text("".join(f"{v}\n" for v in 100.0 + t))
    r = ImageFolderReader(src)
    with caplog.at_level(logging.WARNING, logger=VIDEO_LOG):
        frames = list(r)
    assert [f.index for f in frames] == [0, 1, 3, 5]
    np.testing.assert_allclose([f.t_s for f in frames], t[[0, 1, 3, 5]], atol=1e-9)
    assert r.n_skipped == 2
    assert len([m for m in caplog.messages if "cannot be decoded" in m]) == 1


@pytest.mark.parametrize("how", ["garbage", "truncated", "empty"])
def test_corrupt_image_mid_kitti_sequence(tmp_path, how, caplog):
    """A KITTI folder opens with a corrupt frame (warned once); the reader skips it, and every other
    frame keeps its index and recorded time."""
    root = kitti_sequence(tmp_path / "seq", 6, spoiled={3: how})
    with caplog.at_level(logging.WARNING):
        seq = KittiSequence.open(root)
        r = KittiSequenceReader(root)
        frames = list(r)
    assert seq.n_frames == 6 and seq.image_size == (621, 187)
    assert [f.index for f in frames] == [0, 1, 2, 4, 5]
    np.testing.assert_allclose([f.t_s for f in frames], seq.timestamps_s[[0, 1, 2, 4, 5]])
    assert r.n_skipped == 1
    assert len([m for m in caplog.messages if "cannot be decoded" in m or "not a PNG" in m]) <= 2
    with pytest.raises(InputDataError, match="cannot decode image|not a PNG"):
        seq.image(3)


def test_kitti_sequence_whose_every_image_is_corrupt_is_an_input_error(tmp_path):
    root = kitti_sequence(tmp_path / "seq", 3, spoiled={0: "garbage", 1: "empty", 2: "garbage"})
    with pytest.raises(InputDataError, match="not a PNG|no readable image"):
        KittiSequence.open(root)


# --------------------------------------------------------------- times backwards or repeating
@pytest.mark.parametrize("times", [[0.0, 0.1, 0.1, 0.2], [0.0, 0.2, 0.1, 0.3]], ids=["repeat", "backwards"])
def test_image_folder_times_that_do_not_increase_are_an_input_error(tmp_path, times):
    src = image_folder(tmp_path / "imgs", 4)
    with pytest.raises(InputDataError, match="strictly increasing"):
        ImageFolderReader(src, timestamps=times)
    (src / "timestamps.txt").write_text("".join(f"{t}\n" for t in times))
    with pytest.raises(InputDataError, match="strictly increasing"):
        ImageFolderReader(src)


@pytest.mark.parametrize("second", ["32.100000000", "32.000000000"], ids=["repeat", "backwards"])
def test_kitti_times_that_do_not_increase_are_an_input_error(tmp_path, second):
    root = kitti_sequence(tmp_path / "seq", 3)
    ts = next(root.glob("raw_*/**/timestamps.txt"))
    ts.write_text(f"2011-09-26 13:04:32.100000000\n2011-09-26 13:04:{second}\n2011-09-26 13:04:32.3\n")
    with pytest.raises(InputDataError, match=r"must increase; line 2"):
        KittiSequence.open(root)


class _Capture:
    """A VideoCapture whose container times repeat and go backwards."""

    MSEC = [0.0, 100.0, 100.0, 50.0, 400.0, 0.0]

    def __init__(self, *args):  # noqa: ANN002
        self.i = 0

    def read(self):
        if self.i >= len(self.MSEC):
            return False, None
        self.i += 1
        return True, np.zeros((8, 8, 3), np.uint8)

    def get(self, prop):  # noqa: ANN001
        return self.MSEC[self.i - 1] if prop == cv2.CAP_PROP_POS_MSEC else 0.0

    def release(self):
        pass


def test_video_container_times_that_do_not_increase_fall_back_to_index_over_fps(tmp_path, monkeypatch):
    r = VideoFileReader(video(tmp_path / "v.mp4", 6))
    monkeypatch.setattr(r, "_open", _Capture)
    t = [f.t_s for f in r]
    assert np.all(np.diff(t) > 0)
    np.testing.assert_allclose(t, [0.0, 0.1, 0.2, 0.3, 0.4, 0.5])


def test_run_with_times_that_repeat_or_go_backwards(tmp_path):
    """Batch times only select the ego-motion sample (the filters step on the nominal dt): a run
    whose times repeat or go backwards completes with finite rows for every frame."""
    t = [0.0, 0.1, 0.1, 0.05, 0.4, 0.5, 0.5, 0.7]
    sinks, paths = make_output_sinks(tmp_path / "out", video_fps=None, parquet=False, plots=False)
    src = batches(8, tracks=[(1, 0, 7, 1.0, 20.0, -0.1)], t_s=t)
    s = run_pipeline(src, bank=make_bank(_intr(), dt_s=0.1), ego=none_egomotion([0.0]), sinks=sinks)
    assert s.status == "completed" and s.n_frames == 8
    df = read_tracks_csv(paths.csv)
    # the box and score columns are empty: these batches carry contact points only, no boxes
    box_score = list(TRACK_COLUMNS[TRACK_COLUMNS.index("confirmed") + 1 : TRACK_COLUMNS.index("score") + 1])
    assert box_score == ["box_x1_px", "box_y1_px", "box_x2_px", "box_y2_px", "score"]
    assert df[box_score].isna().all().all()
    assert len(df) == 8 and df.drop(columns=[*TTC_COLUMNS, *box_score]).notna().all().all()


def test_run_with_frame_indices_that_repeat_is_a_pipeline_error(tmp_path):
    sinks, paths = make_output_sinks(tmp_path / "out", video_fps=None, parquet=False, plots=False)
    src = batches(4, tracks=[(1, 0, 3, 1.0, 20.0, 0.0)], frame_index=[0, 1, 1, 2])
    with pytest.raises(PipelineError, match="frame_index must increase, got 1 after 1") as info:
        run_pipeline(src, bank=make_bank(_intr(), dt_s=0.1), ego=none_egomotion([0.0]), sinks=sinks)
    assert info.value.summary.n_frames == 2 and len(read_tracks_csv(paths.csv)) == 2


def _intr():  # noqa: ANN202
    from relhelpers import INTR

    assert CAMERA_JSON["fx"] == INTR.fx
    return INTR
