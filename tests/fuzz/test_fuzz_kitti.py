"""Fuzz the KITTI readers: labels, tracking calibration, timestamps (io/kitti.py, io/video.py)."""

from __future__ import annotations

import numpy as np
import pytest
from fuzzlib import FUZZ, any_input, outcome, write
from hypothesis import given
from samples import LABELS, TIMES_SECONDS, TIMESTAMPS, TRACKING_CALIB

from frontal3d.errors import CalibrationError, InputDataError
from frontal3d.io.kitti import (
    LABEL_COLUMNS,
    read_labels,
    read_timestamps,
    read_timestamps_ns,
    read_tracking_calib,
)
from frontal3d.io.video import read_timestamps_file


@FUZZ
@given(data=any_input(LABELS))
def test_read_labels_any_input(tmp_path, data):
    df = outcome("kitti.read_labels", read_labels, write(tmp_path, data))
    if df is not None:
        assert tuple(df.columns) == LABEL_COLUMNS
        for col in ("frame", "track_id", "occluded"):
            assert df[col].dtype == np.int64
        numeric = [c for c in LABEL_COLUMNS if c not in ("frame", "track_id", "occluded", "type")]
        assert np.isfinite(df[numeric].to_numpy(float)).all()


@FUZZ
@given(data=any_input(TRACKING_CALIB))
def test_read_tracking_calib_any_input(tmp_path, data):
    calib = outcome("kitti.read_tracking_calib", read_tracking_calib, write(tmp_path, data))
    if calib is not None:  # a valid calibration is usable: every derived quantity is defined
        for c in range(4):
            intr = outcome("kitti.TrackingCalib.intrinsics", calib.intrinsics, c, scale=0.5)
            assert intr is None or (intr.fx > 0 and intr.fy > 0)
            t = calib.translation_m(c)
            assert t.shape == (3,)
            assert calib.projection(c, 0.5).shape == (3, 4)
        assert calib.T_cam_imu(3).shape == (4, 4)


@FUZZ
@given(data=any_input(TIMESTAMPS))
def test_read_timestamps_any_input(tmp_path, data):
    p = write(tmp_path, data)
    t = outcome("kitti.read_timestamps", read_timestamps, p)
    if t is not None:
        assert t.dtype == np.float64 and t[0] == 0.0
        assert np.isfinite(t).all() and np.all(np.diff(t) > 0)
    ns = outcome("kitti.read_timestamps_ns", read_timestamps_ns, p)
    if ns is not None:
        assert ns.dtype == np.int64 and ns.size >= 1
    loose = outcome("kitti.read_timestamps", read_timestamps, p, require_increasing=False)
    if loose is not None:
        assert np.isfinite(loose).all() and loose[0] == 0.0


@FUZZ
@given(data=any_input(TIMESTAMPS) | any_input(TIMES_SECONDS))
def test_read_timestamps_file_any_input(tmp_path, data):
    t = outcome("video.read_timestamps_file", read_timestamps_file, write(tmp_path, data))
    if t is not None:
        assert t.ndim == 1 and t.size >= 1 and t[0] == 0.0
        assert np.isfinite(t).all() and np.all(np.diff(t) > 0)


# ------------------------------------------------------------ the bugs found, fixed (regressions)
def _calib_with(key: str, values: str) -> bytes:
    lines = [ln if not ln.startswith(key + ":") else f"{key}: {values}" for ln in TRACKING_CALIB.splitlines()]
    return ("\n".join(lines) + "\n").encode()


@pytest.mark.parametrize(
    ("reader", "error"),
    [(read_labels, InputDataError), (read_tracking_calib, CalibrationError),
     (read_timestamps, InputDataError), (read_timestamps_file, InputDataError)],
)  # fmt: skip
def test_binary_file_is_the_projects_error(tmp_path, reader, error):
    """Was UnicodeDecodeError."""
    with pytest.raises(error, match=r"is not UTF-8 text \(byte 0x80 at offset 3\)"):
        reader(write(tmp_path, b"0 1\x80"))


def test_label_integer_beyond_int64_is_an_input_error(tmp_path):
    """Was OverflowError (pandas' astype(int64))."""
    line = LABELS.splitlines()[2].split(" ", 1)[1]
    with pytest.raises(InputDataError, match=r":1: field 'frame': expected an integer, got '9+' \(outside"):
        read_labels(write(tmp_path, f"{'9' * 20} {line}\n".encode()))


@pytest.mark.parametrize("token", ["nan", "inf", "-inf", "1e400"])
def test_label_non_finite_number_is_an_input_error(tmp_path, token):
    """Was accepted, and only failed later as NaN boxes and distances."""
    toks = LABELS.splitlines()[2].split()
    toks[13] = token  # x
    with pytest.raises(InputDataError, match=rf"field 'x': expected a finite number, got '{token}'"):
        read_labels(write(tmp_path, (" ".join(toks) + "\n").encode()))


@pytest.mark.parametrize("stamp", ["0000-01-01 00:00:00", "1969-12-31 23:59:59", "2262-04-12 00:00:00"])
def test_timestamp_outside_int64_nanoseconds_is_an_input_error(tmp_path, stamp):
    """Year 0000 was OverflowError; times before the epoch made differences able to overflow."""
    with pytest.raises(InputDataError, match="outside 1970-01-01 .. 2262-04-11"):
        read_timestamps(write(tmp_path, f"{stamp}\n".encode()))


def test_seconds_timestamps_whose_span_overflows_are_an_input_error(tmp_path):
    """Was returned as [0, inf]."""
    with pytest.raises(InputDataError, match="finite and strictly increasing"):
        read_timestamps_file(write(tmp_path, b"-1e308\n1e308\n"))


def test_tracking_calib_with_a_singular_projection_is_a_calibration_error(tmp_path):
    """Was accepted; translation_m then raised LinAlgError (singular matrix)."""
    data = _calib_with("P3", "1 1 0 0 1 1 0 0 0 0 1 0")
    with pytest.raises(CalibrationError, match=r"P3: expected K \[I \| t\] with K = "):
        read_tracking_calib(write(tmp_path, data))
