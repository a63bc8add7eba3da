"""A KITTI sequence folder through one camera (frontal3d.io.kitti.sequence)."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from frontal3d.camera import CameraIntrinsics
from frontal3d.errors import InputDataError
from frontal3d.io.kitti import KittiSequence, ground_truth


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


def test_gt_objects_frame(seq: KittiSequence) -> None:
    g0 = seq.gt_objects(0)
    assert g0["track_id"].tolist() == [0]
    assert g0["z_center_m"].iloc[0] == pytest.approx(13.410495 + seq.calib.translation_m(3)[2])
    with pytest.raises(InputDataError, match=r"frame: expected 0..153, got 154"):
        seq.gt_objects(154)

