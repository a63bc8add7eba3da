"""MOTChallenge CSV (--format mot): written by the sink, read back by our reader and by motmetrics'."""

from __future__ import annotations

import numpy as np
import pytest
from formats_helpers import CAMERA, random_results, table, write_all

from frontal3d.errors import InputDataError
from frontal3d.pipeline.formats.motchallenge import MOT_COLUMNS, motchallenge_writer, read_motchallenge


def _write(path, results):
    return write_all(motchallenge_writer(path, camera=CAMERA), results)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_round_trip_gives_the_run_values(tmp_path, seed):
    results = random_results(np.random.default_rng(seed), 8)
    t = table(results)
    p = tmp_path / "tracks_mot.txt"
    w = _write(p, results)
    df = read_motchallenge(p)
    assert tuple(df.columns) == MOT_COLUMNS and len(df) == len(t["frame"]) == w.n_rows
    np.testing.assert_array_equal(df["frame"], t["frame"] + 1)  # 1-based frames
    np.testing.assert_array_equal(df["id"], t["track_id"])
    has = np.isfinite(t["box_x1_px"])
    np.testing.assert_allclose(df["bb_left"][has] - 1, t["box_x1_px"][has], atol=0.005)
    np.testing.assert_allclose(df["bb_top"][has] - 1, t["box_y1_px"][has], atol=0.005)
    np.testing.assert_allclose(df["bb_width"][has], (t["box_x2_px"] - t["box_x1_px"])[has], atol=0.011)
    np.testing.assert_allclose(df["bb_height"][has], (t["box_y2_px"] - t["box_y1_px"])[has], atol=0.011)
    assert (df.loc[~has, ["bb_left", "bb_top", "bb_width", "bb_height"]] == -1).all().all()
    known = np.isfinite(t["score"])
    np.testing.assert_allclose(df["conf"][known], t["score"][known], atol=5e-5)
    assert (df["conf"][~known] == -1).all()
    np.testing.assert_allclose(df[["x", "z"]], np.stack([t["x_lat_m"], t["z_long_m"]], 1), atol=5e-5)
    np.testing.assert_allclose(df["y"], (t["v_px"] - CAMERA.cy) * t["z_long_m"] / CAMERA.fy, atol=5e-5)


def test_motmetrics_reads_it_as_the_same_boxes(tmp_path):
    mm = pytest.importorskip("motmetrics", reason="motmetrics is a dependency of frontal3d")
    results = random_results(np.random.default_rng(5), 6)
    t = table(results)
    p = tmp_path / "tracks_mot.txt"
    _write(p, results)
    df = mm.io.loadtxt(str(p), fmt="mot15-2D").reset_index()
    has = np.isfinite(t["box_x1_px"])
    assert len(df) == has.size  # conf -1 (unknown) is kept by its default threshold
    np.testing.assert_array_equal(df["FrameId"], t["frame"] + 1)
    np.testing.assert_array_equal(df["Id"], t["track_id"])
    # motmetrics undoes the 1-based pixels: X, Y are our box_x1_px, box_y1_px
    np.testing.assert_allclose(df["X"][has], t["box_x1_px"][has], atol=0.005)
    np.testing.assert_allclose(df["Y"][has], t["box_y1_px"][has], atol=0.005)


def test_read_motchallenge_errors(tmp_path):
    with pytest.raises(InputDataError, match="not found"):
        read_motchallenge(tmp_path / "none.txt")
    bad = tmp_path / "bad.txt"
    bad.write_text("1,2,a,b,c,d,1,1,1,1\n")
    with pytest.raises(InputDataError, match="expected lines of 10 numbers"):
        read_motchallenge(bad)
    frac = tmp_path / "frac.txt"
    frac.write_text("1.5,2,1,1,1,1,1,1,1,1\n")
    with pytest.raises(InputDataError, match="frame and id must be integers"):
        read_motchallenge(frac)
