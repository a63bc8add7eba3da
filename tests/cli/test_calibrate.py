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
