from __future__ import annotations

import logging
from pathlib import Path

import cv2
import numpy as np
import pytest

from frontal3d.errors import InputDataError
from frontal3d.io.video import (
    Frame,
    ImageFolderReader,
    KittiSequenceReader,
    VideoFileReader,
    open_frames,
    read_timestamps_file,
)
from frontal3d.perception.tracking import TrackStates
from frontal3d.pipeline.annotate import AnnotatedVideoWriter, draw_tracks, track_colour_bgr

W, H = 96, 64


def _frame(i: int) -> np.ndarray:
    img = np.full((H, W, 3), 30, np.uint8)
    cv2.rectangle(img, (5 + 4 * i, 10), (25 + 4 * i, 40), (255, 255, 255), -1)
    return img


def _states(k: int) -> TrackStates:
    return TrackStates(
        frame_index=k, t_s=0.1 * k, track_id=np.array([7]), class_id=np.array([3]),
        box_xyxy=np.array([[20.0, 10.0, 60.0, 50.0]]), contact_uv_px=np.array([[40.0, 50.0]]),
        score=np.array([0.9]), truncated=np.array([False]), source=np.array(["detector"]),
        confirmed=np.array([True]), class_names={3: "car"},
    )  # fmt: skip


def _write_images(folder: Path, n: int, *, names=None) -> list[Path]:
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for i in range(n):
        p = folder / (names[i] if names else f"{i:04d}.png")
        cv2.imwrite(str(p), _frame(i))
        paths.append(p)
    return paths


# ------------------------------------------------------------------------------- video round trip
def test_write_then_read_back_counts_frames_and_times(tmp_path):
    out = tmp_path / "sub" / "a.mp4"
    with AnnotatedVideoWriter(out, fps=10.0) as w:
        for k in range(12):
            w.write(_frame(k), _states(k) if k % 2 else None)
    assert w.n_frames_written == 12 and out.stat().st_size > 0
    cap = cv2.VideoCapture(str(out))
    n = 0
    while cap.read()[0]:
        n += 1
    cap.release()
    assert n == 12
    r = VideoFileReader(out)
    assert r.n_frames == 12 and r.fps == pytest.approx(10.0)
    frames = list(r)
    assert [f.index for f in frames] == list(range(12))
    np.testing.assert_allclose([f.t_s for f in frames], np.arange(12) / 10.0, atol=1e-6)
    assert frames[0].image_bgr.shape == (H, W, 3)
    # the bright rectangle is where it was written (lossy codec: compare a central pixel)
    assert frames[4].image_bgr[25, 30].mean() > 150 and frames[4].image_bgr[25, 80].mean() < 100
    assert len(list(VideoFileReader(out, max_frames=5))) == 5


def test_writer_released_on_interrupt_file_still_plays(tmp_path):
    out = tmp_path / "b.mp4"
    with pytest.raises(KeyboardInterrupt), AnnotatedVideoWriter(out, fps=5.0) as w:
        for k in range(6):
            w.write(_frame(k))
        raise KeyboardInterrupt
    assert len(list(VideoFileReader(out))) == 6
    with pytest.raises(InputDataError, match="already closed"):
        w.write(_frame(0))


def test_writer_resizes_odd_frames_and_validates(tmp_path):
    out = tmp_path / "c.mp4"
    with AnnotatedVideoWriter(out, fps=10.0) as w:
        w.write(_frame(0))
        w.write(cv2.resize(_frame(1), (W * 2, H * 2)))
        with pytest.raises(InputDataError, match=r"uint8 \(H, W, 3\) image"):
            w.write(np.zeros((H, W), np.uint8))
    frames = list(VideoFileReader(out))
    assert len(frames) == 2 and frames[1].image_bgr.shape == (H, W, 3)
    with pytest.raises(InputDataError, match="fps: expected a positive"):
        AnnotatedVideoWriter(out, fps=0.0)


def test_draw_tracks_draws_on_a_copy():
    img = np.zeros((H, W, 3), np.uint8)
    drawn = draw_tracks(img, _states(0))
    assert img.max() == 0
    colour = np.array(track_colour_bgr(7))
    np.testing.assert_array_equal(drawn[30, 20], colour)  # left edge of the box
    np.testing.assert_array_equal(drawn[50, 40], colour)  # contact point
    assert drawn[30, 40].max() == 0  # inside the box: untouched
    assert track_colour_bgr(7) == track_colour_bgr(7) != track_colour_bgr(8)


class FakeCapture:
    """A capture whose frame 3 fails to decode; 8 frames at 10 Hz."""

    def __init__(self):
        self.i = 0

    def read(self):
        i = self.i
        self.i += 1
        if i >= 8 or i == 3:
            return False, None
        return True, _frame(i)

    def get(self, prop):
        return (self.i - 1) * 100.0 if prop == cv2.CAP_PROP_POS_MSEC else 0.0

    def release(self):
        pass


def test_video_corrupt_frame_skipped_once_timing_kept(tmp_path, monkeypatch, caplog):
    out = tmp_path / "d.mp4"
    with AnnotatedVideoWriter(out, fps=10.0) as w:
        for k in range(8):
            w.write(_frame(k))
    r = VideoFileReader(out)
    monkeypatch.setattr(r, "_open", FakeCapture)
    with caplog.at_level(logging.WARNING, logger="frontal3d.io.video"):
        frames = list(r)
    assert [f.index for f in frames] == [0, 1, 2, 4, 5, 6, 7]
    np.testing.assert_allclose([f.t_s for f in frames], [0.0, 0.1, 0.2, 0.4, 0.5, 0.6, 0.7])
    assert r.n_skipped == 1
    assert len([m for m in caplog.messages if "cannot be decoded" in m]) == 1


