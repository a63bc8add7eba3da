"""The synthetic haze: I = J t + A (1 - t), its transmission maps and its inverse."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from frontal3d.errors import InputDataError, ShapeError
from frontal3d.sim.haze import add_haze, remove_haze, rising_transmission, uniform_transmission


@pytest.fixture
def clear(rng) -> np.ndarray:
    """A random clear frame (the ``rng`` fixture of tests/sim/conftest.py is seeded)."""
    return rng.integers(0, 256, size=(40, 60, 3), dtype=np.uint8)


def test_t_one_is_the_identity(clear):
    assert np.array_equal(add_haze(clear, 1.0), clear)
    assert np.array_equal(add_haze(clear, uniform_transmission(clear.shape, 1.0), airlight=30), clear)


def test_known_value_and_input_untouched(clear):
    before = clear.copy()
    out = add_haze(clear, 0.4, airlight=200)
    assert np.array_equal(clear, before)
    expected = np.clip(np.rint(clear * 0.4 + 200 * 0.6), 0, 255)
    assert np.array_equal(out, expected.astype(np.uint8))
    assert out.min() >= 120 and out.max() <= 222  # [A (1 - t), A (1 - t) + 255 t]


@settings(max_examples=40, deadline=None)
@given(t=st.floats(0.2, 1.0), airlight=st.floats(0.0, 255.0), seed=st.integers(0, 2**31))
def test_round_trip_with_known_t_and_a(t, airlight, seed):
    """The rounding of I (<= 0.5 grey) is magnified by 1/t, plus 0.5 for rounding J."""
    img = np.random.default_rng(seed).integers(0, 256, size=(12, 16, 3), dtype=np.uint8)
    back = remove_haze(add_haze(img, t, airlight=airlight), t, airlight=airlight)
    err = np.abs(back.astype(int) - img.astype(int))
    assert err.max() <= 0.5 / t + 0.5 + 1e-9


def test_round_trip_with_the_rising_map(clear):
    t = rising_transmission(clear.shape, horizon_row_px=12.0)
    back = remove_haze(add_haze(clear, t), t)
    err = np.abs(back.astype(int) - clear.astype(int))
    assert np.all(err <= 0.5 / t[:, :, None] + 0.5)
    assert err[-1].max() <= 1  # t = 0.6 at the bottom: 0.5 / 0.6 + 0.5 < 2


def test_rising_map_values():
    t = rising_transmission((187, 621), horizon_row_px=86.4, t_horizon=0.2, t_bottom=0.6)
    assert t.shape == (187, 621)
    assert np.all(t[:87] == 0.2)  # on and above the horizon row
    assert t[-1, 0] == pytest.approx(0.6)
    col = t[:, 0]
    assert np.all(np.diff(col) >= 0) and np.all(t == col[:, None])
    mid = 86.4 + 0.5 * (186 - 86.4)
    assert np.interp(mid, np.arange(187), col) == pytest.approx(0.4, abs=1e-9)


@pytest.mark.parametrize(
    ("call", "error", "match"),
    [
        (lambda img: add_haze(img, 0.0), InputDataError, r"transmission: expected values in \(0, 1\]"),
        (lambda img: add_haze(img, 1.2), InputDataError, "transmission"),
        (lambda img: add_haze(img, 0.5, airlight=300), InputDataError, "airlight"),
        (lambda img: add_haze(img, np.ones((3, 3))), ShapeError, "transmission: expected a scalar or shape"),
        (lambda img: add_haze(img[:, :, 0], 0.5), ShapeError, "uint8 BGR image"),
        (lambda img: uniform_transmission(img.shape, 0), InputDataError, r"t: expected a transmission"),
        (lambda img: rising_transmission(img.shape, horizon_row_px=39), InputDataError, "horizon_row_px"),
        (lambda img: rising_transmission(img.shape, horizon_row_px=5, t_bottom=2), InputDataError,
         "t_bottom"),
    ],
)
def test_bad_input_is_one_clear_error(clear, call, error, match):
    with pytest.raises(error, match=match):
        call(clear)
