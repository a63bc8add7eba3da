"""The unknown input observer (UIO) baseline of the structure-from-motion literature.

DESIGN.md §3 (Dani et al., ACC 2010 / CDC-ECC 2011; Chwa, Dani & Dixon, IEEE TCST 2016). The UIO
equations, their existence condition and the general constant-matrix design (:func:`design_uio`,
stepped by :func:`uio_update`) live in :mod:`frontal3d.filters.uio_design` and are re-exported
here; for ``x(k+1) = A x + f(x, u) + D d(k)``, ``y = C x`` the observer is
``z(k+1) = M (A x̂ + f(x̂, u)) + K (y − C x̂)``, ``x̂(k) = z(k) − E y(k)``, with ``M D = 0`` and
``N = M A − K C`` Schur stable, so that the error obeys ``e(k+1) = N e(k)`` whatever ``d`` is.
:func:`uio_step` uses this compact form (fewer products than the literal ``N z + L y + M f``; a
test shows they are equal to rounding).

This module holds :func:`sfm_uio_gain` / :func:`sfm_uio_design`: a closed-form, batched gain for
three states measured as ``y = [x1, x2]`` (``C = [I2 0]``, the 3-D SFM model of DESIGN.md §2)
whose ``A`` changes every step and every batch element (state-dependent coefficients evaluated at
``x̂``). Supported directions: ``D`` spanning ``e1`` (object lateral velocity ``q1``, the scenario
of the simulation study, ``q1(t) = 0.1 sin 0.5t``: it enters only ``ds1/dt`` as ``q1 s3``), ``e2``
(vertical ``q2``) or both. :func:`uio_step` and :class:`UnknownInputObserver` step it.

**Closed form** (``D`` spanning ``e_j``, ``j ∈ {1, 2}``, ``i`` the other measured channel). Then
``E = −e_j e_jᵀ`` (``(3, 2)``), ``M = I − e_j e_jᵀ`` (row ``j`` of ``M A`` is zero). With::

    K[j, j] = −p0,  K[j, i] = 0                  row j of N = p0 e_jᵀ
    K[i, j] = A[i, j],  K[3, j] = A[3, j]        column j of N = p0 e_j (decoupled)
    K[i, i] = A[i, i] − n_ii,  K[3, i] = A[3, i] − n_3i

``N`` is block diagonal: ``p0`` and the (``x_i``, ``x3``) block ``[[n_ii, a_i3], [n_3i, a33]]``,
whose off-diagonal ``a_i3 = (M A)[i, 3]`` is fixed by the model (for the SFM model
``a_23 = dt (v3 s2 − v2)``, ``a_13 = dt (v3 s1 − v1)``: the translational parallax that makes depth
observable) and whose characteristic polynomial is matched to ``(z − p1)(z − p2)``::

    n_ii = p1 + p2 − a33,     n_3i = (n_ii a33 − p1 p2) / a_i3

When ``|a_i3|`` is tiny (camera moving along the line of sight of the ``x_i`` channel: depth
momentarily unobservable) ``n_3i`` would blow up; ``a_i3`` is then clamped to
``copysign(floor, a_i3)`` with ``floor = parallax_floor_mps · dt_s``. The depth poles are then
no longer exactly ``p1, p2``: as ``a_i3 → 0`` they move to ``{n_ii, a33}``, i.e. depth is propagated
open loop with a bounded gain while it cannot be observed. For ``D`` spanning ``{e1, e2}`` both
measured channels are cancelled (``E = −[I2; 0]``, ``M = diag(0, 0, 1)``), ``N = diag(p0, p1, a33)``:
the inverse depth is then *not* observable through ``(M A, C)`` (both lateral object velocities
unknown absorb all the parallax) and its mode stays at the open-loop ``a33``; only two poles are
given. Other directions (e.g. ``q3``, which enters along the state-dependent
``[−s1 s3, −s2 s3, −s3²]``) raise :class:`~frontal3d.errors.DesignError`: use :func:`design_uio`
on a fixed linearisation instead.

**Poles.** Discrete poles ``poles`` (inside the unit circle) or continuous-time poles ``poles_ct``
(rad/s, negative real part) mapped by ``p = exp(λ dt_s)``. Order: ``poles[0]`` is the cancelled
measured channel (``x̂_j → y_j``), ``poles[1:3]`` the (``x_i``, ``x3``) depth block (two reals or
a complex-conjugate pair); for ``{e1, e2}``: ``poles[0]`` for ``x1``, ``poles[1]`` for ``x2``.
Default :data:`DEFAULT_POLES_CT_RADPS` ``= (−20, −4, −5)`` rad/s: fast on the measured channel,
a depth time constant of about 0.25 s, which converges on the nominal scenario of DESIGN.md §4
(see ``docs/uio.md`` for the measured numbers).

**Timing.** The UIO estimate needs the *current* measurement: ``x̂(k) = z(k) − E y(k)``. One
step takes ``z(k), y(k), u(k)`` and returns ``z(k+1)`` together with ``x̂(k)`` (the estimate at the
instant of ``y(k)``, at which ``A`` and ``f`` were evaluated). Compare it with the true ``x(k)``
(the SDRE predictor's ``x̂(k+1 | k)`` is compared with ``x(k+1)``).
"""

