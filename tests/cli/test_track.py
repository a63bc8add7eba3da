"""``frontal3d track`` end to end on KITTI frames, and its one-line errors."""

from __future__ import annotations

import csv

import cv2
import pytest
from cli_helpers import cli

from frontal3d.pipeline.track2d import CSV_COLUMNS


@pytest.mark.data
def test_track_kitti_writes_csv_and_video(kitti_dir, tmp_path, monkeypatch, capsys):
    out = tmp_path / "out"
    code = cli(monkeypatch, "track", str(kitti_dir), "--out", str(out), "--max-frames", "12",
               "--detect-every", "5")  # fmt: skip
    cap = capsys.readouterr()
    assert code == 0, cap.err
    assert "12 frames" in cap.out and "FPS" in cap.out
    with (out / "tracks_2d.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert tuple(rows[0].keys()) == CSV_COLUMNS
    frames = {int(r["frame"]) for r in rows}
    assert min(frames) == 1 and max(frames) == 11  # confirmed at frame 1 (adaptive; fixed: frame 5)
    assert {r["source"] for r in rows if r["frame"] == "1"} == {"detector"}
    assert all(r["class"] in {"car", "bus", "truck"} for r in rows)
    video = cv2.VideoCapture(str(out / "tracks_2d.mp4"))
    n = 0
    while video.read()[0]:
        n += 1
    video.release()
    assert n == 12


def test_track_errors_are_one_line(tmp_path, monkeypatch, capsys):
    code = cli(monkeypatch, "track", str(tmp_path / "missing"), "--out", str(tmp_path / "o"))
    assert code == 2
    assert "InputDataError" in capsys.readouterr().err
    code = cli(monkeypatch, "track", str(tmp_path), "--out", str(tmp_path / "o"), "--detector", "onnx")
    err = capsys.readouterr().err
    assert code == 2 and "needs weights" in err
    code = cli(monkeypatch, "track", str(tmp_path), "--out", str(tmp_path / "o"), "--detector", "ultralytics",
               "--weights", str(tmp_path / "w.pt"))  # fmt: skip
    err = capsys.readouterr().err
    assert code == 2 and ("DependencyError" in err or "InputDataError" in err)
    code = cli(monkeypatch, "track", str(tmp_path), "--out", str(tmp_path / "o"), "--flow", "sift")
    assert code == 2 and "--flow" in capsys.readouterr().err
    code = cli(monkeypatch, "track", str(tmp_path), "--out", str(tmp_path / "o"), "--detect-mode", "later")
    assert code == 2 and "--detect-mode" in capsys.readouterr().err
    code = cli(monkeypatch, "track", str(tmp_path), "--out", str(tmp_path / "o"), "--detect-mode", "async",
               "--sync-detect")  # fmt: skip
    assert code == 2 and "contradicts" in capsys.readouterr().err


@pytest.mark.data
@pytest.mark.parametrize("mode", ["sync", "async"])
def test_track_kitti_other_detector_modes(kitti_dir, tmp_path, monkeypatch, capsys, mode):
    """`ahead` (the default, above) gives the rows of `sync`; `async` applies detections late."""
    out = tmp_path / mode
    code = cli(monkeypatch, "track", str(kitti_dir), "--out", str(out), "--max-frames", "12", "--no-video",
               "--detect-mode", mode)  # fmt: skip
    assert code == 0, capsys.readouterr().err
    with (out / "tracks_2d.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    frames = {int(r["frame"]) for r in rows}
    if mode == "sync":
        assert min(frames) == 1 and {r["source"] for r in rows if r["frame"] == "1"} == {"detector"}
    else:  # frame 5's detections confirm the tracks when they arrive: at frame 6 at the earliest
        assert rows and min(frames) >= 6 and max(frames) == 11
