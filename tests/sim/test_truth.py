"""Tests of sim/truth.py: the RK4 truth against the exact point trajectory (a known value)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from frontal3d.errors import InputDataError
from frontal3d.models.sfm3d import sfm_rhs, state_from_point, unknown_input_rhs
from frontal3d.sim.scenario import Sinusoids
from frontal3d.sim.truth import point_trajectory_exact, rk4_truth_step, simulate_truth, truth_inputs


def test_rk4_truth_matches_the_exact_point_trajectory(study):
    sc = study.scenario("nominal").replace(duration_s=4.0, transient_s=1.0)
    s = simulate_truth(sc)
    r = point_trajectory_exact(sc.motion, sc.initial_point_m, sc.t_s)
    np.testing.assert_allclose(s, state_from_point(r), rtol=0, atol=1e-12)
    # a known value: r(t) = r0 + ∫ (v_q - v_c) dt, at t = 2 s
    t = 2.0
    r2 = np.array(
        [
            0.5 + 0.2 * (1 - np.cos(0.5 * t)) - 0.25 * (1 - np.cos(2 * t)),
            0.3 - np.sin(1.5 * t) / 3.0,
            3.0 - 0.2 * (1 - np.cos(t)),
        ]
    )
    np.testing.assert_allclose(s[2000], [r2[0] / r2[2], r2[1] / r2[2], 1 / r2[2]], atol=1e-12)


def test_substeps_agree(study):
    sc = study.scenario("nominal").replace(duration_s=1.0, transient_s=0.1, dt_s=0.01)
    coarse = simulate_truth(sc)
    fine = simulate_truth(sc.replace(truth_substeps=4))
    exact = state_from_point(point_trajectory_exact(sc.motion, sc.initial_point_m, sc.t_s))
    assert np.abs(fine - exact).max() < np.abs(coarse - exact).max() < 1e-8


def test_rk4_step_is_batched_and_uses_the_full_model(study):
    sc = study.scenario("nominal")
    inp = truth_inputs(sc.motion, dt_s=sc.dt_s, n_steps=3)
    s = np.array([[0.1, 0.2, 0.3], [0.0, -0.1, 0.5]])
    one = rk4_truth_step(s, 1, inp)
    assert one.shape == (2, 3)
    np.testing.assert_allclose(one[1], rk4_truth_step(s[1], 1, inp), atol=0)
    # first-order agreement with an Euler step of sfm_rhs + unknown_input_rhs
    u, q = inp.u[2], inp.v_obj_mps[2]
    euler = s + sc.dt_s * (sfm_rhs(s, u) + unknown_input_rhs(s, q))
    np.testing.assert_allclose(one, euler, atol=1e-6)


def test_process_noise_is_added_per_sample(study):
    sc = study.scenario("uncertain").replace(duration_s=0.01, transient_s=0.0)
    z = np.zeros((sc.n_steps, 4, 3))
    z[0, 2, 0] = 1.0
    s = simulate_truth(sc, process_noise=z)
    clean = simulate_truth(sc)
    assert s.shape == (11, 4, 3)
    np.testing.assert_allclose(s[:, 0], clean, atol=1e-15)
    assert s[1, 2, 0] - clean[1, 0] == pytest.approx(sc.process_noise_std[0] * np.sqrt(sc.dt_s), rel=1e-6)


def test_exact_trajectory_needs_a_non_rotating_camera(study):
    m = study.scenario("nominal").motion
    spin = Sinusoids(("sin", "sin", "sin"), np.array([0.0, 0.1, 0.0]), np.array([0.0, 1.0, 0.0]), np.zeros(3))
    with pytest.raises(InputDataError, match="omega_c = 0"):
        point_trajectory_exact(
            dataclasses.replace(m, camera_angular_velocity_radps=spin), np.ones(3), np.zeros(1)
        )
