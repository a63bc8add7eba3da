"""``frontal3d run`` end to end: KITTI sequence, image folder, errors."""

from __future__ import annotations

import json
import math
import sys

import cv2
import numpy as np
import pytest
from cli_helpers import cli

from frontal3d.pipeline.outputs import TRACK_COLUMNS, TTC_COLUMNS, read_tracks_csv


def test_run_on_kitti_writes_every_output(kitti_dir, tmp_path, monkeypatch, capsys):
    out = tmp_path / "out"
    code = cli(monkeypatch, "run", str(kitti_dir), "--max-frames", "30", "--out", str(out))
    cap = capsys.readouterr()
    assert code == 0, cap.err
    assert "frames" in cap.out and "FPS" in cap.out and "completed" in cap.out
    df = read_tracks_csv(out / "tracks.csv")
    assert tuple(df.columns) == TRACK_COLUMNS and len(df) > 0
    assert df.frame.max() <= 29 and df.drop(columns=list(TTC_COLUMNS)).notna().all().all()
    assert (df.z_long_m > 0).all() and set(df["filter"]) == {"switched_sdre"}
    pq = __import__("pandas").read_parquet(out / "tracks.parquet")
    assert len(pq) == len(df)
    video = cv2.VideoCapture(str(out / "annotated.mp4"))
    n = 0
    while video.read()[0]:
        n += 1
    video.release()
    assert n == 30
    pngs = list((out / "plots").glob("track_*.png"))
    assert len(pngs) >= 1


def _images(tmp_path, n=3):
    d = tmp_path / "imgs"
    d.mkdir()
    for k in range(n):
        cv2.imwrite(str(d / f"{k:04d}.png"), np.full((96, 128, 3), 120, np.uint8))
    return d


def test_run_on_images_without_calib_is_a_clear_error(tmp_path, monkeypatch, capsys):
    code = cli(monkeypatch, "run", str(_images(tmp_path)), "--out", str(tmp_path / "o"))
    err = capsys.readouterr().err
    assert code == 2 and "CalibrationError" in err and "--calib" in err


def test_run_on_images_with_no_ego_warns_and_writes_empty_outputs(tmp_path, monkeypatch, capsys):
    cal = tmp_path / "cam.json"
    cal.write_text(json.dumps({"fx": 100.0, "fy": 100.0, "cx": 64.0, "cy": 40.0, "fps": 10}))
    out = tmp_path / "o"
    code = cli(monkeypatch, "run", str(_images(tmp_path)), "--calib", str(cal), "--no-ego",
               "--filter", "geometry", "--camera-height", "1.2", "--out", str(out))  # fmt: skip
    cap = capsys.readouterr()
    assert code == 0, cap.err
    assert "warning" in cap.err and "relative motion" in cap.err
    assert (out / "tracks.csv").read_text().strip() == ",".join(TRACK_COLUMNS)
    assert (out / "tracks.parquet").is_file() and (out / "annotated.mp4").is_file()


@pytest.mark.parametrize(
    ("args", "match"),
    [(["--filter", "kalman"], "--filter"), (["--camera-height", "-1"], "--camera-height"),
     (["--no-ego", "--ego", "x.csv"], "at most one")],
)
def test_run_option_errors(tmp_path, monkeypatch, capsys, args, match):
    cal = tmp_path / "cam.json"
    cal.write_text(json.dumps({"fx": 100.0, "fy": 100.0, "cx": 64.0, "cy": 40.0, "fps": 10}))
    src = str(_images(tmp_path))
    code = cli(monkeypatch, "run", src, "--calib", str(cal), *args, "--out", str(tmp_path / "o"))
    err = capsys.readouterr().err
    assert code == 2 and match in err


