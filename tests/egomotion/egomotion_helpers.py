"""Synthetic camera motions shared by the ego-motion tests: a constant twist and its poses."""

from __future__ import annotations

import numpy as np
from scipy.linalg import expm
from scipy.spatial.transform import Rotation

V_TRUE = np.array([0.3, -0.05, 8.0])
W_TRUE = np.array([0.01, -0.12, 0.02])


def _times(rng: np.random.Generator, n: int) -> np.ndarray:
    return np.concatenate([[0.0], np.cumsum(rng.uniform(0.08, 0.12, n - 1))])


def _chord_poses(t: np.ndarray, T0: np.ndarray) -> np.ndarray:
    """Each step moves by R = exp(w dt), t = v dt in the frame of the step's start."""
    T = [T0]
    for dt in np.diff(t):
        step = np.eye(4)
        step[:3, :3] = Rotation.from_rotvec(W_TRUE * dt).as_matrix()
        step[:3, 3] = V_TRUE * dt
        T.append(T[-1] @ step)
    return np.array(T)


def _twist_poses(t: np.ndarray, T0: np.ndarray) -> np.ndarray:
    """Exact constant body twist: T(t) = T0 expm(xi t)."""
    xi = np.zeros((4, 4))
    xi[:3, :3] = np.array(
        [[0, -W_TRUE[2], W_TRUE[1]], [W_TRUE[2], 0, -W_TRUE[0]], [-W_TRUE[1], W_TRUE[0], 0]]
    )
    xi[:3, 3] = V_TRUE
    return np.array([T0 @ expm(xi * tk) for tk in t])


def _T0(rng: np.random.Generator) -> np.ndarray:
    T0 = np.eye(4)
    T0[:3, :3] = Rotation.random(random_state=rng).as_matrix()
    T0[:3, 3] = rng.normal(size=3) * 10
    return T0

