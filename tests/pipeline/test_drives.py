"""Tests of pipeline/drives.py: what a --drives list file or folder names, and the combined table."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import pytest

from frontal3d.errors import InputDataError
from frontal3d.pipeline.drives import DriveOutcome, list_drives, write_drives_table


def test_a_list_file_keeps_its_order_resolves_relative_paths_and_names_duplicates(tmp_path):
    (tmp_path / "clips").mkdir()
    (tmp_path / "clips" / "day 1.mp4").write_bytes(b"")
    lst = tmp_path / "drives.txt"
    lst.write_text("# my drives\n\nclips/day 1.mp4\n/data/kitti_0000\n  /data/kitti_0000  \n"
                   "/else/kitti_0000\n")
    drives = list_drives(lst)
    others = [Path(p) for p in ("/data/kitti_0000", "/data/kitti_0000", "/else/kitti_0000")]
    assert [d.source for d in drives] == [tmp_path / "clips" / "day 1.mp4", *others]
    # a video's stem, unsafe characters replaced; the same name again gets -2, -3
    assert [d.name for d in drives] == ["day_1", "kitti_0000", "kitti_0000-2", "kitti_0000-3"]


def test_a_folder_of_drives_is_its_sub_folders_and_videos_by_name(tmp_path):
    for name in ("b_drive", "a_drive", ".hidden"):
        (tmp_path / name).mkdir()
    for name in ("c.MP4", "notes.txt", "cam.json"):
        (tmp_path / name).write_bytes(b"")
    drives = list_drives(tmp_path)
    assert [d.name for d in drives] == ["a_drive", "b_drive", "c"]
    assert [d.source for d in drives] == [tmp_path / "a_drive", tmp_path / "b_drive", tmp_path / "c.MP4"]
    # the output folder inside the folder of drives is no drive
    assert [d.name for d in list_drives(tmp_path, exclude=tmp_path / "b_drive")] == ["a_drive", "c"]


def test_one_drive_given_as_drives_is_refused_with_what_to_do(tmp_path):
    seq = tmp_path / "seq"
    (seq / "calib").mkdir(parents=True)
    (seq / "image_02").mkdir()
    with pytest.raises(InputDataError, match="is a KITTI sequence folder, one drive: give it as SOURCE"):
        list_drives(seq)
    imgs = tmp_path / "imgs"
    imgs.mkdir()
    (imgs / "0000.png").write_bytes(b"")
    (imgs / "sub").mkdir()
    with pytest.raises(InputDataError, match="holds images: it is an image folder, one drive"):
        list_drives(imgs)
    video = tmp_path / "clip.mp4"
    video.write_bytes(b"")
    with pytest.raises(InputDataError, match="a single video is SOURCE, not --drives"):
        list_drives(video)


@pytest.mark.parametrize(("make", "match"), [
    (lambda p: p / "none", "--drives: not found"),
    (lambda p: (p / "e.txt").write_text("# nothing\n\n") and p / "e.txt", "names no drive"),
    (lambda p: (p / "empty").mkdir() or p / "empty", "no drive in it"),
])  # fmt: skip
def test_no_drive_is_a_clear_error(tmp_path, make, match):
    with pytest.raises(InputDataError, match=match):
        list_drives(make(tmp_path))


def test_the_combined_table_has_a_row_per_drive_and_the_errors(tmp_path):
    outcomes = [
        DriveOutcome(name="a", source="/x/a", status="completed", exit_code=0, n_frames=12, n_tracks=2,
                     n_rows=20, fps=31.25, wall_s=1.5, abs_rel_pct={"sdre": 2.5, "ekf": 3.25}),
        DriveOutcome(name="b", source="/x/b", status="failed", exit_code=2,
                     error="InputDataError: source not found: '/x/b'", wall_s=0.2),
    ]  # fmt: skip
    csv_path, md_path = write_drives_table(outcomes, tmp_path)
    with open(csv_path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0]) == ["drive", "status", "frames", "tracks", "rows", "fps", "wall_s",
                             "abs_rel_pct_sdre", "abs_rel_pct_ekf", "exit_code", "source", "error"]
    assert [r["drive"] for r in rows] == ["a", "b"] and [r["status"] for r in rows] == ["completed", "failed"]
    assert math.isclose(float(rows[0]["fps"]), 31.25) and rows[0]["rows"] == "20"
    assert float(rows[0]["abs_rel_pct_ekf"]) == 3.25 and rows[1]["abs_rel_pct_ekf"] == ""
    assert rows[1]["frames"] == "" and rows[1]["exit_code"] == "2" and "source not found" in rows[1]["error"]
    md = md_path.read_text()
    assert md.startswith("# Drives: 1 of 2 completed")
    assert "| drive | status | frames | tracks | rows | fps | wall_s | abs-rel % sdre | abs-rel % ekf |" in md
    assert "- `b` (/x/b): InputDataError: source not found" in md
