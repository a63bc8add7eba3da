"""The extended Kalman filter baseline, in the same predictor form as the SDRE filter.

DESIGN.md §3: the same discrete model, linearised by its Jacobians instead of factorised in SDC
form. With ``F = d step / d x`` and ``H = d measure / d x`` evaluated at ``x̂(k)``::

    x̂⁺ = step(x̂, u) + F P Hᵀ (H P Hᵀ + R)⁻¹ (y − measure(x̂, u))
    P⁺  = F P Fᵀ + Q − F P Hᵀ (H P Hᵀ + R)⁻¹ H P Fᵀ

This is the one-step-predictor form of the textbook EKF (FilterPy's ``ExtendedKalmanFilter`` runs
update-then-predict on the same equations); on a linear model it equals the SDRE filter exactly.
"""

from __future__ import annotations

from numpy.typing import ArrayLike, NDArray

from frontal3d.filters.riccati import FilterStep
from frontal3d.filters.sdre import SDREFilter
from frontal3d.filters.step import ObserverOptions, StepResult, riccati_terms_step, time_update
from frontal3d.models.protocol import SDCModel

__all__ = ["ekf", "ekf_predict", "ekf_step", "ekf_terms", "ExtendedKalmanFilter"]


def ekf_step(
    model: SDCModel,
    x: NDArray,
    P: NDArray,
    y: NDArray,
    u: NDArray,
    Q: NDArray,
    R: NDArray,
) -> FilterStep:
    """One batched EKF predictor step.

    Parameters
    ----------
    model : SDCModel
        The discrete model; only ``step``, ``measure`` and their Jacobians are used.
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
    return ekf(model, x, P, y, u, Q=Q, R=R).predictor()


def ekf(
    model: SDCModel, x: NDArray, P: NDArray | None, y: NDArray, u: NDArray, *,
    Q: NDArray | None = None, R: NDArray | None = None, k: ArrayLike = 0, P0: NDArray | None = None,
    period: int | ArrayLike | None = None, schedule: NDArray | None = None,
    observer: ObserverOptions | None = None, filtered: bool = False,
) -> StepResult:  # fmt: skip
    """The EKF's one composition (:class:`~frontal3d.filters.step.StepFunction`).

    :func:`ekf_terms` into the Riccati update; ``filtered`` also gives ``x(k|k)``, ``P(k|k)``.
    ``k``, ``P0``, ``period``, ``schedule`` and ``observer`` are not used.
    """
    return riccati_terms_step(ekf_terms(model, x, y, u), x, P, Q, R, filtered=filtered)


def ekf_terms(
    model: SDCModel, x: NDArray, y: NDArray, u: NDArray
) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """``(x_pred, innovation, F, H)`` of an EKF step, in the order the Riccati update takes them.

    ``x_pred = model.step(x, u)``, ``innovation = y − model.measure(x, u)``, and the Jacobians
    ``F = model.step_jacobian(x, u)``, ``H = model.measure_jacobian(x, u)``.
    """
    return model.step(x, u), y - model.measure(x, u), model.step_jacobian(x, u), model.measure_jacobian(x, u)


def ekf_predict(
    model: SDCModel, x: NDArray, P: NDArray, u: NDArray, *, Q: NDArray, k: ArrayLike = 0,
    P0: NDArray | None = None, period: int | ArrayLike | None = None, schedule: NDArray | None = None,
) -> FilterStep:  # fmt: skip
    """The EKF's open-loop step (no measurement): ``x⁺ = f(x, u)``, ``P⁺ = F P Fᵀ + Q``.

    ``k``, ``P0``, ``period``, ``schedule`` are not used.
    """
    return time_update(x, P, model.step(x, u), model.step_jacobian(x, u), Q)


class ExtendedKalmanFilter(SDREFilter):
    """Stateful wrapper around :func:`ekf_step` (one object or a batch).

    Parameters
    ----------
    model, x0, P0, Q, R, on_singular
        As for :class:`~frontal3d.filters.sdre.SDREFilter`.
    """

    def step(self, y: ArrayLike, u: ArrayLike) -> NDArray:
        """Take measurement ``y(k)`` and input ``u(k)``; return ``x̂(k+1 | k)``."""
        y, u = self._checked(y, u)
        return self._advance(ekf_step(self.model, self.x, self.P, y, u, self.Q, self.R))
