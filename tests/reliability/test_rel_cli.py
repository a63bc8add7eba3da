"""The command line on bad inputs, as a user runs it (``frontal3d`` in a subprocess): one line on
stderr, a non-zero exit code, no traceback unless ``--debug``.

All commands start at once (module fixture) and the tests read their results, so the whole file
costs about one command's start-up per CPU.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from relhelpers import camera_json, image_folder, kitti_sequence

pytestmark = pytest.mark.slow  # about 15 interpreter start-ups

#: The console script of the venv running the tests, else the module entry point.
_SCRIPT = shutil.which("frontal3d", path=str(Path(sys.executable).parent))
ENTRY = [_SCRIPT] if _SCRIPT else [sys.executable, "-c", "from frontal3d.cli import main; main()"]


def _inputs(d: Path) -> dict[str, list[str]]:
    """Bad inputs, and the argument lists that use them (``{out}``: a fresh output folder)."""
    imgs = image_folder(d / "imgs", 3)
    cam = camera_json(d / "cam.json")
    (d / "bad.mp4").write_bytes(b"\x00\x00\x00\x18ftypmp42" + b"\x00" * 200)
    (d / "bad.json").write_text("{fx: 1")
    camera_json(d / "fx0.json", fx=0.0)
    (d / "wrong.csv").write_text("t,vx,vy,vz\n0,0,0,0\n")
    (d / "poses.bin").write_bytes(b"\xff\xd8\xff\xe0" + bytes(range(256)))
    (d / "bad.toml").write_text("[common]\ndt_s = 1e-3\n[[common]]\n")
    seq = kitti_sequence(d / "seq_backwards", 3)
    ts = next(seq.glob("raw_*/**/timestamps.txt"))
    ts.write_text("2011-09-26 13:04:32.2\n2011-09-26 13:04:32.1\n2011-09-26 13:04:32.3\n")
    nolabels = kitti_sequence(d / "seq_nolabels", 3)
    s = str
    return {
        "run_missing_source": ["run", s(d / "absent.mp4"), "--out", "{out}"],
        "run_corrupt_video": ["run", s(d / "bad.mp4"), "--calib", s(cam), "--out", "{out}"],
        "run_calib_not_json": ["run", s(imgs), "--calib", s(d / "bad.json"), "--out", "{out}"],
        "run_calib_fx_zero": ["run", s(imgs), "--calib", s(d / "fx0.json"), "--out", "{out}"],
        "run_twist_wrong_columns": ["run", s(imgs), "--calib", s(cam), "--ego", s(d / "wrong.csv"),
                                    "--out", "{out}"],
        "run_poses_binary": ["run", s(imgs), "--calib", s(cam), "--ego-kitti-poses", s(d / "poses.bin"),
                             "--out", "{out}"],
        "run_camera_height_zero": ["run", s(imgs), "--calib", s(cam), "--camera-height", "0",
                                   "--out", "{out}"],
        "run_kitti_times_backwards": ["run", s(seq), "--out", "{out}"],
        "simulate_bad_toml": ["simulate", "--scenario-file", s(d / "bad.toml"), "--out", "{out}"],
        "calibrate_no_labels": ["calibrate", "--kitti", s(nolabels), "--out", s(d / "cal_out.json")],
        "track_missing_source": ["track", s(d / "absent"), "--out", "{out}"],
        "debug_run_missing_source": ["--debug", "run", s(d / "absent.mp4"), "--out", "{out}"],
        "usage_unknown_option": ["run", "--bogus"],
        "narrow_run_missing_source": ["run", s(d / ("a_long_folder_name_" * 4) / "absent.mp4"),
                                      "--out", "{out}"],
    }  # fmt: skip


#: case: (error class in the message, a fragment of it).
EXPECTED = {
    "run_missing_source": ("InputDataError", "source not found"),
    "run_corrupt_video": ("InputDataError", "cannot open video"),
    "run_calib_not_json": ("CalibrationError", "not valid JSON"),
    "run_calib_fx_zero": ("CalibrationError", "fx"),
    "run_twist_wrong_columns": ("InputDataError", "expected columns"),
    "run_poses_binary": ("InputDataError", "is not UTF-8 text"),
    "run_camera_height_zero": ("InputDataError", "--camera-height-m: expected a positive height"),
    "run_kitti_times_backwards": ("InputDataError", "timestamps must increase"),
    "simulate_bad_toml": ("InputDataError", "not valid TOML"),
    "calibrate_no_labels": ("InputDataError", "has no labels"),
    "track_missing_source": ("InputDataError", "not found"),
}


@pytest.fixture(scope="module")
def cli_results(tmp_path_factory) -> dict[str, subprocess.CompletedProcess]:
    d = tmp_path_factory.mktemp("cli")
    wide = {**os.environ, "COLUMNS": "400", "PYTHONWARNINGS": "ignore"}
    narrow = {k: v for k, v in wide.items() if k != "COLUMNS"}  # as in a pipe or a CI log
    procs = {}
    for i, (name, args) in enumerate(_inputs(d).items()):
        argv = [a.replace("{out}", str(d / f"out{i}")) for a in args]
        env = narrow if name.startswith("narrow_") else wide
        procs[name] = subprocess.Popen([*ENTRY, *argv], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                       text=True, env=env, cwd=d)  # fmt: skip
    out = {}
    for name, p in procs.items():
        stdout, stderr = p.communicate(timeout=180)
        out[name] = subprocess.CompletedProcess(p.args, p.returncode, stdout, stderr)
    return out


@pytest.mark.parametrize("case", sorted(EXPECTED))
def test_cli_error_is_one_line_with_a_non_zero_exit_and_no_traceback(cli_results, case):
    r = cli_results[case]
    cls, fragment = EXPECTED[case]
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2, r.stderr
    assert "Traceback" not in r.stderr
    assert len(lines) == 1, r.stderr
    assert lines[0].startswith(f"error: {cls}: ") and fragment in lines[0], lines[0]


def test_cli_debug_shows_the_traceback(cli_results):
    r = cli_results["debug_run_missing_source"]
    assert r.returncode != 0
    assert "Traceback (most recent call last)" in r.stderr and "InputDataError: source not found" in r.stderr


def test_cli_usage_error_is_a_usage_message_not_an_internal_error(cli_results):
    r = cli_results["usage_unknown_option"]
    assert r.returncode == 2 and "No such option: --bogus" in r.stderr
    assert "internal error" not in r.stderr


def test_cli_error_stays_one_line_when_stderr_is_not_a_terminal(cli_results):
    r = cli_results["narrow_run_missing_source"]
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr


def test_cli_error_writes_no_partial_outputs(cli_results):
    """Inputs are checked before any output is created: no half-written folder is left behind."""
    for name in ("run_missing_source", "run_calib_not_json", "run_twist_wrong_columns"):
        argv = cli_results[name].args
        out = Path(argv[argv.index("--out") + 1])
        assert not out.exists() or not any(out.iterdir()), (name, sorted(out.iterdir()))
