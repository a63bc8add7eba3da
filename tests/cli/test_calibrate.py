"""``frontal3d calibrate``: the truth-free route on a SOURCE, its camera file read back by ``run``."""

from __future__ import annotations

import json
import math

import pytest
from cli_helpers import cli

from frontal3d.io.camera_file import load_calibration


def test_calibrate_needs_a_source_or_kitti(tmp_path, monkeypatch, capsys):
    out = str(tmp_path / "c.json")
    assert cli(monkeypatch, "calibrate", "--out", out) == 2
    assert "give a SOURCE" in capsys.readouterr().err
    assert cli(monkeypatch, "calibrate", str(tmp_path), "--kitti", str(tmp_path), "--out", out) == 2
    assert "one of them" in capsys.readouterr().err
    assert cli(monkeypatch, "calibrate", "--kitti", str(tmp_path), "--boxes", "b.csv", "--out", out) == 2
    assert "not of --kitti" in capsys.readouterr().err
    assert cli(monkeypatch, "calibrate", str(tmp_path), "--boxes", "b.csv", "--detector", "ssd", "--out",
               out) == 2  # fmt: skip
    assert "not used with --boxes" in capsys.readouterr().err


@pytest.mark.slow  # about 20 s
def test_self_calibrate_then_run_with_that_file(kitti_dir, tmp_path, monkeypatch, capsys):
    """Round trip: the truth-free camera file (2-D tracks given by --boxes) is what `run --calib` reads."""
    from frontal3d.eval.truth import kitti_truth
    from frontal3d.io.kitti import KittiSequence

    boxes = kitti_truth(KittiSequence.open(kitti_dir, camera=3)).tracked_boxes().write_csv(tmp_path / "b.csv")
    cal = tmp_path / "self.json"
    code = cli(monkeypatch, "calibrate", str(kitti_dir), "--boxes", str(boxes), "--bootstrap", "40",
               "--out", str(cal), width=200)  # fmt: skip
    cap = capsys.readouterr()
    assert code == 0, cap.err
    c = load_calibration(cal)
    doc = json.loads(cal.read_text())
    rep = doc["report"]
    assert c.camera_height_m == pytest.approx(rep["camera_height_m"])
    assert math.degrees(c.pitch_rad) == pytest.approx(rep["pitch_deg"])
    lo, hi = rep["camera_height_ci95_m"]
    assert lo < c.camera_height_m < hi and rep["n_bootstrap"] == 40
    assert c.double_exponential is None and (tmp_path / "self.png").is_file()
    assert f"{c.camera_height_m:.3f}" in cap.out
    out = tmp_path / "run"
    code = cli(monkeypatch, "run", str(kitti_dir), "--calib", str(cal), "--max-frames", "10", "--no-video",
               "--no-plots", "--out", str(out))  # fmt: skip
    cap = capsys.readouterr()
    assert code == 0, cap.err
    setup = json.loads((out / "run.json").read_text())["setup"]
    assert setup["camera_height_m"]["value"] == pytest.approx(c.camera_height_m, rel=1e-12)
    assert setup["pitch"]["rad"] == pytest.approx(c.pitch_rad, rel=1e-12)
    # a known camera height: the file takes it, the pitch stays the estimate
    given = tmp_path / "given.json"
    assert cli(monkeypatch, "calibrate", str(kitti_dir), "--boxes", str(boxes), "--bootstrap", "0",
               "--camera-height-m", "1.65", "--out", str(given)) == 0  # fmt: skip
    g = load_calibration(given)
    assert g.camera_height_m == 1.65 and g.pitch_rad == pytest.approx(c.pitch_rad)


@pytest.mark.slow  # 40 frames read and tracked
def test_self_calibrate_an_image_folder_recovers_its_mounting(tmp_path, monkeypatch, capsys):
    """An image folder with --fx and --fps, 2-D tracks of cars of the prior's mean height on a flat
    road under a known mounting: the written file holds that pitch and height."""
    import cv2
    import numpy as np

    from frontal3d.models.observation import GroundPlane

    w, h, f = 640, 360, 500.0
    height_m, pitch_rad = 1.3, 0.03
    gp = GroundPlane(fy_px=f, cy_px=h / 2, camera_height_m=height_m, pitch_rad=pitch_rad)
    frames = tmp_path / "images"
    frames.mkdir()
    n = 40
    for k in range(n):
        cv2.imwrite(str(frames / f"{k:06d}.png"), np.full((h, w, 3), 90, np.uint8))
    rows = ["frame,track_id,class,x1_px,y1_px,x2_px,y2_px,score"]
    tracks = [(-3.5, 9.0, 30.0), (0.0, 12.0, 40.0), (3.5, 25.0, 10.0), (-7.0, 15.0, 35.0)]  # x, z0, z1 (m)
    for t, (x_m, z0, z1) in enumerate(tracks):
        for k in range(n):
            z = z0 + (z1 - z0) * k / (n - 1)
            v = float(gp.gain_px_m) / z + float(gp.horizon_row_px)
            u, b, half = w / 2 + f * x_m / z, f * 1.52 / z, f * 0.9 / z
            rows.append(f"{k},{t},car,{u - half:.4f},{v - b:.4f},{u + half:.4f},{v:.4f},0.9")
    boxes = tmp_path / "boxes.csv"
    boxes.write_text("\n".join(rows) + "\n")
    cal = tmp_path / "cam.json"
    code = cli(monkeypatch, "calibrate", str(frames), "--fx", str(f), "--cx", str(w / 2), "--cy", str(h / 2),
               "--fps", "10", "--boxes", str(boxes), "--bootstrap", "20", "--out", str(cal))  # fmt: skip
    cap = capsys.readouterr()
    assert code == 0, cap.err
    c = load_calibration(cal)
    assert c.pitch_rad == pytest.approx(pitch_rad, abs=math.radians(0.01))
    assert c.camera_height_m == pytest.approx(height_m, rel=0.005)
    assert (c.intrinsics.width_px, c.intrinsics.height_px, c.intrinsics.fx) == (w, h, f)
