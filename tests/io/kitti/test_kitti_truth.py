"""Ground truth of a KITTI sequence in its camera (frontal3d.io.kitti.truth)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from frontal3d.egomotion import kitti_camera_poses
from frontal3d.io.kitti import (
    BOX2D_XYXY_COLUMNS,
    BOX3D_XYXY_COLUMNS,
    CONTACT_UV_COLUMNS,
    NEAR_UV_COLUMNS,
    KittiSequence,
    TrackingCalib,
    box_corners,
    select_labels,
)


def _unclipped(lab: pd.DataFrame) -> pd.Series:
    """Fully visible: unoccluded, untruncated, box away from the 1242x375 border."""
    return (
        (lab["occluded"] == 0)
        & (lab["truncated"] == 0)
        & (lab["x1"] > 1)
        & (lab["x2"] < 1240)
        & (lab["y2"] < 373)
    )


def test_box_corners_shapes() -> None:
    c = box_corners([1.5, 2.0, 4.0], [0.0, 1.6, 10.0], 0.0)
    assert c.shape == (8, 3)
    # rotation_y = 0: length along x, width along z, top at y - h
    assert np.ptp(c[:, 0]) == pytest.approx(4.0) and np.ptp(c[:, 2]) == pytest.approx(2.0)
    np.testing.assert_allclose(c[:4, 1], 1.6)
    np.testing.assert_allclose(c[4:, 1], 0.1)
    c5 = box_corners(np.ones((5, 3)), np.zeros((5, 3)), np.linspace(0, 3, 5))
    assert c5.shape == (5, 8, 3)
    c90 = box_corners([1.5, 2.0, 4.0], [0.0, 0.0, 0.0], np.pi / 2)
    assert np.ptp(c90[:, 2]) == pytest.approx(4.0)


def test_label_projection_round_trip(calib: TrackingCalib, labels: pd.DataFrame) -> None:
    """Project the 3-D boxes with P2 at full resolution and compare with the hand-drawn boxes."""
    lab = select_labels(labels)
    lab = lab[_unclipped(lab)]
    assert len(lab) == 151
    corners = box_corners(
        lab[["h", "w", "l"]].to_numpy(), lab[["x", "y", "z"]].to_numpy(), lab["rotation_y"]
    )
    h = np.concatenate([corners, np.ones(corners.shape[:-1] + (1,))], axis=-1) @ calib.P[2].T
    uv = h[..., :2] / h[..., 2:]
    xyxy = np.stack(
        [uv[..., 0].min(-1), uv[..., 1].min(-1), uv[..., 0].max(-1), uv[..., 1].max(-1)], axis=-1
    )
    err = np.abs(xyxy - lab[["x1", "y1", "x2", "y2"]].to_numpy())
    # measured: max 3.18 px, median 0.57 px over the 604 box sides
    assert err.max() < 3.5
    assert np.median(err) < 1.0
    # the lowest footprint corner is the box bottom (measured within 2.8 px)
    assert np.abs(uv[:, :4, 1].max(-1) - lab["y2"].to_numpy()).max() < 3.0
    # the bottom centre projects inside the box, above its bottom edge
    c = np.c_[lab[["x", "y", "z"]].to_numpy(), np.ones(len(lab))] @ calib.P[2].T
    u, v = c[:, 0] / c[:, 2], c[:, 1] / c[:, 2]
    assert np.all((lab["x1"] < u) & (u < lab["x2"]))
    assert np.all(v < lab["y2"])


def test_ground_truth_table(gt: pd.DataFrame, seq: KittiSequence) -> None:
    assert len(gt) == 535
    assert gt["track_id"].nunique() == 12
    assert not gt.duplicated(["frame", "track_id"]).any()
    for col in (*BOX2D_XYXY_COLUMNS, *BOX3D_XYXY_COLUMNS, *CONTACT_UV_COLUMNS, *NEAR_UV_COLUMNS):
        assert col in gt.columns
    # depth range quoted by the data README: 0.4 m to 43 m
    assert gt["z_center_m"].min() == pytest.approx(0.44, abs=0.01)
    assert gt["z_center_m"].max() == pytest.approx(43.34, abs=0.01)
    van = gt[gt["track_id"] == 0]
    assert len(van) == 154 and set(van["type"]) == {"Van"}
    # camera-3 coordinates are rect0 plus t_3
    lab = select_labels(seq.labels).sort_values(["frame", "track_id"]).reset_index(drop=True)
    t3 = seq.calib.translation_m(3)
    np.testing.assert_allclose(gt["x_center_m"], lab["x"] + t3[0])
    np.testing.assert_allclose(gt["z_center_m"], lab["z"] + t3[2])
    # the near edge is nearer than the centre (measured: by 0.63 m at least), by <= l/2
    d_c = np.hypot(gt["x_center_m"], gt["z_center_m"])
    d_n = np.hypot(gt["x_near_m"], gt["z_near_m"])
    assert np.all(d_c - d_n > 0.6)
    assert np.all(d_c - d_n <= gt["length_m"] / 2 + 1e-9)
    # the near-edge midpoint lies on the footprint boundary: half a width or length from centre
    half = np.hypot(gt["x_near_m"] - gt["x_center_m"], gt["z_near_m"] - gt["z_center_m"])
    on_w = np.isclose(half, gt["width_m"] / 2)
    on_l = np.isclose(half, gt["length_m"] / 2)
    assert np.all(on_w | on_l)


def test_ground_truth_pixels(gt: pd.DataFrame, seq: KittiSequence) -> None:
    W, H = seq.image_size
    for cols in (BOX2D_XYXY_COLUMNS, BOX3D_XYXY_COLUMNS):
        b = gt[list(cols)].to_numpy()
        assert np.all((b[:, [0, 2]] >= 0) & (b[:, [0, 2]] <= W - 1))
        assert np.all((b[:, [1, 3]] >= 0) & (b[:, [1, 3]] <= H - 1))
    np.testing.assert_allclose(gt["h_px"], gt["box2d_y2_px"] - gt["box2d_y1_px"])
    # v is not moved by the disparity, only scaled
    lab = select_labels(seq.labels).sort_values(["frame", "track_id"]).reset_index(drop=True)
    inside = ~gt["box2d_clipped"]
    np.testing.assert_allclose(gt.loc[inside, "box2d_y1_px"], lab.loc[inside, "y1"] / 2)
    np.testing.assert_allclose(gt.loc[inside, "box2d_y2_px"], lab.loc[inside, "y2"] / 2)
    # u moves left by the disparity; each side's shift lies between the disparities at the
    # nearest and the farthest corner of the box
    P2, P3 = seq.calib.P[2], seq.calib.P[3]
    bf = P2[0, 3] - P3[0, 3]
    r = np.maximum(gt["length_m"], gt["width_m"]) / 2 * np.sqrt(2)
    lo = bf / (lab["z"] + r) / 2 - 1e-6
    hi = bf / np.maximum(lab["z"] - r, 0.1) / 2 + 1e-6
    for side, col in (("x1", "box2d_x1_px"), ("x2", "box2d_x2_px")):
        shift = lab[side] / 2 - gt[col]
        ok = inside & (lab["z"] - r > 0.1)
        assert ok.sum() > 400
        assert np.all((lo[ok] <= shift[ok]) & (shift[ok] <= hi[ok]))
    # consistency with the projected 3-D box in image_03 (measured: max 1.75 px, median 0.26 px,
    # half the image_02 misfit since the sides move with the projected box)
    ok = (gt["occluded"] == 0) & (gt["truncated"] == 0) & inside & ~gt["box3d_truncated"]
    assert ok.sum() == 149
    err = np.abs(
        gt.loc[ok, list(BOX3D_XYXY_COLUMNS)].to_numpy()
        - gt.loc[ok, list(BOX2D_XYXY_COLUMNS)].to_numpy()
    )
    assert err.max() < 2.0
    assert np.median(err) < 0.4
    # contact points: a ground point nearer in depth is lower in the image
    nearer = (gt["z_near_m"] < gt["z_center_m"] - 0.1) & (gt["z_near_m"] > 0.5)
    assert nearer.sum() > 500
    assert np.all(gt.loc[nearer, "near_v_px"] > gt.loc[nearer, "contact_v_px"])
    # bottom-centre projection agrees with the sequence intrinsics
    uv = seq.intrinsics.project(gt[["x_center_m", "y_center_m", "z_center_m"]].to_numpy())
    np.testing.assert_allclose(gt[list(CONTACT_UV_COLUMNS)].to_numpy(), uv)


def test_ground_truth_near_camera_box_is_truncated(gt: pd.DataFrame) -> None:
    # track 3 passes the camera (0.44 m at the closest): its box is cut by the near plane
    close = gt[gt["z_near_m"] < 0.1]
    assert len(close) >= 1
    assert close["box3d_truncated"].all()
    assert np.isnan(close["near_u_px"]).all()



def test_ground_truth_nearest_footprint_point(gt: pd.DataFrame, seq: KittiSequence) -> None:
    # the nearest footprint point is no farther (ground distance) than the near-edge midpoint and
    # the lowest corner, on every row; it lies on the ground, like the footprint
    d_nearest = np.hypot(gt["x_nearest_m"], gt["z_nearest_m"])
    assert np.all(d_nearest <= np.hypot(gt["x_near_m"], gt["z_near_m"]) + 1e-9)
    assert np.all(d_nearest <= np.hypot(gt["x_low_m"], gt["z_low_m"]) + 1e-9)
    np.testing.assert_allclose(gt["y_nearest_m"], gt["y_center_m"])
    # parked cars (their centres stay within 1 m in the world of the camera poses) seen obliquely
    # (20-70 deg between their length and the line of sight): the nearest point is a corner side,
    # not the near-edge midpoint (measured: tracks 6 and 7, 0.8 m apart laterally)
    T = kitti_camera_poses(seq)[gt["frame"].to_numpy()]
    centre = gt[["x_center_m", "y_center_m", "z_center_m"]].to_numpy()
    world = np.einsum("nij,nj->ni", T[:, :3, :3], centre) + T[:, :3, 3]
    spread = pd.DataFrame(world[:, [0, 2]]).groupby(gt["track_id"].to_numpy()).agg(np.ptp).max(axis=1)
    parked = gt["track_id"].map(spread) < 1.0
    ray = np.arctan2(gt["x_center_m"], gt["z_center_m"])
    off_square = np.degrees(np.abs((gt["rotation_y"] - ray) % np.pi - np.pi / 2))
    oblique_parked = (gt["type"] == "Car") & parked & (off_square > 20) & (off_square < 70)
    assert oblique_parked.sum() > 10
    lateral = (gt["x_nearest_m"] - gt["x_near_m"]).abs()
    assert (lateral[oblique_parked] > 0.2).any()
