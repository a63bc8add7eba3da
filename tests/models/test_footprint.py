"""Placing an oblique vehicle's footprint from its box columns, its lowest corner's depth and a heading."""

import numpy as np
import pytest

from frontal3d.models.cuboid import box_corners, lowest_corner, nearest_footprint_point, project_box_xyxy
from frontal3d.models.footprint import footprint_corners_xz, place_footprint, placed_nearest_point

FX, FY, CX, CY = 720.0, 720.0, 610.0, 180.0


def _scene(rng: np.random.Generator, n: int):
    """Random oblique cars ahead: their box columns, lowest-corner depth, heading and nearest point."""
    hwl = np.stack([np.full(n, 1.5), rng.uniform(1.6, 2.0, n), rng.uniform(3.8, 5.0, n)], axis=-1)
    xyz = np.stack([rng.uniform(-8, 8, n), np.full(n, 1.65), rng.uniform(6, 45, n)], axis=-1)
    ry = rng.uniform(-np.pi, np.pi, n)
    c = box_corners(hwl, xyz, ry)
    box = project_box_xyxy(c, FX, FY, CX, CY)
    sl, sr = (box[:, 0] - CX) / FX, (box[:, 2] - CX) / FX
    z_low = lowest_corner(c[:, :4])[:, 2]
    near = nearest_footprint_point(c[:, :4])[:, [0, 2]]
    return sl, sr, z_low, ry + np.pi / 2, hwl[:, 1], hwl[:, 2], near


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(13)


def test_corners_are_a_rectangle_of_the_size_along_the_heading() -> None:
    rel = footprint_corners_xz([0.0, 0.3], [1.8, 1.8], [4.4, 4.4])
    assert rel.shape == (2, 4, 2)
    # heading 0: the length along z, the width along x
    np.testing.assert_allclose(np.ptp(rel[0, :, 1]), 4.4)
    np.testing.assert_allclose(np.ptp(rel[0, :, 0]), 1.8)
    side = np.linalg.norm(rel[1] - np.roll(rel[1], -1, axis=0), axis=-1)
    np.testing.assert_allclose(np.sort(side), [1.8, 1.8, 4.4, 4.4])


@pytest.mark.parametrize("n", [1, 5, 200])
def test_placed_nearest_point_is_the_true_one_for_an_oblique_cuboid(rng: np.random.Generator, n: int) -> None:
    sl, sr, z_low, psi, w, l_, near = _scene(rng, n)
    got = placed_nearest_point(sl, sr, z_low, psi, w, l_)
    assert got.shape == (n, 2)
    np.testing.assert_allclose(got, near, atol=0.02)
    # the heading is an axis: turned by π, the same footprint
    np.testing.assert_allclose(placed_nearest_point(sl, sr, z_low, psi + np.pi, w, l_), near, atol=0.02)


def test_one_visible_side_places_the_footprint_alone(rng: np.random.Generator) -> None:
    sl, sr, z_low, psi, w, l_, near = _scene(rng, 20)
    left_only = placed_nearest_point(sl, np.full(20, np.nan), z_low, psi, w, l_)
    right_only = placed_nearest_point(np.full(20, np.nan), sr, z_low, psi, w, l_)
    np.testing.assert_allclose(left_only, near, atol=0.02)
    np.testing.assert_allclose(right_only, near, atol=0.02)
    none = placed_nearest_point(np.full(2, np.nan), np.full(2, np.nan), z_low[:2], psi[:2], w[:2], l_[:2])
    assert np.isnan(none).all()


def test_lowest_corner_sits_at_the_given_depth(rng: np.random.Generator) -> None:
    sl, sr, z_low, psi, w, l_, _ = _scene(rng, 30)
    foot = place_footprint(sl, sr, z_low, psi, w, l_)
    np.testing.assert_allclose(foot[..., 1].min(axis=-1), z_low, atol=1e-9)


def test_a_box_that_does_not_fit_the_size_is_refused() -> None:
    # a car seen from behind, 20 m ahead and 1.5 m to the side (its box shows its rear face)
    c = box_corners([1.5, 1.8, 4.4], [1.5, 1.65, 22.2], -np.pi / 2)
    box = project_box_xyxy(c, FX, FY, CX, CY)
    sl, sr = (box[0] - CX) / FX, (box[2] - CX) / FX
    z_low = lowest_corner(c[:4])[2]
    near = nearest_footprint_point(c[:4])[[0, 2]]
    ok = placed_nearest_point(sl, sr, z_low, 0.0, 1.8, 4.4, max_mismatch_m=0.5)
    np.testing.assert_allclose(ok[0], near, atol=0.02)
    # a footprint 1 m wider than the one that made the box: the two columns disagree by 1 m
    assert np.isnan(placed_nearest_point(sl, sr, z_low, 0.0, 2.8, 4.4, max_mismatch_m=0.5)).all()


def test_the_placed_point_lies_within_the_box_columns(rng: np.random.Generator) -> None:
    sl, sr, z_low, psi, w, l_, _ = _scene(rng, 50)
    got = placed_nearest_point(sl, sr, z_low, psi + 0.4, w * 1.2, l_ * 0.8)  # a wrong heading and size
    s = got[:, 0] / got[:, 1]
    assert np.all(s >= sl - 1e-9) and np.all(s <= sr + 1e-9)
