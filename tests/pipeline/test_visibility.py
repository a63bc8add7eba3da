"""Visibility flags of boxes (image border, nearer boxes) and the cues they leave."""

from __future__ import annotations

import numpy as np
import pytest

from frontal3d.errors import InputDataError
from frontal3d.models.planar import measurement_rows
from frontal3d.pipeline.visibility import (
    CUT_BOTTOM,
    CUT_DRIFT_FRACTION,
    CUT_LEFT,
    CUT_RIGHT,
    CUT_TOP,
    EDGE_TOL_PX,
    HIDDEN_BOTTOM,
    box_visibility,
    cue_labels,
    depth_observed,
    truncated_labels,
    valid_rows,
)

SIZE = (200, 100)
ROWS = measurement_rows(("contact", "height", "width"))


def test_border_flags_each_side_within_the_margin():
    boxes = [[50, 20, 80, 60], [1.5, 20, 30, 60], [150, 20, 198.5, 60], [50, 2, 80, 60], [50, 20, 80, 98.2],
             [0, 0, 200, 100], [50, 20, 80, 97.9]]  # fmt: skip
    f = box_visibility(boxes, SIZE)
    every = CUT_LEFT | CUT_RIGHT | CUT_TOP | CUT_BOTTOM
    assert f.tolist() == [0, CUT_LEFT, CUT_RIGHT, CUT_TOP, CUT_BOTTOM, every, 0]
    assert truncated_labels(f).tolist() == ["", "left", "right", "top", "bottom", "left+right+top+bottom", ""]


def test_a_bottom_on_a_nearer_box_top_edge_is_hidden_one_inside_it_or_beside_it_is_not():
    near = [60, 40, 140, 90]  # bottom at 90: nearer
    on_top = [80, 20, 120, 41]  # visible part ending on near's roof (40): hidden
    inside = [80, 20, 120, 60]  # an amodal box reaching down into near: its bottom is the road's
    beside = [130, 20, 170, 41]  # overlaps near by 10 of its 40 px: its bottom is seen
    below = [80, 70, 120, 95]  # its bottom is lower than near's: it is the nearer one
    f = box_visibility([near, on_top, inside, beside, below], SIZE)
    # near's bottom (90) lies 20 px under below's top (70), outside the band of 0.15 x 50 px: not hidden
    assert f.tolist() == [0, HIDDEN_BOTTOM, 0, 0, 0]
    # the band: 0.15 of the box height, at least EDGE_TOL_PX (two box edges' noise, 6.4 px)
    assert EDGE_TOL_PX == pytest.approx(6.364, abs=1e-3)
    for bottom, hidden in ((43, True), (46, True), (46.3, True), (46.5, False), (48, False)):
        got = box_visibility([near, [80, 20, 120, bottom]], SIZE)  # 26-26.5 px tall: 0.15 of it < 6.4
        assert got.tolist() == [0, HIDDEN_BOTTOM if hidden else 0], bottom
    tall = [80, -20, 120, 48]  # 68 px tall (cut at the top): band 0.15 x 68 = 10.2 px > 6.4 px
    assert box_visibility([near, tall], SIZE).tolist() == [0, HIDDEN_BOTTOM | CUT_TOP]
    assert box_visibility([near, tall], SIZE, edge_tol_px=0.0).tolist() == [0, HIDDEN_BOTTOM | CUT_TOP]
    assert box_visibility([near, [80, 20, 120, 46]], SIZE, edge_tol_px=0.0).tolist() == [0, 0]


def test_valid_rows_follow_the_rules():
    flags = [0, CUT_BOTTOM, HIDDEN_BOTTOM, CUT_LEFT, CUT_RIGHT, CUT_TOP, CUT_BOTTOM | CUT_TOP]
    v = valid_rows(flags, ROWS)
    assert ROWS == ("u", "v", "h", "vt", "w", "ul", "ur")
    labels = cue_labels(v, ROWS).tolist()
    assert labels == ["contact+height", "top+width", "top+width", "contact+height+edge",
                      "contact+height+edge", "contact", "width"]  # fmt: skip
    assert v[3].tolist() == [False, True, True, False, False, False, True]  # left cut: the right edge
    assert v[4].tolist() == [False, True, True, False, False, True, False]
    assert depth_observed(v, ROWS).all()
    # without the width cue a cut bottom leaves no depth row (the track coasts), a cut side its centre
    rows2 = measurement_rows(("contact", "height"))
    v2 = valid_rows(flags, rows2)
    assert depth_observed(v2, rows2).tolist() == [True, False, False, True, True, True, False]
    assert v2[3, 0]


def test_bad_input_is_a_clear_error():
    with pytest.raises(InputDataError, match="image_size"):
        box_visibility(np.zeros((1, 4)), (0, 10))
    with pytest.raises(InputDataError, match="unknown measurement rows"):
        valid_rows([0], ("u", "z"))


def test_a_box_cut_at_the_bottom_stays_cut_while_it_drifts_a_band_off_the_border():
    from frontal3d.pipeline.visibility import BottomCutMemory

    memory = BottomCutMemory()
    # track 1: 60 px tall, cut (bottom at 99 of 100), then 5 px off the border (< EDGE_TOL_PX 6.4 px):
    # still cut; then 12 px off: seen. Track 2 was never cut: 5 px off the border is seen. Track 3,
    # 300 px tall (cut at the top too), stays cut 12 px off the border (< 0.045 x 300 = 13.5 px).
    seq = [([1], [[50, 39, 80, 99]]), ([1, 2], [[50, 35, 80, 95], [100, 35, 130, 95]]),
           ([1], [[50, 28, 80, 88]]), ([1], [[50, 35, 80, 95]]),
           ([3], [[0, -200, 60, 99]]), ([3], [[0, -212, 60, 88]]), ([3], [[0, -215, 60, 85]])]  # fmt: skip
    got = []
    for ids, boxes in seq:
        f = box_visibility(boxes, SIZE, was_cut_bottom=memory.previous(ids))
        memory.record(ids, f)
        got.append(f.tolist())
    side = CUT_LEFT | CUT_TOP
    assert CUT_DRIFT_FRACTION == pytest.approx(0.045)
    assert got == [[CUT_BOTTOM], [CUT_BOTTOM, 0], [0], [0], [CUT_BOTTOM | side], [CUT_BOTTOM | side], [side]]
    memory = BottomCutMemory()  # (frames 3-4: once seen, the plain margin again)
    memory.record([3], [CUT_BOTTOM])
    assert memory.previous([3, 1]).tolist() == [True, False]
    memory.record([], [], ended_track_ids=[3])  # an ended track is forgotten
    assert memory.previous([3]).tolist() == [False]
    with pytest.raises(InputDataError, match="was_cut_bottom: expected 1 flags"):
        box_visibility([[50, 39, 80, 99]], SIZE, was_cut_bottom=[True, False])
