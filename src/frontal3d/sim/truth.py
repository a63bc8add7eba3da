"""The true system of the simulation study: the full SFM model integrated with classical RK4.

The truth obeys the continuous-time model of DESIGN.md §2 *with* the unknown input::

    ds/dt = sfm_rhs(s, u(t)) + unknown_input_rhs(s, v_q(t))

integrated by fourth-order Runge-Kutta with ``substeps`` substeps per sample period ``dt_s``
(the inputs are evaluated at the RK4 stage times, so the only error is RK4's ``O(dt^4)``; at
``dt_s = 1e-3`` it is about 1e-13 on this model). Process noise, when on, is added once per
sample as a random walk: ``s(k+1) = RK4(s(k)) + std * sqrt(dt_s) * N(0, 1)``.

With ``omega_c = 0`` the point moves by ``dr/dt = v_q - v_c`` and the exact state is
``state_from_point(r(0) + ∫(v_q - v_c) dt)``; :func:`point_trajectory_exact` gives it (a test
checks the RK4 truth against it).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from frontal3d.errors import InputDataError
from frontal3d.models.sfm3d import sfm_rhs, state_from_point, unknown_input_rhs
from frontal3d.sim.scenario import Motion, Scenario

__all__ = ["TruthInputs", "truth_inputs", "rk4_truth_step", "simulate_truth", "point_trajectory_exact"]


@dataclass(frozen=True)
class TruthInputs:
    """The true inputs tabulated on the RK4 stage grid (every half substep).

    Attributes
    ----------
    dt_s : float
        Sample period (s).
    substeps : int
        RK4 substeps per sample.
    u : numpy.ndarray, shape (2 * substeps * n_steps + 1, 7)
        True model input ``[v_c, omega_c, 1]`` at ``t = j * dt_s / (2 substeps)``.
    v_obj_mps : numpy.ndarray, shape (2 * substeps * n_steps + 1, 3)
        Object velocity ``v_q`` (camera frame, m/s) on the same grid.
    """

    dt_s: float
    substeps: int
    u: NDArray
    v_obj_mps: NDArray

    def at_sample(self, k: int) -> NDArray:
        """True input ``u`` at sample ``k`` (time ``k dt_s``), shape (7,)."""
        return self.u[2 * self.substeps * k]


def truth_inputs(motion: Motion, *, dt_s: float, n_steps: int, substeps: int = 1) -> TruthInputs:
    """Tabulate the true inputs on the RK4 stage grid of ``n_steps`` samples.

    Parameters
    ----------
    motion : Motion
        Camera twist and object velocity.
    dt_s : float
        Sample period (s).
    n_steps : int
        Number of samples to cover.
    substeps : int, default 1
        RK4 substeps per sample.

    Returns
    -------
    TruthInputs
    """
    t = np.arange(2 * substeps * n_steps + 1) * (dt_s / (2 * substeps))
    v = motion.camera_velocity_mps(t)
    w = motion.camera_angular_velocity_radps(t)
    u = np.concatenate([v, w, np.ones((t.size, 1))], axis=-1)
    return TruthInputs(dt_s=dt_s, substeps=substeps, u=u, v_obj_mps=motion.object_velocity_mps(t))


def _rhs(s: NDArray, u: NDArray, q: NDArray) -> NDArray:
    return sfm_rhs(s, u) + unknown_input_rhs(s, q)


def rk4_truth_step(s: NDArray, k: int, inputs: TruthInputs) -> NDArray:
    """Advance the true state from sample ``k`` to ``k + 1`` (no process noise).

    Parameters
    ----------
    s : numpy.ndarray, shape (..., 3)
        True state at ``t = k dt_s``.
    k : int
        Sample index.
    inputs : TruthInputs
        The tabulated inputs.

    Returns
    -------
    numpy.ndarray, shape (..., 3)
    """
    m = inputs.substeps
    h = inputs.dt_s / m
    for j in range(m):
        i0 = 2 * (m * k + j)
        u0, u1, u2 = inputs.u[i0], inputs.u[i0 + 1], inputs.u[i0 + 2]
        q0, q1, q2 = inputs.v_obj_mps[i0], inputs.v_obj_mps[i0 + 1], inputs.v_obj_mps[i0 + 2]
        k1 = _rhs(s, u0, q0)
        k2 = _rhs(s + 0.5 * h * k1, u1, q1)
        k3 = _rhs(s + 0.5 * h * k2, u1, q1)
        k4 = _rhs(s + h * k3, u2, q2)
        s = s + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return s


def simulate_truth(
    scenario: Scenario, *, process_noise: NDArray | None = None, inputs: TruthInputs | None = None
) -> NDArray:
    """Integrate the true state over the whole scenario.

    Parameters
    ----------
    scenario : Scenario
        Gives ``r(0)``, ``dt_s``, the duration, the motion and the substeps.
    process_noise : numpy.ndarray, shape (n_steps, ..., 3), optional
        Standard-normal draws; sample ``k`` adds ``process_noise_std * sqrt(dt_s) * process_noise[k]``.
        Without it the truth is noise-free (and has no batch dimension).
    inputs : TruthInputs, optional
        Pre-tabulated inputs (computed from the scenario if omitted).

    Returns
    -------
    numpy.ndarray, shape (n_steps + 1, ..., 3)
        True states at ``t = k dt_s``.
    """
    n = scenario.n_steps
    if inputs is None:
        inputs = truth_inputs(
            scenario.motion, dt_s=scenario.dt_s, n_steps=n, substeps=scenario.truth_substeps
        )
    s0 = state_from_point(scenario.initial_point_m)
    batch: tuple[int, ...] = () if process_noise is None else process_noise.shape[1:-1]
    out = np.empty((n + 1,) + batch + (3,))
    s = np.broadcast_to(s0, batch + (3,)).copy()
    out[0] = s
    sigma = scenario.process_noise_std * np.sqrt(scenario.dt_s)
    for k in range(n):
        s = rk4_truth_step(s, k, inputs)
        if process_noise is not None:
            s = s + sigma * process_noise[k]
        out[k + 1] = s
    return out


def point_trajectory_exact(motion: Motion, initial_point_m: NDArray, t_s: NDArray) -> NDArray:
    """Exact relative position ``r(t) = r(0) + ∫(v_q - v_c) dt`` for a camera that does not rotate.

    Parameters
    ----------
    motion : Motion
        Must have ``omega_c ≡ 0``.
    initial_point_m : numpy.ndarray, shape (3,)
        ``r(0)``, camera frame (m).
    t_s : numpy.ndarray, shape (T,)
        Times (s).

    Returns
    -------
    numpy.ndarray, shape (T, 3)
        ``r(t)`` in the camera frame (m); ``state_from_point`` of it is the exact state.

    Raises
    ------
    InputDataError
        When the camera rotates (no closed form is implemented for that case).
    """
    if not motion.camera_angular_velocity_radps.is_zero:
        raise InputDataError("point_trajectory_exact: needs omega_c = 0 (no closed form with rotation)")
    return (
        np.asarray(initial_point_m, dtype=float)
        + motion.object_velocity_mps.integral(t_s)
        - motion.camera_velocity_mps.integral(t_s)
    )
