"""Tests of filters/uio_design.py: the general constant-matrix UIO design (poles, design_uio, uio_update)."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.typing import NDArray

from frontal3d.errors import DesignError, ShapeError
from frontal3d.filters.uio import D_Q1Q2
from frontal3d.filters.uio_design import design_uio, discrete_poles, uio_update

C_SFM = np.eye(2, 3)
E1, E2, E3 = np.eye(3)


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20240612)


def sorted_eig(N: NDArray) -> NDArray:
    return np.sort_complex(np.linalg.eigvals(N).astype(complex))


def random_poles(rng: np.random.Generator, n: int) -> NDArray:
    """Distinct real discrete poles in (-0.9, 0.9), well separated."""
    while True:
        p = rng.uniform(-0.9, 0.9, size=n)
        if np.min(np.diff(np.sort(p))) > 0.05:
            return p


# -------------------------------------------------------------------------------------------------
# discrete_poles
# -------------------------------------------------------------------------------------------------
def test_discrete_poles_maps_by_exp_and_rejects_unstable() -> None:
    p = discrete_poles([-20.0, -4.0 + 3.0j, -4.0 - 3.0j], 1e-3)
    np.testing.assert_allclose(p, np.exp(np.array([-20.0, -4.0 + 3.0j, -4.0 - 3.0j]) * 1e-3), rtol=1e-15)
    assert np.all(np.abs(p) < 1)
    assert discrete_poles([-1.0, -2.0], 0.1).dtype == np.float64
    with pytest.raises(DesignError, match="negative real parts"):
        discrete_poles([-1.0, 0.5], 1e-3)
    with pytest.raises(DesignError, match="positive sample period"):
        discrete_poles([-1.0], 0.0)


# -------------------------------------------------------------------------------------------------
# design_uio: general constant-matrix design
# -------------------------------------------------------------------------------------------------
@pytest.mark.parametrize(("n", "p", "q"), [(3, 2, 1), (4, 2, 1), (5, 3, 2)])
def test_design_uio_md_zero_and_requested_poles(rng, n, p, q) -> None:
    A = rng.normal(size=(n, n))
    C = rng.normal(size=(p, n))
    D = rng.normal(size=(n, q))
    poles = random_poles(rng, n)
    d = design_uio(A, C, D, poles)
    np.testing.assert_allclose(d.M @ D, 0.0, atol=1e-12)
    np.testing.assert_allclose(d.M, np.eye(n) + d.E @ C, atol=1e-15)
    np.testing.assert_allclose(d.N, d.M @ A - d.K @ C, atol=1e-12)
    np.testing.assert_allclose(sorted_eig(d.N), np.sort_complex(poles.astype(complex)), atol=1e-8)
    assert np.max(np.abs(np.linalg.eigvals(d.N))) < 1
    # the identity behind e(k+1) = N e(k): M A - L C = N M
    np.testing.assert_allclose(d.M @ A - d.L @ C, d.N @ d.M, atol=1e-10)


def test_design_uio_complex_pair(rng) -> None:
    A = rng.normal(size=(4, 4))
    C = rng.normal(size=(2, 4))
    poles = np.array([0.5 + 0.3j, 0.5 - 0.3j, -0.2, 0.1])
    d = design_uio(A, C, rng.normal(size=4), poles)
    assert d.K.dtype == np.float64
    np.testing.assert_allclose(sorted_eig(d.N), np.sort_complex(poles), atol=1e-8)


def test_design_uio_rank_condition_violated() -> None:
    # the unknown input moves the unmeasured depth only: C D = 0, rank 0 != rank(D) = 1
    with pytest.raises(DesignError, match=r"rank\(C D\) = 0 but rank\(D\) = 1"):
        design_uio(np.eye(3), C_SFM, E3, [0.1, 0.2, 0.3])
    # two unknown inputs seen through one output
    with pytest.raises(DesignError, match=r"rank\(C D\) = 1 but rank\(D\) = 2"):
        design_uio(np.eye(3), np.array([[1.0, 0.0, 0.0]]), np.eye(3)[:, :2], [0.1, 0.2, 0.3])


@pytest.mark.parametrize(("a33", "verdict"), [(1.01, "not detectable"), (0.5, "detectable")])
def test_design_uio_unobservable_pair(a33, verdict) -> None:
    # both measured channels cancelled: the third state is invisible to (M A, C)
    A = np.array([[1.0, 0.0, 0.3], [0.0, 1.0, 0.4], [0.0, 0.0, a33]])
    match = rf"not observable: unobservable mode\(s\) {a33:g}.*; the pair is {verdict}"
    with pytest.raises(DesignError, match=match):
        design_uio(A, C_SFM, D_Q1Q2, [0.1, 0.2, 0.3])


def test_design_uio_bad_poles_and_shapes() -> None:
    A = np.array([[1.0, 0.0, 0.3], [0.0, 1.0, 0.4], [0.0, 0.0, 1.0]])
    with pytest.raises(DesignError, match="inside the unit circle"):
        design_uio(A, C_SFM, E1, [0.1, 0.2, 1.5])
    with pytest.raises(DesignError, match="expected 3 poles"):
        design_uio(A, C_SFM, E1, [0.1, 0.2])
    with pytest.raises(DesignError, match="place_poles cannot place"):
        design_uio(A, C_SFM, E1, [0.2, 0.2, 0.2])  # multiplicity 3 > rank(C) = 2
    with pytest.raises(ShapeError, match="C: expected shape"):
        design_uio(A, np.eye(2, 4), E1, [0.1, 0.2, 0.3])


def test_uio_update_error_identity_lti(rng) -> None:
    """e = M x − z = x − x̂ obeys e(k+1) = N e(k) to 1e-12 whatever the unknown input d(k) is."""
    n, p, q, m = 5, 3, 2, 2
    A = rng.normal(size=(n, n))
    A *= 0.95 / np.max(np.abs(np.linalg.eigvals(A)))
    B, C, D = rng.normal(size=(n, m)), rng.normal(size=(p, n)), rng.normal(size=(n, q))
    des = design_uio(A, C, D, random_poles(rng, n))
    x, z = rng.normal(size=n), rng.normal(size=n)
    max_dev = 0.0
    for _ in range(60):
        u, d = rng.normal(size=m), 5.0 * rng.normal(size=q)
        y = C @ x
        res = uio_update(des, z, y, B @ u)
        e = des.M @ x - z
        np.testing.assert_allclose(x - res.x_hat, e, atol=1e-12)
        x = A @ x + B @ u + D @ d
        max_dev = max(max_dev, np.max(np.abs((des.M @ x - res.z) - des.N @ e)))
        z = res.z
    assert max_dev < 1e-12