from __future__ import annotations

import functools
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from frontal3d.errors import DesignError, NumericalError
from frontal3d.filters.uio_design import DESIGN_RTOL as DESIGN_RTOL  # re-exported (not used here)
from frontal3d.filters.uio_design import (
    UIODesign,
    UIOStep,
    _check_discrete,
    _finish,
    _rank,
    design_uio,
    discrete_poles,
    uio_update,
)
from frontal3d.models.protocol import SDCModel
from frontal3d.validation import as_array, readonly_copy

# DESIGN_RTOL, UIODesign, UIOStep, design_uio, uio_update, discrete_poles (and the private
# _check_discrete, _rank, _finish) moved to frontal3d.filters.uio_design; re-exported here.

__all__ = [
    "D_Q1",
    "D_Q2",
    "D_Q1Q2",
    "DEFAULT_POLES_CT_RADPS",
    "DEFAULT_PARALLAX_FLOOR_MPS",
    "UIODesign",
    "UIOStep",
    "SFMGain",
    "discrete_poles",
    "design_uio",
    "uio_update",
    "sfm_uio_gain",
    "sfm_uio_design",
    "uio_step",
    "UnknownInputObserver",
]


#: Unknown input along ``e1``: object lateral velocity ``q1`` (enters ``ds1/dt`` as ``q1 s3``).
#: The direction the simulation study assumes (``q1(t) = 0.1 sin 0.5t``, DESIGN.md §4).
D_Q1: NDArray = readonly_copy([[1.0], [0.0], [0.0]], np.float64)
#: Unknown input along ``e2``: object vertical velocity ``q2`` (enters ``ds2/dt`` as ``q2 s3``).
D_Q2: NDArray = readonly_copy([[0.0], [1.0], [0.0]], np.float64)
#: Both ``q1`` and ``q2`` unknown (inverse depth then unobservable, see the module docstring).
D_Q1Q2: NDArray = readonly_copy([[1.0, 0.0], [0.0, 1.0], [0.0, 0.0]], np.float64)

#: Default continuous-time poles (rad/s): cancelled channel, then the depth block.
DEFAULT_POLES_CT_RADPS: tuple[float, float, float] = (-20.0, -4.0, -5.0)
#: Default floor (m/s) on the parallax speed ``|(M A)[i, 3]| / dt_s`` of the closed-form design.
DEFAULT_PARALLAX_FLOOR_MPS: float = 0.05


# ---------------------------------------------------------------------------------------------
# closed-form batched design for three states, y = [x1, x2]
# ---------------------------------------------------------------------------------------------
class _Plan(NamedTuple):
    """Resolved direction: which measured channels are cancelled, and E, M."""

    cancelled: tuple[int, ...]  # (0,), (1,) or (0, 1)
    E: NDArray  # (3, 2)
    M: NDArray  # (3, 3)
    m_diag: NDArray  # (3,) diagonal of M (M is diagonal in every supported case)


_C_SFM = readonly_copy(np.eye(2, 3), np.float64)


def _make_plan(cancelled: tuple[int, ...]) -> _Plan:
    E = np.zeros((3, 2))
    for j in cancelled:
        E[j, j] = -1.0
    M = np.eye(3) + E @ _C_SFM
    f64 = np.float64
    return _Plan(cancelled, readonly_copy(E, f64), readonly_copy(M, f64), readonly_copy(np.diagonal(M), f64))


