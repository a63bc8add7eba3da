"""What the simulation study returns: running sums over runs, trajectories, a batch's result.

:func:`frontal3d.sim.study.simulate_batch` and :func:`~frontal3d.sim.study.simulate_chunk` return a
:class:`BatchResult`; the Monte Carlo study folds the :class:`RunningStats` of its chunks
(:meth:`RunningStats.merged`). Errors are ``e = s − x̂`` in the state's units (``s1, s2``
dimensionless, ``s3`` in 1/m).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from frontal3d.errors import InputDataError

__all__ = ["RunningStats", "Trajectories", "BatchResult", "diverged_times"]


@dataclass
class RunningStats:
    """Running sums over the runs of a batch (or of many batches, see :meth:`merged`).

    Attributes
    ----------
    columns : tuple of str
        Estimator names, the ``C`` axis.
    dt_s : float
        Sample period (s).
    n_runs : int
        Runs simulated.
    n_valid : numpy.ndarray of int, shape (C,)
        Runs that did not diverge, per column (the runs the sums are over).
    sum_err, sum_sq_err, sum_abs_err : numpy.ndarray, shape (T + 1, C, 3)
        ``Σ_runs e``, ``Σ_runs e²`` and ``Σ_runs |e|`` per sample, column and state.
    cond_columns : tuple of str
        Columns whose covariance ratio is recorded (the Riccati-based estimators).
    cond_every : int
        Samples between two records of the ratio.
    sum_cond : numpy.ndarray, shape (T_c, C_c)
        ``Σ_runs λmax(P) / λmin(P)`` at samples ``0, cond_every, 2 cond_every, ...``.
    """

    columns: tuple[str, ...]
    dt_s: float
    n_runs: int
    n_valid: NDArray
    sum_err: NDArray
    sum_sq_err: NDArray
    sum_abs_err: NDArray
    cond_columns: tuple[str, ...]
    cond_every: int
    sum_cond: NDArray

    @property
    def t_s(self) -> NDArray:
        """Sample times (s), shape ``(T + 1,)``."""
        return np.arange(self.sum_err.shape[0]) * self.dt_s

    @property
    def cond_t_s(self) -> NDArray:
        """Times (s) of the covariance-ratio records, shape ``(T_c,)``."""
        return np.arange(self.sum_cond.shape[0]) * self.cond_every * self.dt_s

    def column(self, name: str) -> int:
        """Index of column ``name``."""
        try:
            return self.columns.index(name)
        except ValueError:
            raise InputDataError(f"no estimator column {name!r}; have {list(self.columns)}") from None

    def _per_run(self, total: NDArray, n: NDArray) -> NDArray:
        with np.errstate(invalid="ignore", divide="ignore"):
            return total / np.where(n > 0, n, np.nan)

    def mean_err(self) -> NDArray:
        """Mean error over the valid runs, ``(T + 1, C, 3)`` (NaN where no run is valid)."""
        return self._per_run(self.sum_err, self.n_valid[:, None])

    def mean_abs_err(self) -> NDArray:
        """Mean absolute error over the valid runs, ``(T + 1, C, 3)``."""
        return self._per_run(self.sum_abs_err, self.n_valid[:, None])

    def mean_sq_err(self) -> NDArray:
        """Mean squared error over the valid runs, ``(T + 1, C, 3)``."""
        return self._per_run(self.sum_sq_err, self.n_valid[:, None])

    def var_err(self) -> NDArray:
        """Variance of the error over the valid runs (``ddof = 0``), ``(T + 1, C, 3)``."""
        m = self.mean_err()
        return np.maximum(self.mean_sq_err() - m * m, 0.0)

    def mean_cond(self) -> NDArray:
        """Mean of ``λmax(P) / λmin(P)`` over the valid runs, ``(T_c, C_c)``."""
        idx = [self.column(c) for c in self.cond_columns]
        return self._per_run(self.sum_cond, self.n_valid[idx])

    def merged(self, other: RunningStats) -> RunningStats:
        """The statistics of both sets of runs (sums added; ``self`` first, for reproducibility)."""
        if (
            other.columns != self.columns
            or other.cond_columns != self.cond_columns
            or other.sum_err.shape != self.sum_err.shape
            or other.cond_every != self.cond_every
            or other.dt_s != self.dt_s
        ):
            raise InputDataError(
                "cannot merge statistics of different studies (columns, shapes or dt differ)"
            )
        return RunningStats(
            columns=self.columns,
            dt_s=self.dt_s,
            n_runs=self.n_runs + other.n_runs,
            n_valid=self.n_valid + other.n_valid,
            sum_err=self.sum_err + other.sum_err,
            sum_sq_err=self.sum_sq_err + other.sum_sq_err,
            sum_abs_err=self.sum_abs_err + other.sum_abs_err,
            cond_columns=self.cond_columns,
            cond_every=self.cond_every,
            sum_cond=self.sum_cond + other.sum_cond,
        )


@dataclass
class Trajectories:
    """Full trajectories of a (small) batch, for plots of true vs estimated states.

    Attributes
    ----------
    columns : tuple of str
        Estimator names, the ``C`` axis.
    t_s : numpy.ndarray, shape (T + 1,)
        Sample times (s).
    truth : numpy.ndarray, shape (T + 1, B, 3)
        True states.
    estimates : numpy.ndarray, shape (T + 1, C, B, 3)
        Each estimator's estimate of the state at each sample.
    cond_columns : tuple of str
        Columns of ``cond``.
    cond_t_s : numpy.ndarray, shape (T_c,)
    cond : numpy.ndarray, shape (T_c, C_c, B)
        ``λmax(P) / λmin(P)`` per run.
    """

    columns: tuple[str, ...]
    t_s: NDArray
    truth: NDArray
    estimates: NDArray
    cond_columns: tuple[str, ...]
    cond_t_s: NDArray
    cond: NDArray

    def estimate(self, name: str) -> NDArray:
        """Estimates of column ``name``, ``(T + 1, B, 3)``."""
        return self.estimates[:, self.columns.index(name)]


@dataclass
class BatchResult:
    """Result of :func:`simulate_batch` / :func:`simulate_chunk`.

    Attributes
    ----------
    stats : RunningStats
        Sums over the runs that did not diverge (per column).
    diverged : numpy.ndarray of bool, shape (C, B)
        Which runs diverged, per column.
    diverged_at : numpy.ndarray of int, shape (C, B)
        Sample index of the first divergence (-1 for runs that did not diverge).
    vc_scale : numpy.ndarray, shape (B, 3)
        The velocity factors the estimators were given.
    trajectories : Trajectories or None
        Only when asked for.
    """

    stats: RunningStats
    diverged: NDArray
    diverged_at: NDArray
    vc_scale: NDArray
    trajectories: Trajectories | None = None


def diverged_times(result: BatchResult) -> dict[str, list[float]]:
    """Time (s) of the first divergence of every diverged run, per column (empty lists if none)."""
    dt = result.stats.dt_s
    return {
        col: [float(k * dt) for k in result.diverged_at[c][result.diverged[c]]]
        for c, col in enumerate(result.stats.columns)
    }
