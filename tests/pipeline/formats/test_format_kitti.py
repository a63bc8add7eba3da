"""KITTI tracking results (--format kitti): written by the sink, read back by read_tracking_results."""

from __future__ import annotations

import numpy as np
import pytest
from formats_helpers import CAMERA, random_results, table, write_all

from frontal3d.errors import InputDataError
from frontal3d.io.kitti import read_labels, read_tracking_results
from frontal3d.io.kitti.labels import RESULT_COLUMNS
from frontal3d.pipeline.formats.kitti_tracking import kitti_tracking_writer, kitti_type


def _write(path, results, **kw):
    return write_all(kitti_tracking_writer(path, camera=CAMERA, **kw), results)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_round_trip_gives_the_run_values(tmp_path, seed):
    results = random_results(np.random.default_rng(seed), 8)
    t = table(results)
    p = tmp_path / "tracks_kitti.txt"
    w = _write(p, results)
    df = read_tracking_results(p)
    assert tuple(df.columns) == RESULT_COLUMNS and len(df) == len(t["frame"]) == w.n_rows
    np.testing.assert_array_equal(df["frame"], t["frame"])
    np.testing.assert_array_equal(df["track_id"], t["track_id"])
    assert df["type"].tolist() == [kitti_type(c) for c in t["class"]]
    for ours, theirs in (("box_x1_px", "x1"), ("box_y1_px", "y1"), ("box_x2_px", "x2"), ("box_y2_px", "y2")):
        has = np.isfinite(t[ours])
        np.testing.assert_allclose(df[theirs][has], t[ours][has], atol=0.005)
        assert (df[theirs][~has] == -1).all()  # frame 2 came without boxes
    assert (~np.isfinite(t["box_x1_px"])).sum() > 0
    np.testing.assert_allclose(df["x"], t["x_lat_m"], atol=5e-5)
    np.testing.assert_allclose(df["z"], t["z_long_m"], atol=5e-5)
    # y: the contact pixel's ray at the estimated depth
    np.testing.assert_allclose(df["y"], (t["v_px"] - CAMERA.cy) * t["z_long_m"] / CAMERA.fy, atol=5e-5)
    known = np.isfinite(t["score"])
    np.testing.assert_allclose(df["score"][known], t["score"][known], atol=5e-5)
    assert (df["score"][~known] == 1).all() and (~known).any()
    assert (df[["h", "w", "l", "truncated", "occluded"]] == -1).all().all()
    assert (df[["alpha", "rotation_y"]] == -10).all().all()
    # the label reader refuses the 18-field lines: a result file is not a label file
    with pytest.raises(InputDataError, match="expected 17 fields"):
        read_labels(p)


def test_locations_in_kitti_reference_frame(tmp_path):
    results = random_results(np.random.default_rng(3), 4)
    t = table(results)
    t_cam = np.array([-0.473, 0.002, 0.003])  # KITTI camera 3 relative to camera 0
    p = tmp_path / "k.txt"
    _write(p, results, t_cam_m=t_cam)
    df = read_tracking_results(p)
    np.testing.assert_allclose(df["x"], t["x_lat_m"] + 0.473, atol=5e-5)
    np.testing.assert_allclose(df["z"], t["z_long_m"] - 0.003, atol=5e-5)
    with pytest.raises(InputDataError, match="t_cam_m: expected 3 finite numbers"):
        kitti_tracking_writer(tmp_path / "bad.txt", camera=CAMERA, t_cam_m=[0.0, np.nan, 0.0])


def test_partial_file_until_closed_and_types(tmp_path):
    p = tmp_path / "k.txt"
    w = kitti_tracking_writer(p, camera=CAMERA)
    w.write(random_results(np.random.default_rng(4), 1)[0])
    partial = tmp_path / "k.txt.partial"
    assert not p.exists() and len(read_tracking_results(partial)) == 3  # flushed per frame
    w.close()
    w.close()  # idempotent
    assert p.is_file() and not partial.exists()
    assert [kitti_type(c) for c in ("car", "Van", "bus", "person", "bicycle", "dog")] == [
        "Car", "Van", "Truck", "Pedestrian", "Cyclist", "Misc"]  # fmt: skip


def test_read_tracking_results_errors(tmp_path):
    with pytest.raises(InputDataError, match="not found"):
        read_tracking_results(tmp_path / "none.txt")
    bad = tmp_path / "bad.txt"
    bad.write_text("0 1 Car -1 -1 -10 1 2 3 4 -1 -1 -1 1 2 3 -10\n")  # 17 fields: a label line
    with pytest.raises(InputDataError, match="expected 18 fields"):
        read_tracking_results(bad)
    empty = tmp_path / "empty.txt"
    empty.write_text("")
    df = read_tracking_results(empty)
    assert len(df) == 0 and tuple(df.columns) == RESULT_COLUMNS
