"""``frontal3d run --format kitti --format mot --rerun FILE.rrd`` on KITTI 0000: as tracks.csv says."""

from __future__ import annotations

import numpy as np
import pytest
from cli_helpers import cli

from frontal3d.io.kitti import read_tracking_results
from frontal3d.io.kitti.calib import read_tracking_calib
from frontal3d.pipeline.formats.motchallenge import read_motchallenge
from frontal3d.pipeline.outputs import read_tracks_csv


@pytest.mark.slow
def test_run_writes_every_format_matching_tracks_csv(kitti_dir, tmp_path, monkeypatch, capsys):
    out = tmp_path / "out"
    rrd = tmp_path / "rec" / "run.rrd"
    pytest.importorskip("rerun", reason="--rerun needs rerun-sdk (pip install 'frontal3d[viz]')")
    # each name once, any case
    args = ["--format", "kitti", "--format", "MOT", "--format", "kitti", "--rerun", str(rrd)]
    code = cli(monkeypatch, "run", str(kitti_dir), "--max-frames", "20", "--no-video", "--no-plots",
               *args, "--out", str(out), width=200)  # fmt: skip
    cap = capsys.readouterr()
    assert code == 0, cap.err
    assert "format kitti" in cap.out and "format mot" in cap.out and "run.rrd" in cap.out
    tracks = read_tracks_csv(out / "tracks.csv")
    assert len(tracks) > 0
    kitti = read_tracking_results(out / "tracks_kitti.txt")
    mot = read_motchallenge(out / "tracks_mot.txt")
    assert len(kitti) == len(mot) == len(tracks)
    np.testing.assert_array_equal(kitti["frame"], tracks["frame"])
    np.testing.assert_array_equal(mot["frame"], tracks["frame"] + 1)
    np.testing.assert_array_equal(kitti["track_id"], tracks["track_id"])
    np.testing.assert_allclose(kitti["x1"], tracks["box_x1_px"], atol=0.005)
    np.testing.assert_allclose(mot["bb_left"] - 1, tracks["box_x1_px"], atol=0.005)
    np.testing.assert_allclose(mot["z"], tracks["z_long_m"], atol=5e-5)
    np.testing.assert_allclose(kitti["score"], tracks["score"], atol=5e-5)
    # KITTI's locations are in its reference camera 0: camera 3 sits 0.47 m to its right
    t3 = read_tracking_calib(kitti_dir / "calib" / "0000.txt").translation_m(3)
    np.testing.assert_allclose(kitti["x"], tracks["x_lat_m"] - t3[0], atol=1e-4)
    np.testing.assert_allclose(kitti["z"], tracks["z_long_m"] - t3[2], atol=1e-4)
    assert not list(out.glob("*.partial"))
    from rerun.chunk import RrdReader

    entities = {c.entity_path for c in RrdReader(str(rrd)).stream().to_chunks()}
    assert {"/camera/image", "/camera/image/boxes", "/world/tracks", "/world/intervals"} <= entities
    assert {f"/tracks/{t}/z_long_m" for t in tracks["track_id"].unique()} <= entities


@pytest.mark.parametrize(
    ("args", "match"),
    [(["--format", "csv"], "--format: expected kitti or mot"),
     (["--rerun", "x.mp4"], "expected a file name ending in .rrd")],
)
def test_format_errors_are_one_line_before_any_file(kitti_dir, tmp_path, monkeypatch, capsys, args, match):
    out = tmp_path / "o"
    code = cli(monkeypatch, "run", str(kitti_dir), *args, "--out", str(out))
    err = capsys.readouterr().err
    assert code == 2 and match in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1
    assert not (out / "tracks.csv").exists()