def test_video_errors(tmp_path):
    with pytest.raises(InputDataError, match="video file not found"):
        VideoFileReader(tmp_path / "none.mp4")
    bad = tmp_path / "bad.mp4"
    bad.write_bytes(b"\x00" * 100)
    with pytest.raises(InputDataError, match="cannot open video|no decodable frame"):
        VideoFileReader(bad)


# ---------------------------------------------------------------------------------- image folders
def test_image_folder_natural_order_and_fps(tmp_path):
    _write_images(tmp_path, 3, names=["img10.png", "img2.png", "img1.png"])
    r = ImageFolderReader(tmp_path, fps=20.0)
    assert [p.name for p in r.paths] == ["img1.png", "img2.png", "img10.png"]
    frames = list(r)
    assert [f.t_s for f in frames] == [0.0, 0.05, 0.1]
    assert isinstance(frames[0], Frame) and frames[0].image_bgr.dtype == np.uint8
    assert len(list(ImageFolderReader(tmp_path, fps=20.0, max_frames=2))) == 2


def test_image_folder_corrupt_frames_skipped_warn_once(tmp_path, caplog):
    paths = _write_images(tmp_path, 6)
    paths[2].write_bytes(b"not a png")
    paths[4].write_bytes(b"")
    r = ImageFolderReader(tmp_path, fps=10.0)
    with caplog.at_level(logging.WARNING, logger="frontal3d.io.video"):
        frames = list(r)
    assert [f.index for f in frames] == [0, 1, 3, 5]
    np.testing.assert_allclose([f.t_s for f in frames], [0.0, 0.1, 0.3, 0.5])
    assert r.n_skipped == 2
    assert len([m for m in caplog.messages if "cannot be decoded" in m]) == 1


def test_image_folder_timestamps(tmp_path):
    _write_images(tmp_path / "data", 3)
    (tmp_path / "timestamps.txt").write_text(
        "2011-09-26 13:02:25.964389445\n2011-09-26 13:02:26.074268829\n2011-09-26 13:02:26.174020092\n"
    )  # KITTI raw layout: image_02/timestamps.txt beside image_02/data/
    r = ImageFolderReader(tmp_path / "data")
    np.testing.assert_allclose([f.t_s for f in r], [0.0, 0.109879384, 0.209630647], atol=1e-9)
    assert r.fps == pytest.approx(1 / 0.104815, rel=1e-3)
    np.testing.assert_allclose(
        [f.t_s for f in ImageFolderReader(tmp_path / "data", timestamps=[1.0, 1.5, 2.5])], [1.0, 1.5, 2.5]
    )
    ts = tmp_path / "t.txt"
    ts.write_text("10.0\n10.2\n10.5\n")
    np.testing.assert_allclose(read_timestamps_file(ts), [0.0, 0.2, 0.5])
    with pytest.raises(InputDataError, match="3 timestamps for 2 images"):
        ImageFolderReader(_two(tmp_path), timestamps=[0.0, 0.1, 0.2])


def _two(tmp_path: Path) -> Path:
    _write_images(tmp_path / "two", 2)
    return tmp_path / "two"


def test_image_folder_errors(tmp_path):
    with pytest.raises(InputDataError, match="image folder not found"):
        ImageFolderReader(tmp_path / "nope", fps=10)
    (tmp_path / "empty").mkdir()
    (tmp_path / "empty" / "notes.txt").write_text("x")
    with pytest.raises(InputDataError, match="no images"):
        ImageFolderReader(tmp_path / "empty", fps=10)
    two = _two(tmp_path)
    with pytest.raises(InputDataError, match="frame times unknown: give fps="):
        ImageFolderReader(two)
    with pytest.raises(InputDataError, match="strictly increasing"):
        ImageFolderReader(two, timestamps=[0.0, 0.0])
    with pytest.raises(InputDataError, match="fps: expected a positive"):
        ImageFolderReader(two, fps=-1.0)


def test_open_frames_dispatch(tmp_path):
    two = _two(tmp_path)
    assert isinstance(open_frames(two, fps=10), ImageFolderReader)
    out = tmp_path / "v.mp4"
    with AnnotatedVideoWriter(out, fps=10.0) as w:
        w.write(_frame(0))
    assert isinstance(open_frames(out), VideoFileReader)
    with pytest.raises(InputDataError, match="source not found"):
        open_frames(tmp_path / "missing")


# ------------------------------------------------------------------------------------ KITTI (data)
@pytest.mark.data
def test_kitti_sequence_reader(kitti_dir):
    r = open_frames(kitti_dir, max_frames=4)
    assert isinstance(r, KittiSequenceReader)
    assert r.sequence.n_frames == 154 and r.n_frames == 4
    frames = list(r)
    assert [f.index for f in frames] == [0, 1, 2, 3]
    np.testing.assert_allclose([f.t_s for f in frames], r.sequence.timestamps_s[:4])
    assert 0.09 < frames[1].t_s < 0.12  # KITTI raw: about 10 Hz, recorded times
    assert frames[0].image_bgr.shape == (187, 621, 3)
    assert r.fps == pytest.approx(10.0, rel=0.05)
