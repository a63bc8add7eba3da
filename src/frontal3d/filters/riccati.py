"""The one-step-predictor Riccati update shared by the SDRE, switched SDRE and EKF filters.

All functions are pure and batched: states ``(..., n)``, covariances ``(..., n, n)``. Nothing
here knows about cameras or models; the callers evaluate the matrices.

For one or two outputs (``p <= 2``, every model of the package) ``S G = Kᵀ`` is solved in closed
form (Cramer's rule, ``G = adj(S) Kᵀ / det S``) and the definiteness of ``S`` tested directly
(``det``, diagonal); larger ``p`` use a Cholesky test and an LU solve (``numpy.linalg``'s batched
ones, or one LAPACK call per matrix for stacks of up to :data:`SMALL_BATCH`), one solve for the gains
of both the predictor and the filtered estimate. Either way ``S⁻¹`` is never formed and
multiplied. Non-finite numbers are not screened on the way in: they reach ``x⁺`` or ``P⁺``, which
are checked once at the end.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

__all__ = ["FilterStep", "riccati_predictor_update", "riccati_update_filtered", "symmetrize", "mv",
           "cholesky_diagonal", "SMALL_BATCH"]  # fmt: skip

#: Innovation covariances whose smallest eigenvalue is below (about) this fraction of the largest
#: are treated as singular (about 1e4 times machine epsilon). For ``p = 2`` the test is
#: ``det S > SINGULAR_RTOL (trace S)²``: ``det / trace² = λmin λmax / (λmin + λmax)²`` lies between
#: ``λmin / (4 λmax)`` and ``λmin / λmax``.
SINGULAR_RTOL = 1e-12

#: Stacks of at most this many matrices are factored and solved by one LAPACK call per matrix:
#: ``numpy.linalg``'s batched wrappers cost about ten such calls of a 7x7 matrix each, whatever the
#: batch (the same LAPACK routines, ``potrf`` and ``gesv``).
SMALL_BATCH = 4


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


def _collapse(M: NDArray) -> NDArray:
    """A matrix broadcast over the whole batch (zero strides, e.g. a constant ``C``) as one 2-D matrix."""
    if M.ndim > 2 and M.size and not any(M.strides[:-2]):
        return M[(0,) * (M.ndim - 2)]
    return M


def mv(M: NDArray, v: NDArray) -> NDArray:
    """Batched matrix-vector product ``M v``: ``(..., a, b) x (..., b) -> (..., a)``.

    einsum: faster than stacked matmul for the tiny matrices of the models here.
    """
    return np.einsum("...ij,...j->...i", M, v)


def _transpose(M: NDArray) -> NDArray:
    """``Mᵀ`` over the last two axes, C-contiguous (stacked matmul is ~3x slower on a view)."""
    return np.ascontiguousarray(M.swapaxes(-1, -2))


def _every(b: NDArray) -> bool:
    """``b.all()`` for a boolean array (count_nonzero: a fraction of a reduction's per-call cost)."""
    return np.count_nonzero(b) == b.size


def _small(S: NDArray) -> bool:
    return S.dtype == np.float64 and (S.ndim == 2 or (S.ndim == 3 and S.shape[0] <= SMALL_BATCH))


def _lapack():  # noqa: ANN202
    # imported when first needed: a Monte Carlo worker steps large stacks only and keeps SciPy out
    from scipy.linalg import lapack

    return lapack


def cholesky_diagonal(S: NDArray) -> NDArray | None:
    """The diagonal of the lower Cholesky factor of every matrix of ``S (..., p, p)`` (finite).

    None when one of them is not numerically positive definite (the factorisation fails), as
    ``numpy.linalg.cholesky`` raises; the lower triangle is read. Small stacks
    (:data:`SMALL_BATCH`) are factored one matrix at a time.
    """
    if _small(S):
        flat = S.reshape(-1, *S.shape[-2:])
        d = np.empty(flat.shape[:-1])
        lapack = _lapack()
        for i in range(flat.shape[0]):
            c, info = lapack.dpotrf(flat[i], lower=1, clean=0)
            if info != 0:
                return None
            d[i] = c.diagonal()
        return d.reshape(S.shape[:-1])
    try:
        return np.diagonal(np.linalg.cholesky(S), axis1=-2, axis2=-1)
    except np.linalg.LinAlgError:
        return None


def _solve(S: NDArray, rhs: NDArray) -> NDArray:
    """``numpy.linalg.solve(S, rhs)`` for ``rhs (..., p, k)``; small stacks one ``gesv`` per matrix."""
    if not (_small(S) and rhs.dtype == np.float64):
        return np.linalg.solve(S, rhs)
    lapack = _lapack()
    shape = S.shape[:-2] + rhs.shape[-2:]
    if S.ndim == 2 and rhs.ndim == 2:
        _, _, out, info = lapack.dgesv(S, rhs)
        if info > 0:
            raise np.linalg.LinAlgError("Singular matrix")
        return out
    flat_S = S.reshape(-1, *S.shape[-2:])
    flat_b = (rhs if rhs.shape == shape else np.broadcast_to(rhs, shape)).reshape(-1, *shape[-2:])
    out = np.empty(flat_b.shape)
    for i in range(flat_S.shape[0]):
        _, _, out[i], info = lapack.dgesv(flat_S[i], flat_b[i])
        if info > 0:
            raise np.linalg.LinAlgError("Singular matrix")
    return out.reshape(shape)


def _solve_general(
    S: NDArray, Ms: tuple[NDArray, ...], innovation: NDArray
) -> tuple[NDArray, list[tuple[NDArray, NDArray]]]:
    """``p > 2``: Cholesky definiteness test, ``G = S⁻¹ Mᵀ`` by LU for every ``M`` in one solve."""
    finite = np.isfinite(S)
    if _every(finite):
        finite, S_safe = True, S
    else:
        finite = finite.all(axis=(-2, -1))
        S_safe = np.where(finite[..., None, None], S, np.eye(S.shape[-1]))
    d = cholesky_diagonal(S_safe)
    if d is None:
        ev = np.linalg.eigvalsh(S_safe)
        ok = finite & (ev[..., 0] > SINGULAR_RTOL * np.abs(ev[..., -1]))
    else:
        # Cholesky succeeded; still reject numerically singular S (condition ~ (dmax/dmin)^2).
        ok = finite & (d.min(axis=-1) ** 2 > SINGULAR_RTOL * d.max(axis=-1) ** 2)
    if not _every(ok):
        S_safe = np.where(ok[..., None, None], S, np.eye(S.shape[-1]))
    n = [M.shape[-2] for M in Ms]
    rhs = [M.swapaxes(-1, -2) for M in Ms]
    rhs = np.concatenate(rhs, axis=-1) if len(rhs) > 1 else rhs[0]
    G_all = _solve(S_safe, rhs)  # (..., p, sum n); one LU of S for every M
    vG = (innovation[..., None, :] @ G_all)[..., 0, :]
    out, i = [], 0
    for M, m in zip(Ms, n, strict=True):
        G = G_all[..., i : i + m]
        out.append((vG[..., i : i + m], M @ G))
        i += m
    return ok, out


def _s_inverse_terms(
    S: NDArray, Ms: tuple[NDArray, ...], v: NDArray
) -> tuple[NDArray, list[tuple[NDArray, NDArray]]]:
    """``ok`` and, for each ``M`` of ``Ms`` (shape ``(..., n, p)``), ``M S⁻¹ v`` and ``M S⁻¹ Mᵀ``.

    One factorisation (closed form for ``p <= 2``) serves every ``M``; ``S⁻¹`` is never formed.
    """
    p = S.shape[-1]
    if p == 1:
        s = S[..., 0, 0]
        ok = s > 0.0
        r = (v[..., 0] / s)[..., None]
        out = []
        for M in Ms:
            m0 = M[..., 0]
            out.append((m0 * r, m0[..., :, None] * (m0 / s[..., None])[..., None, :]))
        return ok, out
    if p == 2:
        a, d = S[..., 0, 0], S[..., 1, 1]
        b = 0.5 * (S[..., 0, 1] + S[..., 1, 0])
        det = a * d - b * b
        tr = a + d
        ok = (det > SINGULAR_RTOL * (tr * tr)) & (a > 0.0) & (d > 0.0)
        # S G = Mᵀ by Cramer's rule, adj(S) = [[d, -b], [-b, a]]: rows g0, g1 of G
        r = (1.0 / det)[..., None]
        out = []
        for M in Ms:
            m0, m1 = M[..., 0], M[..., 1]
            g0 = (d[..., None] * m0 - b[..., None] * m1) * r
            g1 = (a[..., None] * m1 - b[..., None] * m0) * r
            gain = g0 * v[..., 0, None] + g1 * v[..., 1, None]
            out.append((gain, m0[..., :, None] * g0[..., None, :] + m1[..., :, None] * g1[..., None, :]))
        return ok, out
    return _solve_general(0.5 * (S + S.swapaxes(-1, -2)), Ms, v)


def _riccati(
    x: NDArray, P: NDArray, x_pred: NDArray, innovation: NDArray, A: NDArray, C: NDArray, Q: NDArray,
    R: NDArray, filtered: bool,
) -> tuple[FilterStep, NDArray | None, NDArray | None]:
    C = _collapse(C)
    with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
        PCT = P @ _transpose(C)  # (..., n, p)
        S = C @ PCT + R  # (..., p, p), symmetrised in the solve
        K = A @ PCT  # A P Cᵀ, (..., n, p)
        APAT = (A @ P) @ _transpose(A)
        ok, terms = _s_inverse_terms(S, (K, PCT) if filtered else (K,), innovation)
        gain, KG = terms[0]
        x_new = x_pred + gain
        P_new = symmetrize(APAT + Q - KG)
        if filtered:
            fgain, PG = terms[1]
            x_f = x + fgain
            P_f = symmetrize(P - PG)
    if not ok.shape == x_new.shape[:-1] == P_new.shape[:-2]:  # e.g. one P, a batch of predictions
        batch = np.broadcast_shapes(ok.shape, x_new.shape[:-1], P_new.shape[:-2])
        ok = np.broadcast_to(ok, batch).copy()
        x_new = np.broadcast_to(x_new, batch + x_new.shape[-1:]).copy()
        P_new = np.broadcast_to(P_new, batch + P_new.shape[-2:]).copy()
    if not (_every(np.isfinite(x_new)) and _every(np.isfinite(P_new))):
        ok = ok & np.isfinite(x_new).all(axis=-1) & np.isfinite(P_new).all(axis=(-2, -1))
    all_ok = _every(ok)
    if not all_ok:
        x_new = np.where(ok[..., None], x_new, np.broadcast_to(x, x_new.shape))
        P_new = np.where(ok[..., None, None], P_new, np.broadcast_to(P, P_new.shape))
    if not filtered:
        return FilterStep(x_new, P_new, ok), None, None
    if x_f.shape != x_new.shape or P_f.shape != P_new.shape:
        x_f = np.broadcast_to(x_f, x_new.shape)
        P_f = np.broadcast_to(P_f, P_new.shape)
    if not all_ok:
        x_f = np.where(ok[..., None], x_f, np.broadcast_to(x, x_new.shape))
        P_f = np.where(ok[..., None, None], P_f, np.broadcast_to(P, P_new.shape))
    return FilterStep(x_new, P_new, ok), x_f, P_f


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
        ``x⁺``, ``P⁺`` and the per-element ``ok`` mask: False where ``S`` (symmetrised) is not
        numerically positive definite (see :data:`SINGULAR_RTOL`) or non-finite, or where ``x⁺``
        or ``P⁺`` is non-finite (any non-finite input reaches them). Linear solves (closed form
        for ``p <= 2``), never an inverse. Non-finite inputs raise no ``RuntimeWarning``: they
        are reported through ``ok``.
    """
    return _riccati(x, P, x_pred, innovation, A, C, Q, R, False)[0]


def riccati_update_filtered(
    x: NDArray,
    P: NDArray,
    x_pred: NDArray,
    innovation: NDArray,
    A: NDArray,
    C: NDArray,
    Q: NDArray,
    R: NDArray,
) -> tuple[FilterStep, NDArray, NDArray]:
    """:func:`riccati_predictor_update` plus the filtered estimate of the same step.

    With ``S`` and the innovation ``v`` of the step, ``x(k|k) = x + P Cᵀ S⁻¹ v`` and
    ``P(k|k) = P − P Cᵀ S⁻¹ C P``, from the same solve of ``S`` (closed form for ``p <= 2``).

    Returns
    -------
    (FilterStep, numpy.ndarray (..., n), numpy.ndarray (..., n, n))
        The predictor step and ``x(k|k)``, ``P(k|k)``; where ``ok`` is False the latter are ``x``
        and ``P`` unchanged.
    """
    step, x_f, P_f = _riccati(x, P, x_pred, innovation, A, C, Q, R, True)
    assert x_f is not None and P_f is not None
    return step, x_f, P_f
