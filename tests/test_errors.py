"""Tests of errors.py: the exception family and its standard-exception parents."""

from __future__ import annotations

import pytest

from frontal3d import errors
from frontal3d.errors import (
    CalibrationError,
    DependencyError,
    DesignError,
    Frontal3dError,
    InputDataError,
    NumericalError,
    ShapeError,
)


@pytest.mark.parametrize(
    ("cls", "std"),
    [
        (ShapeError, ValueError),
        (InputDataError, ValueError),
        (CalibrationError, ValueError),
        (DesignError, ValueError),
        (NumericalError, RuntimeError),
        (DependencyError, RuntimeError),
    ],
)
def test_each_error_is_a_frontal3d_error_and_its_standard_parent(cls, std):
    assert issubclass(cls, Frontal3dError) and issubclass(cls, std)
    with pytest.raises(std, match="the message"):
        raise cls("the message")
    with pytest.raises(Frontal3dError, match="the message"):
        raise cls("the message")


def test_value_and_runtime_errors_are_disjoint():
    assert not issubclass(NumericalError, ValueError)
    assert not issubclass(ShapeError, RuntimeError)


def test_all_lists_every_exception_class():
    exported = {getattr(errors, name) for name in errors.__all__}
    defined = {v for v in vars(errors).values() if isinstance(v, type) and issubclass(v, Exception)}
    assert exported == defined
