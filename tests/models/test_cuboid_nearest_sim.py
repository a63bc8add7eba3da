"""models.cuboid.nearest_footprint_point: the footprint point nearest the camera, on known boxes."""

from __future__ import annotations

import numpy as np

from frontal3d.models.cuboid import box_corners, near_edge_midpoint, nearest_footprint_point


def test_centred_square_on_car_nearest_point_is_the_near_edge_midpoint():
    # rotation_y = -pi/2: seen from behind, length along +z; bottom centre on the axis, 20 m ahead
    foot = box_corners([1.5, 1.8, 4.0], [0.0, 1.65, 20.0], -np.pi / 2)[:4]
    got = nearest_footprint_point(foot)
    assert got.shape == (3,)
    np.testing.assert_allclose(got, [0.0, 1.65, 18.0], atol=1e-12)
    np.testing.assert_allclose(got, near_edge_midpoint(foot), atol=1e-12)


def test_offset_square_on_car_nearest_point_is_on_the_near_edge_at_its_inner_end():
    # 3.5 m to the right, 1.8 m wide: the near edge spans x in [2.6, 4.4] at z = 18 m
    foot = box_corners([1.5, 1.8, 4.0], [3.5, 1.65, 20.0], -np.pi / 2)[:4]
    np.testing.assert_allclose(nearest_footprint_point(foot), [2.6, 1.65, 18.0], atol=1e-12)
    # vectorised over leading axes; mirrored to the left gives x = -2.6
    both = np.stack([foot, foot * [-1.0, 1.0, 1.0]])[None]
    got = nearest_footprint_point(both)
    assert got.shape == (1, 2, 3)
    np.testing.assert_allclose(got[0], [[2.6, 1.65, 18.0], [-2.6, 1.65, 18.0]], atol=1e-12)
