"""The switched SDRE filter: the SDRE step with its covariance reset on a schedule.

The paper's contribution (DESIGN.md §3): ``P`` is reset to its initial value ``P(0)`` every ``N_s``
steps (switching period ``N_s · dt_s``, the "switching frequency" of Remark 9), which keeps the
ratio of the largest to the smallest eigenvalue of ``P`` small (Remark 10) and keeps the gain
alive under model uncertainty. An explicit reset schedule (step indices) may be given instead.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from frontal3d.errors import InputDataError, ShapeError
from frontal3d.filters.riccati import FilterStep
from frontal3d.filters.sdre import SDREFilter, sdre_predict, sdre_terms
from frontal3d.filters.step import ObserverOptions, StepResult, riccati_terms_step
from frontal3d.models.protocol import SDCModel

__all__ = [
    "reset_due",
    "reset_covariance",
    "switched_sdre",
    "switched_sdre_predict",
    "switched_sdre_step",
    "SwitchedSDREFilter",
]


def _check_period(period: int | ArrayLike | None) -> None:
    if period is None:
        return
    if type(period) is int:  # the hot path of the bank: one period for every track
        if period < 1:
            raise ShapeError(f"period: expected a positive integer number of steps, got {period!r}")
        return
    if isinstance(period, np.ndarray) and period.dtype.kind in "iu" and period.size:  # the study's slab
        if period.min() < 1:
            bad = period.tolist()
            raise ShapeError(f"period: expected positive integer numbers of steps, got {bad!r:.80}")
        return
    p = np.asarray(period)
    if (p.dtype == object or p.size == 0 or not np.all(np.isfinite(p)) or np.any(p != np.round(p))
            or np.any(p < 1)):  # fmt: skip
        raise ShapeError(f"period: expected a positive integer number of steps, got {period!r}")


def reset_due(
    k_next: ArrayLike, *, period: int | ArrayLike | None, schedule: NDArray | None = None
) -> NDArray:
    """True where step index ``k_next`` is a reset instant.

    Parameters
    ----------
    k_next : int or array of int, shape (...)
        Index of the step whose covariance is being produced (``P(k_next)``).
    period : int, array of int (broadcast against ``k_next``) or None
        Reset when ``k_next`` is a positive multiple of ``period`` (``N_s``); an array gives each
        batch element its own period (a switching-period sweep in one batch).
    schedule : array of int, optional
        Explicit step indices at which ``P`` is reset (in addition to ``period``).

    Raises
    ------
    ShapeError
        If ``period`` is not a positive integer.
    """
    _check_period(period)
    k_next = np.asarray(k_next)
    due = None
    if period is not None:
        p = period if type(period) is int else np.asarray(period, dtype=np.int64)
        due = (k_next > 0) & (k_next % p == 0)
    if schedule is not None:
        listed = np.isin(k_next, schedule)
        due = listed if due is None else due | listed
    return np.zeros(k_next.shape, dtype=bool) if due is None else due


def switched_sdre_step(
    model: SDCModel,
    x: NDArray,
    P: NDArray,
    y: NDArray,
    u: NDArray,
    Q: NDArray,
    R: NDArray,
    *,
    P0: NDArray,
    k: ArrayLike,
    period: int | None,
    schedule: NDArray | None = None,
) -> tuple[FilterStep, NDArray]:
    """One batched switched-SDRE step.

    Identical to :func:`~frontal3d.filters.sdre.sdre_step`, then ``P(k+1) := P0`` where
    ``k + 1`` is a reset instant (see :func:`reset_due`).

    Parameters
    ----------
    model, x, P, y, u, Q, R
        As for :func:`~frontal3d.filters.sdre.sdre_step`.
    P0 : (n, n) or (..., n, n)
        The covariance to reset to.
    k : int or array of int, shape (...)
        Index of the current step (steps taken so far); one per batch element allowed, so that
        tracks born at different times keep their own schedule.
    period : int or None
        ``N_s``: reset every ``period`` steps.
    schedule : array of int, optional
        Explicit reset step indices.

    Returns
    -------
    (FilterStep, numpy.ndarray of bool, shape (...))
        The step result and where a reset happened.
    """
    res = switched_sdre(model, x, P, y, u, Q=Q, R=R, k=k, P0=P0, period=period, schedule=schedule)
    return res.predictor(), res.reset


def switched_sdre(
    model: SDCModel, x: NDArray, P: NDArray | None, y: NDArray, u: NDArray, *,
    Q: NDArray | None = None, R: NDArray | None = None, k: ArrayLike = 0, P0: NDArray | None = None,
    period: int | ArrayLike | None = None, schedule: NDArray | None = None,
    observer: ObserverOptions | None = None, filtered: bool = False,
) -> StepResult:  # fmt: skip
    """The switched SDRE filter's one composition (:class:`~frontal3d.filters.step.StepFunction`).

    The SDRE step (:func:`~frontal3d.filters.sdre.sdre_terms` into the Riccati update), then
    ``P(k+1) := P0`` where ``k + 1`` is a reset instant of ``period`` (``N_s``; an int or an array
    of them broadcast against the batch) and/or ``schedule`` (:func:`reset_due`); ``reset`` says
    where. ``filtered`` also gives ``x(k|k)``, ``P(k|k)`` (from ``P(k)``, before any reset).
    ``observer`` is not used.
    """
    if P0 is None:
        raise InputDataError("switched_sdre: give P0, the covariance the switching resets to")
    if period is None and schedule is None:
        raise ShapeError("switched filter needs a reset period or a schedule, got neither")
    res = riccati_terms_step(sdre_terms(model, x, y, u), x, P, Q, R, filtered=filtered)
    due = reset_due(np.asarray(k) + 1, period=period, schedule=schedule)
    if due.shape != res.ok.shape:
        due = np.broadcast_to(due, res.ok.shape)
    return res._replace(P=reset_covariance(res.predictor(), P0, due).P, reset=due)


def switched_sdre_predict(
    model: SDCModel, x: NDArray, P: NDArray, u: NDArray, *, Q: NDArray, k: ArrayLike = 0,
    P0: NDArray | None = None, period: int | ArrayLike | None = None, schedule: NDArray | None = None,
) -> FilterStep:  # fmt: skip
    """The switched filter's open-loop step (a frame without a measurement).

    :func:`~frontal3d.filters.sdre.sdre_predict`, then ``P(k+1) := P0`` where ``k + 1`` is a reset
    instant: the schedule runs on whether or not the frame had a measurement.
    """
    if P0 is None:
        raise InputDataError("switched_sdre: give P0, the covariance the switching resets to")
    res = sdre_predict(model, x, P, u, Q=Q)
    due = reset_due(np.asarray(k) + 1, period=period, schedule=schedule)
    if due.shape != res.ok.shape:
        due = np.broadcast_to(due, res.ok.shape)
    return reset_covariance(res, P0, due)


def reset_covariance(res: FilterStep, P0: NDArray, due: NDArray) -> FilterStep:
    """The switching of the switched SDRE filter: ``P(k+1) := P0`` where ``due``.

    Parameters
    ----------
    res : FilterStep
        A predictor step (``x(k+1|k)``, ``P(k+1)``).
    P0 : (n, n) or (..., n, n)
        The covariance to reset to.
    due : numpy.ndarray of bool, shape (...)
        Where to reset (:func:`reset_due` of ``k + 1``).

    Returns
    -------
    FilterStep
        ``res`` itself when nothing is due, else a copy with the reset covariances.
    """
    due = np.asarray(due, dtype=bool)
    if not due.any():
        return res
    P_new = np.where(due[..., None, None], np.broadcast_to(P0, res.P.shape), res.P)
    return FilterStep(res.x, P_new, res.ok)


class SwitchedSDREFilter(SDREFilter):
    """Stateful switched SDRE filter (see :func:`switched_sdre_step`).

    Parameters
    ----------
    model, x0, P0, Q, R, on_singular
        As for :class:`~frontal3d.filters.sdre.SDREFilter`.
    period : int or None
        ``N_s``, steps between covariance resets (must be >= 1).
    schedule : sequence of int, optional
        Explicit reset step indices instead of, or on top of, ``period``.

    Attributes
    ----------
    n_resets : int
        Number of reset instants so far.
    """

    def __init__(
        self,
        model: SDCModel,
        x0: ArrayLike,
        P0: ArrayLike,
        Q: ArrayLike,
        R: ArrayLike,
        *,
        period: int | None,
        schedule: ArrayLike | None = None,
        on_singular: str = "raise",
    ) -> None:
        super().__init__(model, x0, P0, Q, R, on_singular=on_singular)
        _check_period(period)
        if period is None and schedule is None:
            raise ShapeError("switched filter needs a reset period or a schedule, got neither")
        self.period = None if period is None else int(period)
        self.schedule = None if schedule is None else np.asarray(schedule, dtype=int)
        self.n_resets = 0

    def step(self, y: ArrayLike, u: ArrayLike) -> NDArray:
        """Take ``y(k)``, ``u(k)``; return ``x̂(k+1 | k)``, resetting ``P`` when due."""
        y, u = self._checked(y, u)
        res, due = switched_sdre_step(
            self.model, self.x, self.P, y, u, self.Q, self.R,
            P0=self.P0, k=self.k, period=self.period, schedule=self.schedule,
        )
        x_next = self._advance(res)  # raises before counting when the step fails
        self.n_resets += int(np.any(due))
        return x_next
