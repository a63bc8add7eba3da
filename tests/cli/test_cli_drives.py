"""``run --drives`` and ``evaluate --drives``: each drive as if run alone, the combined table, failures."""

from __future__ import annotations

import csv
import importlib.util
import json

import cv2
import numpy as np
import pytest
from cli_helpers import cli

from frontal3d.cli._drives import drive_argv

HAS_RAY = importlib.util.find_spec("ray") is not None


@pytest.fixture
def synthetic(tmp_path):
    """Two image-folder drives (12 and 8 frames), their camera, and 2-D tracks of one approaching car."""
    root = tmp_path / "drives"
    for name, n in (("a", 12), ("b", 8)):
        d = root / name
        d.mkdir(parents=True)
        for k in range(n):
            cv2.imwrite(str(d / f"{k:04d}.png"), np.full((96, 128, 3), 100 + k, np.uint8))
    cam = tmp_path / "cam.json"
    cam.write_text(json.dumps({"fx": 100.0, "fy": 100.0, "cx": 64.0, "cy": 40.0, "fps": 10}))
    rows = ["frame,track_id,class,x1_px,y1_px,x2_px,y2_px"]
    for k in range(12):
        w, y2 = 20 + k, 60 + k
        rows.append(f"{k},1,car,{54 - w / 2:.1f},{y2 - 0.8 * w:.1f},{54 + w / 2:.1f},{y2:.1f}")
    boxes = tmp_path / "boxes.csv"
    boxes.write_text("\n".join(rows) + "\n")
    opts = ["--calib", str(cam), "--no-ego", "--boxes", str(boxes), "--no-video", "--no-plots"]
    return root, opts


def _table(out):
    with open(out / "drives.csv", newline="") as fh:
        return {r["drive"]: r for r in csv.DictReader(fh)}


def _n_rows(path):
    return len(path.read_text().strip().splitlines()) - 1


def _drives_equal_alone(monkeypatch, capsys, tmp_path, root, opts, out, names):
    for name in names:  # each drive alone, as a user would run it
        alone = tmp_path / f"alone_{name}"
        code = cli(monkeypatch, "run", str(root / name), "--out", str(alone), *opts)
        assert code == 0, capsys.readouterr().err
        assert (out / name / "tracks.csv").read_bytes() == (alone / "tracks.csv").read_bytes(), name
        assert (out / name / "tracks.parquet").is_file() and (out / name / "run.json").is_file()


@pytest.mark.parametrize("workers", [1, pytest.param(2, marks=pytest.mark.slow)])
def test_a_folder_of_drives_gives_each_drive_as_alone_and_the_combined_table(
    synthetic, tmp_path, monkeypatch, capsys, workers
):
    root, opts = synthetic
    out = tmp_path / "out"
    code = cli(monkeypatch, "run", "--drives", str(root), "--out", str(out), "--workers", str(workers), *opts)
    cap = capsys.readouterr()
    assert code == 0, cap.err
    _drives_equal_alone(monkeypatch, capsys, tmp_path, root, opts, out, ["a", "b"])
    table = _table(out)
    assert list(table) == ["a", "b"]
    for name, n_frames in (("a", 12), ("b", 8)):
        r = table[name]
        assert r["status"] == "completed" and r["exit_code"] == "0" and r["error"] == ""
        assert int(r["frames"]) == n_frames and int(r["tracks"]) == 1
        assert int(r["rows"]) == _n_rows(out / name / "tracks.csv") > 0
        assert float(r["fps"]) > 0
        assert (out / f"{name}.log").read_text().count("frontal3d run") == 1  # the drive's own summary
    assert "# Drives: 2 of 2 completed" in (out / "drives.md").read_text()
    doc = json.loads((out / "run.json").read_text())
    assert doc["status"] == "completed" and [d["name"] for d in doc["drives"]] == ["a", "b"]
    one = json.loads((out / "a" / "run.json").read_text())  # the drive's own command line
    assert one["argv"][:4] == ["run", str(root / "a"), "--out", str(out / "a")]
    assert one["pipeline"]["n_frames"] == 12 and "--drives" not in one["argv"]


