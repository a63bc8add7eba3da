from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pandas as pd
import pytest

from frontal3d.camera import CameraIntrinsics
from frontal3d.errors import CalibrationError, InputDataError
from frontal3d.io.kitti import (
    BOX2D_XYXY_COLUMNS,
    BOX3D_XYXY_COLUMNS,
    CONTACT_UV_COLUMNS,
    LABEL_COLUMNS,
    NEAR_UV_COLUMNS,
    KittiSequence,
    TrackingCalib,
    box_corners,
    ground_truth,
    read_labels,
    read_timestamps,
    read_timestamps_ns,
    read_tracking_calib,
    select_labels,
)


@pytest.fixture(scope="module")
def calib(kitti_dir: Path) -> TrackingCalib:
    return read_tracking_calib(kitti_dir / "calib" / "0000.txt")


@pytest.fixture(scope="module")
def labels(kitti_dir: Path) -> pd.DataFrame:
    return read_labels(kitti_dir / "label_02" / "0000.txt")


@pytest.fixture(scope="module")
def seq(kitti_dir: Path) -> KittiSequence:
    return KittiSequence.open(kitti_dir, camera=3)


@pytest.fixture(scope="module")
def gt(seq: KittiSequence) -> pd.DataFrame:
    return ground_truth(seq)


def _unclipped(lab: pd.DataFrame) -> pd.Series:
    """Fully visible: unoccluded, untruncated, box away from the 1242x375 border."""
    return (
        (lab["occluded"] == 0)
        & (lab["truncated"] == 0)
        & (lab["x1"] > 1)
        & (lab["x2"] < 1240)
        & (lab["y2"] < 373)
    )


# ---------------------------------------------------------------- calibration
def test_calib_values(calib: TrackingCalib) -> None:
    assert calib.P[2][0, 0] == pytest.approx(721.5377)
    assert calib.P[3][0, 3] == pytest.approx(-339.5242)
    assert calib.R0_rect.shape == (3, 3)
    np.testing.assert_allclose(calib.R0_rect @ calib.R0_rect.T, np.eye(3), atol=1e-5)
    assert calib.Tr_velo_to_cam.shape == (4, 4)
    assert calib.Tr_imu_to_velo[0, 3] == pytest.approx(-0.8086759)
    assert not calib.P[0].flags.writeable


def test_baseline_exact(calib: TrackingCalib) -> None:
    # t = K^-1 P[:, 3]: x = (P[0,3] - cx t_z) / fx, t_z = P[2,3]
    P3 = calib.P[3]
    expected = -(P3[0, 3] - P3[0, 2] * P3[2, 3]) / P3[0, 0]
    assert calib.baseline_m(3) == pytest.approx(expected, abs=1e-12)
    assert calib.baseline_m(3) == pytest.approx(0.47286, abs=1e-5)
    # the shortcut P[0,3] / -fx is 2.3 mm off because it drops the cx * t_z term
    assert calib.baseline_m(3) - P3[0, 3] / -P3[0, 0] == pytest.approx(0.0023, abs=1e-4)
    assert calib.baseline_m(0) == 0.0
    assert calib.baseline_m(1) == pytest.approx(0.537150588, abs=1e-9)  # ORB-SLAM3 bf / fx
    # stereo colour pair 2-3: KITTI's 0.54 m
    assert calib.baseline_m(3) - calib.baseline_m(2) == pytest.approx(0.5327, abs=1e-3)


def test_to_camera_matches_projection(calib: TrackingCalib) -> None:
    rng = np.random.default_rng(0)
    pts = rng.uniform([-10, -2, 2], [10, 3, 60], size=(5, 3))
    for cam in range(4):
        P = calib.projection(cam)
        h = np.c_[pts, np.ones(5)] @ P.T
        uv_P = h[:, :2] / h[:, 2:]
        uv_K = calib.intrinsics(cam).project(calib.to_camera(pts, cam))
        np.testing.assert_allclose(uv_K, uv_P, atol=1e-9)


def test_intrinsics_half_scale(calib: TrackingCalib) -> None:
    k = calib.intrinsics(3, scale=0.5)
    assert (k.fx, k.cx, k.cy) == pytest.approx((360.76885, 304.77965, 86.427))
    assert k.image_size == (621, 187)
    np.testing.assert_allclose(calib.projection(3, 0.5)[:2], calib.P[3][:2] * 0.5)
    np.testing.assert_allclose(calib.projection(3, 0.5)[2], calib.P[3][2])


