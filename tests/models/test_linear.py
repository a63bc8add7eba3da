"""Tests of models/linear.py: the LTI reference model."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from frontal3d.errors import ShapeError
from frontal3d.models.linear import LinearModel
from frontal3d.models.protocol import SDCModel


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(3)


@pytest.fixture
def model(rng) -> LinearModel:
    return LinearModel(rng.normal(size=(4, 4)), rng.normal(size=(4, 2)), rng.normal(size=(2, 4)),
                       rng.normal(size=(2, 2)), dt_s=0.1)


def test_is_an_sdc_model(model):
    assert isinstance(model, SDCModel)
    assert (model.n_x, model.n_u, model.n_y, model.dt_s) == (4, 2, 2, 0.1)


def test_construction_does_not_touch_caller_arrays(rng):
    A, B, C, D = rng.normal(size=(3, 3)), rng.normal(size=(3, 1)), rng.normal(size=(2, 3)), np.zeros((2, 1))
    m = LinearModel(A, B, C, D)
    assert A.flags.writeable and B.flags.writeable  # the caller keeps writeable arrays ...
    A[0, 0] += 1.0
    assert m.A_[0, 0] != A[0, 0]  # ... and the model keeps its own frozen copy
    assert not m.A_.flags.writeable
    with pytest.raises(ValueError, match="read-only"):
        m.B_[0, 0] = 1.0


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        (dict(A_=np.ones((2, 3))), r"A: expected shape \(n, n\), got shape \(2, 3\)"),
        (dict(B_=np.ones((3, 1))), r"B: expected shape \(2, None\), got shape \(3, 1\)"),
        (dict(C_=np.ones((1, 3))), r"C: expected shape \(None, 2\), got shape \(1, 3\)"),
        (dict(D_=np.ones((1, 2))), r"D: expected shape \(1, 1\), got shape \(1, 2\)"),
        (dict(A_=[[1.0, np.nan], [0.0, 1.0]]), r"A: expected finite values, got non-finite .*\[ 1\., nan"),
    ],
)
def test_bad_matrices_raise(kwargs, message):
    good = dict(A_=np.eye(2), B_=np.ones((2, 1)), C_=np.ones((1, 2)), D_=np.zeros((1, 1)))
    with pytest.raises(ShapeError, match=message):
        LinearModel(**{**good, **kwargs})


@pytest.mark.parametrize("batch", [(), (1,), (5,), (2, 3)])
def test_shapes_and_values_over_batch(model, rng, batch):
    x, u = rng.normal(size=batch + (4,)), rng.normal(size=batch + (2,))
    assert model.A(x, u).shape == batch + (4, 4)
    assert model.B(x, u).shape == batch + (4, 2)
    assert model.C(x, u).shape == batch + (2, 4)
    assert model.D(x, u).shape == batch + (2, 2)
    x_next, y = model.step(x, u), model.measure(x, u)
    assert x_next.shape == batch + (4,) and y.shape == batch + (2,)
    for idx in np.ndindex(*batch):
        np.testing.assert_allclose(x_next[idx], model.A_ @ x[idx] + model.B_ @ u[idx], rtol=1e-14, atol=1e-14)
        np.testing.assert_allclose(y[idx], model.C_ @ x[idx] + model.D_ @ u[idx], rtol=1e-14, atol=1e-14)


def test_matrices_broadcast_state_against_input(model, rng):
    assert model.A(rng.normal(size=4), rng.normal(size=(5, 2))).shape == (5, 4, 4)
    assert model.step(rng.normal(size=(5, 4)), rng.normal(size=2)).shape == (5, 4)


finite = st.floats(-10, 10, allow_nan=False)


_rng = np.random.default_rng(4)
HYP_MODEL = LinearModel(_rng.normal(size=(4, 4)), _rng.normal(size=(4, 2)), _rng.normal(size=(2, 4)),
                        _rng.normal(size=(2, 2)))


@settings(max_examples=50, deadline=None)
@given(x=arrays(np.float64, 4, elements=finite), u=arrays(np.float64, 2, elements=finite))
def test_jacobians_match_central_differences(x, u):
    model = HYP_MODEL
    h = 1e-5

    def central(f):
        return np.stack([(f(x + h * e, u) - f(x - h * e, u)) / (2 * h) for e in np.eye(4)], axis=-1)

    J_step, J_meas = central(model.step), central(model.measure)
    np.testing.assert_allclose(model.step_jacobian(x, u), J_step, rtol=1e-7, atol=1e-7)
    np.testing.assert_allclose(model.measure_jacobian(x, u), J_meas, rtol=1e-7, atol=1e-7)
