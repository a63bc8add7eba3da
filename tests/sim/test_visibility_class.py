"""Visibility classes from the renderer's geometry: hidden bottom over a roof, truncated at a border."""

from __future__ import annotations

import numpy as np
import pytest

from frontal3d.errors import InputDataError
from frontal3d.sim.drive import Motion, VehicleSpec, simulate_drive
from frontal3d.sim.drive_scenario import DriveScenario
from frontal3d.sim.queue_scenario import queue_scenario
from frontal3d.sim.render import RenderStyle, SceneRenderer, visibility
from frontal3d.sim.visibility_class import VISIBILITY_CLASSES, cue_visibility, visible_part_boxes

PLAIN = RenderStyle(tree_spacing_m=0.0)
CAM_M = 1.6  # the camera is this far ahead of the host's reference point


def _standing(vehicles) -> DriveScenario:
    """The queue road and camera, the host standing still at s = 0 and standing vehicles."""
    base = queue_scenario(seed=0)
    return DriveScenario(road=base.road, host=Motion(0.0, 0.0), camera=base.camera, vehicles=tuple(vehicles),
                         fps=10.0, duration_s=0.3)  # fmt: skip


def _veh(vid, kind, lwh, rear_m, d_m=0.0):
    """A standing vehicle whose rear is ``rear_m`` ahead of the camera."""
    return VehicleSpec(vid, kind, *lwh, (90, 90, 90), Motion(CAM_M + rear_m + lwh[0] / 2, 0.0, d0_m=d_m))


@pytest.fixture(scope="module")
def standing():
    lead = _veh(1, "car", (4.4, 1.8, 1.48), 3.0)  # 3 m ahead: its bottom is below the image
    near = _veh(2, "car", (4.4, 1.8, 1.48), 8.0, d_m=-3.6)  # right lane, all inside the image
    van = _veh(3, "van", (5.2, 2.0, 2.05), 10.4)  # right behind the lead car, taller
    drive = simulate_drive(_standing([lead, near, van]))
    vis = visibility(drive, renderer=SceneRenderer(drive, style=PLAIN))
    return drive, vis, cue_visibility(drive, vis)


def test_a_van_seen_over_a_roof_has_a_hidden_bottom_at_the_roof_line(standing):
    drive, vis, cv = standing
    names = cv.class_names()
    assert names[0, 2] == "hidden_bottom" and 0.05 < vis.visible_fraction[0, 2] < 0.5
    seen = visible_part_boxes(vis)[0]
    # the bottom of the van's visible part is the lead car's top (roof) row, not the van's own bottom
    assert abs(seen[2, 3] - seen[0, 1]) <= 1.0
    assert drive.box_xyxy_px[0, 2, 3] - seen[2, 3] > 50 and cv.bottom_hidden_px[0, 2] > 50


def test_a_car_cut_at_the_image_bottom_is_truncated_and_a_free_one_clear(standing):
    drive, vis, cv = standing
    H = drive.intrinsics.height_px
    names = cv.class_names()
    assert names[0, 0] == "truncated" and cv.edge_names()[0, 0] == "bottom"
    assert visible_part_boxes(vis)[0, 0, 3] == H - 0.5 and drive.box_xyxy_px[0, 0, 3] > H
    assert names[0, 1] == "clear" and not cv.truncated_edges[0, 1].any()
    # a clear vehicle's visible box is its projected box to a pixel
    assert np.abs(visible_part_boxes(vis)[0, 1] - drive.box_xyxy_px[0, 1]).max() <= 1.0


def test_the_class_index_names_the_classes(standing):
    _, _, cv = standing
    assert cv.class_index.shape == (3, 3) and set(np.unique(cv.class_index)) <= {0, 1, 2}
    assert [VISIBILITY_CLASSES[i] for i in cv.class_index[0]] == list(cv.class_names()[0])


def test_errors(standing):
    drive, vis, _ = standing
    with pytest.raises(InputDataError, match="tol_px"):
        cue_visibility(drive, vis, tol_px=-1.0)
    other = simulate_drive(_standing(drive.vehicles[:1]))
    with pytest.raises(InputDataError, match="shape"):
        cue_visibility(other, vis)