def test_T_cam_imu_axes(calib: TrackingCalib) -> None:
    R = calib.T_cam_imu(0)[:3, :3]
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-5)
    # IMU forward -> camera z, IMU left -> camera -x, IMU up -> camera -y (within ~1 deg)
    np.testing.assert_allclose(R @ [1, 0, 0], [0, 0, 1], atol=0.02)
    np.testing.assert_allclose(R @ [0, 1, 0], [-1, 0, 0], atol=0.02)
    np.testing.assert_allclose(R @ [0, 0, 1], [0, -1, 0], atol=0.02)
    # camera 3 frame: same rotation, translated by t_3
    T3 = calib.T_cam_imu(3)
    np.testing.assert_allclose(T3[:3, :3], R)
    np.testing.assert_allclose(T3[:3, 3] - calib.T_cam_imu(0)[:3, 3], calib.translation_m(3))


def test_calib_tracking_aliases(tmp_path: Path, kitti_dir: Path) -> None:
    text = (kitti_dir / "calib" / "0000.txt").read_text()
    text = (
        text.replace("R0_rect:", "R_rect")
        .replace("Tr_velo_to_cam:", "Tr_velo_cam")
        .replace("Tr_imu_to_velo:", "Tr_imu_velo")
    )
    f = tmp_path / "0001.txt"
    f.write_text(text)
    c = read_tracking_calib(f)
    assert c.baseline_m(3) == pytest.approx(0.47286, abs=1e-5)


def test_calib_wrong_count(tmp_path: Path, kitti_dir: Path) -> None:
    lines = (kitti_dir / "calib" / "0000.txt").read_text().splitlines()
    lines[2] = lines[2].rsplit(" ", 3)[0]  # P2 loses values
    f = tmp_path / "bad.txt"
    f.write_text("\n".join(lines))
    with pytest.raises(CalibrationError, match=r"P2: expected 12 values, got"):
        read_tracking_calib(f)


def test_calib_missing_key_and_non_numeric(tmp_path: Path, kitti_dir: Path) -> None:
    lines = (kitti_dir / "calib" / "0000.txt").read_text().splitlines()
    f = tmp_path / "nokey.txt"
    f.write_text("\n".join(line for line in lines if not line.startswith("R0_rect")))
    with pytest.raises(CalibrationError, match=r"missing key R0_rect or R_rect"):
        read_tracking_calib(f)
    f.write_text("\n".join(lines).replace("P1: 7.215377000000e+02", "P1: abc"))
    with pytest.raises(CalibrationError, match=r"P1: expected numbers, got 'abc"):
        read_tracking_calib(f)


def test_calib_missing_file(tmp_path: Path) -> None:
    missing = tmp_path / "nope.txt"
    with pytest.raises(InputDataError, match=str(missing)):
        read_tracking_calib(missing)


def test_calib_bad_camera(calib: TrackingCalib) -> None:
    with pytest.raises(InputDataError, match=r"expected an integer 0..3, got 4"):
        calib.baseline_m(4)


# ---------------------------------------------------------------- labels
def test_labels_parse(labels: pd.DataFrame) -> None:
    assert list(labels.columns) == list(LABEL_COLUMNS)
    assert len(labels) == 1089
    assert labels["frame"].dtype == np.int64 and labels["track_id"].dtype == np.int64
    assert labels["frame"].min() == 0 and labels["frame"].max() == 153
    first = labels[(labels.frame == 0) & (labels.track_id == 0)].iloc[0]
    assert first["type"] == "Van"
    assert first["z"] == pytest.approx(13.410495)
    assert first["rotation_y"] == pytest.approx(-2.115488)
    dontcare = labels[labels["type"] == "DontCare"]
    assert len(dontcare) == 378 and (dontcare["track_id"] == -1).all()


def test_select_labels(labels: pd.DataFrame) -> None:
    veh = select_labels(labels)
    assert set(veh["type"]) == {"Car", "Van"}
    assert veh["track_id"].nunique() == 12
    assert len(veh) == 243 + 292
    assert len(select_labels(labels, classes=None)) == 1089 - 378
    with_dc = select_labels(labels, classes=("Car",), include_dontcare=True)
    assert len(with_dc) == 243 + 378
    assert select_labels(labels, frames=[0])["track_id"].tolist() == [0]
    assert len(labels) == 1089  # not modified


def test_labels_errors(tmp_path: Path) -> None:
    f = tmp_path / "lab.txt"
    with pytest.raises(InputDataError, match=str(f)):
        read_labels(f)
    f.write_text("0 1 Car 0 0 -1 1 2 3 4 1.5 1.6 3.9 1 1.6 10\n")
    with pytest.raises(InputDataError, match=r":1: expected 17 fields .* got 16"):
        read_labels(f)
    f.write_text("0 x Car 0 0 -1 1 2 3 4 1.5 1.6 3.9 1 1.6 10 0\n")
    with pytest.raises(InputDataError, match=r"field 'track_id': expected an integer, got 'x'"):
        read_labels(f)
    f.write_text("\n")
    empty = read_labels(f)
    assert empty.empty and list(empty.columns) == list(LABEL_COLUMNS)


