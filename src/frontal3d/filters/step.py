"""The one signature of a filter step: what every registered filter takes and returns.

Each filter module defines its composition with this signature (:class:`StepFunction`):
``sdre`` (:mod:`frontal3d.filters.sdre`), ``switched_sdre`` (:mod:`frontal3d.filters.switched`),
``ekf`` (:mod:`frontal3d.filters.ekf`) and the UIO adapter of :mod:`frontal3d.filters.registry`,
which maps the names to them. A step ignores the options that are not its own (``P0``, ``period``
and ``schedule`` are the switched filter's, ``observer`` the UIO's, ``Q``/``R``/``P`` the Riccati
filters'), so that one call serves every filter of a comparison.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from frontal3d.errors import InputDataError
from frontal3d.filters.riccati import (
    FilterStep,
    riccati_predictor_update,
    riccati_update_filtered,
    symmetrize,
)
from frontal3d.filters.uio import D_Q1, DEFAULT_PARALLAX_FLOOR_MPS
from frontal3d.models.protocol import SDCModel

__all__ = ["StepResult", "StepFunction", "PredictFunction", "ObserverOptions", "riccati_terms_step",
           "time_update"]


class StepResult(NamedTuple):
    """What one registered step returns (batched over the leading axes ``(...)``).

    Attributes
    ----------
    x : numpy.ndarray, shape (..., n)
        The state carried to the next step: ``x̂(k+1 | k)`` (Riccati filters) or the observer
        state ``z(k+1)`` (UIO). Held where ``ok`` is False.
    P : numpy.ndarray, shape (..., n, n), or None
        ``P(k+1)`` (after the switched filter's reset); None for the UIO.
    ok : numpy.ndarray of bool, shape (...)
        False where the step failed (singular or non-finite innovation covariance, non-finite
        numbers); ``x`` and ``P`` are then the inputs.
    x_now : numpy.ndarray, shape (..., n), or None
        The estimate at the instant of ``y(k)``: the filtered ``x(k|k)`` of a Riccati filter when
        asked for (``filtered=True``, else None), the UIO's ``x̂(k) = z(k) − E y(k)`` always.
    P_now : numpy.ndarray, shape (..., n, n), or None
        ``P(k|k)`` with ``x_now`` of a Riccati filter; None otherwise.
    reset : numpy.ndarray of bool, shape (...)
        Where ``P(k+1)`` was reset to ``P0`` (the switched filter's switching); all False for the
        other filters.
    """

    x: NDArray
    P: NDArray | None
    ok: NDArray
    x_now: NDArray | None
    P_now: NDArray | None
    reset: NDArray

    def predictor(self) -> FilterStep:
        """``(x, P, ok)`` as the :class:`~frontal3d.filters.riccati.FilterStep` of the pure steps."""
        return FilterStep(self.x, self.P, self.ok)


@dataclass(frozen=True)
class ObserverOptions:
    """Design of the UIO (:func:`~frontal3d.filters.uio.uio_step`).

    Attributes
    ----------
    D_dir : array_like, shape (3,) or (3, q)
        Direction of the unknown input (default :data:`~frontal3d.filters.uio.D_Q1`, the object's
        lateral velocity).
    poles_ct : tuple of float, optional
        Continuous-time poles (rad/s); default the module's.
    poles : tuple of float, optional
        Discrete poles instead.
    parallax_floor_mps : float
        Clamp floor of the closed-form gain (m/s).
    """

    D_dir: ArrayLike = field(default_factory=lambda: D_Q1)
    poles_ct: ArrayLike | None = None
    poles: ArrayLike | None = None
    parallax_floor_mps: float = DEFAULT_PARALLAX_FLOOR_MPS


class StepFunction(Protocol):
    """The signature of every registered step."""

    def __call__(
        self,
        model: SDCModel,
        x: NDArray,
        P: NDArray | None,
        y: NDArray,
        u: NDArray,
        *,
        Q: NDArray | None = None,
        R: NDArray | None = None,
        k: ArrayLike = 0,
        P0: NDArray | None = None,
        period: int | ArrayLike | None = None,
        schedule: NDArray | None = None,
        observer: ObserverOptions | None = None,
        filtered: bool = False,
    ) -> StepResult:
        """One batched step from ``x(k)``, ``P(k)``, ``y(k)``, ``u(k)``.

        ``k`` is the index of the current step (steps taken so far), per element or shared.
        """
        ...


def riccati_terms_step(
    terms: tuple[NDArray, NDArray, NDArray, NDArray],
    x: NDArray,
    P: NDArray | None,
    Q: NDArray | None,
    R: NDArray | None,
    *,
    filtered: bool,
) -> StepResult:
    """The Riccati update of a filter's ``(x_pred, innovation, A, C)`` terms, as a :class:`StepResult`.

    ``filtered`` also gives ``x(k|k)``, ``P(k|k)`` from the same solve of ``S``
    (:func:`~frontal3d.filters.riccati.riccati_update_filtered`).
    """
    if Q is None or R is None or P is None:
        raise InputDataError("a Riccati filter step needs P, Q and R")
    if filtered:
        step, xf, Pf = riccati_update_filtered(x, P, *terms, Q, R)
    else:
        step, xf, Pf = riccati_predictor_update(x, P, *terms, Q, R), None, None
    return StepResult(step.x, step.P, step.ok, xf, Pf, np.zeros(step.ok.shape, dtype=bool))


class PredictFunction(Protocol):
    """The signature of a registered open-loop step (a frame without a measurement)."""

    def __call__(
        self,
        model: SDCModel,
        x: NDArray,
        P: NDArray,
        u: NDArray,
        *,
        Q: NDArray,
        k: ArrayLike = 0,
        P0: NDArray | None = None,
        period: int | ArrayLike | None = None,
        schedule: NDArray | None = None,
    ) -> FilterStep:
        """``x(k+1 | k−1) = step(x, u)``, ``P(k+1) = F P Fᵀ + Q`` (then the filter's own switching)."""
        ...


def time_update(x: NDArray, P: NDArray, x_pred: NDArray, F: NDArray, Q: NDArray) -> FilterStep:
    """The time update without a measurement: ``x⁺ = x_pred``, ``P⁺ = F P Fᵀ + Q`` (symmetric).

    ``ok`` is False where ``x⁺`` or ``P⁺`` is not finite; there ``x`` and ``P`` are returned.
    """
    with np.errstate(invalid="ignore", over="ignore"):
        P_new = symmetrize(F @ P @ np.swapaxes(F, -1, -2) + Q)
    ok = np.isfinite(x_pred).all(axis=-1) & np.isfinite(P_new).all(axis=(-2, -1))
    if not ok.all():
        x_pred = np.where(ok[..., None], x_pred, x)
        P_new = np.where(ok[..., None, None], P_new, P)
    return FilterStep(x_pred, P_new, ok)
