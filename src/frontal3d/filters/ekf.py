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

from frontal3d.filters.riccati import FilterStep, riccati_predictor_update
from frontal3d.filters.sdre import SDREFilter
from frontal3d.models.protocol import SDCModel

__all__ = ["ekf_step", "ekf_terms", "ExtendedKalmanFilter"]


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
    return riccati_predictor_update(x, P, *ekf_terms(model, x, y, u), Q, R)


def ekf_terms(
    model: SDCModel, x: NDArray, y: NDArray, u: NDArray
) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """``(x_pred, innovation, F, H)`` of an EKF step, in the order the Riccati update takes them.

    ``x_pred = model.step(x, u)``, ``innovation = y − model.measure(x, u)``, and the Jacobians
    ``F = model.step_jacobian(x, u)``, ``H = model.measure_jacobian(x, u)``.
    """
    return model.step(x, u), y - model.measure(x, u), model.step_jacobian(x, u), model.measure_jacobian(x, u)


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
