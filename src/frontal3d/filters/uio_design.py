"""The general constant-matrix unknown input observer (UIO) design of the SFM literature.

DESIGN.md §3 (Dani et al., ACC 2010 / CDC-ECC 2011; Chwa, Dani & Dixon, IEEE TCST 2016), run in
discrete time with the model's sample period ``dt_s``. For::

    x(k+1) = A x + f(x, u) + D d(k),        y(k) = C x

with the unknown input ``d`` (``(q,)``) entering along the known direction(s) ``D`` (``(n, q)``),
the observer is::

    z(k+1) = N z(k) + L y(k) + M f(x̂, u),       x̂(k) = z(k) − E y(k)
    M = I + E C,   M D = 0,   N = M A − K C,   L = K (I + C E) − M A E

With ``e = M x − z`` (which equals ``x − x̂``) these identities give ``e(k+1) = N e(k)`` whatever
``d`` is, so ``K`` is chosen to make ``N`` Schur stable. It exists iff ``rank(C D) = rank(D)``;
``E = −D (C D)⁺`` (Moore-Penrose) gives ``M D = 0``. Substituting ``N`` and ``L`` shows the
update is also::

    z(k+1) = M (A x̂ + f(x̂, u)) + K (y − C x̂)                                    (compact form)

i.e. a Luenberger correction of the model step, projected by ``M`` so that the direction ``D``
never reaches the estimate. The closed-form batched SFM observer of :mod:`frontal3d.filters.uio`
steps the compact form; :func:`uio_update` here steps the literal one (a test shows they agree to
rounding).

This module holds the design for constant ``A, C, D`` of any size: :func:`design_uio` (``K`` by
pole placement of ``(M A, C)`` through its dual, ``scipy.signal.place_poles``, with the existence,
detectability and stability checks), :func:`uio_update` to step it, the value types
:class:`UIODesign` and :class:`UIOStep` shared with the closed-form observer, and the pole helpers
(:func:`discrete_poles`: continuous-time poles mapped by ``p = exp(λ dt_s)``). Everything here is
re-exported by :mod:`frontal3d.filters.uio`.

**Timing.** ``x̂(k) = z(k) − E y(k)`` needs the *current* measurement: one step takes ``z(k)`` and
``y(k)`` and returns ``z(k+1)`` together with ``x̂(k)``, the estimate at the instant of ``y(k)``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from frontal3d.errors import DesignError
from frontal3d.filters.riccati import mv
from frontal3d.validation import as_array

__all__ = [
    "DESIGN_RTOL",
    "UIODesign",
    "UIOStep",
    "discrete_poles",
    "design_uio",
    "uio_update",
]

#: Relative tolerance of the rank, ``M D = 0`` and placed-pole checks of :func:`design_uio`.
DESIGN_RTOL = 1e-9


# ---------------------------------------------------------------------------------------------
# value types
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class UIODesign:
    """Matrices of a UIO (see the module docstring for the equations).

    Attributes
    ----------
    E : numpy.ndarray, shape (n, p)
        ``−D (C D)⁺``; the estimate is ``x̂ = z − E y``.
    M : numpy.ndarray, shape (n, n)
        ``I + E C`` (``M D = 0``).
    K : numpy.ndarray, shape (..., n, p)
        Observer gain (batched for the closed-form SFM design).
    N : numpy.ndarray, shape (..., n, n)
        ``M A − K C``, Schur stable.
    L : numpy.ndarray, shape (..., n, p)
        ``K (I + C E) − M A E``.
    """

    E: NDArray
    M: NDArray
    K: NDArray
    N: NDArray
    L: NDArray


class UIOStep(NamedTuple):
    """Result of one batched UIO step.

    Attributes
    ----------
    z : numpy.ndarray, shape (..., n)
        Observer state ``z(k+1)``; equal to the input ``z(k)`` where ``ok`` is False (held).
    x_hat : numpy.ndarray, shape (..., n)
        Estimate ``x̂(k) = z(k) − E y(k)`` at the instant of the measurement ``y(k)``
        (non-finite where ``y(k)`` or ``z(k)`` is).
    ok : numpy.ndarray of bool, shape (...)
        False where the step produced non-finite numbers (non-finite ``y``, ``u`` or ``z``,
        overflow); the other elements are untouched.
    """

    z: NDArray
    x_hat: NDArray
    ok: NDArray


# ---------------------------------------------------------------------------------------------
# poles
# ---------------------------------------------------------------------------------------------
def discrete_poles(poles_ct: ArrayLike, dt_s: float) -> NDArray:
    """Map continuous-time poles to discrete ones, ``p = exp(λ dt_s)``.

    Parameters
    ----------
    poles_ct : array_like, shape (m,)
        Continuous-time poles (rad/s), real or complex, with negative real part.
    dt_s : float
        Sample period (s), positive.

    Returns
    -------
    numpy.ndarray, shape (m,)
        Discrete poles (real dtype when all inputs are real), inside the unit circle.

    Raises
    ------
    DesignError
        If a pole has a non-negative real part or ``dt_s`` is not positive.
    """
    lam = np.atleast_1d(np.asarray(poles_ct))
    if lam.ndim != 1 or not np.all(np.isfinite(lam)):
        raise DesignError(f"poles_ct: expected a 1-D sequence of finite poles in rad/s, got {poles_ct!r}")
    if not (np.isfinite(dt_s) and dt_s > 0):
        raise DesignError(f"dt_s: expected a positive sample period in s, got {dt_s!r}")
    if np.any(lam.real >= 0):
        raise DesignError(f"poles_ct: expected negative real parts (rad/s), got {lam.tolist()}")
    p = np.exp(lam * dt_s)
    return p.real.copy() if not np.iscomplexobj(lam) else p


def _check_discrete(poles: ArrayLike, *, name: str = "poles") -> NDArray:
    p = np.atleast_1d(np.asarray(poles))
    if p.ndim != 1 or not np.all(np.isfinite(p)):
        raise DesignError(f"{name}: expected a 1-D sequence of finite discrete poles, got {poles!r}")
    if np.any(np.abs(p) >= 1.0):
        raise DesignError(
            f"{name}: expected poles strictly inside the unit circle, got |p| = {np.abs(p).tolist()}"
        )
    return p


# ---------------------------------------------------------------------------------------------
# general constant-matrix design
# ---------------------------------------------------------------------------------------------
def _rank(X: NDArray) -> int:
    if X.size == 0:
        return 0
    sv = np.linalg.svd(X, compute_uv=False)
    return int(np.sum(sv > DESIGN_RTOL * max(1.0, sv[0])))


def design_uio(A: ArrayLike, C: ArrayLike, D: ArrayLike, poles: ArrayLike) -> UIODesign:
    """Design a discrete UIO for constant ``A, C, D`` by pole placement.

    Parameters
    ----------
    A : array_like, shape (n, n)
        Linear part of the discrete dynamics.
    C : array_like, shape (p, n)
        Output matrix.
    D : array_like, shape (n,) or (n, q)
        Unknown-input direction(s).
    poles : array_like, shape (n,)
        Requested eigenvalues of ``N`` (discrete, strictly inside the unit circle; complex ones
        in conjugate pairs; a pole may repeat at most ``rank(C)`` times). Use
        :func:`discrete_poles` to give them in continuous time.

    Returns
    -------
    UIODesign
        ``E, M, K, N, L``, all 2-D.

    Raises
    ------
    DesignError
        If ``rank(C D) != rank(D)`` (no UIO exists), ``M D = 0`` fails numerically, the pair
        ``(M A, C)`` has unobservable modes (the message lists them and says whether the pair is
        still detectable), ``place_poles`` cannot place the poles, or ``N`` is not Schur stable.
    ShapeError
        On inconsistent shapes or non-finite entries.

    Notes
    -----
    ``K`` is the transpose of the state-feedback gain that places the poles of the dual pair
    ``((M A)ᵀ, Cᵀ)``; ``N = M A − K C`` then has the requested eigenvalues.
    """
    A = as_array(A, name="A", shape=("n", "n"))
    n = A.shape[0]
    C = as_array(C, name="C", shape=(None, n))
    D = as_array(D, name="D")
    if D.ndim == 1:
        D = D[:, None]
    D = as_array(D, name="D", shape=(n, None))
    p = _check_discrete(poles)
    if p.shape[0] != n:
        raise DesignError(f"poles: expected {n} poles (one per state), got {p.shape[0]}: {p.tolist()}")

    CD = C @ D
    r_cd, r_d = _rank(CD), _rank(D)
    if r_cd != r_d:
        raise DesignError(
            f"no UIO exists: rank(C D) = {r_cd} but rank(D) = {r_d}; the unknown input must be "
            "visible in the output (rank(C D) = rank(D))"
        )
    E = -D @ np.linalg.pinv(CD)
    M = np.eye(n) + E @ C
    MD = M @ D
    if np.max(np.abs(MD), initial=0.0) > 1e3 * DESIGN_RTOL * max(1.0, np.max(np.abs(D), initial=0.0)):
        raise DesignError(f"M D = 0 fails numerically: max |M D| = {np.max(np.abs(MD)):.3e}")

    MA = M @ A
    unobs = []
    for lam in np.linalg.eigvals(MA):
        pbh = np.vstack([lam * np.eye(n) - MA, C.astype(complex)])
        if _rank(pbh) < n:
            unobs.append(complex(lam))
    if unobs:
        detectable = all(abs(lam) < 1.0 for lam in unobs)
        verdict = (
            "detectable (those modes are stable but cannot be placed)" if detectable else "not detectable"
        )
        modes = ", ".join(f"{lam.real:.6g}{lam.imag:+.6g}j" for lam in unobs)
        raise DesignError(
            f"(M A, C) is not observable: unobservable mode(s) {modes}; the pair is "
            f"{verdict}; the requested poles cannot be placed"
        )
    import scipy.signal  # here, not at module level: it costs ~0.8 s of every worker's start-up

    try:
        res = scipy.signal.place_poles(MA.T, C.T, p)
    except (ValueError, np.linalg.LinAlgError) as exc:
        raise DesignError(f"place_poles cannot place {p.tolist()} for (M A, C): {exc}") from exc
    K = np.real_if_close(res.gain_matrix.T).astype(float)
    N = MA - K @ C
    L = K @ (np.eye(C.shape[0]) + C @ E) - MA @ E
    ev = np.linalg.eigvals(N)
    rho = float(np.max(np.abs(ev)))
    if rho >= 1.0:
        raise DesignError(
            f"N is not Schur stable: spectral radius {rho:.6g} >= 1 (eigenvalues {ev.tolist()})"
        )
    got = np.sort_complex(ev.astype(complex))
    want = np.sort_complex(p.astype(complex))
    if np.max(np.abs(got - want)) > 1e-6 * max(1.0, float(np.max(np.abs(want)))):
        raise DesignError(f"pole placement inaccurate: requested {want.tolist()}, got {got.tolist()}")
    return UIODesign(E=E, M=M, K=K, N=N, L=L)


def uio_update(design: UIODesign, z: ArrayLike, y: ArrayLike, f: ArrayLike) -> UIOStep:
    """One step of the literal UIO recursion ``z⁺ = N z + L y + M f``, batched.

    Parameters
    ----------
    design : UIODesign
        From :func:`design_uio` (or :func:`~frontal3d.filters.uio.sfm_uio_design`, whose ``K, N, L``
        may be batched).
    z : array_like, shape (..., n)
        Observer state ``z(k)``.
    y : array_like, shape (..., p)
        Measurement ``y(k)``.
    f : array_like, shape (..., n)
        Known nonlinearity ``f(x̂(k), u(k))`` evaluated by the caller at ``x̂(k) = z − E y``
        (e.g. ``B u`` for a linear model).

    Returns
    -------
    UIOStep
        ``z(k+1)``, ``x̂(k)`` and the per-element ``ok`` mask (``z`` held where not ok).
    """
    n, p = design.E.shape
    z = as_array(z, name="z", shape=("...", n), finite=False)
    y = as_array(y, name="y", shape=("...", p), finite=False)
    f = as_array(f, name="f", shape=("...", n), finite=False)
    with np.errstate(invalid="ignore", over="ignore"):
        x_hat = z - y @ design.E.T
        z_new = mv(design.N, z) + mv(design.L, y) + f @ design.M.T
    return _finish(z, z_new, x_hat)


def _finish(z: NDArray, z_new: NDArray, x_hat: NDArray) -> UIOStep:
    if np.isfinite(z_new).all():  # one global check; per element only when something is off
        return UIOStep(z_new, x_hat, np.ones(z_new.shape[:-1], dtype=bool))
    ok = np.isfinite(z_new).all(axis=-1)
    if not ok.all():
        z_new = np.where(ok[..., None], z_new, np.broadcast_to(z, z_new.shape))
    return UIOStep(z_new, x_hat, ok)
