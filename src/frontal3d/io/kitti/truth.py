"""Per-object ground truth of a KITTI sequence in its camera's frame and pixels: :func:`ground_truth`."""

from __future__ import annotations

from collections.abc import Iterable
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from frontal3d.errors import InputDataError
from frontal3d.io.kitti.labels import VEHICLE_CLASSES, select_labels
from frontal3d.models.cuboid import (
    box_corners,
    lowest_corner,
    near_edge_midpoint,
    nearest_footprint_point,
)

if TYPE_CHECKING:
    from frontal3d.io.kitti.sequence import KittiSequence

__all__ = [
    "NEAR_PLANE_M",
    "BOX2D_XYXY_COLUMNS",
    "BOX3D_XYXY_COLUMNS",
    "CONTACT_UV_COLUMNS",
    "NEAR_UV_COLUMNS",
    "ground_truth",
]

#: Near clipping plane (m) used when projecting 3-D boxes that reach behind the camera.
NEAR_PLANE_M = 0.1

#: Ground-truth column groups (see :func:`ground_truth`); ``df[list(...)].to_numpy()`` gives arrays.
BOX2D_XYXY_COLUMNS: tuple[str, ...] = ("box2d_x1_px", "box2d_y1_px", "box2d_x2_px", "box2d_y2_px")
BOX3D_XYXY_COLUMNS: tuple[str, ...] = ("box3d_x1_px", "box3d_y1_px", "box3d_x2_px", "box3d_y2_px")
CONTACT_UV_COLUMNS: tuple[str, ...] = ("contact_u_px", "contact_v_px")
NEAR_UV_COLUMNS: tuple[str, ...] = ("near_u_px", "near_v_px")


_BOX_EDGES = np.array(
    [[0, 1], [1, 2], [2, 3], [3, 0], [4, 5], [5, 6], [6, 7], [7, 4], [0, 4], [1, 5], [2, 6],
     [3, 7]]
)


def _clip_xyxy(
    xyxy: NDArray, width: int, height: int
) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    lo = np.array([0.0, 0.0, 0.0, 0.0])
    hi = np.array([width - 1.0, height - 1.0, width - 1.0, height - 1.0])
    with np.errstate(invalid="ignore"):
        clipped = np.clip(xyxy, lo, hi)
        was = np.any(np.abs(clipped - xyxy) > 1e-9, axis=-1) | np.any(np.isnan(xyxy), axis=-1)
    return clipped, was


