"""The one-step-predictor Riccati update shared by the SDRE, switched SDRE and EKF filters.

All functions are pure and batched: states ``(..., n)``, covariances ``(..., n, n)``. Nothing
here knows about cameras or models; the callers evaluate the matrices.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

__all__ = ["FilterStep", "riccati_predictor_update", "symmetrize"]

#: Innovation covariances whose smallest eigenvalue is below this fraction of the largest are
#: treated as singular (about 1e4 times machine epsilon).
SINGULAR_RTOL = 1e-12


class FilterStep(NamedTuple):
    """Result of one batched filter step.

    Attributes
    ----------
    x : numpy.ndarray, shape (..., n)
        Next state estimate ``x(k+1 | k)``.
    P : numpy.ndarray, shape (..., n, n)
        Next covariance (symmetric).
    ok : numpy.ndarray of bool, shape (...)
        False where the innovation covariance was singular or non-finite, or the update produced
        non-finite numbers; there ``x`` and ``P`` are returned unchanged (not updated).
    """

    x: NDArray
    P: NDArray
    ok: NDArray


def symmetrize(P: NDArray) -> NDArray:
    """Return ``(P + Pᵀ) / 2`` over the last two axes."""
    return 0.5 * (P + np.swapaxes(P, -1, -2))


def _mv(M: NDArray, v: NDArray) -> NDArray:
    return (M @ v[..., None])[..., 0]


def _definite_mask(S: NDArray, finite: NDArray) -> NDArray:
    """True where the symmetric ``S`` is finite and numerically positive definite."""
    eye = np.eye(S.shape[-1])
    S_safe = np.where(finite[..., None, None], S, eye)
    try:
        Lc = np.linalg.cholesky(S_safe)
    except np.linalg.LinAlgError:
        ev = np.linalg.eigvalsh(S_safe)
        return finite & (ev[..., 0] > SINGULAR_RTOL * np.abs(ev[..., -1]))
    d = np.diagonal(Lc, axis1=-2, axis2=-1)
    # Cholesky succeeded; still reject numerically singular S (condition ~ (dmax/dmin)^2).
    return finite & (d.min(axis=-1) ** 2 > SINGULAR_RTOL * d.max(axis=-1) ** 2)


def riccati_predictor_update(
    x: NDArray,
    P: NDArray,
    x_pred: NDArray,
    innovation: NDArray,
    A: NDArray,
    C: NDArray,
    Q: NDArray,
    R: NDArray,
) -> FilterStep:
    """Take one step of the predictor-form Riccati filter (paper eqs 5-7).

    The recursion is::

        S  = C P Cᵀ + R
        L  = A P Cᵀ S⁻¹
        x⁺ = x_pred + L · innovation
        P⁺ = A P Aᵀ + Q − A P Cᵀ S⁻¹ C P Aᵀ

    Parameters
    ----------
    x : (..., n)
        Current estimate (returned where the step fails).
    P : (..., n, n)
        Current covariance.
    x_pred : (..., n)
        Open-loop prediction: ``A x + B u`` (SDRE) or ``f(x, u)`` (EKF).
    innovation : (..., p)
        ``y − C x − D u`` (SDRE) or ``y − h(x, u)`` (EKF).
    A : (..., n, n)
        State matrix (SDC) or state Jacobian (EKF).
    C : (..., p, n)
        Output matrix (SDC) or output Jacobian (EKF).
    Q : (..., n, n)
        Process-noise covariance.
    R : (..., p, p)
        Measurement-noise covariance.

    Returns
    -------
    FilterStep
        ``x⁺``, ``P⁺`` and the per-element ``ok`` mask. Uses linear solves, never an inverse.
    """
    CT = np.swapaxes(C, -1, -2)
    AT = np.swapaxes(A, -1, -2)
    PCT = P @ CT
    S = symmetrize(C @ PCT + R)
    K = A @ PCT  # (..., n, p)
    finite = (
        np.isfinite(S).all(axis=(-2, -1))
        & np.isfinite(K).all(axis=(-2, -1))
        & np.isfinite(x_pred).all(axis=-1)
        & np.isfinite(innovation).all(axis=-1)
    )
    ok = _definite_mask(S, finite)
    if not finite.all():
        # the failed elements are discarded below; keep inf * 0 from raising a RuntimeWarning
        innovation = np.where(finite[..., None], innovation, 0.0)
    eye = np.broadcast_to(np.eye(S.shape[-1]), S.shape)
    S_safe = np.where(ok[..., None, None], S, eye)
    # G = S⁻¹ Kᵀ, so that L = Gᵀ.
    G = np.linalg.solve(S_safe, np.swapaxes(K, -1, -2))
    x_new = x_pred + _mv(np.swapaxes(G, -1, -2), innovation)
    P_new = symmetrize(A @ P @ AT + Q - K @ G)
    ok = ok & np.isfinite(x_new).all(axis=-1) & np.isfinite(P_new).all(axis=(-2, -1))
    if not ok.all():
        x_new = np.where(ok[..., None], x_new, np.broadcast_to(x, x_new.shape))
        P_new = np.where(ok[..., None, None], P_new, np.broadcast_to(P, P_new.shape))
    return FilterStep(x_new, P_new, ok)