def test_a_missing_drive_fails_cleanly_and_the_other_completes(synthetic, tmp_path, monkeypatch, capsys):
    root, opts = synthetic
    lst = tmp_path / "list.txt"
    lst.write_text(f"{root / 'a'}\nnot_there\n")  # relative: beside the list file
    out = tmp_path / "out"
    code = cli(monkeypatch, "run", "--drives", str(lst), "--out", str(out), *opts, width=300)
    cap = capsys.readouterr()
    assert code == 1, cap.err
    assert "Traceback" not in cap.err + cap.out
    missing = str(tmp_path / "not_there")
    assert f"failed not_there: InputDataError: source not found: {missing!r}" in cap.err
    assert "1 of 2 drive(s) failed" in cap.err and "Exit code 1" in cap.err
    table = _table(out)
    assert table["a"]["status"] == "completed"
    assert int(table["a"]["rows"]) == _n_rows(out / "a" / "tracks.csv")
    bad = table["not_there"]
    assert bad["status"] == "failed" and bad["exit_code"] == "2" and bad["frames"] == ""
    assert bad["error"] == f"InputDataError: source not found: {missing!r}"
    assert json.loads((out / "run.json").read_text())["status"] == "failed"
    assert "source not found" in (out / "drives.md").read_text()


def test_an_earlier_table_is_refused_without_overwrite(synthetic, tmp_path, monkeypatch, capsys):
    root, opts = synthetic
    out = root / "runs"  # inside the folder of drives: not a drive itself
    args = ["run", "--drives", str(root), "--out", str(out), *opts]
    assert cli(monkeypatch, *args) == 0
    capsys.readouterr()
    assert cli(monkeypatch, *args) == 2
    assert "holds the outputs of an earlier run" in capsys.readouterr().err
    assert cli(monkeypatch, *args, "--overwrite") == 0  # passed on to every drive too
    assert [(k, r["status"]) for k, r in _table(out).items()] == [("a", "completed"), ("b", "completed")]


@pytest.mark.parametrize(("args", "fragment"), [
    (["run", "x", "--drives", "d.txt", "--out", "o"], "give SOURCE or --drives, not both"),
    (["run", "x", "--workers", "2", "--out", "o"], "--workers: options of --drives"),
    (["run", "x", "--backend", "ray", "--out", "o"], "--backend: options of --drives"),
    (["run", "--drives", "d.txt", "--backend", "dask", "--out", "o"], "backend: expected one of"),
    (["run", "--drives", "nowhere", "--out", "o"], "--drives: not found"),
    (["evaluate", "--drives", "d.txt", "--truth", "t.csv", "--out", "o"], "--truth: not with --drives"),
    (["evaluate", "x", "--workers", "2", "--out", "o"], "--workers: options of --drives"),
])  # fmt: skip
def test_option_errors_are_one_line(tmp_path, monkeypatch, capsys, args, fragment):
    (tmp_path / "d.txt").write_text("x\n")
    monkeypatch.chdir(tmp_path)
    assert cli(monkeypatch, *args, width=300) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and fragment in err, err
    assert not (tmp_path / "o").exists()


def test_drive_argv_replaces_source_and_out_and_drops_the_drive_options(tmp_path):
    argv = ["-q", "run", "--drives", "l.txt", "--out=runs", "--max-frames", "20", "--workers", "2",
            "--backend=local", "--ray-address", "auto", "--no-video"]  # fmt: skip
    got = drive_argv(argv, command="run", source=tmp_path / "s", out_dir=tmp_path / "runs" / "s")
    assert got == ["-q", "run", str(tmp_path / "s"), "--out", str(tmp_path / "runs" / "s"), "--max-frames",
                   "20", "--no-video"]  # fmt: skip



@pytest.mark.parametrize("form", [["--rerun", "rec/all.rrd"], ["--rerun=rec/all.rrd"]])
def test_drive_argv_gives_each_drive_its_own_rerun_file(tmp_path, form):
    argv = ["run", "--drives", "l.txt", "--out", "runs", *form, "--no-video"]
    out_dir = tmp_path / "runs" / "s"
    got = drive_argv(argv, command="run", source=tmp_path / "s", out_dir=out_dir)
    assert got == ["run", str(tmp_path / "s"), "--out", str(out_dir), "--rerun", str(out_dir / "all.rrd"),
                   "--no-video"]  # fmt: skip

@pytest.mark.slow  # a local Ray starts
@pytest.mark.skipif(not HAS_RAY, reason='ray is not installed (pip install "frontal3d[ray]"); the local '
                    "backend is tested without it")  # fmt: skip
def test_the_ray_backend_gives_the_same_drives(synthetic, tmp_path, monkeypatch, capsys):
    root, opts = synthetic
    out = tmp_path / "out"
    code = cli(monkeypatch, "run", "--drives", str(root), "--out", str(out), "--backend", "ray",
               "--workers", "2", *opts)  # fmt: skip
    assert code == 0, capsys.readouterr().err
    _drives_equal_alone(monkeypatch, capsys, tmp_path, root, opts, out, ["a", "b"])
    assert [r["status"] for r in _table(out).values()] == ["completed", "completed"]


