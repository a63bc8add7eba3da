"""The discrete state-dependent Riccati equation (SDRE) filter in predictor form.

DESIGN.md §3, paper eqs 5-7. All matrices are evaluated at the current estimate ``x̂(k)``. On a
linear time-invariant model this is exactly the one-step-predictor Kalman filter.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from frontal3d.errors import NumericalError
from frontal3d.filters.riccati import FilterStep
from frontal3d.filters.step import ObserverOptions, StepResult, riccati_terms_step, time_update
from frontal3d.models.protocol import SDCModel
from frontal3d.validation import as_array

__all__ = ["sdre", "sdre_predict", "sdre_step", "sdre_terms", "SDREFilter"]


def sdre_step(
    model: SDCModel,
    x: NDArray,
    P: NDArray,
    y: NDArray,
    u: NDArray,
    Q: NDArray,
    R: NDArray,
) -> FilterStep:
    """One batched SDRE predictor step.

    The open-loop prediction and the innovation come from the model's direct evaluation,
    ``model.step(x, u)`` and ``model.measure(x, u)``, which the :class:`~frontal3d.models.protocol.SDCModel`
    contract makes equal to ``A(x, u) x + B(x, u) u`` and ``C(x, u) x + D(x, u) u`` (each model's
    tests check it): ``B`` and ``D`` are never formed. ``A`` and ``C`` enter the gain and the
    Riccati update.

    Parameters
    ----------
    model : SDCModel
        The discrete model in SDC form.
    x : (..., n)
        Estimate ``x̂(k | k-1)``.
    P : (..., n, n)
        Its covariance.
    y : (..., p)
        Measurement at step ``k``.
    u : (..., m)
        Known input at step ``k``.
    Q : (n, n) or (..., n, n)
        Process-noise covariance.
    R : (p, p) or (..., p, p)
        Measurement-noise covariance.

    Returns
    -------
    FilterStep
        ``x̂(k+1 | k)``, ``P(k+1)`` and the per-element ``ok`` mask (see
        :func:`~frontal3d.filters.riccati.riccati_predictor_update`).
    """
    return sdre(model, x, P, y, u, Q=Q, R=R).predictor()


def sdre(
    model: SDCModel, x: NDArray, P: NDArray | None, y: NDArray, u: NDArray, *,
    Q: NDArray | None = None, R: NDArray | None = None, k: ArrayLike = 0, P0: NDArray | None = None,
    period: int | ArrayLike | None = None, schedule: NDArray | None = None,
    observer: ObserverOptions | None = None, filtered: bool = False,
) -> StepResult:  # fmt: skip
    """The SDRE filter's one composition (:class:`~frontal3d.filters.step.StepFunction`).

    :func:`sdre_terms` into the Riccati update; ``filtered`` also gives ``x(k|k)``, ``P(k|k)``.
    ``k``, ``P0``, ``period``, ``schedule`` and ``observer`` are not used (no switching).
    """
    return riccati_terms_step(sdre_terms(model, x, y, u), x, P, Q, R, filtered=filtered)


def sdre_terms(
    model: SDCModel, x: NDArray, y: NDArray, u: NDArray
) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """``(x_pred, innovation, A, C)`` of an SDRE step, in the order the Riccati update takes them.

    ``x_pred = model.step(x, u)`` (``== A x + B u``), ``innovation = y − model.measure(x, u)``
    (``== y − C x − D u``), ``A = model.A(x, u)``, ``C = model.C(x, u)``.
    """
    return model.step(x, u), y - model.measure(x, u), model.A(x, u), model.C(x, u)


def sdre_predict(
    model: SDCModel, x: NDArray, P: NDArray, u: NDArray, *, Q: NDArray, k: ArrayLike = 0,
    P0: NDArray | None = None, period: int | ArrayLike | None = None, schedule: NDArray | None = None,
) -> FilterStep:  # fmt: skip
    """The SDRE filter's open-loop step (no measurement): ``x⁺ = A x + B u``, ``P⁺ = A P Aᵀ + Q``.

    ``x⁺`` is ``model.step(x, u)`` (``== A x + B u`` by the SDC contract). ``k``, ``P0``,
    ``period``, ``schedule`` are not used.
    """
    return time_update(x, P, model.step(x, u), model.A(x, u), Q)


class SDREFilter:
    """Stateful wrapper around :func:`sdre_step` (one object or a batch).

    Parameters
    ----------
    model : SDCModel
        Discrete model in SDC form.
    x0 : array_like, shape (..., n)
        Initial estimate.
    P0 : array_like, shape (n, n) or (..., n, n)
        Initial covariance (symmetric positive definite).
    Q, R : array_like
        Process ``(n, n)`` and measurement ``(p, p)`` noise covariances.
    on_singular : {"raise", "hold"}, default "raise"
        What :meth:`step` does when an element's innovation covariance is singular or
        non-finite: raise :class:`~frontal3d.errors.NumericalError` naming the elements, or
        hold those elements unchanged and record them in :attr:`last_ok`.
    """

    def __init__(
        self,
        model: SDCModel,
        x0: ArrayLike,
        P0: ArrayLike,
        Q: ArrayLike,
        R: ArrayLike,
        *,
        on_singular: str = "raise",
    ) -> None:
        n, p = model.n_x, model.n_y
        if on_singular not in ("raise", "hold"):
            raise ValueError(f"on_singular: expected 'raise' or 'hold', got {on_singular!r}")
        self.model = model
        self.x = as_array(x0, name="x0", shape=("...", n)).copy()
        self.P0 = as_array(P0, name="P0", shape=("...", n, n)).copy()
        self.P = np.broadcast_to(self.P0, self.x.shape[:-1] + (n, n)).copy()
        self.Q = as_array(Q, name="Q", shape=("...", n, n))
        self.R = as_array(R, name="R", shape=("...", p, p))
        self.on_singular = on_singular
        self.k = 0
        self.last_ok = np.ones(self.x.shape[:-1], dtype=bool)

    def _advance(self, result: FilterStep) -> NDArray:
        if self.on_singular == "raise" and not np.all(result.ok):
            bad = np.argwhere(~np.asarray(result.ok)).tolist()
            raise NumericalError(
                f"singular or non-finite innovation covariance at step {self.k}, "
                f"batch elements {bad[:10]}{'...' if len(bad) > 10 else ''}"
            )
        self.x, self.P, self.last_ok = result.x, result.P, np.asarray(result.ok)
        self.k += 1
        return self.x

    def _checked(self, y: ArrayLike, u: ArrayLike) -> tuple[NDArray, NDArray]:
        y = as_array(y, name="y", shape=("...", self.model.n_y), finite=False)
        u = as_array(u, name="u", shape=("...", self.model.n_u), finite=False)
        return y, u

    def step(self, y: ArrayLike, u: ArrayLike) -> NDArray:
        """Take measurement ``y(k)`` and input ``u(k)``; return ``x̂(k+1 | k)``."""
        y, u = self._checked(y, u)
        return self._advance(sdre_step(self.model, self.x, self.P, y, u, self.Q, self.R))
