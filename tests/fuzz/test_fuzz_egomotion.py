"""Fuzz the ego-motion readers: pose file, oxts file, twist CSV (egomotion.py)."""

from __future__ import annotations

import re

import numpy as np
import pytest
from fuzzlib import FUZZ, any_input, outcome, write
from hypothesis import given
from samples import OXTS, POSES, TWIST_CSV

from frontal3d.egomotion import (
    OXTS_FIELDS,
    EgoMotion,
    from_oxts,
    from_poses,
    read_oxts_file,
    read_pose_file,
    read_twist_csv,
)
from frontal3d.errors import InputDataError


def _check_ego(ego: EgoMotion) -> None:
    assert np.isfinite(ego.t_s).all() and np.all(np.diff(ego.t_s) > 0)
    assert np.isfinite(ego.v_cam_mps).all() and np.isfinite(ego.omega_cam_radps).all()
    assert ego.v_cam_mps.shape == ego.omega_cam_radps.shape == (len(ego), 3)


@FUZZ
@given(data=any_input(POSES))
def test_read_pose_file_any_input(tmp_path, data):
    T = outcome("egomotion.read_pose_file", read_pose_file, write(tmp_path, data))
    if T is None:
        return
    assert T.ndim == 3 and T.shape[1:] == (4, 4) and T.shape[0] >= 1
    np.testing.assert_array_equal(T[:, 3], np.broadcast_to([0.0, 0.0, 0.0, 1.0], (T.shape[0], 4)))
    # the reader's output goes on to from_poses: a twist or the project's own error, both ways
    t = 0.1 * np.arange(T.shape[0])
    for on_bad in ("raise", "interpolate"):
        ego = outcome("egomotion.from_poses(file)", from_poses, T, t, on_bad=on_bad)
        if ego is not None:
            _check_ego(ego)


@FUZZ
@given(data=any_input(OXTS))
def test_read_oxts_file_any_input(tmp_path, data):
    rec = outcome("egomotion.read_oxts_file", read_oxts_file, write(tmp_path, data))
    if rec is None:
        return
    assert len(rec) >= 1
    assert all(getattr(rec, f).shape == (len(rec),) for f in OXTS_FIELDS)
    t = 0.1 * np.arange(len(rec))
    for axes in ("level", "body"):
        ego = outcome("egomotion.from_oxts(file)", from_oxts, rec, t, np.eye(4), axes=axes,
                      on_bad="interpolate")  # fmt: skip
        if ego is not None:
            _check_ego(ego)


@FUZZ
@given(data=any_input(TWIST_CSV, sep=","))
def test_read_twist_csv_any_input(tmp_path, data):
    p = write(tmp_path, data, "twist.csv")
    for on_bad in ("raise", "interpolate"):
        ego = outcome("egomotion.read_twist_csv", read_twist_csv, p, on_bad=on_bad)
        if ego is not None:
            _check_ego(ego)


# ------------------------------------------------------------ the bugs found, fixed (regressions)
@pytest.mark.parametrize("reader", [read_pose_file, read_oxts_file])
def test_binary_file_is_an_input_error(tmp_path, reader):
    """Was UnicodeDecodeError."""
    with pytest.raises(InputDataError, match="is not UTF-8 text"):
        reader(write(tmp_path, b"\xff\xfe1 2 3"))


@pytest.mark.parametrize("token", ["nan", "inf", "-inf", "1e300"])
def test_oxts_integer_field_not_an_integer_is_an_input_error(tmp_path, token):
    """NaN was ValueError, inf OverflowError; 1e300 became an undefined int64."""
    toks = OXTS.split()
    toks[25] = token  # navstat
    shown = re.escape(str(float(token)))
    with pytest.raises(InputDataError, match=rf"field 'navstat': expected an integer, got {shown}"):
        read_oxts_file(write(tmp_path, " ".join(toks).encode()))
