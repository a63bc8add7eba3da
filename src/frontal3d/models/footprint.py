"""An oblique vehicle's footprint placed from its box columns, its nearest corner's depth and a heading.

A vehicle's 2-D box is the bounding box of its projected cuboid (:mod:`frontal3d.models.cuboid`):
its side columns are the bearings of the footprint's outermost corners (a corner's column depends
on its ``x / z`` only, so the roof corners above them share it), its bottom row the depth of the
corner nearest in depth. Given that depth ``z_low``, the footprint's size ``W x L`` and its heading
``ψ`` in the camera frame, the footprint is placed in closed form:

- the corners relative to the footprint centre are ``±L/2 d ± W/2 n``, ``d = (sin ψ, cos ψ)`` the
  length axis and ``n = (cos ψ, −sin ψ)`` the width axis (``(x, z)``, camera frame);
- the centre's depth puts the lowest corner at ``z_low``: ``Z = z_low − min_k dz_k``;
- at that depth each corner's ratio ``(X + dx_k) / (Z + dz_k)`` grows with ``X``, so the left column
  ``s_l = min_k ...`` gives ``X_l = max_k (s_l z_k − dx_k)`` and the right column
  ``X_r = min_k (s_r z_k − dx_k)``; ``X`` is their mean (the columns of a box cut at one side: the
  visible one alone).

The point reported is the footprint point nearest the camera
(:func:`~frontal3d.models.cuboid.nearest_footprint_point`), what DESIGN.md §7 scores against.
The heading is an axis: ``ψ`` and ``ψ + π`` give the same footprint.

Frames: camera frame, x right, z forward (m); ``s = (u − cx) / fx`` normalised columns of the
undistorted image.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from frontal3d.models.cuboid import nearest_footprint_point

__all__ = ["footprint_corners_xz", "place_footprint", "placed_nearest_point"]

_SIGNS = np.array([[0.5, 0.5], [0.5, -0.5], [-0.5, -0.5], [-0.5, 0.5]])  # (length, width) per corner


def footprint_corners_xz(
    heading_rad: ArrayLike, width_m: ArrayLike, length_m: ArrayLike
) -> NDArray[np.float64]:
    """Footprint corners relative to its centre, in order around it.

    Parameters
    ----------
    heading_rad : array_like, shape (N,)
        Angle of the length axis from the optical axis towards +x (rad).
    width_m, length_m : array_like, shape (N,)
        Footprint size (m).

    Returns
    -------
    numpy.ndarray, shape (N, 4, 2)
        ``(dx, dz)`` of the corners (m).
    """
    psi = np.atleast_1d(np.asarray(heading_rad, dtype=float))
    w = np.broadcast_to(np.asarray(width_m, dtype=float), psi.shape)
    l_ = np.broadcast_to(np.asarray(length_m, dtype=float), psi.shape)
    d = np.stack([np.sin(psi), np.cos(psi)], axis=-1)  # length axis (x, z)
    n = np.stack([np.cos(psi), -np.sin(psi)], axis=-1)  # width axis
    return (_SIGNS[None, :, 0, None] * l_[:, None, None] * d[:, None, :]
            + _SIGNS[None, :, 1, None] * w[:, None, None] * n[:, None, :])  # fmt: skip


def place_footprint(
    s_left: ArrayLike,
    s_right: ArrayLike,
    z_low_m: ArrayLike,
    heading_rad: ArrayLike,
    width_m: ArrayLike,
    length_m: ArrayLike,
) -> NDArray[np.float64]:
    """The footprint corners (camera frame) of boxes of known heading and size (module docstring).

    Parameters
    ----------
    s_left, s_right : array_like, shape (N,)
        Normalised columns of the box's left and right sides; NaN for a side cut by the image
        border (the other one alone places the footprint; both NaN: NaN).
    z_low_m : array_like, shape (N,)
        Depth of the footprint corner nearest in depth (m): what the box's bottom row shows.
    heading_rad, width_m, length_m : array_like, shape (N,)
        As :func:`footprint_corners_xz`.

    Returns
    -------
    numpy.ndarray, shape (N, 4, 2)
        ``(x, z)`` of the four corners (m).
    """
    sl = np.atleast_1d(np.asarray(s_left, dtype=float))
    sr = np.broadcast_to(np.asarray(s_right, dtype=float), sl.shape)
    zl = np.broadcast_to(np.asarray(z_low_m, dtype=float), sl.shape)
    rel = footprint_corners_xz(np.broadcast_to(heading_rad, sl.shape), width_m, length_m)
    dx, dz = rel[..., 0], rel[..., 1]
    zc = zl - dz.min(axis=-1)
    zk = zc[:, None] + dz
    x_l = np.max(sl[:, None] * zk - dx, axis=-1)
    x_r = np.min(sr[:, None] * zk - dx, axis=-1)
    xc = np.where(np.isnan(x_l), x_r, np.where(np.isnan(x_r), x_l, 0.5 * (x_l + x_r)))
    return np.stack([xc[:, None] + dx, zk], axis=-1)


def placed_nearest_point(
    s_left: ArrayLike,
    s_right: ArrayLike,
    z_low_m: ArrayLike,
    heading_rad: ArrayLike,
    width_m: ArrayLike,
    length_m: ArrayLike,
    *,
    max_mismatch_m: float = np.inf,
) -> NDArray[np.float64]:
    """The nearest footprint point ``(x, z)`` (m) of the footprint :func:`place_footprint` places.

    The point's bearing is kept within the box's columns (a footprint point's column lies between
    them). ``max_mismatch_m``: where the two columns place the footprint's centre farther apart than
    this (the box is not that of a footprint of this size at this heading: a wrong size prior or
    heading), NaN.

    Returns
    -------
    numpy.ndarray, shape (N, 2)
        NaN where the footprint could not be placed (no visible side, a non-finite input, a mismatch).
    """
    sl = np.atleast_1d(np.asarray(s_left, dtype=float))
    sr = np.broadcast_to(np.asarray(s_right, dtype=float), sl.shape)
    foot = place_footprint(sl, sr, z_low_m, heading_rad, width_m, length_m)
    f3 = np.zeros(foot.shape[:-1] + (3,))
    f3[..., 0], f3[..., 2] = foot[..., 0], foot[..., 1]
    ok = np.isfinite(f3).all(axis=(-2, -1))
    if np.isfinite(max_mismatch_m):
        ok &= np.abs(_mismatch(sl, sr, z_low_m, heading_rad, width_m, length_m)) <= max_mismatch_m
    near = nearest_footprint_point(np.where(ok[:, None, None], f3, 1.0))[:, [0, 2]]
    with np.errstate(invalid="ignore"):
        lo, hi = np.where(np.isfinite(sl), sl, -np.inf), np.where(np.isfinite(sr), sr, np.inf)
        near[:, 0] = np.clip(near[:, 0], lo * near[:, 1], hi * near[:, 1])
    return np.where(ok[:, None], near, np.nan)


def _mismatch(s_left, s_right, z_low_m, heading_rad, width_m, length_m) -> NDArray[np.float64]:  # noqa: ANN001
    """``X_l − X_r`` (m): how far apart the two columns place the centre (0: the box fits)."""
    sl = np.atleast_1d(np.asarray(s_left, dtype=float))
    sr = np.broadcast_to(np.asarray(s_right, dtype=float), sl.shape)
    zl = np.broadcast_to(np.asarray(z_low_m, dtype=float), sl.shape)
    rel = footprint_corners_xz(np.broadcast_to(heading_rad, sl.shape), width_m, length_m)
    dx, dz = rel[..., 0], rel[..., 1]
    zk = (zl - dz.min(axis=-1))[:, None] + dz
    return np.max(sl[:, None] * zk - dx, axis=-1) - np.min(sr[:, None] * zk - dx, axis=-1)