def test_ctrl_c_leaves_complete_outputs(kitti_dir, tmp_path):
    """A real SIGINT to a running ``frontal3d run``: exit 130, CSV and MP4 complete and consistent."""
    import os
    import re
    import signal
    import subprocess
    import time

    out = tmp_path / "out"
    env = {**os.environ, "PYTHONIOENCODING": "utf-8", "COLUMNS": "120"}
    proc = subprocess.Popen(
        [sys.executable, "-c", "from frontal3d.cli import main; main()", "run", str(kitti_dir),
         "--out", str(out), "--no-plots"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
    )  # fmt: skip
    csv = out / "tracks.csv"
    partial = out / "tracks.csv.partial"  # its name while the run lasts
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and proc.poll() is None:
        if partial.is_file() and len(partial.read_text().splitlines()) > 6:
            break
        time.sleep(0.05)
    assert proc.poll() is None, "the run ended before it could be interrupted"
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stderr
    assert "interrupted" in stdout and "interrupted" in stderr
    n_frames = int(re.search(r"frames\s*\S\s*(\d+)", stdout).group(1))
    assert 0 < n_frames < 154
    df = read_tracks_csv(csv)
    assert df.drop(columns=list(TTC_COLUMNS)).notna().all().all() and df.frame.max() <= n_frames - 1
    assert csv.read_text().endswith("\n") and not partial.exists()
    video = cv2.VideoCapture(str(out / "annotated.mp4"))
    assert video.isOpened()
    n = 0
    while video.read()[0]:
        n += 1
    video.release()
    assert n == n_frames
    assert (out / "tracks.parquet").is_file()
    assert json.loads((out / "run.json").read_text())["status"] == "interrupted"


@pytest.mark.slow  # about 5 s
def test_calibrate_then_run_with_that_file(kitti_dir, tmp_path, monkeypatch, capsys):
    """Round trip: the JSON `frontal3d calibrate` writes is what `frontal3d run --calib` reads; the
    ground plane takes its pitch, ``--vertical fitted`` its double exponential."""
    from frontal3d.io.camera_file import load_calibration

    cal = tmp_path / "calib.json"
    assert cli(monkeypatch, "calibrate", "--kitti", str(kitti_dir), "--out", str(cal)) == 0
    capsys.readouterr()
    c = load_calibration(cal)
    runs = {}
    for vertical in ("ground_plane", "fitted"):
        out = tmp_path / vertical
        code = cli(monkeypatch, "run", str(kitti_dir), "--calib", str(cal), "--vertical", vertical,
                   "--max-frames", "25", "--no-video", "--no-plots", "--out", str(out))  # fmt: skip
        cap = capsys.readouterr()
        assert code == 0, cap.err
        runs[vertical] = read_tracks_csv(out / "tracks.csv")
        assert len(runs[vertical]) > 0 and runs[vertical].drop(columns=list(TTC_COLUMNS)).notna().all().all()
        text = " ".join(cap.out.split())
        if vertical == "ground_plane":
            assert f"pitch {math.degrees(c.pitch_rad):+.3f}°" in text and "calib.json" in text
        else:
            assert f"double exponential a1={c.double_exponential.a1:.4g}" in text
    level = tmp_path / "level"
    assert cli(monkeypatch, "run", str(kitti_dir), "--max-frames", "25", "--no-video", "--no-plots",
               "--out", str(level)) == 0  # fmt: skip
    assert "pitch +0.000°" in " ".join(capsys.readouterr().out.split())
    base = read_tracks_csv(level / "tracks.csv")
    # the same detections and tracks, other distances
    for df in runs.values():
        assert df[["frame", "track_id"]].equals(base[["frame", "track_id"]])
        assert not np.allclose(df.z_long_m, base.z_long_m)


def test_run_vertical_errors(kitti_dir, tmp_path, monkeypatch, capsys):
    out = str(tmp_path / "o")
    assert cli(monkeypatch, "run", str(kitti_dir), "--vertical", "fitted", "--out", out) == 2
    assert "needs --calib" in capsys.readouterr().err
    assert cli(monkeypatch, "run", str(kitti_dir), "--vertical", "spline", "--out", out) == 2
    assert "--vertical" in capsys.readouterr().err
    plain = tmp_path / "cam.json"
    plain.write_text(json.dumps({"fx": 1.0, "fy": 1.0, "cx": 1.0, "cy": 1.0}))
    assert cli(monkeypatch, "run", str(kitti_dir), "--calib", str(plain), "--out", out) == 2
    assert "another camera or image scale" in capsys.readouterr().err


def test_run_detector_modes(kitti_dir, tmp_path, monkeypatch, capsys):
    """ahead (default) and --sync-detect write the same rows; async applies the detections late."""
    monkeypatch.setenv("COLUMNS", "200")
    rows = {}
    for name, args in (("ahead", []), ("sync", ["--sync-detect"]),
                       ("async", ["--detect-mode", "async", "--detect-latency", "2"])):  # fmt: skip
        out = tmp_path / name
        code = cli(monkeypatch, "run", str(kitti_dir), "--max-frames", "20", "--no-video", "--no-plots",
                   "--out", str(out), *args)  # fmt: skip
        cap = capsys.readouterr()
        assert code == 0, cap.err
        text = " ".join(cap.out.split())
        assert {"ahead": "every 5 frames (adaptive), ahead", "sync": "every 5 frames (adaptive), sync",
                "async": "every 5 frames (adaptive), async (2 frames late, median)"}[name] \
            in text  # fmt: skip
        rows[name] = read_tracks_csv(out / "tracks.csv")
    assert rows["ahead"].equals(rows["sync"]) and len(rows["ahead"]) > 0
    assert len(rows["async"]) > 0 and rows["async"].frame.min() > rows["sync"].frame.min()


@pytest.mark.parametrize(
    ("args", "match"),
    [(["--detect-latency", "2"], "--detect-latency is for --detect-mode async"),
     (["--sync-detect", "--detect-mode", "async"], "contradicts"),
     (["--detect-mode", "later"], "--detect-mode: expected")],
)
def test_run_detector_mode_errors(kitti_dir, tmp_path, monkeypatch, capsys, args, match):
    code = cli(monkeypatch, "run", str(kitti_dir), "--out", str(tmp_path / "o"), *args)
    assert code == 2 and match in capsys.readouterr().err
