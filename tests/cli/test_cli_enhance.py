"""``--enhance`` (the detector's input conditioning) on run, track and evaluate."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest
from cli_helpers import cli as run_cli

from frontal3d.errors import InputDataError
from frontal3d.perception.detectors import build_detector
from frontal3d.pipeline.track2d import run_tracking


def cli(monkeypatch, *args: str) -> int:
    return run_cli(monkeypatch, *args, width=200)  # the summary's rows unwrapped


def _hazy(tmp_path, n: int = 6) -> tuple[str, str]:
    """Flat grey frames at the airlight's level (a hazy scene with nothing in it)."""
    d = tmp_path / "imgs"
    d.mkdir()
    for k in range(n):
        cv2.imwrite(str(d / f"{k:04d}.png"), np.full((96, 128, 3), 200, np.uint8))
    cal = tmp_path / "cam.json"
    cal.write_text(json.dumps({"fx": 100.0, "fy": 100.0, "cx": 64.0, "cy": 40.0, "fps": 10}))
    return str(d), str(cal)


def test_run_reports_the_conditioning(tmp_path, monkeypatch, capsys):
    src, cal = _hazy(tmp_path)
    code = cli(monkeypatch, "run", src, "--calib", cal, "--no-ego", "--out", str(tmp_path / "o"),
               "--no-video", "--no-plots", "--enhance", "auto", "--tiles", "1")  # fmt: skip
    cap = capsys.readouterr()
    assert code == 0, cap.err
    assert "ssd (car,bus,truck; score >= 0.4; enhance auto)" in " ".join(cap.out.split())
    run_json = json.loads((tmp_path / "o" / "run.json").read_text())
    assert "auto" in json.dumps(run_json)


def test_track_takes_it(tmp_path, monkeypatch, capsys):
    src, _ = _hazy(tmp_path)
    code = cli(monkeypatch, "track", src, "--out", str(tmp_path / "o"), "--fps", "10", "--no-video",
               "--enhance", "dehaze")  # fmt: skip
    cap = capsys.readouterr()
    assert code == 0, cap.err
    assert "0 tracks" in cap.out


@pytest.mark.parametrize(
    ("command", "args", "match"),
    [
        ("run", ["--enhance", "fog"], "enhance: expected one of none, auto, clahe, gamma, stretch, dehaze"),
        ("run", ["--boxes", "b.csv", "--enhance", "clahe"],
         "--enhance: detector options, not used with --boxes"),
        ("track", ["--enhance", "fog"], "enhance: expected one of"),
        ("evaluate", ["--truth", "t.csv", "--boxes", "truth", "--enhance", "clahe"],
         "--enhance: detector options, not used with --boxes truth"),
    ],
)  # fmt: skip
def test_errors_are_one_line(tmp_path, monkeypatch, capsys, command, args, match):
    src, cal = _hazy(tmp_path, 2)
    calib = ["--fps", "10"] if command == "track" else ["--calib", cal]
    code = cli(monkeypatch, command, src, *calib, "--out", str(tmp_path / "o"), *args)
    err = capsys.readouterr().err
    assert code == 2 and match in err and len(err.strip().splitlines()) == 1, err


def test_api_refuses_enhance_with_a_built_detector(tmp_path):
    src, _ = _hazy(tmp_path, 2)
    with pytest.raises(InputDataError, match="enhance: options of a detector spec"):
        run_tracking(src, tmp_path / "o", detector=build_detector("ssd"), enhance="clahe", fps=10.0)
