"""2-D tracks made elsewhere: the checked value type and its CSV form."""

from __future__ import annotations

import numpy as np
import pytest

from frontal3d.errors import InputDataError
from frontal3d.perception.tracked_boxes import TrackedBoxes


def _tb() -> TrackedBoxes:
    return TrackedBoxes(
        [2, 0, 0, 1],
        [5, 5, 6, 5],
        [[1, 2, 3, 4], [0, 0, 10, 10], [5, 5, 9, 9], [1, 1, 3, 3]],
        ["car", "car", "van", "car"],
        [0.9, 0.8, np.nan, 0.7],
    )


def test_rows_by_frame_and_ends():
    tb = _tb()
    assert {f: r.tolist() for f, r in tb.rows_by_frame().items()} == {0: [1, 2], 1: [3], 2: [0]}
    assert tb.last_frame == {5: 2, 6: 0}
    assert {f: v.tolist() for f, v in tb.ends_by_frame().items()} == {3: [5], 1: [6]}
    sel = tb.select(tb.frame == 0)
    assert sel.track_id.tolist() == [5, 6] and sel.class_name == ("car", "van")
    assert not tb.frame.flags.writeable


def test_csv_round_trip_is_exact(tmp_path):
    tb = _tb()
    back = TrackedBoxes.read_csv(tb.write_csv(tmp_path / "b.csv"))
    np.testing.assert_array_equal(back.box_xyxy, tb.box_xyxy)
    np.testing.assert_array_equal(back.score, tb.score)
    assert back.class_name == tb.class_name and back.frame.tolist() == tb.frame.tolist()


@pytest.mark.parametrize(
    ("kw", "match"),
    [
        ({"frame": [0, 0], "track_id": [1, 1]}, "track 1 appears twice in frame 0"),
        ({"frame": [0, -1]}, "frame indices must be >= 0"),
        ({"frame": [0.5, 1]}, "frame must be integers"),
        ({"box_xyxy": [[0, 0, 1, 1], [5, 5, 4, 9]]}, r"box \[5.0, 5.0, 4.0, 9.0\] is not a finite"),
        ({"box_xyxy": [[0, 0, 1, 1], [0, 0, np.nan, 1]]}, "is not a finite"),
        ({"class_name": ["car"]}, "one row per"),
    ],
)
def test_bad_rows_are_refused(kw, match):
    base = {
        "frame": [0, 1],
        "track_id": [1, 1],
        "box_xyxy": [[0, 0, 1, 1], [0, 0, 1, 1]],
        "class_name": ["car"] * 2,
    }
    with pytest.raises(InputDataError, match=match):
        TrackedBoxes(**{**base, **kw})


def test_csv_errors(tmp_path):
    p = tmp_path / "b.csv"
    p.write_text("frame,track_id,x1_px\n0,1,3\n")
    with pytest.raises(InputDataError, match="missing column"):
        TrackedBoxes.read_csv(p)
    p.write_text("frame,track_id,class,x1_px,y1_px,x2_px,y2_px\n0,1,car,a,1,2,3\n")
    with pytest.raises(InputDataError, match="must be numbers"):
        TrackedBoxes.read_csv(p)
    with pytest.raises(InputDataError, match="not found"):
        TrackedBoxes.read_csv(tmp_path / "none.csv")