# ---------------------------------------------------------------- timestamps
def test_timestamps(seq: KittiSequence) -> None:
    t = seq.timestamps_s
    assert t.shape == (154,) and t[0] == 0.0
    dt = np.diff(t)
    assert np.all(dt > 0)
    # measured: 0.10295 .. 0.10356 s, mean 0.10326 s
    assert 0.100 < dt.min() and dt.max() < 0.106
    assert t[-1] == pytest.approx(15.799516672, abs=1e-9)


def test_timestamps_nanosecond_exact(tmp_path: Path) -> None:
    f = tmp_path / "ts.txt"
    f.write_text("2011-09-26 23:59:59.999999999\n2011-09-27 00:00:00.000000001\n")
    ns = read_timestamps_ns(f)
    assert int(ns[1] - ns[0]) == 2
    assert read_timestamps(f)[1] == pytest.approx(2e-9, rel=1e-12)
    f.write_text("2011-09-26 13:04:32.5\n2011-09-26 13:04:33\n")
    np.testing.assert_array_equal(read_timestamps(f), [0.0, 0.5])


def test_timestamps_errors(tmp_path: Path) -> None:
    f = tmp_path / "ts.txt"
    with pytest.raises(InputDataError, match=str(f)):
        read_timestamps(f)
    f.write_text("2011-09-26 13:04:32.1\n2011-09-26 13:04:32.0\n")
    with pytest.raises(InputDataError, match=r"must increase; line 2"):
        read_timestamps(f)
    f.write_text("13:04:32.1\n")
    with pytest.raises(InputDataError, match=r":1: expected a timestamp like"):
        read_timestamps(f)


# ---------------------------------------------------------------- sequence
def test_sequence_open(seq: KittiSequence, kitti_dir: Path) -> None:
    assert seq.n_frames == 154
    assert seq.image_size == (621, 187)
    assert seq.scale == pytest.approx(0.5)
    assert seq.intrinsics == CameraIntrinsics(
        fx=360.76885, fy=360.76885, cx=304.77965, cy=86.427, width_px=621, height_px=187
    )
    assert seq.image_paths[0].name == "0000000000.png"
    assert seq.timestamps_path is not None and seq.timestamps_path.parent.name == "image_03"
    assert seq.pose_path == kitti_dir / "ego_poses_orbslam3" / "CameraTrajectory.txt"
    assert seq.labels is not None and len(seq.labels) == 1089
    assert seq.calib.image_size_px == (1242, 375)  # from the full-resolution meta frame
    np.testing.assert_allclose(seq.projection()[:2], seq.calib.P[3][:2] / 2)
    img = seq.image(0)
    assert img.shape == (187, 621, 3) and img.dtype == np.uint8


def test_sequence_errors(tmp_path: Path, kitti_dir: Path) -> None:
    with pytest.raises(InputDataError, match="sequence folder not found"):
        KittiSequence.open(tmp_path / "none")
    with pytest.raises(InputDataError, match=r"no images: .*image_01"):
        KittiSequence.open(kitti_dir, camera=1)
    with pytest.raises(InputDataError, match=r"camera: expected an integer 0..3, got 7"):
        KittiSequence.open(kitti_dir, camera=7)
    # a synthetic sequence of three blank half-resolution images in tmp_path
    root = tmp_path / "seq"
    (root / "image_03").mkdir(parents=True)
    for k in range(3):
        cv2.imwrite(str(root / "image_03" / f"{k:010d}.png"), np.zeros((187, 621, 3), np.uint8))
    with pytest.raises(InputDataError, match="no tracking calibration"):
        KittiSequence.open(root)
    (root / "calib").mkdir()
    (root / "calib" / "0000.txt").write_text((kitti_dir / "calib" / "0000.txt").read_text())
    with pytest.raises(InputDataError, match="no timestamps"):
        KittiSequence.open(root)
    small = KittiSequence.open(root, nominal_fps=10.0)
    assert small.timestamps_source == "nominal" and small.labels is None
    np.testing.assert_allclose(small.timestamps_s, [0.0, 0.1, 0.2])
    with pytest.raises(InputDataError, match="has no labels"):
        ground_truth(small)


# ---------------------------------------------------------------- ground truth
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


def test_gt_objects_frame(seq: KittiSequence) -> None:
    g0 = seq.gt_objects(0)
    assert g0["track_id"].tolist() == [0]
    assert g0["z_center_m"].iloc[0] == pytest.approx(13.410495 + seq.calib.translation_m(3)[2])
    with pytest.raises(InputDataError, match=r"frame: expected 0..153, got 154"):
        seq.gt_objects(154)
