"""The one observation builder and border rule, and the tracked-box source."""

from __future__ import annotations

import numpy as np
import pytest

from frontal3d.errors import InputDataError
from frontal3d.io.video import Frame
from frontal3d.perception.tracked_boxes import TrackedBoxes
from frontal3d.pipeline import BOTTOM_MARGIN_PX, contact_visible, observation_batch, tracked_box_observations


def test_observation_batch_applies_the_border_rule_and_the_contact_point():
    boxes = [[10, 20, 30, 60], [0, 30, 20, 97.9], [80, 10, 100, 98.1], [40, 0, 60, 50]]
    b = observation_batch(
        3,
        0.3,
        track_ids=[1, 2, 3, 4],
        box_xyxy=boxes,
        class_names=["Car", "van", "car", "Bus"],
        image_size=(100, 100),
        ended_track_ids=[9],
        sources=["a", "b", "c", "d"],
    )
    assert BOTTOM_MARGIN_PX == 2.0
    assert b.track_ids.tolist() == [1, 2, 4]  # 3's bottom is within 2 px of the lower border
    assert b.class_names == ("car", "van", "bus") and b.sources == ("a", "b", "d")
    assert b.contact_uv_px.tolist() == [[20.0, 60.0], [10.0, 97.9], [50.0, 50.0]]
    assert b.box_height_px.tolist() == [40.0, 67.9, 50.0]
    assert b.ended_track_ids.tolist() == [9]
    assert contact_visible(np.array(boxes), 100).tolist() == [True, True, False, True]
    with pytest.raises(InputDataError, match="expected one box"):
        observation_batch(
            0, 0.0, track_ids=[1, 2], box_xyxy=[[0, 0, 1, 1]], class_names=["car"] * 2, image_size=(10, 10)
        )


def test_tracked_box_observations_yield_every_frame_with_ends_and_images():
    tb = TrackedBoxes(
        [0, 0, 1, 3], [1, 2, 1, 1], [[0, 0, 5, 5], [5, 5, 9, 9.5], [1, 1, 5, 6], [2, 2, 6, 7]], ["car"] * 4
    )
    frames = [Frame(k, 0.1 * k, np.full((10, 10, 3), k, np.uint8)) for k in (0, 2, 3)]  # frame 1 undecodable
    out = list(tracked_box_observations(tb, t_s=0.1 * np.arange(5), image_size=(10, 10), frames=frames))
    assert [b.frame_index for b in out] == [0, 1, 2, 3, 4]
    assert [b.track_ids.tolist() for b in out] == [[1], [1], [], [1], []]  # track 2 touches the bottom
    assert [b.ended_track_ids.tolist() for b in out] == [[], [2], [], [], [1]]
    assert [None if b.image_bgr is None else int(b.image_bgr[0, 0, 0]) for b in out] == [0, None, 2, 3, None]
    assert out[0].sources == ("external",)
    with pytest.raises(InputDataError, match="rows for frame 3 but the source has 2 frames"):
        list(tracked_box_observations(tb, t_s=[0.0, 0.1], image_size=(10, 10)))
