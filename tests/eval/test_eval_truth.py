"""Ground truth from KITTI labels and from the documented truth CSV."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from frontal3d.errors import InputDataError
from frontal3d.eval.metrics import REFERENCES
from frontal3d.eval.truth import BOX_COLUMNS, GroundTruth, kitti_truth, read_truth_csv


def _csv(tmp_path, text: str):
    p = tmp_path / "truth.csv"
    p.write_text(text)
    return p


def test_truth_csv_with_and_without_boxes(tmp_path):
    gt = read_truth_csv(
        _csv(tmp_path, "frame,object_id,class,z_m,x_m\n1,7,Car,20.5,-1.0\n0,7,Car,21.0,-1.1\n")
    )
    assert gt.references == ("given",) and not gt.has_boxes
    assert gt.table[["frame", "track_id", "class", "z_given_m"]].values.tolist() == [
        [0, 7, "car", 21.0],
        [1, 7, "car", 20.5],
    ]
    assert gt.table["scored"].all() and gt.truth_columns == ("z_given_m", "x_given_m")
    with pytest.raises(InputDataError, match="no truth rows with boxes"):
        gt.tracked_boxes()
    gt = read_truth_csv(
        _csv(
            tmp_path,
            "frame,object_id,class,z_m,x_m,x1_px,y1_px,x2_px,y2_px,extra\n"
            "0,3,van,12.0,2.0,10,20,50,60,x\n0,4,person,8.0,1.0,60,20,70,60,y\n",
        ),
        classes=["van"],
    )
    assert gt.has_boxes and gt.table["scored"].tolist() == [True, False]
    tb = gt.tracked_boxes()
    assert (
        tb.track_id.tolist() == [3, 4]
        and tb.box_xyxy[0].tolist() == [10, 20, 50, 60]
        and tb.source == "truth"
    )


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("frame,object_id,class,z_m\n0,1,car,10\n", r"missing column\(s\) \['x_m'\]"),
        ("frame,object_id,class,z_m,x_m\n0,1,car,-3,1\n", "z_m > 0"),
        ("frame,object_id,class,z_m,x_m\n0.5,1,car,3,1\n", "integer frame"),
        ("frame,object_id,class,z_m,x_m\n0,1,car,abc,1\n", "must be numbers"),
        ("frame,object_id,class,z_m,x_m\n0,1,car,3,1\n0,1,car,4,1\n", "appears twice in frame 0"),
        ("frame,object_id,class,z_m,x_m,x1_px,y1_px\n0,1,car,3,1,4,5\n", "all four box columns"),
        ("frame,object_id,class,z_m,x_m,x1_px,y1_px,x2_px,y2_px\n0,1,car,3,1,50,5,40,9\n", "x1 < x2"),
        ("", "not a readable truth CSV"),
    ],
)
def test_truth_csv_errors(tmp_path, text, match):
    with pytest.raises(InputDataError, match=match):
        read_truth_csv(_csv(tmp_path, text))
    with pytest.raises(InputDataError, match="not found"):
        read_truth_csv(tmp_path / "none.csv")


def test_ground_truth_checks_its_columns():
    t = pd.DataFrame(
        {"frame": [0], "track_id": [1], "class": ["car"], "scored": [True], **{c: [1.0] for c in BOX_COLUMNS}}
    )
    with pytest.raises(InputDataError, match="z_near_m"):
        GroundTruth(t, ("near",), "all", "test")


def test_kitti_truth(kitti_dir):
    from frontal3d.io.kitti import KittiSequence

    gt = kitti_truth(KittiSequence.open(kitti_dir))
    assert gt.references == REFERENCES and gt.has_boxes
    t = gt.table
    assert set(t["class"]) <= {"car", "van", "truck"} and int(t["scored"].sum()) == 262
    # the nearest footprint point is never farther than the near-edge midpoint
    near = np.hypot(t["x_near_m"], t["z_near_m"])
    assert (np.hypot(t["x_nearest_m"], t["z_nearest_m"]) <= near + 1e-6).all()
    tb = gt.tracked_boxes()
    assert len(tb) < len(t)  # boxes clipped to nothing (behind or beside the image) are not fed
    assert (tb.box_xyxy[:, 2] > tb.box_xyxy[:, 0]).all()


def test_kitti_dontcare_regions_move_to_the_camera(kitti_dir):
    from types import SimpleNamespace

    from frontal3d.eval.truth import KITTI_DONTCARE_NEAREST_M, kitti_dontcare_regions
    from frontal3d.io.kitti import DONTCARE_TRACK_ID, KittiSequence

    seq = KittiSequence.open(kitti_dir, camera=3)
    dc = seq.labels[seq.labels["track_id"] == DONTCARE_TRACK_ID]
    r3 = kitti_dontcare_regions(seq)
    assert len(r3) == len(dc) == 378 and (r3["frame"].to_numpy() == dc["frame"].to_numpy()).all()
    assert kitti_truth(seq).ignore_regions.equals(r3)
    # camera 2 draws them: only scaled
    cam2 = SimpleNamespace(labels=seq.labels, calib=seq.calib, camera=2, scale=seq.scale)
    r2 = kitti_dontcare_regions(cam2)
    np.testing.assert_allclose(r2[list(BOX_COLUMNS)], dc[["x1", "y1", "x2", "y2"]].to_numpy() * seq.scale)
    # camera 3 sees the content left of where camera 2 does: widened left by the disparity at 10 m
    P = seq.calib.P
    disparity_px = (P[2][0, 3] - P[3][0, 3]) / KITTI_DONTCARE_NEAREST_M * seq.scale
    assert disparity_px == pytest.approx(19.2, abs=0.1)  # 0.54 m baseline, 721 px focal length, halved
    np.testing.assert_allclose(r3["box_x1_px"], r2["box_x1_px"] - disparity_px)
    rest = ["box_y1_px", "box_x2_px", "box_y2_px"]
    np.testing.assert_allclose(r3[rest], r2[rest])
    # no labels: no regions
    assert len(kitti_dontcare_regions(SimpleNamespace(labels=None))) == 0