#: The three supported directions, built once (read-only).
_PLANS: dict[tuple[int, ...], _Plan] = {c: _make_plan(c) for c in ((0,), (1,), (0, 1))}


def _plan(D_dir: ArrayLike) -> _Plan:
    """Classify ``D_dir`` by its column space: span(e1), span(e2) or span(e1, e2)."""
    D = np.asarray(D_dir, dtype=float)
    if D.ndim == 1:
        D = D[:, None]
    if D.ndim != 2 or D.shape[0] != 3 or D.shape[1] < 1 or not np.all(np.isfinite(D)):
        raise DesignError(f"D_dir: expected a finite (3,) or (3, q) direction, got {np.asarray(D_dir)!r}")
    row = np.abs(D).max(axis=1)  # how much each state row is touched
    tol = 1e-12 * max(float(row.max()), np.finfo(float).tiny)
    t1, t2, t3 = (bool(r > tol) for r in row)
    if not t3 and t1 and not t2:
        return _PLANS[(0,)]
    if not t3 and t2 and not t1:
        return _PLANS[(1,)]
    if not t3 and t1 and t2 and _rank(D[:2]) == 2:
        return _PLANS[(0, 1)]
    raise DesignError(
        f"D_dir: the closed-form SFM design supports directions spanning e1 (q1), e2 (q2) or "
        f"both, got {D.tolist()}; use design_uio on a fixed linearisation for other directions"
    )


def _resolve_poles(plan: _Plan, poles: ArrayLike | None, poles_ct: ArrayLike | None, dt_s: float) -> NDArray:
    """Discrete poles as real coefficients ``(p0, c1, c2)`` for :func:`_gain`."""
    if poles is not None and poles_ct is not None:
        raise DesignError("give either poles (discrete) or poles_ct (continuous time, rad/s), not both")
    want = 2 if len(plan.cancelled) == 2 else 3
    if poles is None:
        ct = DEFAULT_POLES_CT_RADPS[:want] if poles_ct is None else poles_ct
        p = _check_discrete(discrete_poles(ct, dt_s), name="poles_ct")
    else:
        p = _check_discrete(poles)
    if p.shape[0] != want:
        what = (
            "one per cancelled channel (x1, x2); the inverse-depth mode is unobservable and stays at a33"
            if want == 2
            else "the cancelled channel, then the two depth-block poles"
        )
        raise DesignError(f"poles: expected {want} poles ({what}), got {p.shape[0]}: {p.tolist()}")
    if want == 2:
        if np.any(np.imag(p) != 0):
            raise DesignError(f"poles: the two cancelled-channel poles must be real, got {p.tolist()}")
        return np.array([p[0].real, p[1].real, 0.0])
    if np.imag(p[0]) != 0:
        raise DesignError(f"poles[0] (cancelled channel) must be real, got {p[0]!r}")
    p1, p2 = complex(p[1]), complex(p[2])
    if (p1.imag != 0 or p2.imag != 0) and abs(p1 - p2.conjugate()) > 1e-12 * max(1.0, abs(p1)):
        raise DesignError(f"poles[1:3]: expected two reals or a conjugate pair, got {[p1, p2]}")
    # (p0, p1 + p2, p1 p2): all real
    return np.array([np.real(p[0]), (p1 + p2).real, (p1 * p2).real])


_Key = tuple[str, tuple[int, ...], bytes] | None


def _key(a: ArrayLike | None) -> _Key:
    """Hashable value of an array-like (dtype, shape, bytes); None stays None."""
    if a is None:
        return None
    arr = np.asarray(a)
    if arr.dtype.hasobject:
        raise TypeError("object arrays have no byte key")
    return arr.dtype.str, arr.shape, arr.tobytes()


def _unkey(key: _Key) -> NDArray | None:
    return None if key is None else np.frombuffer(key[2], dtype=key[0]).reshape(key[1])


@functools.lru_cache(maxsize=32)
def _resolved_by_key(d_key: _Key, poles_key: _Key, poles_ct_key: _Key, dt_s: float) -> tuple[_Plan, NDArray]:
    plan = _plan(_unkey(d_key))
    coeffs = _resolve_poles(plan, _unkey(poles_key), _unkey(poles_ct_key), dt_s)
    coeffs.setflags(write=False)
    return plan, coeffs


