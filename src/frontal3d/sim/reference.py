"""The unbatched reference: the same study as :func:`~frontal3d.sim.study.simulate_batch`, one run at a time.

A plain Python loop over runs and samples with the stateful filter classes
(:class:`~frontal3d.filters.sdre.SDREFilter`, :class:`~frontal3d.filters.switched.SwitchedSDREFilter`,
:class:`~frontal3d.filters.ekf.ExtendedKalmanFilter`, :class:`~frontal3d.filters.uio.UnknownInputObserver`),
each stepping one run. It draws exactly the same random numbers as the batched study (same generator,
same order), so a test checks that the batched trajectories equal these to rounding, and the Monte Carlo
benchmark times it as the baseline the vectorised batch is compared against. It does not handle
divergence (the reference is for short, well-behaved cases).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from frontal3d.filters.ekf import ExtendedKalmanFilter
from frontal3d.filters.sdre import SDREFilter
from frontal3d.filters.switched import SwitchedSDREFilter
from frontal3d.filters.uio import UnknownInputObserver
from frontal3d.models.sfm3d import SFM3DModel, state_from_point
from frontal3d.sim.scenario import Scenario
from frontal3d.sim.study import _draw_factors, _Noise
from frontal3d.sim.truth import rk4_truth_step, truth_inputs

__all__ = ["REFERENCE_FILTERS", "simulate_unbatched"]

#: Estimators of the reference loop.
REFERENCE_FILTERS = ("uio", "sdre", "switched_sdre", "ekf")


def simulate_unbatched(
    scenario: Scenario,
    n_runs: int,
    seed: np.random.SeedSequence | int,
    *,
    runs: Sequence[int] | None = None,
    n_steps: int | None = None,
) -> tuple[NDArray, dict[str, NDArray]]:
    """Simulate runs of a batch one by one with the stateful filter classes.

    Parameters
    ----------
    scenario : Scenario
    n_runs : int
        Size ``B`` of the batch whose random draws are reproduced.
    seed : numpy.random.SeedSequence or int
        The batch seed (as given to :func:`~frontal3d.sim.study.simulate_batch`).
    runs : sequence of int, optional
        Which runs of the batch to simulate (default all).
    n_steps : int, optional
        Stop after this many samples (default the scenario's); for timing a few runs.

    Returns
    -------
    truth : numpy.ndarray, shape (n_steps + 1, R, 3)
        True states of the ``R`` simulated runs.
    estimates : dict of str to numpy.ndarray, shape (n_steps + 1, R, 3)
        Each estimator's estimate, with the timing of the batched study (SDRE/EKF ``x̂(k | k−1)``,
        UIO ``x̂(k)``).
    """
    T = scenario.n_steps if n_steps is None else int(n_steps)
    runs = list(range(n_runs)) if runs is None else list(runs)
    d = scenario.design
    model = SFM3DModel(dt_s=scenario.dt_s)
    inputs = truth_inputs(
        scenario.motion, dt_s=scenario.dt_s, n_steps=scenario.n_steps, substeps=scenario.truth_substeps
    )
    rng = np.random.default_rng(seed)
    factors = _draw_factors(rng, scenario, n_runs)
    noise = _Noise(rng, scenario, n_runs)
    # draw every block the batch would draw, in its order
    meas = np.zeros((T + 1, n_runs, 2))
    proc = np.zeros((T, n_runs, 3))
    for k in range(T + 1):
        m = noise.measurement(k)
        if m is not None:
            meas[k] = m
        if k < T:
            p = noise.process(k)
            if p is not None:
                proc[k] = p
    s0 = state_from_point(scenario.initial_point_m)
    truth = np.empty((T + 1, len(runs), 3))
    est = {name: np.empty((T + 1, len(runs), 3)) for name in REFERENCE_FILTERS}
    for j, b in enumerate(runs):
        scale7 = np.concatenate([factors[b], np.ones(4)])
        s = s0.copy()
        y = s[:2] + meas[0, b]
        x0 = np.array([y[0], y[1], scenario.initial_inverse_depth_factor * s0[2]])
        sdre = SDREFilter(model, x0, d.P0, d.Q, d.R, on_singular="hold")
        sw = SwitchedSDREFilter(
            model, x0, d.P0, d.Q, d.R, period=d.switching_period_steps, on_singular="hold"
        )
        ekf = ExtendedKalmanFilter(model, x0, d.P0, d.Q, d.R, on_singular="hold")
        uio = UnknownInputObserver(
            model, x0, D_dir=d.uio_unknown_input_direction, poles_ct=d.uio_poles_ct, y0=y, on_nonfinite="hold"
        )
        for k in range(T):
            u = inputs.at_sample(k) * scale7
            truth[k, j] = s
            est["uio"][k, j] = uio.step(y, u)
            est["sdre"][k, j] = sdre.x
            est["switched_sdre"][k, j] = sw.x
            est["ekf"][k, j] = ekf.x
            sdre.step(y, u)
            sw.step(y, u)
            ekf.step(y, u)
            s = rk4_truth_step(s, k, inputs) + proc[k, b]
            y = s[:2] + meas[k + 1, b]
        truth[T, j] = s
        est["uio"][T, j] = uio.estimate(y)
        est["sdre"][T, j] = sdre.x
        est["switched_sdre"][T, j] = sw.x
        est["ekf"][T, j] = ekf.x
    return truth, est
