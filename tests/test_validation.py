"""Tests of validation.py: ``as_array``, the one shape-validation helper."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from frontal3d.errors import ShapeError
from frontal3d.validation import as_array


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(0)


def test_converts_and_does_not_copy_when_not_needed(rng):
    a = rng.normal(size=(2, 3))
    out = as_array(a, name="a", shape=(2, 3))
    assert out is a  # no conversion needed: the same array, not mutated
    out_list = as_array([[1, 2, 3]], name="a", shape=(1, 3))
    assert out_list.dtype == np.float64 and out_list.shape == (1, 3)
    assert as_array([1, 2], name="i", dtype=np.int64).dtype == np.int64


@pytest.mark.parametrize("batch", [(), (1,), (5,), (2, 3)])
def test_leading_ellipsis_admits_any_batch(rng, batch):
    assert as_array(rng.normal(size=batch + (3,)), name="x", shape=("...", 3)).shape == batch + (3,)
    P = as_array(rng.normal(size=batch + (3, 3)), name="P", shape=("...", "n", "n"))
    assert P.shape == batch + (3, 3)


def test_ellipsis_still_checks_the_core_shape():
    with pytest.raises(ShapeError, match=r"x: expected shape \(\.\.\., 3\), got shape \(4, 2\)"):
        as_array(np.zeros((4, 2)), name="x", shape=("...", 3))
    with pytest.raises(ShapeError, match=r"P: expected shape \(\.\.\., 3, 3\), got shape \(3,\)"):
        as_array(np.zeros(3), name="P", shape=("...", 3, 3))


def test_without_ellipsis_the_rank_must_match():
    with pytest.raises(ShapeError, match=r"A: expected shape \(2, 2\), got shape \(1, 2, 2\)"):
        as_array(np.zeros((1, 2, 2)), name="A", shape=(2, 2))


def test_named_dimensions_must_agree():
    assert as_array(np.zeros((4, 4)), name="A", shape=("n", "n")).shape == (4, 4)
    with pytest.raises(ShapeError, match=r"A: expected shape \(n, n\), got shape \(4, 3\)"):
        as_array(np.zeros((4, 3)), name="A", shape=("n", "n"))
    assert as_array(np.zeros((4, 3)), name="B", shape=("n", "m")).shape == (4, 3)  # different names


def test_none_admits_any_length():
    assert as_array(np.zeros((2, 7)), name="B", shape=(2, None)).shape == (2, 7)


def test_message_quotes_the_values():
    with pytest.raises(ShapeError, match=r"got shape \(2,\), values \[1\.5, 2\.5\]"):
        as_array([1.5, 2.5], name="v", shape=(3,))
    with pytest.raises(ShapeError, match=r"values \[0\., 1\., 2\., 3\., 4\., 5\.\]\.\.\."):
        as_array(np.arange(10.0), name="v", shape=(3,))


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_values_are_rejected_unless_allowed(bad):
    value = [0.0, 1.0, bad]
    msg = rf"y: expected finite values, got non-finite .*\[ +0\., +1\., +{bad}\]"
    with pytest.raises(ShapeError, match=msg):
        as_array(value, name="y", shape=(3,))
    out = as_array(value, name="y", shape=(3,), finite=False)
    assert np.isnan(out[2]) if np.isnan(bad) else out[2] == bad


def test_unconvertible_value_raises_shape_error():
    with pytest.raises(ShapeError, match=r"x: cannot convert 'abc' to a float64 array"):
        as_array("abc", name="x")
    with pytest.raises(ShapeError, match=r"x: cannot convert \[\[1, 2\], \[3\]\] to a float64 array"):
        as_array([[1, 2], [3]], name="x")
    with pytest.raises(ValueError, match="cannot convert"):  # ShapeError is a ValueError
        as_array(object(), name="x")


@given(st.lists(st.integers(1, 4), min_size=0, max_size=3), st.integers(1, 4))
def test_batch_shapes_round_trip(batch, n):
    arr = np.zeros(tuple(batch) + (n, n))
    assert as_array(arr, name="P", shape=("...", n, n)).shape == tuple(batch) + (n, n)