def _resolved(
    D_dir: ArrayLike, poles: ArrayLike | None, poles_ct: ArrayLike | None, dt_s: float
) -> tuple[_Plan, NDArray]:
    """:func:`_plan` and :func:`_resolve_poles`, memoised on the values (a pure function).

    Saves the direction's classification (an SVD for two columns) and the pole mapping on every
    call of :func:`uio_step`. Bad arguments are re-checked unmemoised, so that the error quotes
    the caller's own values.
    """
    try:
        return _resolved_by_key(_key(D_dir), _key(poles), _key(poles_ct), float(dt_s))
    except (DesignError, TypeError, ValueError):
        plan = _plan(D_dir)
        return plan, _resolve_poles(plan, poles, poles_ct, dt_s)


def _gain(A: NDArray, plan: _Plan, coeffs: NDArray, a_floor: float) -> tuple[NDArray, NDArray]:
    """Closed-form K ``(..., 3, 2)`` and the clamp mask ``(...)`` for SDC matrices ``A (..., 3, 3)``."""
    K = np.zeros(A.shape[:-2] + (3, 2))
    p0, c1, c2 = coeffs  # c1, c2: (p0, p1) when both cancelled; (p1 + p2, p1 p2) otherwise
    if len(plan.cancelled) == 2:
        K[..., 0, 0] = -p0
        K[..., 1, 1] = -c1
        K[..., 2, :] = A[..., 2, :2]
        return K, np.zeros(A.shape[:-2], dtype=bool)
    (j,) = plan.cancelled
    i = 1 - j
    K[..., j, j] = -p0
    K[..., i, j] = A[..., i, j]
    K[..., 2, j] = A[..., 2, j]
    a33 = A[..., 2, 2]
    a_i3 = A[..., i, 2]
    clamped = np.abs(a_i3) < a_floor
    a_safe = np.where(clamped, np.copysign(a_floor, a_i3), a_i3)
    n_ii = c1 - a33
    n_3i = (n_ii * a33 - c2) / a_safe
    K[..., i, i] = A[..., i, i] - n_ii
    K[..., 2, i] = A[..., 2, i] - n_3i
    return K, clamped


def _correction(
    A: NDArray, plan: _Plan, coeffs: NDArray, a_floor: float, r: NDArray
) -> tuple[NDArray, NDArray]:
    """``K(A) r`` of :func:`_gain` without forming ``K`` (the step's hot path); also the clamp mask."""
    p0, c1, c2 = coeffs
    r0, r1 = r[..., 0], r[..., 1]
    if len(plan.cancelled) == 2:
        corr = (-p0 * r0, -c1 * r1, A[..., 2, 0] * r0 + A[..., 2, 1] * r1)
        return np.stack(np.broadcast_arrays(*corr), axis=-1), np.zeros(A.shape[:-2], dtype=bool)
    (j,) = plan.cancelled
    i = 1 - j
    rj, ri = (r0, r1) if j == 0 else (r1, r0)
    a33 = A[..., 2, 2]
    a_i3 = A[..., i, 2]
    clamped = np.abs(a_i3) < a_floor
    a_safe = np.where(clamped, np.copysign(a_floor, a_i3), a_i3)
    n_ii = c1 - a33
    n_3i = (n_ii * a33 - c2) / a_safe
    batch = A.shape[:-2] if A.shape[:-2] == r.shape[:-1] else np.broadcast_shapes(A.shape[:-2], r.shape[:-1])
    out = np.empty(batch + (3,))
    out[..., j] = -p0 * rj
    out[..., i] = A[..., i, j] * rj + (A[..., i, i] - n_ii) * ri
    out[..., 2] = A[..., 2, j] * rj + (A[..., 2, i] - n_3i) * ri
    return out, clamped


def _floor(parallax_floor_mps: float, dt_s: float) -> float:
    if not (np.isfinite(parallax_floor_mps) and parallax_floor_mps > 0):
        raise DesignError(f"parallax_floor_mps: expected a positive floor in m/s, got {parallax_floor_mps!r}")
    return float(parallax_floor_mps) * float(dt_s)


class SFMGain(NamedTuple):
    """Closed-form gain of :func:`sfm_uio_gain`.

    Attributes
    ----------
    K : numpy.ndarray, shape (..., 3, 2)
        Observer gain.
    E : numpy.ndarray, shape (3, 2)
    M : numpy.ndarray, shape (3, 3)
    clamped : numpy.ndarray of bool, shape (...)
        True where ``|(M A)[i, 3]|`` was below the floor and clamped (depth momentarily
        unobservable; the depth poles then differ from the requested ones).
    """

    K: NDArray
    E: NDArray
    M: NDArray
    clamped: NDArray


