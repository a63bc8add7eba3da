"""ObservationBatch: the measurements of its cues, the empty batch and its checks."""

from __future__ import annotations

import numpy as np
import pytest
from pipeline_helpers import observe

from frontal3d.errors import InputDataError
from frontal3d.pipeline import ObservationBatch


def test_batch_measurements_follow_the_cues():
    uv, h, box = observe(np.array([1.0, -1.0]), np.array([10.0, 20.0]))
    b = ObservationBatch(0, 0.0, [4, 7], ("car", "van"), uv, h, box_xyxy=box)
    assert len(b) == 2
    np.testing.assert_array_equal(b.measurements(("contact", "height")), np.column_stack([uv, h]))
    np.testing.assert_array_equal(b.measurements(("contact",)), uv)
    np.testing.assert_array_equal(b.measurements(("height",)), np.column_stack([uv[:, 0], h]))
    assert not b.track_ids.flags.writeable


def test_empty_batch_is_valid():
    b = ObservationBatch(3, 0.3, [], (), np.zeros((0, 2)), [])
    assert len(b) == 0 and b.measurements(("contact", "height")).shape == (0, 3)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        (dict(track_ids=[1, 1]), "unique"),
        (dict(class_names=("car",)), "one row per track"),
        (dict(contact_uv_px=[[1.0, np.nan], [2.0, 3.0]]), "not finite"),
        (dict(ended_track_ids=[2]), "both observed and ended"),
        (dict(box_xyxy=np.zeros((2, 3))), "box_xyxy"),
        (dict(t_s=float("nan")), "t_s"),
        (dict(track_ids=[1.5, 2.0]), "integers"),
        (dict(image_bgr=np.zeros((4, 4), np.uint8)), "image_bgr"),
    ],
)
def test_batch_errors(kwargs, match):
    base = dict(frame_index=0, t_s=0.0, track_ids=[1, 2], class_names=("car", "car"),
                contact_uv_px=[[1.0, 2.0], [3.0, 4.0]], box_height_px=[5.0, 6.0])  # fmt: skip
    base.update(kwargs)
    with pytest.raises(InputDataError, match=match):
        ObservationBatch(**base)
