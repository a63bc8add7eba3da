"""Round two of the reliability cases: the output folder, hostile paths, OS errors, logging.

Each test names the case of docs/reliability.md it covers. CLI cases run ``frontal3d`` in a
subprocess, as a user does.
"""

from __future__ import annotations

import errno
import json
import logging
import os
import shutil
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest
from relhelpers import CAMERA_JSON, frame_image, image_folder, video

from frontal3d.camera import CameraIntrinsics
from frontal3d.errors import InputDataError, OutputError
from frontal3d.io.files import write_atomic
from frontal3d.pipeline import FrameResult, ObservationBatch, open_source, resolve_ego
from frontal3d.pipeline.folder import LOCK_NAME, claim_output_folder
from frontal3d.pipeline.outputs import TRACK_COLUMNS, TracksCsvWriter

_SCRIPT = shutil.which("frontal3d", path=str(Path(sys.executable).parent))
ENTRY = [_SCRIPT] if _SCRIPT else [sys.executable, "-c", "from frontal3d.cli import main; main()"]


def cli(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONWARNINGS": "ignore"}
    env.pop("COLUMNS", None)
    return subprocess.run(
        [*ENTRY, *args],
        capture_output=True,
        text=True,
        env=env,
        cwd=cwd,
        timeout=300,
        errors="backslashreplace",
    )


def _one_line_error(r: subprocess.CompletedProcess, fragment: str) -> None:
    assert r.returncode == 2, r.stderr
    assert "Traceback" not in r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and fragment in lines[0], r.stderr


@pytest.fixture
def source(tmp_path) -> tuple[Path, Path]:
    """A 6-frame image folder and its camera file."""
    cam = tmp_path / "cam.json"
    cam.write_text(json.dumps(CAMERA_JSON))
    return image_folder(tmp_path / "imgs", 6), cam


# ------------------------------------------------------------------------------ the output folder
def test_claim_refuses_an_earlier_runs_folder_and_overwrite_removes_only_its_files(tmp_path):
    out = tmp_path / "out"
    (out / "plots").mkdir(parents=True)
    (out / "plots" / "track_9999.png").write_bytes(b"stale")
    (out / "tracks.csv").write_text("old")
    (out / "my_notes.txt").write_text("mine")
    with pytest.raises(
        OutputError, match=r"holds the outputs of an earlier run \(tracks.csv, plots\).*--overwrite"
    ):
        with claim_output_folder(out):
            pass
    assert not (out / LOCK_NAME).exists()  # released on the refusal
    with claim_output_folder(out, overwrite=True) as d:
        assert d == out and (out / LOCK_NAME).is_file()
        assert not (out / "plots").exists() and not (out / "tracks.csv").exists()
        assert (out / "my_notes.txt").read_text() == "mine"
    assert not (out / LOCK_NAME).exists()


def test_claim_refuses_a_folder_another_run_is_writing(tmp_path, caplog):
    out = tmp_path / "out"
    with claim_output_folder(out):
        with pytest.raises(
            OutputError, match=rf"being written by another frontal3d run \(process {os.getpid()}\)"
        ):
            with claim_output_folder(out):
                pass
    # a lock left by a process that no longer runs is taken over, with a warning
    out.mkdir(exist_ok=True)
    dead = subprocess.run(
        [sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True, check=True
    ).stdout.strip()
    (out / LOCK_NAME).write_text(dead + "\n")
    with caplog.at_level(logging.WARNING, logger="frontal3d"), claim_output_folder(out):
        pass
    assert any("no longer runs" in r.getMessage() for r in caplog.records)


def test_claim_turns_os_errors_into_output_errors(tmp_path, monkeypatch):
    f = tmp_path / "a_file"
    f.write_text("x")
    with pytest.raises(OutputError, match="is a file, not a folder"):
        with claim_output_folder(f):
            pass
    with pytest.raises(OutputError, match="choose a shorter name"):
        with claim_output_folder(tmp_path / ("x" * 300)):
            pass

    def read_only(self, *a, **k):  # noqa: ANN001, ANN002, ANN003
        raise OSError(errno.EROFS, "Read-only file system", str(self))

    monkeypatch.setattr(Path, "mkdir", read_only)
    with pytest.raises(OutputError, match="Read-only file system; choose a writable --out"):
        with claim_output_folder(tmp_path / "new"):
            pass


def test_cli_rerun_into_a_used_folder_is_refused_then_overwritten(tmp_path, source):
    imgs, cam = source
    out = tmp_path / "out"
    args = ["run", str(imgs), "--calib", str(cam), "--no-ego", "--no-video", "--out", str(out)]
    assert cli(*args, cwd=tmp_path).returncode == 0
    stale = out / "plots" / "track_9999.png"
    stale.parent.mkdir(exist_ok=True)
    stale.write_bytes(b"stale")
    _one_line_error(cli(*args, cwd=tmp_path), "holds the outputs of an earlier run")
    r = cli(*args, "--overwrite", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert not stale.exists() and (out / "tracks.csv").is_file() and not (out / LOCK_NAME).exists()
    assert not list(out.glob("*.partial"))


def test_cli_second_concurrent_run_into_one_folder_is_refused(tmp_path, source):
    imgs, cam = source
    out = tmp_path / "out"
    with claim_output_folder(out):  # a run of this process is writing into it
        r = cli("run", str(imgs), "--calib", str(cam), "--no-ego", "--out", str(out), cwd=tmp_path)
    _one_line_error(r, "is being written by another frontal3d run")


def test_cli_out_that_is_a_file_and_a_name_too_long(tmp_path, source):
    imgs, cam = source
    (tmp_path / "f").write_text("x")
    base = ["run", str(imgs), "--calib", str(cam), "--no-ego", "--out"]
    _one_line_error(cli(*base, str(tmp_path / "f"), cwd=tmp_path), "is a file, not a folder")
    _one_line_error(cli(*base, str(tmp_path / ("x" * 300)), cwd=tmp_path), "choose a shorter name")


def _result(k: int, n: int) -> FrameResult:
    ids = np.arange(n)
    b = ObservationBatch(k, 0.1 * k, ids, ("car",) * n, np.full((n, 2), 100.0), np.full(n, 30.0))
    z = np.full(n, 20.0)
    nan = np.full(n, np.nan)
    return FrameResult(b, "sdre", ids, ("car",) * n, ids, z, z, z, z, nan, nan, z, z, np.zeros(n, bool))


class _FillsUp:
    """A raw file that takes ``budget`` bytes, then fails like a full disk (mid-row)."""

    def __init__(self, f, budget: int) -> None:  # noqa: ANN001
        self._f, self.budget = f, budget

    def write(self, data: memoryview) -> int:
        if len(data) > self.budget:
            n = self._f.write(data[: self.budget])
            self.budget = 0
            if n:
                return n
            raise OSError(errno.ENOSPC, "No space left on device")
        self.budget -= len(data)
        return self._f.write(data)

    def __getattr__(self, name: str):  # noqa: ANN204
        return getattr(self._f, name)


def test_tracks_csv_on_a_full_disk_keeps_whole_rows_and_says_where(tmp_path):
    path = tmp_path / "tracks.csv"
    w = TracksCsvWriter(path)
    assert (tmp_path / "tracks.csv.partial").is_file() and not path.exists()  # a temporary name meanwhile
    w.write(_result(0, 3))
    w._f = _FillsUp(w._f, budget=50)  # the next frame's rows do not fit
    with pytest.raises(
        OutputError, match=r"tracks.csv'.*No space left on device \(the file keeps its 3 whole rows"
    ):
        w.write(_result(1, 3))
    lines = path.read_text().splitlines()  # renamed into place, cut at the last whole row
    assert lines[0] == ",".join(TRACK_COLUMNS) and len(lines) == 4
    assert all(len(line.split(",")) == len(TRACK_COLUMNS) for line in lines)
    assert not (tmp_path / "tracks.csv.partial").exists()



def test_the_text_formats_on_a_full_disk_keep_whole_lines_too(tmp_path):
    from frontal3d.pipeline.formats.motchallenge import motchallenge_writer

    path = tmp_path / "tracks_mot.txt"
    w = motchallenge_writer(path, camera=CameraIntrinsics(fx=700, fy=700, cx=600, cy=180, width_px=1242,
                                                          height_px=375))  # fmt: skip
    w.write(_result(0, 3))
    w._f = _FillsUp(w._f, budget=20)
    with pytest.raises(OutputError, match=r"tracks_mot.txt'.*\(the file keeps its 3 whole rows"):
        w.write(_result(1, 3))
    lines = path.read_text().splitlines()
    assert len(lines) == 3 and all(line.startswith("1,") for line in lines)  # frame 0 is MOT frame 1
    assert not (tmp_path / "tracks_mot.txt.partial").exists()

def test_write_atomic_leaves_the_old_file_when_it_fails(tmp_path, monkeypatch):
    p = tmp_path / "metrics.json"
    write_atomic(p, "{}")
    monkeypatch.setattr(os, "replace", lambda *a: (_ for _ in ()).throw(OSError(errno.ENOSPC, "No space")))
    with pytest.raises(OutputError, match="No space"):
        write_atomic(p, '{"new": 1}')
    assert p.read_text() == "{}" and not (tmp_path / "metrics.json.partial").exists()


# ------------------------------------------------------------------------------ hostile inputs
def _non_utf8(tmp_path: Path, name: bytes) -> Path:
    raw = os.fsencode(tmp_path) + b"/" + name
    try:
        open(raw, "wb").close()
    except OSError:
        pytest.skip("this file system refuses names that are not UTF-8")
    os.unlink(raw)
    return Path(os.fsdecode(raw))


def test_non_utf8_file_names_are_refused_not_a_segfault(tmp_path, source):
    imgs, cam = source
    vid = _non_utf8(tmp_path, b"clip\xfe.mp4")
    video(tmp_path / "ok.mp4", 3)
    os.rename(tmp_path / "ok.mp4", vid)
    _one_line_error(
        cli("run", str(vid), "--calib", str(cam), "--out", str(tmp_path / "o1"), cwd=tmp_path),
        r"clip\xfe.mp4': its name holds bytes that are not UTF-8",
    )
    bad_img = _non_utf8(tmp_path, b"imgs/0000\xff.png")
    os.rename(imgs / "0000.png", bad_img)
    _one_line_error(
        cli("run", str(imgs), "--calib", str(cam), "--out", str(tmp_path / "o2"), cwd=tmp_path),
        "its name holds bytes that are not UTF-8",
    )


def test_images_of_mixed_sizes_end_with_a_clear_error(tmp_path, source):
    imgs, cam = source
    cv2.imwrite(str(imgs / "0003.png"), frame_image(3, w=320, h=120))
    src = open_source(imgs, calib=cam)
    with pytest.raises(
        InputDataError, match=r"0003.png: frame 3 is 320x120 px but the frames before it are 621x187"
    ):
        list(src.frames())
    r = cli("run", str(imgs), "--calib", str(cam), "--no-ego", "--out", str(tmp_path / "o"), cwd=tmp_path)
    # the run's summary table, then the error as the last line (exit 2, no traceback)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    last = r.stderr.strip().splitlines()[-1]
    assert last.startswith("error: PipelineError: ") and "frame 3 is 320x120 px" in last, r.stderr
    assert (tmp_path / "o" / "tracks.csv").is_file()  # outputs closed, whatever was estimated kept


def test_threads_beyond_the_cpu_count_are_cut_with_a_warning(caplog):
    from frontal3d.perception.detectors.base import set_opencv_threads

    cpus = os.cpu_count() or 1
    with caplog.at_level(logging.WARNING, logger="frontal3d"):
        assert set_opencv_threads(100_000) == cpus
    assert any(f"more than the {cpus} CPUs" in r.getMessage() for r in caplog.records)
    set_opencv_threads(None)


def test_pose_file_longer_than_the_video_says_so(tmp_path, source):
    imgs, cam = source
    poses = tmp_path / "poses.txt"
    poses.write_text("".join(f"1 0 0 0 0 1 0 0 0 0 1 {0.5 * k}\n" for k in range(10)))
    src = open_source(imgs, calib=cam)
    _, note = resolve_ego(src, kitti_poses=poses)
    assert note == f"{poses}: 10 poses for 6 frames; the poses after frame 5 are not used"
    short = tmp_path / "short.txt"
    short.write_text("".join(f"1 0 0 0 0 1 0 0 0 0 1 {0.5 * k}\n" for k in range(4)))
    assert "the last twist is held after the last pose" in resolve_ego(src, kitti_poses=short)[1]


# ------------------------------------------------------------------------------ logging
def test_verbosity_flags_govern_warnings_and_information(tmp_path, source):
    imgs, cam = source
    base = ["run", str(imgs), "--calib", str(cam), "--no-video", "--no-plots"]
    default = cli(*base, "--out", str(tmp_path / "a"), cwd=tmp_path)
    assert default.returncode == 0 and "warning: no ego-motion given" in default.stderr
    quiet = cli("-q", *base, "--out", str(tmp_path / "b"), cwd=tmp_path)
    assert quiet.returncode == 0 and "warning" not in quiet.stderr
    env_vars = "os.environ['OPENCV_LOG_LEVEL'], os.environ['OPENCV_FFMPEG_LOGLEVEL']"
    code = f"import os, frontal3d.cli; print({env_vars})"
    env = {k: v for k, v in os.environ.items() if not k.startswith("OPENCV_")}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True)
    assert out.stdout.split() == ["ERROR", "16"]


def test_verbose_shows_the_estimators_information(tmp_path, kitti_dir):
    """-v shows INFO records: the bank dropping a track unobserved for more than max_coast_s."""
    import pandas as pd

    from frontal3d.eval.truth import kitti_truth
    from frontal3d.io.kitti import KittiSequence

    boxes = kitti_truth(KittiSequence.open(kitti_dir)).tracked_boxes().write_csv(tmp_path / "b.csv")
    # the van (track 0, in every frame) unobserved for 1 s: dropped (boxes at the border no longer are)
    t = pd.read_csv(boxes)
    t[~((t["track_id"] == 0) & t["frame"].between(50, 59))].to_csv(boxes, index=False)
    args = ["run", str(kitti_dir), "--boxes", str(boxes), "--no-video", "--no-plots"]
    r = cli("-v", *args, "--out", str(tmp_path / "v"), cwd=tmp_path)
    assert r.returncode == 0 and "info: track" in r.stderr, r.stderr[-2000:]
    r = cli(*args, "--out", str(tmp_path / "d"), cwd=tmp_path)
    assert r.returncode == 0 and "info:" not in r.stderr
