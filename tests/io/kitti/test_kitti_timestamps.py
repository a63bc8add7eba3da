"""KITTI raw timestamps (frontal3d.io.kitti.timestamps)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from frontal3d.errors import InputDataError
from frontal3d.io.kitti import KittiSequence, read_timestamps, read_timestamps_ns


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

