"""Shared fixtures. Keep this file small: one fixture per shared resource."""

from __future__ import annotations

from pathlib import Path

import pytest

#: ../shared/data relative to the repository root (read-only KITTI test data, never copied here).
SHARED_DATA_DIR = (Path(__file__).parents[1] / ".." / "shared" / "data").resolve()


@pytest.fixture(scope="session")
def kitti_dir() -> Path:
    """The KITTI tracking sequence 0000 folder, or skip when the shared data is absent."""
    seq = SHARED_DATA_DIR / "kitti_tracking_0000"
    if not seq.is_dir():
        pytest.skip(f"KITTI test data not found at {seq}")
    return seq
