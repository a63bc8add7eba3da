"""Fixtures shared by the tests of frontal3d.io.kitti: the sequence 0000 read in its parts."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest

from frontal3d.io.kitti import KittiSequence, TrackingCalib, ground_truth, read_labels, read_tracking_calib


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

