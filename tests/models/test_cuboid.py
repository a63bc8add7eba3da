"""The cuboid geometry: corners, reference points and the projected box, on known values and on KITTI."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from frontal3d.models.cuboid import (
    box_corners,
    lowest_corner,
    near_edge_midpoint,
    nearest_footprint_point,
    project_box_xyxy,
)

FX, FY, CX, CY = 720.0, 720.0, 600.0, 180.0


def test_corners_of_a_car_seen_from_behind():
    # rotation_y = -pi/2: the length runs along +z (driving away). Bottom centre 1 m right, 20 m ahead.
    c = box_corners([1.5, 1.8, 4.0], [1.0, 1.65, 20.0], -np.pi / 2)
    foot = c[:4]
    assert np.allclose(np.sort(np.unique(np.round(foot[:, 0], 9))), [0.1, 1.9])
    assert np.allclose(np.sort(np.unique(np.round(foot[:, 2], 9))), [18.0, 22.0])
    assert np.allclose(c[4:, 1], 1.65 - 1.5) and np.allclose(c[4:, [0, 2]], foot[:, [0, 2]])
    # The near edge is the rear face: its midpoint is 2 m in front of the centre.
    assert np.allclose(near_edge_midpoint(foot), [1.0, 1.65, 18.0])
    # Both rear corners are at z = 18 m; the lowest corner is one of them.
    low = lowest_corner(foot)
    assert low[2] == pytest.approx(18.0) and low[0] in (pytest.approx(0.1), pytest.approx(1.9))


def test_projected_box_of_a_square_on_car():
    c = box_corners([1.5, 1.8, 4.0], [0.0, 1.65, 20.0], -np.pi / 2)
    x1, y1, x2, y2 = project_box_xyxy(c, FX, FY, CX, CY)
    # Columns: the rear face, at 18 m (nearer than the front face, so wider).
    assert x1 == pytest.approx(CX - FX * 0.9 / 18.0) and x2 == pytest.approx(CX + FX * 0.9 / 18.0)
    # Bottom: the rear corners on the ground; top: the roof (below the camera) at its far end, 22 m.
    assert y2 == pytest.approx(CY + FY * 1.65 / 18.0)
    assert y1 == pytest.approx(CY + FY * 0.15 / 22.0)
    # A box reaching behind the camera has no projected box.
    assert np.isnan(project_box_xyxy(box_corners([1.5, 1.8, 4.0], [0.0, 1.65, 1.0], -np.pi / 2),
                                     FX, FY, CX, CY)).all()


@settings(max_examples=200, deadline=None)
@given(
    x=st.floats(-8, 8), z=st.floats(8, 60), yaw=st.floats(-np.pi, np.pi),
    h=st.floats(1.2, 3.0), w=st.floats(1.4, 2.5), l=st.floats(3.0, 7.0),
)
def test_box_bottom_row_is_the_lowest_corner(x, z, yaw, h, w, l):
    c = box_corners([h, w, l], [x, 1.65, z], yaw)
    box = project_box_xyxy(c, FX, FY, CX, CY)
    low = lowest_corner(c[:4])
    assert box[3] == pytest.approx(FY * low[1] / low[2] + CY, rel=1e-12)
    # The near-edge midpoint is the midpoint of two adjacent footprint corners, no farther from the
    # camera than any other edge midpoint.
    mids = 0.5 * (c[:4] + np.roll(c[:4], -1, axis=0))
    near = near_edge_midpoint(c[:4])
    assert any(np.allclose(near, m) for m in mids)
    assert np.hypot(near[0], near[2]) <= np.hypot(mids[:, 0], mids[:, 2]).min() + 1e-12


def test_batched_reference_points_match_one_at_a_time():
    rng = np.random.default_rng(3)
    hwl = rng.uniform([1.2, 1.5, 3.0], [2.5, 2.2, 6.0], size=(4, 5, 3))
    xyz = np.concatenate([rng.uniform(-6, 6, (4, 5, 1)), np.full((4, 5, 1), 1.6),
                          rng.uniform(5, 50, (4, 5, 1))], axis=-1)
    ry = rng.uniform(-np.pi, np.pi, (4, 5))
    c = box_corners(hwl, xyz, ry)
    near, low, box = near_edge_midpoint(c[..., :4, :]), lowest_corner(c[..., :4, :]), project_box_xyxy(
        c, FX, FY, CX, CY)
    for i in range(4):
        for j in range(5):
            one = box_corners(hwl[i, j], xyz[i, j], ry[i, j])
            assert np.allclose(near[i, j], near_edge_midpoint(one[:4]))
            assert np.allclose(low[i, j], lowest_corner(one[:4]))
            assert np.allclose(box[i, j], project_box_xyxy(one, FX, FY, CX, CY))


def _footprint(x, z, rotation_y, w=1.8, l=4.0):
    return box_corners([1.5, w, l], [x, 1.65, z], rotation_y)[:4]


def test_nearest_footprint_point_of_a_square_on_car():
    # Seen from behind (rotation_y = -pi/2), 20 m ahead: the near edge (the rear face) is at z = 18 m.
    centred = _footprint(0.0, 20.0, -np.pi / 2)
    assert np.allclose(nearest_footprint_point(centred), near_edge_midpoint(centred))
    assert np.allclose(nearest_footprint_point(centred), [0.0, 1.65, 18.0])
    # Off to the side: the point of the near edge toward the camera axis, |x_c| - w/2 from it.
    assert np.allclose(nearest_footprint_point(_footprint(3.5, 20.0, -np.pi / 2)), [2.6, 1.65, 18.0])
    assert np.allclose(nearest_footprint_point(_footprint(-3.5, 20.0, -np.pi / 2)), [-2.6, 1.65, 18.0])
    # Straddling the camera axis (|x_c| < w/2): straight ahead on the near edge.
    assert np.allclose(nearest_footprint_point(_footprint(0.5, 20.0, -np.pi / 2)), [0.0, 1.65, 18.0])
    assert np.allclose(nearest_footprint_point(_footprint(-0.7, 20.0, -np.pi / 2)), [0.0, 1.65, 18.0])


@pytest.mark.parametrize("yaw_deg", [30.0, 40.0, 50.0, -40.0, -90.0 + 35.0, -90.0 - 45.0])
def test_nearest_footprint_point_of_an_oblique_car_is_a_corner(yaw_deg):
    foot = _footprint(1.0, 15.0, np.deg2rad(yaw_deg))
    nearest = nearest_footprint_point(foot)
    d_corners = np.hypot(foot[:, 0], foot[:, 2])
    assert np.allclose(nearest, foot[np.argmin(d_corners)])
    # ... and not the near-edge midpoint, which is half an edge away from it.
    assert np.hypot(*(nearest - near_edge_midpoint(foot))[[0, 2]]) > 0.5


def test_nearest_footprint_point_shapes_and_camera_inside():
    one = _footprint(2.0, 12.0, 0.3)
    assert nearest_footprint_point(one).shape == (3,)
    assert nearest_footprint_point(one[None]).shape == (1, 3)
    rng = np.random.default_rng(5)
    feet = box_corners(rng.uniform([1.2, 1.5, 3.0], [2.5, 2.2, 6.0], (2, 5, 3)),
                       np.concatenate([rng.uniform(-6, 6, (2, 5, 1)), np.full((2, 5, 1), 1.6),
                                       rng.uniform(5, 50, (2, 5, 1))], axis=-1),
                       rng.uniform(-np.pi, np.pi, (2, 5)))[..., :4, :]
    batch = nearest_footprint_point(feet)
    assert batch.shape == (2, 5, 3)
    for i in range(2):
        for j in range(5):
            assert np.allclose(batch[i, j], nearest_footprint_point(feet[i, j]))
    # The camera over the footprint (never the case for a vehicle in front of it): the point below it.
    assert np.allclose(nearest_footprint_point(_footprint(0.3, 0.5, 0.2)), [0.0, 1.65, 0.0])
    assert np.allclose(nearest_footprint_point(_footprint(0.3, 0.5, 0.2)[::-1]), [0.0, 1.65, 0.0])


@settings(max_examples=200, deadline=None)
@given(
    x=st.floats(-8, 8), z=st.floats(8, 60), yaw=st.floats(-np.pi, np.pi),
    w=st.floats(1.4, 2.5), l=st.floats(3.0, 7.0),
)
def test_nearest_footprint_point_is_the_closest_point_of_the_rectangle(x, z, yaw, w, l):
    foot = _footprint(x, z, yaw, w, l)
    edge = np.roll(foot, -1, axis=0) - foot
    p = nearest_footprint_point(foot)
    # On the rectangle's boundary: within 1e-9 m of one of its four edge segments.
    s = np.clip(np.einsum("ki,ki->k", p - foot, edge) / np.einsum("ki,ki->k", edge, edge), 0.0, 1.0)
    assert np.linalg.norm(foot + s[:, None] * edge - p, axis=1).min() < 1e-9
    # No farther from the camera (ground distance) than any corner or any edge midpoint.
    d = np.hypot(p[0], p[2])
    mids = 0.5 * (foot + np.roll(foot, -1, axis=0))
    assert d <= np.hypot(foot[:, 0], foot[:, 2]).min() + 1e-12
    assert d <= np.hypot(mids[:, 0], mids[:, 2]).min() + 1e-12
    # The brute-force minimum over 2,000 points along the edges (500 per edge), to within its step.
    u = np.linspace(0.0, 1.0, 500)
    dense = (foot[:, None, :] + u[None, :, None] * edge[:, None, :]).reshape(-1, 3)
    step = np.linalg.norm(edge, axis=1).max() / (u.size - 1)
    brute = np.hypot(dense[:, 0], dense[:, 2]).min()
    assert d <= brute + 1e-12
    assert brute - d <= step


def test_kitti_label_boxes_are_projected_cuboids(kitti_dir):
    """The KITTI label box is the projected 3-D label to about a pixel (full-resolution image_02).

    This is why the cuboid geometry, not the flat "box bottom = near face" picture, is what a box
    observation measures: the bottom row shows the lowest corner, the columns the outermost ones.
    """
    from frontal3d.io.kitti import KittiSequence

    seq = KittiSequence.open(kitti_dir, camera=3)
    lab = seq.labels
    lab = lab[lab["type"].isin(["Car", "Van"]) & (lab["occluded"] <= 1)]
    c = box_corners(lab[["h", "w", "l"]].to_numpy(float), lab[["x", "y", "z"]].to_numpy(float),
                    lab["rotation_y"].to_numpy(float))
    P2 = seq.calib.P[2]
    hom = c @ P2[:, :3].T + P2[:, 3]
    uv = hom[..., :2] / hom[..., 2:]
    proj = np.column_stack([uv[..., 0].min(1), uv[..., 1].min(1), uv[..., 0].max(1), uv[..., 1].max(1)])
    label = lab[["x1", "y1", "x2", "y2"]].to_numpy(float)
    W, H = seq.calib.image_size_px
    inside = (c[..., 2] > 0.5).all(1) & (label[:, 0] > 1) & (label[:, 1] > 1) & (label[:, 2] < W - 2) & (
        label[:, 3] < H - 2)
    assert inside.sum() > 200
    d = np.abs(label - proj)[inside]
    assert d.mean() < 1.0 and np.percentile(d, 90) < 2.0, (d.mean(0), np.percentile(d, 90, axis=0))
