"""Per-frame box inversions: exact on synthetic cuboids, and the KITTI figures the docs quote."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from frontal3d.camera import CameraIntrinsics
from frontal3d.eval.ceiling import HYPOTHESES, box_inversions, main, summarise
from frontal3d.models.cuboid import box_corners, near_edge_midpoint, project_box_xyxy

INTR = CameraIntrinsics(fx=720.0, fy=720.0, cx=620.0, cy=180.0, width_px=1240, height_px=375)


def _synthetic(n: int = 30) -> pd.DataFrame:
    rng = np.random.default_rng(5)
    rows = []
    for i in range(n):
        hwl = rng.uniform([1.4, 1.6, 3.6], [2.2, 2.0, 5.2])
        xyz = np.array([rng.uniform(-6, 6), 1.6, rng.uniform(8, 45)])
        ry = rng.uniform(-np.pi, np.pi)
        c = box_corners(hwl, xyz, ry)
        x1, y1, x2, y2 = project_box_xyxy(c, INTR.fx, INTR.fy, INTR.cx, INTR.cy)
        near = near_edge_midpoint(c[:4])
        rows.append({"frame": i, "track_id": i, "type": "Car", "height_m": hwl[0], "width_m": hwl[1],
                     "length_m": hwl[2], "rotation_y": ry, "y_center_m": 1.6, "x_near_m": near[0],
                     "z_near_m": near[2], "box2d_x1_px": x1, "box2d_y1_px": y1, "box2d_x2_px": x2,
                     "box2d_y2_px": y2})
    return pd.DataFrame(rows)


def test_true_cuboid_inversion_is_exact_on_projected_cuboids():
    inv = box_inversions(_synthetic(), INTR)
    t = inv[inv["hypothesis"] == "cuboid_true"]
    assert np.isfinite(t["z_from_height_m"]).all()
    assert np.allclose(t["z_from_height_m"], t["z_near_m"], rtol=1e-5)
    assert np.allclose(t["x_from_height_m"], t["x_near_m"], atol=1e-4)
    assert np.allclose(t["x_given_depth_m"], t["x_near_m"], atol=1e-4)
    s = summarise(inv)
    assert set(s["hypothesis"]) == set(HYPOTHESES)
    over = s[s["range_m"] == "overall"].set_index("hypothesis")
    assert over.loc["cuboid_true", "long_abs_rel"] < 1e-5
    # Random yaws: the flat model's columns are far off.
    assert over.loc["flat", "lat_mae_given_depth_m"] > 0.1


@pytest.mark.slow  # about 7 s
def test_kitti_box_inversions(kitti_dir):
    """The figures of docs/evaluation.md §5 (floors and ceilings measured on KITTI 0000)."""
    from frontal3d.eval.truth import kitti_scored_mask as scored_mask
    from frontal3d.io.kitti import KittiSequence, ground_truth

    seq = KittiSequence.open(kitti_dir, camera=3)
    gt = ground_truth(seq)
    s = summarise(box_inversions(gt[scored_mask(gt)], seq.intrinsics))
    over = s[s["range_m"] == "overall"].set_index("hypothesis")
    assert (over["n"] == 262).all() and (over["n_failed"] == 0).all()
    # The label box is the projected cuboid: with the true yaw and size it gives the near edge.
    assert over.loc["cuboid_true", "long_abs_rel"] < 0.012
    assert over.loc["cuboid_true", "lat_mae_m"] < 0.05
    # The bottom-centre column cannot give the lateral offset to 0.3 m even with the true depth;
    # with the true yaw (and only prior sizes) it can.
    assert over.loc["flat", "lat_mae_given_depth_m"] == pytest.approx(0.506, abs=0.01)
    assert over.loc["cuboid_prior_true_yaw", "lat_mae_given_depth_m"] < 0.06
    assert over.loc["cuboid_prior_true_yaw", "lat_mae_m"] < 0.25
    # With class-prior sizes, the box height alone gives depth to about 4 % per frame, whatever the yaw.
    for hyp in ("flat", "cuboid_prior_aligned", "cuboid_prior_true_yaw"):
        assert 0.03 < over.loc[hyp, "long_abs_rel"] < 0.05, hyp


def test_main_usage_and_errors(tmp_path, capsys):
    assert main([]) == 2
    assert main(["--help"]) == 0
    assert main([str(tmp_path / "missing")]) == 2
    assert "error:" in capsys.readouterr().out
    assert main([str(tmp_path), "x"]) == 2 and "CAMERA" in capsys.readouterr().out
    assert main([str(tmp_path), "--bogus"]) == 2 and "usage" in capsys.readouterr().out


def _drive_past(n: int = 25) -> np.ndarray:
    """Camera poses (camera -> world) of a car driving 8 m/s along z and turning slowly."""
    T = np.tile(np.eye(4), (n, 1, 1))
    for k in range(n):
        yaw = 0.01 * k
        c, s = np.cos(yaw), np.sin(yaw)
        T[k, :3, :3] = [[c, 0, s], [0, 1, 0], [-s, 0, c]]
        T[k, :3, 3] = [0.3 * np.sin(0.2 * k), 0.0, 0.8 * k]
    return T


def _boxes_of(cub_hwl, xyz, ry, T):
    from frontal3d.eval.ceiling import _to_cameras

    c = box_corners(cub_hwl, xyz, ry)
    return project_box_xyxy(_to_cameras(c, T), INTR.fx, INTR.fy, INTR.cx, INTR.cy)


def test_static_cuboid_fit_recovers_a_parked_car():
    from frontal3d.eval.ceiling import fit_static_cuboid

    T = _drive_past()
    hwl, xyz, ry = (1.45, 1.8, 4.6), (3.5, 1.65, 45.0), -np.pi / 2 + 0.5  # 29° off the road
    boxes = _boxes_of(hwl, xyz, ry, T)
    assert np.isfinite(boxes).all()
    fit = fit_static_cuboid(boxes, T, INTR, (1.52, 1.75, 4.3))
    assert fit.rms_px < 0.2 and fit.n_frames == len(T)
    # A MAP fit: the size prior (10 %) pulls the 4.6 m length towards 4.3 m, and the yaw with it.
    assert abs((fit.yaw_rad - ry + np.pi / 2) % np.pi - np.pi / 2) < np.radians(4)  # yaw, modulo 180°
    assert fit.x_m == pytest.approx(3.5, abs=0.15) and fit.z_m == pytest.approx(45.0, rel=0.02)
    assert np.allclose(fit.hwl_m, hwl, rtol=0.06)
    # Noise of 1 px on every edge: still within a few degrees and centimetres of lateral offset.
    rng = np.random.default_rng(1)
    noisy = fit_static_cuboid(boxes + rng.normal(0, 1.0, boxes.shape), T, INTR, (1.52, 1.75, 4.3))
    assert 0.5 < noisy.rms_px < 1.5
    assert abs((noisy.yaw_rad - ry + np.pi / 2) % np.pi - np.pi / 2) < np.radians(8)
    assert noisy.x_m == pytest.approx(3.5, abs=0.3)


def test_static_cuboid_fit_flags_a_moving_car():
    from frontal3d.eval.ceiling import fit_static_cuboid

    T = _drive_past()
    # Drives away at 5 m/s, drifting sideways.
    boxes = np.stack([_boxes_of((1.5, 1.8, 4.5), (0.5 + 0.05 * k, 1.65, 20.0 + 0.5 * k), -np.pi / 2,
                                T[k:k + 1])[0] for k in range(len(T))])
    fit = fit_static_cuboid(boxes, T, INTR, (1.52, 1.75, 4.3))
    assert fit.rms_px > 3.0


def test_multiview_on_kitti_parked_cars(kitti_dir):
    """docs/evaluation.md §5: the whole-track static fit of KITTI 0000's parked cars."""
    from frontal3d.egomotion import kitti_camera_poses
    from frontal3d.eval.ceiling import STATIC_MAX_RMS_PX, _multiview_summary, multiview_inversions
    from frontal3d.eval.truth import kitti_scored_mask as scored_mask
    from frontal3d.io.kitti import KittiSequence, ground_truth

    seq = KittiSequence.open(kitti_dir, camera=3)
    gt = ground_truth(seq)
    mv = multiview_inversions(gt[scored_mask(gt)], seq.intrinsics, kitti_camera_poses(seq))
    rms = mv.groupby("track_id")["rms_px"].last()
    assert rms[0] > 20 and (rms.drop(0) < STATIC_MAX_RMS_PX).all()  # the van moves, the others are parked
    s = _multiview_summary(mv, STATIC_MAX_RMS_PX).set_index("range_m")
    # measured: lateral 0.08 / 0.13 / 0.19 / 0.22 m, depth 3.9 / 3.5 / 4.4 / 4.1 % (139 rows)
    assert s.loc["overall", "n"] == 139
    assert (s.loc[["0-10", "10-20", "20-30"], "lat_mae_m"] < 0.25).all()
    assert s.loc["overall", "lat_mae_m"] < 0.18 and s.loc["overall", "long_abs_rel"] < 0.045
