"""The queue scenario: the lead car closed on to 3 m, cars over its roof, truncated boxes, no collisions."""

from __future__ import annotations

import numpy as np
import pytest

from frontal3d.sim.drive import simulate_drive
from frontal3d.sim.observe import DetectionNoise, simulate_detections
from frontal3d.sim.queue_scenario import QUEUE_CUT_IN_ID, QUEUE_LEAD_ID, QUEUE_VAN_ID, queue_scenario
from frontal3d.sim.render import SceneRenderer, visibility
from frontal3d.sim.visibility_class import cue_visibility, visible_part_boxes


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_lead_car_is_closed_on_from_25_to_3_m(seed):
    d = simulate_drive(queue_scenario(seed=seed))
    t = d.truth_table()
    lead = t[t.track_id == QUEUE_LEAD_ID].set_index("frame")["z_nearest_m"]
    assert len(lead) == d.n_frames and abs(lead.iloc[0] - 25.0) < 0.3
    assert 2.9 < lead.min() < 3.1 and lead.iloc[-1] < 3.1
    assert (lead.iloc[-25:] < 3.2).all()  # it stays close for the last 2.5 s
    assert (np.diff(d.host_s_m) >= -1e-9).all() and np.ptp(d.host_s_m) > 40  # stop-and-go, never back


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_no_two_vehicles_overlap(seed):
    scn = queue_scenario(seed=seed)
    t = np.arange(scn.n_frames) / scn.fps
    motions = [(v.length_m, v.width_m, v.motion) for v in scn.vehicles] + [(4.4, 1.8, scn.host)]
    for i, (li, wi, mi) in enumerate(motions):
        for lj, wj, mj in motions[i + 1:]:
            apart_s = np.abs(mi.s(t) - mj.s(t)) > 0.5 * (li + lj) + 0.5
            apart_d = np.abs(mi.d(t) - mj.d(t)) > 0.5 * (wi + wj) + 0.1
            assert (apart_s | apart_d).all()


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_every_vehicle_heads_along_the_road(seed):
    # a standing vehicle keeps its heading (no lateral wander); the cut-in turns by at most 25 deg
    scn = queue_scenario(seed=seed)
    t = np.arange(scn.n_frames) / scn.fps
    for v in scn.vehicles:
        heading = np.degrees(np.abs(np.arctan2(v.motion.d_rate(t), v.motion.s_rate(t))))
        assert heading.max() < (25.0 if v.vehicle_id == QUEUE_CUT_IN_ID else 1e-6), v.vehicle_id


def test_the_cut_in_car_crosses_the_host_lane():
    scn = queue_scenario(seed=0)
    car = next(v for v in scn.vehicles if v.vehicle_id == QUEUE_CUT_IN_ID)
    d = car.motion.d(np.arange(scn.n_frames) / scn.fps)
    assert d[0] > 3.0 and np.abs(d).min() < 0.05 and d[-1] > 3.0


@pytest.fixture(scope="module")
def queue_geometry():
    d = simulate_drive(queue_scenario(seed=0))
    vis = visibility(d, renderer=SceneRenderer(d))
    return d, vis, cue_visibility(d, vis)


@pytest.mark.slow  # the renderer's visibility of 300 frames, about 15 s
def test_the_van_is_seen_over_the_lead_cars_roof_with_its_bottom_hidden(queue_geometry):
    d, vis, cv = queue_geometry
    j_lead, j_van = (list(d.vehicle_ids).index(i) for i in (QUEUE_LEAD_ID, QUEUE_VAN_ID))
    names = cv.class_names()
    hidden = names[:, j_van] == "hidden_bottom"
    assert hidden.mean() > 0.5
    boxes = visible_part_boxes(vis)
    lead_seen = vis.visible_fraction[:, j_lead] > 0.9
    both = hidden & lead_seen
    assert both.sum() > 100
    # the bottom of what is seen of the van is the lead car's roof line
    gap = np.abs(boxes[both, j_van, 3] - boxes[both, j_lead, 1])
    assert np.median(gap) <= 1.0
    assert (vis.visible_fraction[both, j_van] > 0.2).mean() > 0.8


@pytest.mark.slow
def test_truncated_boxes_appear_and_the_simulated_detector_keeps_them_at_the_border(queue_geometry):
    d, vis, cv = queue_geometry
    H = d.intrinsics.height_px
    j = list(d.vehicle_ids).index(QUEUE_LEAD_ID)
    names = cv.class_names()
    cut = names[:, j] == "truncated"
    assert cut.sum() >= 20 and cut[-1]
    t = d.truth_table()
    z = t[t.track_id == QUEUE_LEAD_ID].set_index("frame")["z_nearest_m"].to_numpy()
    assert z[cut].max() < 4.3 and z[~cut & (vis.visible_fraction[:, j] > 0.5)].min() > 3.9
    assert {"truncated", "hidden_bottom", "clear"} <= set(names.ravel())
    dets = simulate_detections(d, vis, noise=DetectionNoise(min_visible_fraction=0.2), boxes="visible")
    last = dets.frames[-1].boxes_xyxy[list(dets.vehicle_index[-1]).index(j)]
    assert last[3] == H - 0.5  # the lead car's box is cut at the image bottom, whatever the jitter
    van = list(d.vehicle_ids).index(QUEUE_VAN_ID)
    n_van = sum(van in idx for idx in dets.vehicle_index)
    assert n_van > 100  # seen over the roof, detected