def sfm_uio_gain(
    A: ArrayLike,
    *,
    D_dir: ArrayLike = D_Q1,
    dt_s: float,
    poles_ct: ArrayLike | None = None,
    poles: ArrayLike | None = None,
    parallax_floor_mps: float = DEFAULT_PARALLAX_FLOOR_MPS,
) -> SFMGain:
    """Closed-form, batched UIO gain for three states measured as ``y = [x1, x2]``.

    See the module docstring for the formulas; no pole-placement iteration, a few array
    operations per call whatever the batch size.

    Parameters
    ----------
    A : array_like, shape (..., 3, 3)
        Discrete state matrix per batch element (the SDC ``A(x̂, u)``).
    D_dir : array_like, shape (3,) or (3, q), default :data:`D_Q1`
        Unknown-input direction: spanning ``e1`` (object lateral velocity ``q1``), ``e2``
        (``q2``) or both (:data:`D_Q1Q2`). Scaling or mixing the columns changes nothing.
    dt_s : float
        Sample period (s): maps ``poles_ct`` and scales the clamp floor.
    poles_ct : array_like, optional
        Continuous-time poles (rad/s, negative real part), mapped by ``exp(λ dt_s)``; default
        :data:`DEFAULT_POLES_CT_RADPS` (its first two for ``D_Q1Q2``).
    poles : array_like, optional
        Discrete poles instead of ``poles_ct`` (not both). Order: cancelled channel first, then
        the depth block (3 poles); for ``D_Q1Q2`` two poles, ``x1`` then ``x2``.
    parallax_floor_mps : float, default 0.05
        Floor (m/s) on ``|(M A)[i, 3]| / dt_s`` (for the SFM model the parallax speed
        ``|v3 s2 − v2|`` with ``D_Q1``, ``|v3 s1 − v1|`` with ``D_Q2``); below it the coupling is
        clamped keeping its sign.

    Returns
    -------
    SFMGain
        ``K (..., 3, 2)``, ``E``, ``M`` and the ``clamped`` mask.

    Raises
    ------
    DesignError
        For an unsupported direction (use :func:`design_uio`), a wrong number of poles, poles
        outside the unit circle (or ``poles_ct`` with non-negative real part).
    """
    A = as_array(A, name="A", shape=("...", 3, 3))
    plan = _plan(D_dir)
    coeffs = _resolve_poles(plan, poles, poles_ct, dt_s)
    K, clamped = _gain(A, plan, coeffs, _floor(parallax_floor_mps, dt_s))
    return SFMGain(K, plan.E, plan.M, clamped)


def sfm_uio_design(
    A: ArrayLike,
    *,
    D_dir: ArrayLike = D_Q1,
    dt_s: float,
    poles_ct: ArrayLike | None = None,
    poles: ArrayLike | None = None,
    parallax_floor_mps: float = DEFAULT_PARALLAX_FLOOR_MPS,
) -> UIODesign:
    """Full batched :class:`UIODesign` (``K, N, L`` of shape ``(..., 3, ·)``) from :func:`sfm_uio_gain`.

    Same parameters as :func:`sfm_uio_gain`. Use it to inspect ``N`` or to step with
    :func:`uio_update`; :func:`uio_step` only needs ``K`` and is faster.
    """
    A = as_array(A, name="A", shape=("...", 3, 3))
    g = sfm_uio_gain(
        A, D_dir=D_dir, dt_s=dt_s, poles_ct=poles_ct, poles=poles, parallax_floor_mps=parallax_floor_mps
    )
    MA = g.M @ A
    N = MA - g.K @ _C_SFM
    L = g.K @ (np.eye(2) + _C_SFM @ g.E) - MA @ g.E
    return UIODesign(E=g.E, M=g.M, K=g.K, N=N, L=L)


def _check_model(model: SDCModel) -> None:
    if model.n_x != 3 or model.n_y != 2:
        raise DesignError(
            f"the closed-form UIO needs 3 states and 2 outputs (C = [I2 0]), got n_x = {model.n_x}, "
            f"n_y = {model.n_y}; use design_uio and uio_update"
        )


