"""Run the paper's simulation study (§IV): the truth and the four estimators, batched over runs.

One call of :func:`simulate_batch` integrates the true system of ``n_runs`` runs and steps every
estimator over all of them at once: each estimator takes ONE vectorised step per sample over the
batch, through the filter registry (:data:`frontal3d.filters.registry.FILTERS`: the same step
functions the framework's estimator bank calls). The SDRE filter, the switched filter of the design
and those of a switching-period sweep share one ``"switched_sdre"`` call over a ``(periods, runs)``
batch, each row with its own period; the SDRE row's period exceeds the run, so no reset is ever due
and the row is the SDRE step exactly (the switched filter is the SDRE step plus a reset schedule).

Estimators (the columns of the results):

``uio``
    ``FILTERS["uio"]``, unknown input along ``D`` (design). Its estimate at sample ``k`` is
    ``x̂(k) = z(k) − E y(k)`` (it uses ``y(k)``).
``sdre``, ``switched_sdre``, ``switched_sdre@N``
    ``FILTERS["switched_sdre"]`` in predictor form (for ``sdre`` with no reset instant in the run,
    which is ``FILTERS["sdre"]`` exactly); the switched ones reset
    ``P := P0`` when :func:`~frontal3d.filters.switched.reset_due` says so (period ``N_s`` of the
    design, or ``N`` of the sweep). Estimate at sample ``k``: ``x̂(k | k−1)``.
``ekf``
    ``FILTERS["ekf"]``, same timing as the SDRE filters.

All start from ``x̂(0) = [y1(0), y2(0), f s3(0)]`` (``f`` = ``initial_inverse_depth_factor``) and
``P(0) = P0``, and are given ``u = [c ⊙ v_c(t), omega_c(t), 1]`` where ``c`` is the scenario's
velocity factor (fixed, or ``U(lo, hi)`` per run and element). Errors are ``e = s − x̂`` (paper
eq. 8), in the state's units (``s1, s2`` dimensionless, ``s3`` in 1/m).

**Divergence.** A run of an estimator diverges at the first sample where its estimate is
non-finite, has ``s3 <= 0``, ``s3 >`` ``max_inverse_depth_per_m`` or ``|s1|, |s2| >``
``max_abs_image_ratio``, or its step reports a singular innovation covariance. That run is
counted and excluded (for that estimator only) from every average; its estimator state is then
re-seeded with finite values so that the batch goes on. The running sums weight a run out from
the sample it diverges at; its earlier samples are removed by :func:`simulate_chunk`, which replays
just the diverged runs up to their divergence (the simulation is deterministic given its seed, and
every run's random draws are the same whichever runs are replayed) and subtracts their sums.

**Randomness.** One ``numpy.random.Generator`` per batch, from its ``SeedSequence``: first the
velocity factors ``(n_runs, 3)``, then per block of :data:`NOISE_BLOCK_STEPS` samples (the last
block holds what is left of the ``n_steps + 1`` samples) the measurement noise ``(block, n_runs, 2)``
and the process noise ``(block, n_runs, 3)``. The draws do not depend on which estimators or sweep
periods are run.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
from numpy.typing import NDArray

from frontal3d.errors import InputDataError, NumericalError
from frontal3d.filters.registry import FILTERS, observer_estimate, observer_state
from frontal3d.filters.step import ObserverOptions
from frontal3d.models.sfm3d import SFM3DModel, state_from_point
from frontal3d.sim.results import BatchResult, RunningStats, Trajectories, diverged_times
from frontal3d.sim.scenario import DivergenceBound, Scenario
from frontal3d.sim.truth import TruthInputs, rk4_truth_step, truth_inputs

__all__ = [
    "FILTER_NAMES",
    "FILTER_LABELS",
    "NOISE_BLOCK_STEPS",
    "DEFAULT_COND_EVERY",
    "sweep_column",
    "diverged_estimates",
    "diverged_times",
    "RunningStats",
    "Trajectories",
    "BatchResult",
    "simulate_batch",
    "simulate_chunk",
    "run_scenario",
]

#: The four estimators of every comparison, in report order.
FILTER_NAMES: tuple[str, ...] = ("uio", "sdre", "switched_sdre", "ekf")
#: Display names.
FILTER_LABELS: dict[str, str] = {name: FILTERS[name].label for name in FILTER_NAMES}
#: Samples per block of pre-drawn noise (fixes the order of the random draws).
NOISE_BLOCK_STEPS = 1000
#: The eigenvalue ratio of ``P`` is recorded every this many samples (20 ms at 1 kHz: 25 points per
#: switching period of the design).
DEFAULT_COND_EVERY = 20


def sweep_column(period_steps: int) -> str:
    """Column name of the switched filter run at switching period ``period_steps`` in a sweep."""
    return f"switched_sdre@{int(period_steps)}"


def _layout(sweep_periods: Sequence[int], design_period: int) -> tuple[tuple[str, ...], list[int | None]]:
    """Internal column order: the Riccati slab (sdre, switched, sweep...), then ekf, then uio."""
    periods: list[int | None] = [None, design_period, *[int(p) for p in sweep_periods]]
    slab = ("sdre", "switched_sdre", *[sweep_column(p) for p in sweep_periods])
    return slab + ("ekf", "uio"), periods


def _draw_factors(rng: np.random.Generator, scenario: Scenario, n_runs: int) -> NDArray:
    if scenario.vc_scale_range is not None:
        lo, hi = scenario.vc_scale_range
        return rng.uniform(lo, hi, size=(n_runs, 3))
    assert scenario.vc_scale is not None  # guaranteed by the scenario checks
    return np.broadcast_to(scenario.vc_scale, (n_runs, 3)).copy()


class _Noise:
    """Block-wise pre-drawn noise, in a fixed draw order (see the module docstring)."""

    def __init__(
        self, rng: np.random.Generator, scenario: Scenario, n_runs: int, *, select: NDArray | None = None
    ) -> None:
        self.rng = rng
        self.n_runs = n_runs
        self.select = select
        self.n_samples = scenario.n_steps + 1
        self.meas_std = scenario.measurement_noise_std
        self.proc_std = scenario.process_noise_std * np.sqrt(scenario.dt_s)
        self.on_meas = bool(np.any(self.meas_std > 0))
        self.on_proc = bool(np.any(self.proc_std > 0))
        self.block = -1
        self.meas: NDArray | None = None
        self.proc: NDArray | None = None

    def _load(self, block: int) -> None:
        while self.block < block:
            self.block += 1
            size = min(NOISE_BLOCK_STEPS, self.n_samples - self.block * NOISE_BLOCK_STEPS)
            shape = (size, self.n_runs)
            self.meas = self.rng.standard_normal(shape + (2,)) * self.meas_std if self.on_meas else None
            self.proc = self.rng.standard_normal(shape + (3,)) * self.proc_std if self.on_proc else None
            if self.select is not None:  # every run's draws, whichever runs are simulated
                self.meas = None if self.meas is None else self.meas[:, self.select]
                self.proc = None if self.proc is None else self.proc[:, self.select]

    def measurement(self, k: int) -> NDArray | None:
        """Measurement noise of sample ``k`` ``(B, 2)``, or None when off."""
        self._load(k // NOISE_BLOCK_STEPS)
        return None if self.meas is None else self.meas[k % NOISE_BLOCK_STEPS]

    def process(self, k: int) -> NDArray | None:
        """Process noise added on the step ``k -> k + 1`` ``(B, 3)``, or None when off."""
        self._load(k // NOISE_BLOCK_STEPS)
        return None if self.proc is None else self.proc[k % NOISE_BLOCK_STEPS]


def diverged_estimates(x: NDArray, bound: DivergenceBound) -> NDArray:
    """True where estimates ``x (..., 3)`` count as diverged (see the module docstring).

    Non-finite values, ``s3 <= 0``, ``s3 > bound.max_inverse_depth_per_m`` or
    ``|s1|, |s2| > bound.max_abs_image_ratio``. Returns a bool array of shape ``(...)``.
    """
    with np.errstate(invalid="ignore"):
        good = (
            (np.abs(x[..., 0]) <= bound.max_abs_image_ratio)
            & (np.abs(x[..., 1]) <= bound.max_abs_image_ratio)
            & (x[..., 2] > 0)
            & (x[..., 2] <= bound.max_inverse_depth_per_m)
        )
    return ~good


def _cond_ratio(P: NDArray) -> NDArray:
    ev = np.linalg.eigvalsh(P)
    with np.errstate(divide="ignore", invalid="ignore"):
        return ev[..., -1] / ev[..., 0]


def simulate_batch(
    scenario: Scenario,
    n_runs: int,
    seed: np.random.SeedSequence | int,
    *,
    sweep_periods: Sequence[int] = (),
    exclude: NDArray | None = None,
    select: Sequence[int] | None = None,
    n_steps: int | None = None,
    record_trajectories: bool = False,
    cond_every: int = DEFAULT_COND_EVERY,
    inputs: TruthInputs | None = None,
    progress: Callable[[int], None] | None = None,
) -> BatchResult:
    """Simulate ``n_runs`` runs of ``scenario`` and every estimator, in one batch (one pass).

    The sums weight a run of an estimator out from the sample at which it diverges, but keep its
    earlier samples; :func:`simulate_chunk` removes those (use it for clean statistics).

    Parameters
    ----------
    scenario : Scenario
        The scenario (its ``runs`` is ignored here: ``n_runs`` is simulated).
    n_runs : int
        Batch size ``B``.
    seed : numpy.random.SeedSequence or int
        Seed of the batch's random draws.
    sweep_periods : sequence of int, optional
        Extra switched-SDRE columns, one per switching period (steps).
    exclude : numpy.ndarray of bool, shape (C, B_sel), optional
        Runs to leave out of the sums from the start, in the internal column order of the result
        (``B_sel`` is the number of simulated runs).
    select : sequence of int, optional
        Simulate only these runs of the ``n_runs``-run batch (their random draws are those they
        have in the whole batch); default all.
    n_steps : int, optional
        Stop after this many samples (default the scenario's); the sums then have
        ``n_steps + 1`` rows.
    record_trajectories : bool, default False
        Also keep the full trajectories (memory ``O(T C B)``: only for a few runs).
    cond_every : int, default 20
        Samples between records of ``λmax(P) / λmin(P)``.
    inputs : TruthInputs, optional
        Pre-tabulated true inputs (computed if omitted).
    progress : callable, optional
        Called with the number of samples just advanced (every 500 samples and at the end).

    Returns
    -------
    BatchResult
    """
    if n_runs < 1:
        raise InputDataError(f"n_runs: expected >= 1, got {n_runs}")
    if cond_every < 1:
        raise InputDataError(f"cond_every: expected >= 1, got {cond_every}")
    for p in sweep_periods:
        if int(p) != p or p < 1:
            raise InputDataError(f"sweep period: expected a positive integer number of steps, got {p!r}")
    T = scenario.n_steps if n_steps is None else int(n_steps)
    if not 0 <= T <= scenario.n_steps:
        raise InputDataError(f"n_steps: expected 0..{scenario.n_steps}, got {n_steps}")
    sel = np.arange(n_runs) if select is None else np.asarray(select, dtype=np.int64)
    if sel.ndim != 1 or sel.size == 0 or sel.min() < 0 or sel.max() >= n_runs:
        raise InputDataError(f"select: expected run indices in 0..{n_runs - 1}, got {select!r:.80}")
    B = sel.size
    design = scenario.design
    columns, periods = _layout(sweep_periods, design.switching_period_steps)
    C = len(columns)
    G = len(periods)  # Riccati slab size
    i_ekf, i_uio = G, G + 1
    cond_columns = columns[: G + 1]
    if inputs is None:
        inputs = truth_inputs(
            scenario.motion, dt_s=scenario.dt_s, n_steps=T, substeps=scenario.truth_substeps
        )
    model = SFM3DModel(dt_s=scenario.dt_s)
    Q, R, P0 = design.Q, design.R, design.P0
    div = scenario.divergence

    rng = np.random.default_rng(seed)
    factors = _draw_factors(rng, scenario, n_runs)[sel]
    noise = _Noise(rng, scenario, n_runs, select=None if select is None else sel)
    scale7 = np.concatenate([factors, np.ones((B, 4))], axis=1)  # v_c scaled, omega and 1 not

    # truth and the first measurement
    s = np.broadcast_to(state_from_point(scenario.initial_point_m), (B, 3)).copy()
    s3_hat0 = scenario.initial_inverse_depth_factor * s[:, 2]

    def measure(k: int, s_k: NDArray) -> NDArray:
        y = s_k[:, :2].copy()
        n = noise.measurement(k)
        return y if n is None else y + n

    y = measure(0, s)
    x0 = np.column_stack([y, s3_hat0])

    # estimator states
    X_r = np.broadcast_to(x0, (G, B, 3)).copy()
    P_r = np.broadcast_to(P0, (G, B, 3, 3)).copy()
    X_e = x0.copy()
    P_e = np.broadcast_to(P0, (B, 3, 3)).copy()
    observer = ObserverOptions(D_dir=design.uio_unknown_input_direction, poles_ct=design.uio_poles_ct)
    z_u = observer_state(x0, y, observer)  # x̂(0) = x0 at y(0)
    x_u = x0.copy()
    # The Riccati slab (sdre, then the switched filter at the design period and at each sweep period)
    # is ONE call of the switched filter's step, each row with its own N_s: the switched filter is
    # the SDRE step plus a reset schedule, and the sdre row's period exceeds the run (no reset is
    # ever due), so that row is the SDRE step exactly (tests/filters/test_registry.py checks it
    # against FILTERS["sdre"] applied by hand). One call instead of two keeps the Monte Carlo 13 %
    # faster.
    slab_periods = np.array([T + 1, *periods[1:]], dtype=np.int64)[:, None]  # (G, 1)
    switched_f, ekf_f, uio_f = (FILTERS[n].step for n in ("switched_sdre", "ekf", "uio"))

    # accumulators
    w = np.ones((C, B)) if exclude is None else (~np.asarray(exclude, dtype=bool)).astype(float)
    if w.shape != (C, B):
        raise InputDataError(f"exclude: expected shape {(C, B)}, got {np.shape(exclude)}")
    excluded0 = w == 0.0
    w_row = w[:, None, :]  # a view: follows the updates of w
    sum_err = np.zeros((T + 1, C, 3))
    sum_sq = np.zeros((T + 1, C, 3))
    sum_abs = np.zeros((T + 1, C, 3))
    n_cond = T // cond_every + 1
    sum_cond = np.zeros((n_cond, G + 1))
    diverged = np.zeros((C, B), dtype=bool)
    diverged_at = np.full((C, B), -1, dtype=np.int64)
    X_all = np.empty((C, B, 3))
    traj = None
    if record_trajectories:
        traj = Trajectories(
            columns=columns,
            t_s=scenario.t_s[: T + 1],
            truth=np.empty((T + 1, B, 3)),
            estimates=np.empty((T + 1, C, B, 3)),
            cond_columns=cond_columns,
            cond_t_s=np.arange(n_cond) * cond_every * scenario.dt_s,
            cond=np.empty((n_cond, G + 1, B)),
        )
    ok_r = np.ones((G, B), dtype=bool)
    ok_e = np.ones(B, dtype=bool)
    ok_u = np.ones(B, dtype=bool)

    def record(k: int, x_uio: NDArray) -> None:
        X_all[:G] = X_r
        X_all[i_ekf] = X_e
        X_all[i_uio] = x_uio
        # divergence: non-finite, s3 <= 0, beyond the bounds, or a failed step
        bad = diverged_estimates(X_all, div)
        bad[:G] |= ~ok_r
        bad[i_ekf] |= ~ok_e
        bad[i_uio] |= ~ok_u
        if bad.any():
            diverged_at[bad & ~diverged] = k
            diverged[:] |= bad
            w[bad] = 0.0  # out of the sums from this sample on
            _reseed(bad, y_k=y, x_uio=x_uio)
            X_all[:G] = X_r
            X_all[i_ekf] = X_e
            X_all[i_uio] = x_uio
        e = s[None] - X_all
        # weighted sums over the runs as (C, 1, B) @ (C, B, 3): a few times faster than einsum here
        sum_err[k] = (w_row @ e)[:, 0]
        sum_sq[k] = (w_row @ (e * e))[:, 0]
        sum_abs[k] = (w_row @ np.abs(e))[:, 0]
        if k % cond_every == 0:
            ratio = np.empty((G + 1, B))
            ratio[:G] = _cond_ratio(P_r)
            ratio[G] = _cond_ratio(P_e)
            sum_cond[k // cond_every] = (w_row[: G + 1] @ ratio[:, :, None])[:, 0, 0]
            if traj is not None:
                traj.cond[k // cond_every] = ratio
        if traj is not None:
            traj.truth[k] = s
            traj.estimates[k] = X_all

    def _reseed(new: NDArray, *, y_k: NDArray, x_uio: NDArray) -> None:
        """Give the diverged runs finite estimator states so the batch keeps going."""
        safe = np.column_stack([y_k, s3_hat0])
        for g in range(G):
            m = new[g]
            if m.any():
                X_r[g, m] = safe[m]
                P_r[g, m] = P0
        m = new[i_ekf]
        if m.any():
            X_e[m] = safe[m]
            P_e[m] = P0
        m = new[i_uio]
        if m.any():
            x_uio[m] = safe[m]
            z_u[m] = observer_state(safe[m], y_k[m], observer)

    done = 0
    for k in range(T):
        u = inputs.at_sample(k) * scale7
        r_u = uio_f(model, z_u, None, y, u, observer=observer)
        ok_u = np.asarray(r_u.ok)
        x_u = np.where(ok_u[:, None], r_u.x_now, x_u)  # a failed step holds z and x̂
        z_u = r_u.x
        record(k, x_u)
        r_r = switched_f(model, X_r, P_r, y, u, Q=Q, R=R, k=k, P0=P0, period=slab_periods)
        X_r, P_r, ok_r = r_r.x, r_r.P, np.asarray(r_r.ok)
        r_e = ekf_f(model, X_e, P_e, y, u, Q=Q, R=R)
        X_e, P_e, ok_e = r_e.x, r_e.P, np.asarray(r_e.ok)
        # truth: k -> k + 1
        s = rk4_truth_step(s, k, inputs)
        pn = noise.process(k)
        if pn is not None:
            s = s + pn
        y = measure(k + 1, s)
        if progress is not None and (k + 1) % 500 == 0:
            progress(500)
            done += 500
    x_u = observer_estimate(z_u, y, observer)
    ok_u = np.isfinite(x_u).all(axis=-1)
    record(T, x_u)
    if progress is not None and T > done:
        progress(T - done)

    n_valid = (~excluded0 & ~diverged).sum(axis=1)
    stats = RunningStats(
        columns=columns,
        dt_s=scenario.dt_s,
        n_runs=B,
        n_valid=np.asarray(n_valid, dtype=np.int64),
        sum_err=sum_err,
        sum_sq_err=sum_sq,
        sum_abs_err=sum_abs,
        cond_columns=cond_columns,
        cond_every=cond_every,
        sum_cond=sum_cond,
    )
    return BatchResult(
        stats=stats, diverged=diverged, diverged_at=diverged_at, vc_scale=factors, trajectories=traj
    )


def simulate_chunk(
    scenario: Scenario,
    n_runs: int,
    seed: np.random.SeedSequence | int,
    *,
    sweep_periods: Sequence[int] = (),
    select: Sequence[int] | None = None,
    record_trajectories: bool = False,
    cond_every: int = DEFAULT_COND_EVERY,
    progress: Callable[[int], None] | None = None,
) -> BatchResult:
    """:func:`simulate_batch` with the diverged runs excluded from the sums.

    Runs the batch once. The sums of that pass weight each diverged run (of each estimator) out from
    its divergence on; to remove its earlier samples, the diverged runs alone are replayed (same
    seed, same draws, hence the same numbers) up to the last divergence, with each run counted in
    the columns where it diverged, and those sums are subtracted. The replay costs a small batch
    for as many samples as the latest divergence, not a second pass over the chunk.

    Parameters
    ----------
    scenario, n_runs, seed, sweep_periods, select, record_trajectories, cond_every, progress
        As for :func:`simulate_batch`: with ``select``, only those runs of the ``n_runs``-run batch
        are simulated, each with the draws it has in the whole batch (a Monte Carlo task that is
        a part of a chunk).

    Returns
    -------
    BatchResult
        ``stats`` sums over the runs that did not diverge (``stats.n_valid`` counts them, per
        column); ``diverged`` and ``diverged_at`` say which runs diverged and when.
    """
    inputs = truth_inputs(
        scenario.motion, dt_s=scenario.dt_s, n_steps=scenario.n_steps, substeps=scenario.truth_substeps
    )
    first = simulate_batch(
        scenario,
        n_runs,
        seed,
        sweep_periods=sweep_periods,
        select=select,
        record_trajectories=record_trajectories,
        cond_every=cond_every,
        inputs=inputs,
        progress=progress,
    )
    if not first.diverged.any():
        return first
    local = np.flatnonzero(first.diverged.any(axis=0))  # positions among the simulated runs
    runs = local if select is None else np.asarray(select, dtype=np.int64)[local]
    last = int(first.diverged_at[first.diverged].max())
    replay = simulate_batch(
        scenario,
        n_runs,
        seed,
        sweep_periods=sweep_periods,
        select=runs,
        exclude=~first.diverged[:, local],
        n_steps=last,
        cond_every=cond_every,
        inputs=inputs,
    )
    if not np.array_equal(replay.diverged_at, first.diverged_at[:, local]):
        raise NumericalError(
            "the replay of the diverged runs did not reproduce their divergence; the study is not "
            "deterministic (please report this)"
        )
    st, rp = first.stats, replay.stats
    rows, rows_c = rp.sum_err.shape[0], rp.sum_cond.shape[0]
    for name in ("sum_err", "sum_sq_err", "sum_abs_err"):
        getattr(st, name)[:rows] -= getattr(rp, name)
    st.sum_cond[:rows_c] -= rp.sum_cond
    # sums of squares and of |e| cannot go negative; clear the rounding left where all runs diverged
    for name in ("sum_sq_err", "sum_abs_err"):
        np.maximum(getattr(st, name), 0.0, out=getattr(st, name))
    return first


def run_scenario(
    scenario: Scenario,
    *,
    sweep_periods: Sequence[int] = (),
    record_trajectories: bool = True,
    cond_every: int = DEFAULT_COND_EVERY,
    progress: Callable[[int], None] | None = None,
) -> BatchResult:
    """Run all ``scenario.runs`` runs of a (small) scenario as one batch.

    The batch seed is ``SeedSequence(scenario.seed).spawn(1)[0]``, the seed a one-chunk Monte Carlo
    study of the same scenario would use, so that both give the same numbers.

    Parameters
    ----------
    scenario : Scenario
    sweep_periods : sequence of int, optional
        Extra switched-SDRE columns.
    record_trajectories : bool, default True
        Keep the full trajectories for plots.
    cond_every : int, default 20
    progress : callable, optional
        See :func:`simulate_batch`.

    Returns
    -------
    BatchResult
    """
    seed = np.random.SeedSequence(scenario.seed).spawn(1)[0]
    return simulate_chunk(
        scenario,
        scenario.runs,
        seed,
        sweep_periods=sweep_periods,
        record_trajectories=record_trajectories,
        cond_every=cond_every,
        progress=progress,
    )