@pytest.mark.slow  # the detector on 2 x 6 KITTI frames, and each drive alone
def test_kitti_twice_with_the_detector_gives_each_drive_as_alone(kitti_dir, tmp_path, monkeypatch, capsys):
    lst = tmp_path / "list.txt"
    lst.write_text(f"{kitti_dir}\n{kitti_dir}\n")
    out = tmp_path / "out"
    opts = ["--max-frames", "6", "--no-video", "--no-plots"]
    code = cli(monkeypatch, "run", "--drives", str(lst), "--out", str(out), "--workers", "2", *opts)
    assert code == 0, capsys.readouterr().err
    name = kitti_dir.name
    alone = tmp_path / "alone"
    assert cli(monkeypatch, "run", str(kitti_dir), "--out", str(alone), *opts) == 0
    for d in (name, f"{name}-2"):
        assert (out / d / "tracks.csv").read_bytes() == (alone / "tracks.csv").read_bytes(), d
    assert [int(r["frames"]) for r in _table(out).values()] == [6, 6]



def test_evaluate_drives_scores_each_video_or_folder_against_its_own_truth_file(synthetic, tmp_path,
                                                                                  monkeypatch, capsys):
    root, opts = synthetic
    opts = [o for o in opts if o not in ("--boxes",) and not o.endswith("boxes.csv")]
    for name, n in (("a", 12), ("b", 8)):  # truth.csv inside each image folder, the format of --truth
        rows = ["frame,object_id,class,z_m,x_m,x1_px,y1_px,x2_px,y2_px"]
        for k in range(n):
            w, y2 = 20 + k, 60 + k
            rows.append(f"{k},1,car,{100 * 1.75 / w:.3f},0.0,{54 - w / 2:.1f},{y2 - 0.8 * w:.1f},"
                        f"{54 + w / 2:.1f},{y2:.1f}")  # fmt: skip
        (root / name / "truth.csv").write_text("\n".join(rows) + "\n")
    (root / "c").mkdir()  # a third drive without truth fails alone, with evaluate's own message
    cv2.imwrite(str(root / "c" / "0000.png"), np.full((96, 128, 3), 100, np.uint8))
    opts += ["--boxes", "truth", "--no-ablation", "--filter", "geometry"]
    out = tmp_path / "out"
    assert cli(monkeypatch, "evaluate", "--drives", str(root), "--out", str(out), *opts) == 1
    table = _table(out)
    assert [table[d]["status"] for d in ("a", "b", "c")] == ["completed", "completed", "failed"]
    assert "--truth" in table["c"]["error"]
    for name in ("a", "b"):
        alone = tmp_path / f"alone_{name}"
        assert cli(monkeypatch, "evaluate", str(root / name), "--truth", str(root / name / "truth.csv"),
                   "--out", str(alone), *opts) == 0, capsys.readouterr().err  # fmt: skip
        want = json.loads((alone / "metrics.json").read_text())["results"]
        assert json.loads((out / name / "metrics.json").read_text())["results"] == want
        assert float(table[name]["abs_rel_pct_geometry"]) == pytest.approx(
            100 * want["geometry"]["overall"]["long_abs_rel"], rel=1e-3)

@pytest.mark.slow  # two evaluations and one alone
def test_evaluate_drives_tables_each_filters_overall_abs_rel(kitti_dir, tmp_path, monkeypatch, capsys):
    lst = tmp_path / "list.txt"
    lst.write_text(f"{kitti_dir}\n{kitti_dir}\n")
    out = tmp_path / "out"
    opts = ["--boxes", "truth", "--max-frames", "40", "--no-ablation", "--no-plots", "--filter", "sdre",
            "--filter", "geometry"]  # fmt: skip
    code = cli(monkeypatch, "evaluate", "--drives", str(lst), "--out", str(out), *opts)
    assert code == 0, capsys.readouterr().err
    alone = tmp_path / "alone"
    assert cli(monkeypatch, "evaluate", str(kitti_dir), "--out", str(alone), *opts) == 0
    metrics = json.loads((alone / "metrics.json").read_text())
    rows = list(_table(out).values())
    assert len(rows) == 2
    for r in rows:
        for f in ("sdre", "geometry"):
            want = 100 * metrics["results"][f]["overall"]["long_abs_rel"]
            assert float(r[f"abs_rel_pct_{f}"]) == pytest.approx(want, rel=1e-3)  # 4 digits in the CSV
        assert int(r["frames"]) == metrics["pipeline"]["n_frames"] == 40
    for d in (kitti_dir.name, f"{kitti_dir.name}-2"):
        assert (out / d / "tracks.csv").read_bytes() == (alone / "tracks.csv").read_bytes()
        assert json.loads((out / d / "metrics.json").read_text())["results"] == metrics["results"]
    assert "abs-rel % sdre" in (out / "drives.md").read_text()
