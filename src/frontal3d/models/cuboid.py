"""A vehicle's 3-D box as one camera sees it: corners, reference points, projected 2-D box.

The 2-D box of a vehicle (a detector's, or a KITTI label's, which is the bounding box of the
projected 3-D label to about 1 px) is the bounding box of its projected cuboid. Which parts of the
cuboid define it depends on the vehicle's yaw relative to the camera:

- the **bottom row** is the footprint corner with the smallest depth (:func:`lowest_corner`), not
  the midpoint of the near edge (:func:`near_edge_midpoint`, the reference DESIGN.md §7 scores
  against), unless the vehicle is seen square on;
- the **columns** are the outermost corners, so the bottom-centre column of an oblique vehicle is
  not the column of any point of its near face;
- the **top row** is the nearest roof corner for a vehicle taller than the camera and the farthest
  for a lower one.

Frames: a camera frame with x right, y down, z forward (m); pixels (px) of a pinhole camera
without distortion. Corner order and yaw follow the KITTI devkit (:func:`box_corners`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from frontal3d.validation import as_array

__all__ = [
    "box_corners",
    "near_edge_midpoint",
    "lowest_corner",
    "project_box_xyxy",
    "nearest_footprint_point",
]


def box_corners(
    hwl_m: ArrayLike, xyz_m: ArrayLike, rotation_y: ArrayLike
) -> NDArray[np.float64]:
    """The 8 corners of 3-D boxes (KITTI devkit convention).

    Parameters
    ----------
    hwl_m : array_like, shape (..., 3)
        Height, width, length (m).
    xyz_m : array_like, shape (..., 3)
        Bottom centre of the box (m), camera frame (x right, y down, z forward).
    rotation_y : array_like, shape (...)
        Yaw about the camera's y (down) axis (rad); 0 means the length runs along +x, ``-π/2``
        along +z (a vehicle driving away from the camera, seen from behind).

    Returns
    -------
    numpy.ndarray, shape (..., 8, 3)
        Corners 0-3 on the ground (footprint, in order around it), 4-7 the same ones on top
        (``y - h``); corner ``k + 4`` is above corner ``k``.
    """
    hwl = as_array(hwl_m, name="hwl_m", shape=("...", 3))
    xyz = as_array(xyz_m, name="xyz_m", shape=("...", 3))
    ry = as_array(rotation_y, name="rotation_y")
    h, w, l = hwl[..., 0, None], hwl[..., 1, None], hwl[..., 2, None]
    xc = np.array([0.5, 0.5, -0.5, -0.5, 0.5, 0.5, -0.5, -0.5]) * l
    yc = np.array([0.0, 0.0, 0.0, 0.0, -1.0, -1.0, -1.0, -1.0]) * h
    zc = np.array([0.5, -0.5, -0.5, 0.5, 0.5, -0.5, -0.5, 0.5]) * w
    c, s = np.cos(ry)[..., None], np.sin(ry)[..., None]
    X = c * xc + s * zc
    Z = -s * xc + c * zc
    return np.stack([X, np.broadcast_to(yc, X.shape), Z], axis=-1) + xyz[..., None, :]


def near_edge_midpoint(footprint_m: ArrayLike) -> NDArray[np.float64]:
    """Midpoint of the footprint edge nearest the camera centre (DESIGN.md §7's contact point).

    Parameters
    ----------
    footprint_m : array_like, shape (..., 4, 3)
        Footprint corners in order around it (camera frame, m), e.g. ``box_corners(...)[..., :4, :]``.

    Returns
    -------
    numpy.ndarray, shape (..., 3)
        Of the four edge midpoints ``(k, k+1)``, the one closest to the camera centre in the
        ground plane (distance ``hypot(x, z)``).
    """
    foot = np.asarray(footprint_m, dtype=np.float64)
    mids = 0.5 * (foot + np.roll(foot, -1, axis=-2))
    k = np.argmin(np.hypot(mids[..., 0], mids[..., 2]), axis=-1)
    return np.take_along_axis(mids, k[..., None, None], axis=-2)[..., 0, :]


def lowest_corner(footprint_m: ArrayLike) -> NDArray[np.float64]:
    """The footprint corner of smallest depth: the one the bottom row of the 2-D box shows.

    For a camera above the ground, a ground point's row ``cy + fy · y / z`` grows as ``z`` falls,
    so the bottom of the projected box is the corner with the smallest ``z``.

    Parameters
    ----------
    footprint_m : array_like, shape (..., 4, 3)
        Footprint corners (camera frame, m).

    Returns
    -------
    numpy.ndarray, shape (..., 3)
    """
    foot = np.asarray(footprint_m, dtype=np.float64)
    k = np.argmin(foot[..., 2], axis=-1)
    return np.take_along_axis(foot, k[..., None, None], axis=-2)[..., 0, :]


def project_box_xyxy(
    corners_m: ArrayLike, fx_px: float, fy_px: float, cx_px: float, cy_px: float
) -> NDArray[np.float64]:
    """Bounding box of projected corners, for boxes wholly in front of the camera.

    Parameters
    ----------
    corners_m : array_like, shape (..., K, 3)
        Points in the camera frame (m), every ``z > 0``.
    fx_px, fy_px, cx_px, cy_px : float
        Pinhole intrinsics (px).

    Returns
    -------
    numpy.ndarray, shape (..., 4)
        ``x1, y1, x2, y2`` (px), unclipped; NaN where any point has ``z <= 0``.
    """
    pts = np.asarray(corners_m, dtype=np.float64)
    z = pts[..., 2]
    front = np.all(z > 0, axis=-1)
    zs = np.where(z > 0, z, 1.0)
    u = fx_px * pts[..., 0] / zs + cx_px
    v = fy_px * pts[..., 1] / zs + cy_px
    out = np.stack([u.min(-1), v.min(-1), u.max(-1), v.max(-1)], axis=-1)
    return np.where(front[..., None], out, np.nan)


def nearest_footprint_point(footprint_m: ArrayLike) -> NDArray[np.float64]:
    """The point of the footprint's boundary nearest the camera centre in the ground plane.

    For each of the four edges ``(k, k+1)`` the camera centre's orthogonal projection onto the
    edge in ``(x, z)``, clamped to the segment; of those, the one with the smallest ground distance
    ``hypot(x, z)``. It is never farther than :func:`near_edge_midpoint` or :func:`lowest_corner`,
    and equals the near-edge midpoint for a vehicle seen square on and centred on the optical axis.

    Parameters
    ----------
    footprint_m : array_like, shape (..., 4, 3)
        Footprint corners in order around the rectangle (camera frame: x right, y down, z forward;
        m), e.g. ``box_corners(...)[..., :4, :]``.

    Returns
    -------
    numpy.ndarray, shape (..., 3)
        The nearest boundary point (m); its ``y`` is interpolated along the edge like ``x, z``.

    Raises
    ------
    ShapeError
        If the input is not of shape ``(..., 4, 3)``.
    """
    foot = as_array(footprint_m, name="footprint_m", shape=("...", 4, 3), finite=False)
    a = foot
    d = np.roll(foot, -1, axis=-2) - a
    dd = d[..., 0] ** 2 + d[..., 2] ** 2
    ad = a[..., 0] * d[..., 0] + a[..., 2] * d[..., 2]
    t = np.divide(-ad, dd, out=np.zeros_like(ad), where=dd > 0)
    p = a + np.clip(t, 0.0, 1.0)[..., None] * d
    k = np.argmin(np.hypot(p[..., 0], p[..., 2]), axis=-1)
    return np.take_along_axis(p, k[..., None, None], axis=-2)[..., 0, :]
