"""``--detector``, ``--classes``, ``--score``, ``--tiles`` on run/track/evaluate, and the warning of
a run that finds nothing."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest
from cli_helpers import cli as run_cli

from frontal3d.pipeline.outputs import read_tracks_csv


def cli(monkeypatch, *args: str) -> int:
    return run_cli(monkeypatch, *args, width=200)  # the summary's rows unwrapped


def _blank(tmp_path, n: int = 12) -> tuple[str, str]:
    d = tmp_path / "imgs"
    d.mkdir()
    for k in range(n):
        cv2.imwrite(str(d / f"{k:04d}.png"), np.full((96, 128, 3), 120, np.uint8))
    cal = tmp_path / "cam.json"
    cal.write_text(json.dumps({"fx": 100.0, "fy": 100.0, "cx": 64.0, "cy": 40.0, "fps": 10}))
    return str(d), str(cal)


def test_run_finding_nothing_warns_and_exits_0(tmp_path, monkeypatch, capsys):
    src, cal = _blank(tmp_path)
    code = cli(monkeypatch, "run", src, "--calib", cal, "--no-ego", "--out", str(tmp_path / "o"),
               "--no-video", "--no-plots", "--classes", "car,person", "--score", "0.3",
               "--tiles", "1")  # fmt: skip
    cap = capsys.readouterr()
    assert code == 0, cap.err
    assert (
        "warning: no tracks in 12 frames: the detector found objects in 0 of the 12 frames it ran on"
        in cap.err
    )
    assert "--detect-every 1" in cap.err and "--classes" in cap.err
    out = " ".join(cap.out.split())
    assert "ssd (car,person; score >= 0.3; enhance auto), every 5 frames (adaptive), ahead" in out
    assert "in 0 of 12 detector frames" in out and "warning" in out and "completed" in out


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (["--detector", "onnx:missing.onnx"], "detector onnx: model file not found: 'missing.onnx'"),
        (
            ["--detector", "yolo"],
            "detector: expected one of ssd, onnx:PATH, darknet:CFG,WEIGHTS, ultralytics:PATH",
        ),
        (["--classes", "car,pedestrian"], "COCO calls a pedestrian 'person'"),
        (["--classes", ","], "comma-separated class names"),
        (["--score", "1.5"], "--score"),
        (["--tiles", "0"], "--tiles"),
        (["--boxes", "b.csv", "--classes", "person"], "--classes: detector options, not used with --boxes"),
        (["--boxes", "b.csv", "--tentative-score", "0.5"], "--tentative-score: detector options, not used"),
        (["--boxes", "b.csv", "--extend-score", "0.2"], "--extend-score: detector options, not used"),
        (["--schedule", "often"], "--schedule: expected adaptive or fixed, got 'often'"),
        (["--extend-score", "1.5"], "--extend-score"),
    ],
)
def test_run_detector_option_errors_are_one_line(tmp_path, monkeypatch, capsys, args, match):
    src, cal = _blank(tmp_path, 2)
    code = cli(monkeypatch, "run", src, "--calib", cal, "--no-ego", "--out", str(tmp_path / "o"), *args)
    err = capsys.readouterr().err
    assert code == 2 and match in err and len(err.strip().splitlines()) == 1, err


def test_tiles_are_for_the_ssd_only(tmp_path, monkeypatch, capsys):
    src, cal = _blank(tmp_path, 2)
    model = tmp_path / "m.onnx"
    model.write_bytes(b"x")
    code = cli(monkeypatch, "run", src, "--calib", cal, "--out", str(tmp_path / "o"), "--detector",
               f"onnx:{model}", "--tiles", "2")  # fmt: skip
    err = capsys.readouterr().err
    assert code == 2 and "only the ssd detector tiles its input" in err


def test_track_options_and_their_older_forms(tmp_path, monkeypatch, capsys):
    src, _ = _blank(tmp_path, 12)
    code = cli(
        monkeypatch,
        "track",
        src,
        "--out",
        str(tmp_path / "o"),
        "--fps",
        "10",
        "--no-video",
        "--classes",
        "person",
    )
    cap = capsys.readouterr()
    assert code == 0 and "warning: no tracks in 12 frames" in cap.err and "0 tracks" in cap.out
    code = cli(monkeypatch, "track", src, "--out", str(tmp_path / "o2"), "--detector", "onnx", "--weights",
               str(tmp_path / "w.onnx"))  # fmt: skip
    assert code == 2 and "model file not found" in capsys.readouterr().err
    code = cli(monkeypatch, "track", src, "--out", str(tmp_path / "o3"), "--score", "0.3",
               "--score-threshold", "0.3")  # fmt: skip
    assert code == 2 and "give --score once" in capsys.readouterr().err


def test_evaluate_detector_options_with_truth_boxes_are_refused(tmp_path, monkeypatch, capsys):
    src, cal = _blank(tmp_path, 2)
    code = cli(monkeypatch, "evaluate", src, "--calib", cal, "--truth", "t.csv", "--boxes", "truth",
               "--score", "0.3", "--out", str(tmp_path / "o"))  # fmt: skip
    assert code == 2 and "--score: detector options, not used with --boxes truth" in capsys.readouterr().err


@pytest.mark.data
def test_run_kitti_people_writes_their_class(kitti_dir, tmp_path, monkeypatch, capsys):
    out = tmp_path / "o"
    code = cli(monkeypatch, "run", str(kitti_dir), "--classes", "person,bicycle", "--max-frames", "40",
               "--no-video", "--no-plots", "--out", str(out))  # fmt: skip
    cap = capsys.readouterr()
    assert code == 0, cap.err
    df = read_tracks_csv(out / "tracks.csv")
    assert len(df) > 0 and set(df["class"]) <= {"person", "bicycle"} and "person" in set(df["class"])
    assert "ssd (person,bicycle; score >= 0.4; enhance auto)" in " ".join(cap.out.split())


@pytest.mark.data
def test_evaluate_kitti_pedestrians_and_cyclists_on_truth_boxes(kitti_dir, tmp_path, monkeypatch, capsys):
    out = tmp_path / "o"
    code = cli(monkeypatch, "evaluate", str(kitti_dir), "--classes", "person,bicycle", "--boxes", "truth",
               "--filter", "switched_sdre", "--no-ablation", "--no-plots", "--out", str(out))  # fmt: skip
    cap = capsys.readouterr()
    assert code == 0, cap.err
    doc = json.loads((out / "metrics.json").read_text())
    # 7 Pedestrian + 128 Cyclist labels scored (occluded <= 1, not clipped); all observed
    assert doc["matching"]["n_scored_labels"] == 135 and doc["label_recall"] == 1.0
    assert "Pedestrian" in doc["selection"] and "Cyclist" in doc["selection"]
    overall = doc["results"]["switched_sdre"]["overall"]
    assert overall["n"] == 135 and overall["long_abs_rel"] < 0.03  # measured 0.014
    assert "recall 1.00" in cap.out
