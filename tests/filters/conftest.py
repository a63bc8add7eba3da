"""Fixtures shared by the filter tests: the noiseless nominal 3-D SFM run (DESIGN.md §4)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest
from numpy.typing import NDArray

from frontal3d.models.sfm3d import SFM3DModel, sfm_input, state_from_point


@dataclass(frozen=True)
class NominalRun:
    """Truth of a static point seen by a camera translating across the line of sight."""

    model: SFM3DModel
    s_true: NDArray  # (K + 1, 3): s(0) ... s(K)
    y: NDArray  # (K, 2): noiseless y(k) = [s1, s2](k)
    u: NDArray  # (K, 7)
    x0: NDArray  # (3,): the filters' start, half the true inverse depth
    P0: NDArray
    Q: NDArray
    R: NDArray


@pytest.fixture(scope="session")
def nominal_run() -> NominalRun:
    """dt = 1 ms, 10 s, v_c = [0.5 sin 2t, 0.5 cos 1.5t, 0.2 sin t] m/s, small omega, point 3 m ahead."""
    dt, n_steps = 1e-3, 10_000
    model = SFM3DModel(dt_s=dt)
    t = dt * np.arange(n_steps)
    v = np.stack([0.5 * np.sin(2 * t), 0.5 * np.cos(1.5 * t), 0.2 * np.sin(t)], axis=-1)
    w = np.stack([0.02 * np.sin(t), 0.03 * np.cos(0.5 * t), 0.01 * np.ones_like(t)], axis=-1)
    u = sfm_input(v, w)
    s = np.empty((n_steps + 1, 3))
    s[0] = state_from_point([0.3, -0.2, 3.0])
    for k in range(n_steps):
        s[k + 1] = model.step(s[k], u[k])
    x0 = s[0] * np.array([1.0, 1.0, 0.5])
    return NominalRun(
        model=model,
        s_true=s,
        y=s[:-1, :2].copy(),
        u=u,
        x0=x0,
        P0=np.diag([1e-4, 1e-4, 1e-1]),
        Q=np.diag([1e-8, 1e-8, 1e-6]),
        R=np.diag([1e-6, 1e-6]),
    )


def _run_filter(filt, run: NominalRun) -> tuple[NDArray, NDArray]:
    n_steps = run.y.shape[0]
    xs = np.empty((n_steps + 1, 3))
    Ps = np.empty((n_steps + 1, 3, 3))
    xs[0], Ps[0] = filt.x, filt.P
    for k in range(n_steps):
        xs[k + 1] = filt.step(run.y[k], run.u[k])
        Ps[k + 1] = filt.P
    return xs, Ps


@pytest.fixture(scope="session")
def run_filter():
    """``run_filter(filt, run)`` steps ``filt`` through ``run``; returns x (K+1, 3) and P (K+1, 3, 3)."""
    return _run_filter