def _step(
    model: SDCModel, z: NDArray, y: NDArray, u: NDArray, plan: _Plan, coeffs: NDArray, a_floor: float
) -> tuple[UIOStep, NDArray]:
    with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
        batch = z.shape[:-1]
        if not batch == y.shape[:-1] == u.shape[:-1]:
            batch = np.broadcast_shapes(batch, y.shape[:-1], u.shape[:-1])
        x_hat = z.copy() if batch == z.shape[:-1] else np.broadcast_to(z, batch + (3,)).copy()
        for j in plan.cancelled:  # x̂ = z − E y with E = −Σ e_j e_jᵀ
            x_hat[..., j] += y[..., j]
        A = model.A(x_hat, u)
        C = model.C(x_hat, u)
        if not (C == _C_SFM).all():
            raise DesignError(
                "the closed-form UIO needs C = [I2 0] (y = [x1, x2]); use design_uio and uio_update"
            )
        corr, clamped = _correction(A, plan, coeffs, a_floor, y - x_hat[..., :2])
        z_new = model.step(x_hat, u) * plan.m_diag + corr  # step == A x̂ + B u (model contract)
    return _finish(z, z_new, x_hat), clamped


def uio_step(
    model: SDCModel,
    z: ArrayLike,
    y: ArrayLike,
    u: ArrayLike,
    *,
    D_dir: ArrayLike = D_Q1,
    poles_ct: ArrayLike | None = None,
    poles: ArrayLike | None = None,
    parallax_floor_mps: float = DEFAULT_PARALLAX_FLOOR_MPS,
) -> UIOStep:
    """One batched UIO step with the gain redesigned at the current estimate.

    ``x̂(k) = z(k) − E y(k)``; ``A = A(x̂, u)`` of the SDC model and ``f = B(x̂, u) u``; the
    closed-form gain ``K(A)`` of :func:`sfm_uio_gain`; then
    ``z(k+1) = M (A x̂ + f) + K (y − C x̂)``, which equals ``N z + L y + M f``. ``A x̂ + f`` is
    evaluated as ``model.step(x̂, u)``, equal to it by the
    :class:`~frontal3d.models.protocol.SDCModel` contract (``B`` is never formed). The direction
    and the poles are resolved once per distinct ``(D_dir, poles, poles_ct, dt_s)`` and memoised
    (read-only results), so that stepping with this function costs what
    :meth:`UnknownInputObserver.step` costs.

    Parameters
    ----------
    model : SDCModel
        Three states, two outputs with ``C = [I2 0]`` (e.g. :class:`~frontal3d.models.sfm3d.SFM3DModel`).
    z : array_like, shape (..., 3)
        Observer state ``z(k)``.
    y : array_like, shape (..., 2)
        Measurement ``y(k)``.
    u : array_like, shape (..., n_u)
        Known input ``u(k)`` (broadcast against ``z``).
    D_dir, poles_ct, poles, parallax_floor_mps
        As for :func:`sfm_uio_gain` (``dt_s`` is the model's). ``D_dir`` is the object-motion
        direction the observer assumes; default :data:`D_Q1` (lateral ``q1``, the scenario).

    Returns
    -------
    UIOStep
        ``z(k+1)``, ``x̂(k)`` and the ``ok`` mask (non-finite elements: ``ok`` False, ``z`` held,
        the other elements untouched).

    Raises
    ------
    DesignError
        For a model that is not 3-state with ``C = [I2 0]``, an unsupported direction, bad poles.
    ShapeError
        On wrong trailing shapes.
    """
    _check_model(model)
    z = as_array(z, name="z", shape=("...", 3), finite=False)
    y = as_array(y, name="y", shape=("...", 2), finite=False)
    u = as_array(u, name="u", shape=("...", model.n_u), finite=False)
    plan, coeffs = _resolved(D_dir, poles, poles_ct, model.dt_s)
    res, _ = _step(model, z, y, u, plan, coeffs, _floor(parallax_floor_mps, model.dt_s))
    return res


