"""The renderer: frames of the right size, vehicles where the projection says, painter's order."""

from __future__ import annotations

import numpy as np
import pytest

from frontal3d.errors import InputDataError
from frontal3d.sim.drive import (
    Motion,
    VehicleSpec,
    box_corners_local,
    default_scenario,
    simulate_drive,
    with_vehicles,
)
from frontal3d.sim.render import RenderStyle, SceneRenderer, clip_polygon_near, visibility

PLAIN = RenderStyle(tree_spacing_m=0.0)  # no trees: nothing but the road around the vehicles


def _car(vid: int, s0: float, colour, *, d0: float = 0.0, height: float = 1.48, speed: float = 15.0):
    return VehicleSpec(vid, "car", 4.4, 1.8, height, colour, Motion(s0, speed, d0_m=d0))


def _drive(vehicles, n_frames: int = 3):
    return simulate_drive(with_vehicles(default_scenario(seed=0), vehicles), n_frames=n_frames)


@pytest.fixture(scope="module")
def default_frames():
    d = simulate_drive(default_scenario(seed=0), n_frames=60)
    r = SceneRenderer(d)
    return d, r, [r.render(k) for k in (0, 59)]


def test_frames_have_the_camera_size_and_are_deterministic(default_frames):
    d, r, imgs = default_frames
    W, H = d.intrinsics.image_size
    for img in imgs:
        assert img.shape == (H, W, 3) and img.dtype == np.uint8
    np.testing.assert_array_equal(r.render(0), imgs[0])
    with pytest.raises(InputDataError, match="out of range"):
        r.render(60)


def test_the_scene_looks_like_a_road(default_frames):
    d, r, imgs = default_frames
    img = imgs[0].astype(int)
    top = img[:20].reshape(-1, 3).mean(axis=0)
    assert top[0] > top[2] + 40  # sky: blue over red
    bottom = img[-30:, 430:530].reshape(-1, 3).mean(axis=0)
    assert np.ptp(bottom) < 15 and 60 < bottom.mean() < 140  # asphalt: a mid grey
    hz = int(round(r.horizon_row_px))
    above = img[hz - 25, :60].mean(axis=0)
    below = img[hz + 25, :60].mean(axis=0)
    assert above[0] > above[1] and below[1] > below[0] and below[1] > below[2]  # sky above, grass below
    # lane lines: bright near-white pixels on the road below the horizon
    road = img[hz + 40 :, 200:760]
    assert np.count_nonzero((road > 215).all(axis=-1)) > 500


def test_a_vehicle_is_drawn_where_its_3d_box_projects():
    car = _car(1, 30.0, (20, 20, 230), d0=-3.6)
    d = _drive([car])
    empty = _drive([])
    k = 1
    img = SceneRenderer(d, style=PLAIN).render(k).astype(int)
    bg = SceneRenderer(empty, style=PLAIN).render(k).astype(int)
    diff = np.abs(img - bg).sum(axis=-1) > 24
    ys, xs = np.nonzero(diff)
    box = d.box_xyxy_px[k, 0]
    # the shadow on the road reaches a little beyond the footprint
    shadow = box_corners_local(car.length_m + 0.3, car.width_m + 0.25, 0.0)[:4]
    sh = d.intrinsics.project(shadow @ d.R_cam_vehicle[k, 0].T + d.center_cam_m[k, 0])
    lo = np.minimum(box[:2], sh.min(axis=0)) - 2.0
    hi = np.maximum(box[2:], sh.max(axis=0)) + 2.0
    assert xs.min() >= lo[0] and ys.min() >= lo[1] and xs.max() <= hi[0] and ys.max() <= hi[1]
    w, h = box[2] - box[0], box[3] - box[1]
    assert xs.max() - xs.min() >= 0.9 * w and ys.max() - ys.min() >= 0.9 * h
    # and the body colour is inside the box: red-dominant pixels, none outside it
    red = (img[..., 2] > 120) & (img[..., 2] > img[..., 0] + 60) & (img[..., 2] > img[..., 1] + 60)
    ry, rx = np.nonzero(red)
    assert rx.size > 100
    assert rx.min() >= box[0] - 1 and rx.max() <= box[2] + 1
    assert ry.min() >= box[1] - 1 and ry.max() <= box[3] + 1


def test_painters_order_hides_the_far_vehicle():
    magenta, red = (230, 20, 230), (20, 20, 230)
    near = _car(1, 18.0, red)
    far = _car(2, 45.0, magenta, height=1.3)  # lower than the near car's roof: hidden behind it
    def n_magenta(img: np.ndarray) -> int:
        return int(np.count_nonzero((img[..., 0] > 120) & (img[..., 2] > 120) & (img[..., 1] < 70)))

    for vehicles in ([near, far], [far, near]):
        d = _drive(vehicles)
        r = SceneRenderer(d, style=PLAIN)
        img = r.render(0).astype(int)
        assert n_magenta(img) == 0  # whatever the list order
        vis = visibility(d, renderer=r)
        j_far = [v.vehicle_id for v in d.vehicles].index(2)
        assert vis.visible_fraction[0, j_far] < 0.01
        assert vis.visible_fraction[0, 1 - j_far] == pytest.approx(1.0)
    # side by side in different lanes, both are seen
    d = _drive([_car(1, 18.0, red), _car(2, 45.0, magenta, d0=3.6, height=1.3)])
    img = SceneRenderer(d, style=PLAIN).render(0).astype(int)
    assert n_magenta(img) > 50


def test_visibility_of_the_default_drive(default_frames):
    d, r, _ = default_frames
    vis = visibility(d, renderer=r)
    F, V = d.n_frames, len(d.vehicles)
    assert vis.visible_fraction.shape == (F, V) and vis.visible_box_xyxy_px.shape == (F, V, 4)
    assert np.all((vis.visible_fraction >= 0) & (vis.visible_fraction <= 1))
    out = ~np.isfinite(d.box_xyxy_px).all(axis=-1) | ~d.in_front & (d.corners_cam_m[..., 2].max(-1) < 0.3)
    assert np.all(vis.visible_fraction[out] == 0)
    seen = vis.visible_fraction > 0
    b, v = d.box_xyxy_px[seen], vis.visible_box_xyxy_px[seen]
    # what is seen lies inside the projected box (to a pixel)
    assert np.all(v[:, 0] >= np.floor(b[:, 0]) - 1) and np.all(v[:, 2] <= np.ceil(b[:, 2]) + 1)
    label = r.label_image(0)
    assert label.shape == (d.intrinsics.height_px, d.intrinsics.width_px)
    assert set(np.unique(label)) <= set(range(V + 1))


def test_clip_polygon_near():
    sq = np.array([[-1.0, 0.0, -1.0], [1.0, 0.0, -1.0], [1.0, 0.0, 3.0], [-1.0, 0.0, 3.0]])
    q = clip_polygon_near(sq, 1.0)
    assert q.shape == (4, 3) and np.all(q[:, 2] >= 1.0 - 1e-12)
    assert sorted(q[:, 2].tolist()) == pytest.approx([1.0, 1.0, 3.0, 3.0])
    assert clip_polygon_near(sq - [0, 0, 10], 1.0).shape == (0, 3)
    np.testing.assert_array_equal(clip_polygon_near(sq + [0, 0, 5], 1.0), sq + [0, 0, 5])