def ground_truth(
    seq: KittiSequence,
    *,
    classes: Iterable[str] | None = VEHICLE_CLASSES,
    frames: Iterable[int] | None = None,
) -> pd.DataFrame:
    """Per-object ground truth in the frame and pixels of the sequence's camera.

    Parameters
    ----------
    seq : KittiSequence
        With labels.
    classes : iterable of str or None, keyword-only
        Types to keep (default ``("Car", "Van")``); None keeps all but ``DontCare``.
    frames : iterable of int or None, keyword-only
        Frames to keep; None keeps all.

    Returns
    -------
    pandas.DataFrame
        One row per (frame, track_id), sorted, with columns:

        - ``frame, track_id, type, truncated, occluded`` from the labels;
          ``height_m, width_m, length_m, rotation_y`` (m, rad).
        - ``x_center_m, y_center_m, z_center_m``: bottom centre of the 3-D box in camera ``c``.
        - ``x_near_m, y_near_m, z_near_m``: midpoint of the footprint edge nearest the camera
          (the edge whose midpoint is closest to the camera centre), camera ``c``.
        - ``x_nearest_m, y_nearest_m, z_nearest_m``: the footprint point nearest the camera (the
          closest point of the footprint rectangle to the camera centre in the ground plane, the
          reference DESIGN.md §7 scores distances against;
          :func:`frontal3d.models.cuboid.nearest_footprint_point`), camera ``c``.
        - ``x_low_m, z_low_m``: the footprint corner of smallest depth, which the bottom row of the
          box shows (:func:`frontal3d.models.cuboid.lowest_corner`), camera ``c``.
        - :data:`BOX2D_XYXY_COLUMNS`: the hand-drawn label box (image_02), moved to camera ``c``
          by the stereo disparity at full resolution (``v`` unchanged), then scaled and clipped to
          the image. Each side ``x1``, ``x2`` moves by as much as the same side of the projected
          3-D box moves from image_02 to camera ``c`` (the disparity ``(P2[0,3] - Pc[0,3]) / z``
          at the depth of the corner that defines the side; at the bottom-centre depth for
          boxes reaching behind the camera); ``box2d_clipped`` is True when it touched the image_02 border or
          was clipped in camera ``c`` (its edge there is then the border, not the object);
          ``h_px`` its height.
        - :data:`BOX3D_XYXY_COLUMNS`: the bounding box of the projected 3-D box (8 corners, cut at
          the near plane :data:`NEAR_PLANE_M`), clipped; ``box3d_truncated`` when clipping
          changed it (or part of the box is behind the camera); ``box3d_visible`` when any of it
          is in the image.
        - :data:`CONTACT_UV_COLUMNS`: projection of the bottom centre; :data:`NEAR_UV_COLUMNS`:
          projection of the near-edge midpoint (px, unclipped, NaN when behind the camera).

        Pixels are those of ``seq.image_paths`` (scale ``seq.scale``).

    Raises
    ------
    InputDataError
        If the sequence has no labels.
    """
    if seq.labels is None:
        raise InputDataError(f"{seq.root}: sequence has no labels (label_02/SSSS.txt)")
    lab = select_labels(seq.labels, classes=classes, frames=frames)
    lab = lab.sort_values(["frame", "track_id"], kind="stable").reset_index(drop=True)
    c = seq.camera
    intr = seq.intrinsics
    W, H = seq.image_size
    t_c = seq.calib.translation_m(c)

    hwl = lab[["h", "w", "l"]].to_numpy(dtype=np.float64).reshape(-1, 3)
    xyz0 = lab[["x", "y", "z"]].to_numpy(dtype=np.float64).reshape(-1, 3)
    ry = lab["rotation_y"].to_numpy(dtype=np.float64)
    center = xyz0 + t_c
    corners = box_corners(hwl, center, ry)  # (N, 8, 3) camera c

    near = near_edge_midpoint(corners[:, :4]) if len(lab) else np.zeros((0, 3))
    low = lowest_corner(corners[:, :4]) if len(lab) else np.zeros((0, 3))
    nearest = nearest_footprint_point(corners[:, :4]) if len(lab) else np.zeros((0, 3))

    # 3-D box projection, cut at the near plane.
    a = corners[:, _BOX_EDGES[:, 0]]
    b = corners[:, _BOX_EDGES[:, 1]]
    za, zb = a[..., 2] - NEAR_PLANE_M, b[..., 2] - NEAR_PLANE_M
    crosses = za * zb < 0
    with np.errstate(divide="ignore", invalid="ignore"):
        f = np.where(crosses, za / (za - zb), np.nan)
    cut = a + f[..., None] * (b - a)
    pts = np.concatenate([corners, cut], axis=1)  # (N, 20, 3)
    ok = np.concatenate([corners[..., 2] >= NEAR_PLANE_M, crosses], axis=1)
    pts = np.where(ok[..., None], pts, np.nan)
    uv = intr.project(np.where(ok[..., None], pts, 1.0), behind="nan")
    uv = np.where(ok[..., None], uv, np.nan)
    any_ok = ok.any(axis=1)
    raw3 = np.full((len(lab), 4), np.nan)
    if any_ok.any():
        sel = uv[any_ok]
        raw3[any_ok] = np.column_stack(
            [np.nanmin(sel[..., 0], axis=1), np.nanmin(sel[..., 1], axis=1),
             np.nanmax(sel[..., 0], axis=1), np.nanmax(sel[..., 1], axis=1)]
        )
    box3, trunc3 = _clip_xyxy(raw3, W, H)
    trunc3 |= ~ok[:, :8].all(axis=1)
    visible3 = any_ok & (raw3[:, 2] >= 0) & (raw3[:, 0] <= W - 1) & (raw3[:, 3] >= 0) & (
        raw3[:, 1] <= H - 1
    )

    # Hand-drawn 2-D box, image_02 -> camera c by disparity.
    P2, Pc = seq.calib.P[2], seq.calib.P[c]
    box2_full = lab[["x1", "y1", "x2", "y2"]].to_numpy(dtype=np.float64).reshape(-1, 4)
    W2, H2 = seq.calib.image_size_px
    at_border2 = (box2_full[:, 0] <= 0.5) | (box2_full[:, 1] <= 0.5) | (
        box2_full[:, 2] >= W2 - 1.5) | (box2_full[:, 3] >= H2 - 1.5)
    # Each vertical side moves as the same side of the projected 3-D box moves between image_02
    # and camera c: for a point at depth z that is the disparity (P2[0,3] - Pc[0,3]) / z, and it
    # follows the box corner that defines the side in each image (one depth for the whole box is
    # up to 7 px off at half scale for a car 8 m ahead seen at an angle). Boxes reaching behind
    # the camera use the disparity at the bottom-centre depth.
    corners0 = corners - t_c
    with np.errstate(divide="ignore", invalid="ignore"):
        d0 = (P2[0, 3] - Pc[0, 3]) / xyz0[:, 2]
    du = np.column_stack([d0, d0])  # shift of (x1, x2), full-res px
    front = np.all(corners0[..., 2] >= NEAR_PLANE_M, axis=1)
    if front.any():
        sides = []
        for P in (P2, Pc):
            hom = corners0[front] @ P[:, :3].T + P[:, 3]
            u = hom[..., 0] / hom[..., 2]
            sides.append(np.column_stack([u.min(axis=1), u.max(axis=1)]))
        du[front] = sides[0] - sides[1]
    box2 = box2_full.copy()
    box2[:, 0] -= du[:, 0]
    box2[:, 2] -= du[:, 1]
    box2 *= seq.scale
    box2, clipped2 = _clip_xyxy(box2, W, H)

    with np.errstate(invalid="ignore"):
        contact_uv = intr.project(np.where(center[:, 2:3] > 0, center, 1.0), behind="nan")
        contact_uv[center[:, 2] <= 0] = np.nan
        near_uv = intr.project(np.where(near[:, 2:3] > 0, near, 1.0), behind="nan")
        near_uv[near[:, 2] <= 0] = np.nan

    out = pd.DataFrame(
        {
            "frame": lab["frame"].to_numpy(),
            "track_id": lab["track_id"].to_numpy(),
            "type": lab["type"].to_numpy(),
            "truncated": lab["truncated"].to_numpy(),
            "occluded": lab["occluded"].to_numpy(),
            "height_m": hwl[:, 0],
            "width_m": hwl[:, 1],
            "length_m": hwl[:, 2],
            "rotation_y": ry,
            "x_center_m": center[:, 0],
            "y_center_m": center[:, 1],
            "z_center_m": center[:, 2],
            "x_near_m": near[:, 0],
            "y_near_m": near[:, 1],
            "z_near_m": near[:, 2],
            "x_nearest_m": nearest[:, 0],
            "y_nearest_m": nearest[:, 1],
            "z_nearest_m": nearest[:, 2],
            "x_low_m": low[:, 0],
            "z_low_m": low[:, 2],
        }
    )
    for i, col in enumerate(BOX2D_XYXY_COLUMNS):
        out[col] = box2[:, i]
    out["box2d_clipped"] = clipped2 | at_border2
    out["h_px"] = box2[:, 3] - box2[:, 1]
    for i, col in enumerate(BOX3D_XYXY_COLUMNS):
        out[col] = box3[:, i]
    out["box3d_truncated"] = trunc3
    out["box3d_visible"] = visible3
    for i, col in enumerate(CONTACT_UV_COLUMNS):
        out[col] = contact_uv[:, i]
    for i, col in enumerate(NEAR_UV_COLUMNS):
        out[col] = near_uv[:, i]
    return out

