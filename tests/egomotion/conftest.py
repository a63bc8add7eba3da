"""Fixtures shared by the tests of frontal3d.egomotion."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest


@pytest.fixture()
def rng() -> np.random.Generator:
    return np.random.default_rng(7)


@pytest.fixture(scope="module")
def oxts_path(kitti_dir: Path) -> Path:
    return next(kitti_dir.glob("raw_*_meta/*/oxts/data/0000000000.txt"))