class UnknownInputObserver:
    """Stateful wrapper around :func:`uio_step` (one object or a batch), like ``SDREFilter``.

    Parameters
    ----------
    model : SDCModel
        Three states, ``y = [x1, x2]`` (e.g. :class:`~frontal3d.models.sfm3d.SFM3DModel`).
    x0 : array_like, shape (..., 3)
        Initial estimate ``x̂(0)``.
    D_dir : array_like, shape (3,) or (3, q), default :data:`D_Q1`
        The object-motion direction the observer assumes and cancels: :data:`D_Q1` (lateral
        object velocity ``q1``; the simulation study's ``q1(t) = 0.1 sin 0.5t``), :data:`D_Q2`
        or :data:`D_Q1Q2`.
    poles_ct : array_like, optional
        Continuous-time poles (rad/s); default :data:`DEFAULT_POLES_CT_RADPS`.
    poles : array_like, optional
        Discrete poles instead (not both).
    parallax_floor_mps : float, default 0.05
        Clamp floor of the closed-form gain (see :func:`sfm_uio_gain`).
    y0 : array_like, shape (..., 2), optional
        First measurement; default ``C x̂0 = x0[..., :2]``. The observer state starts at
        ``z(0) = x̂0 + E y0``, so that ``z(0) − E y(0) = x̂0`` when ``y(0) = y0``.
    on_nonfinite : {"raise", "hold"}, default "raise"
        What :meth:`step` does when an element's step is non-finite: raise
        :class:`~frontal3d.errors.NumericalError` naming the elements, or hold those elements
        (``z`` and ``x``) and record them in :attr:`last_ok`.

    Attributes
    ----------
    x : numpy.ndarray, shape (..., 3)
        The estimate ``x̂`` at the last measurement (``x̂0`` before the first step; after
        ``step(y(k), u(k))`` it is ``x̂(k) = z(k) − E y(k)``).
    z : numpy.ndarray, shape (..., 3)
        Observer state (``z(k+1)`` after ``step(y(k), u(k))``).
    E, M : numpy.ndarray
        ``(3, 2)`` and ``(3, 3)`` matrices of the direction.
    """

    def __init__(
        self,
        model: SDCModel,
        x0: ArrayLike,
        *,
        D_dir: ArrayLike = D_Q1,
        poles_ct: ArrayLike | None = None,
        poles: ArrayLike | None = None,
        parallax_floor_mps: float = DEFAULT_PARALLAX_FLOOR_MPS,
        y0: ArrayLike | None = None,
        on_nonfinite: str = "raise",
    ) -> None:
        _check_model(model)
        if on_nonfinite not in ("raise", "hold"):
            raise ValueError(f"on_nonfinite: expected 'raise' or 'hold', got {on_nonfinite!r}")
        self.model = model
        self._plan = _plan(D_dir)
        self._coeffs = _resolve_poles(self._plan, poles, poles_ct, model.dt_s)
        self._a_floor = _floor(parallax_floor_mps, model.dt_s)
        self.E, self.M = self._plan.E, self._plan.M
        self.x = as_array(x0, name="x0", shape=("...", 3)).copy()
        y0a = self.x[..., :2] if y0 is None else as_array(y0, name="y0", shape=("...", 2))
        self.z = self.x + y0a @ self.E.T
        self.on_nonfinite = on_nonfinite
        self.k = 0
        self.last_ok = np.ones(self.z.shape[:-1], dtype=bool)
        self.last_clamped = np.zeros(self.z.shape[:-1], dtype=bool)

    def estimate(self, y: ArrayLike) -> NDArray:
        """``x̂ = z − E y`` for a new measurement ``y (..., 2)`` without stepping."""
        y = as_array(y, name="y", shape=("...", 2))
        return self.z - y @ self.E.T

    def step(self, y: ArrayLike, u: ArrayLike) -> NDArray:
        """Take ``y(k)``, ``u(k)``; advance ``z`` to ``z(k+1)`` and return ``x̂(k)``."""
        y = as_array(y, name="y", shape=("...", 2), finite=False)
        u = as_array(u, name="u", shape=("...", self.model.n_u), finite=False)
        res, clamped = _step(self.model, self.z, y, u, self._plan, self._coeffs, self._a_floor)
        ok = np.asarray(res.ok)
        if not ok.all():
            if self.on_nonfinite == "raise":
                bad = np.argwhere(~ok).tolist()
                raise NumericalError(
                    f"non-finite UIO step at step {self.k}, batch elements {bad[:10]}"
                    f"{'...' if len(bad) > 10 else ''}"
                )
            x_new = np.where(ok[..., None], res.x_hat, np.broadcast_to(self.x, res.x_hat.shape))
        else:
            x_new = res.x_hat
        self.z, self.x, self.last_ok, self.last_clamped = res.z, x_new, ok, clamped
        self.k += 1
        return self.x
