"""The 3-D structure-from-motion model of a tracked point (DESIGN.md §2, paper eqs 60-62).

State ``s = [s1, s2, s3] = [X/Z, Y/Z, 1/Z]`` of a point at ``r = [X, Y, Z]`` (m) in the camera
frame (x right, y down, z forward). Known input ``u = [v1, v2, v3, w1, w2, w3, 1]``: the camera's
linear velocity ``v_c`` (m/s) and angular velocity ``omega_c`` (rad/s), both in the camera frame,
and a constant 1 (the column for terms that are not proportional to a state). The object's own
velocity ``v_q`` (m/s, camera frame) is the *unknown input*: it is not part of ``u``; the
simulator adds it through :func:`unknown_input_rhs`. Measurement ``y = [s1, s2]`` (normalised image
coordinates).

SDC factorisation (not unique, paper Remark 1). With ``A = I + dt A_c`` and ``B = dt B_c``::

    A_c = [[-w2 s1 + w1 s2,  w3,               v3 s1 - v1   ],
           [-w3,             -w2 s1 + w1 s2,    v3 s2 - v2   ],
           [ 0,               0,                v3 s3 - w2 s1 + w1 s2]]
    B_c: row 1 carries -w2, row 2 carries +w1 (the rotation terms with no state factor).

The translational terms ``(v3 s1 - v1) s3`` and ``(v3 s2 - v2) s3`` are kept in the third column of
``A``, so that the pair ``{A, C}`` is observable exactly when the camera translates across the
line of sight (``v1 != v3 s1`` or ``v2 != v3 s2``): depth is observable from motion parallax and
from nothing else. ``A(s) s + B(s) u`` equals the explicit Euler step to rounding (a test).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from frontal3d.errors import ShapeError
from frontal3d.validation import as_array

__all__ = [
    "SFM3DModel",
    "sfm_input",
    "sfm_rhs",
    "unknown_input_rhs",
    "state_from_point",
    "point_from_state",
]

N_X = 3
N_U = 7
N_Y = 2


def sfm_input(v_cam_mps: ArrayLike, omega_cam_radps: ArrayLike) -> NDArray:
    """Stack the camera twist into the model input ``u = [v, omega, 1]``.

    Parameters
    ----------
    v_cam_mps, omega_cam_radps : array_like, shape (..., 3)
        Camera linear (m/s) and angular (rad/s) velocity, camera frame.

    Returns
    -------
    numpy.ndarray, shape (..., 7)
    """
    v = as_array(v_cam_mps, name="v_cam_mps", shape=("...", 3))
    w = as_array(omega_cam_radps, name="omega_cam_radps", shape=("...", 3))
    v, w = np.broadcast_arrays(v, w)
    return np.concatenate([v, w, np.ones(v.shape[:-1] + (1,))], axis=-1)


def _batch(x: NDArray, u: NDArray) -> tuple[int, ...]:
    """Broadcast batch shape of ``x (..., n)`` and ``u (..., m)``.

    ``np.broadcast_shapes`` costs microseconds per call, and the filters call the model several
    times per step; the usual cases (equal batches, or one a trailing part of the other) are
    decided here directly.
    """
    a = (x.shape if isinstance(x, np.ndarray) else np.shape(x))[:-1]
    b = (u.shape if isinstance(u, np.ndarray) else np.shape(u))[:-1]
    if len(a) < len(b):
        a, b = b, a
    if a[len(a) - len(b):] == b:
        return a
    return np.broadcast_shapes(a, b)


def _out(s: NDArray, u: NDArray) -> NDArray:
    """The ``(..., 3)`` output of a right-hand side: batch of ``s`` and ``u`` broadcast, float."""
    return np.empty(_batch(s, u) + (N_X,), dtype=np.result_type(s, u, 1.0))


def sfm_rhs(s: NDArray, u: NDArray) -> NDArray:
    """Continuous-time right-hand side ``ds/dt`` of eq. 61-62 for a static point (``v_q = 0``).

    Parameters
    ----------
    s : numpy.ndarray, shape (..., 3)
    u : numpy.ndarray, shape (..., 7)
        ``[v1, v2, v3, w1, w2, w3, 1]``.

    Returns
    -------
    numpy.ndarray, shape (..., 3), units 1/s.
    """
    out = _out(s, u)
    s1, s2, s3 = s[..., 0], s[..., 1], s[..., 2]
    v1, v2, v3, w1, w2, w3 = (u[..., i] for i in range(6))
    out[..., 0] = (w3 * s2 - w2 - w2 * s1**2 + w1 * s1 * s2) + (v3 * s1 - v1) * s3
    out[..., 1] = (-w3 * s1 + w1 - w2 * s1 * s2 + w1 * s2**2) + (v3 * s2 - v2) * s3
    out[..., 2] = v3 * s3**2 - (w2 * s1 - w1 * s2) * s3
    return out


def unknown_input_rhs(s: NDArray, v_obj_mps: NDArray) -> NDArray:
    """Contribution of the object's own velocity ``v_q`` (camera frame, m/s) to ``ds/dt``.

    ``[q1 s3 - s1 q3 s3, q2 s3 - s2 q3 s3, -q3 s3^2]`` (eq. 61).
    """
    out = _out(s, v_obj_mps)
    s1, s2, s3 = s[..., 0], s[..., 1], s[..., 2]
    q1, q2, q3 = v_obj_mps[..., 0], v_obj_mps[..., 1], v_obj_mps[..., 2]
    out[..., 0] = q1 * s3 - s1 * q3 * s3
    out[..., 1] = q2 * s3 - s2 * q3 * s3
    out[..., 2] = -q3 * s3**2
    return out


def state_from_point(r_cam_m: ArrayLike) -> NDArray:
    """``[X/Z, Y/Z, 1/Z]`` of points ``(..., 3)`` in the camera frame (m); ``Z`` must be > 0."""
    r = as_array(r_cam_m, name="r_cam_m", shape=("...", 3))
    if np.any(r[..., 2] <= 0):
        raise ShapeError(f"r_cam_m: expected Z > 0 (in front of the camera), got Z min {r[..., 2].min()}")
    return np.stack([r[..., 0] / r[..., 2], r[..., 1] / r[..., 2], 1.0 / r[..., 2]], axis=-1)


def point_from_state(s: ArrayLike) -> NDArray:
    """Inverse of :func:`state_from_point`; ``s3`` must be > 0."""
    s = as_array(s, name="s", shape=("...", 3))
    if np.any(s[..., 2] <= 0):
        raise ShapeError(f"s: expected inverse depth s3 > 0, got min {s[..., 2].min()}")
    Z = 1.0 / s[..., 2]
    return np.stack([s[..., 0] * Z, s[..., 1] * Z, Z], axis=-1)


@dataclass(frozen=True)
class SFM3DModel:
    """Euler-discretised SFM model in SDC form (see the module docstring).

    Parameters
    ----------
    dt_s : float
        Sample period (s) of the explicit Euler step (paper Remark 13).
    """

    dt_s: float
    n_x: int = N_X
    n_u: int = N_U
    n_y: int = N_Y

    def __post_init__(self) -> None:
        if not (np.isfinite(self.dt_s) and self.dt_s > 0):
            raise ShapeError(f"dt_s: expected a positive finite sample period in s, got {self.dt_s!r}")

    # -- SDC matrices -------------------------------------------------------------------------
    def A(self, x: NDArray, u: NDArray) -> NDArray:  # noqa: D102
        x = np.asarray(x, dtype=float)
        u = np.asarray(u, dtype=float)
        batch = _batch(x, u)
        s1, s2, s3 = x[..., 0], x[..., 1], x[..., 2]
        v1, v2, v3, w1, w2, w3 = (u[..., i] for i in range(6))
        dt = self.dt_s
        A = np.zeros(batch + (3, 3))
        rot = -w2 * s1 + w1 * s2
        A[..., 0, 0] = 1.0 + dt * rot
        A[..., 0, 1] = dt * w3
        A[..., 0, 2] = dt * (v3 * s1 - v1)
        A[..., 1, 0] = -dt * w3
        A[..., 1, 1] = 1.0 + dt * rot
        A[..., 1, 2] = dt * (v3 * s2 - v2)
        A[..., 2, 2] = 1.0 + dt * (v3 * s3 + rot)
        return A

    def B(self, x: NDArray, u: NDArray) -> NDArray:  # noqa: D102
        x = np.asarray(x, dtype=float)
        u = np.asarray(u, dtype=float)
        batch = _batch(x, u)
        B = np.zeros(batch + (3, 7))
        B[..., 0, 4] = -self.dt_s
        B[..., 1, 3] = self.dt_s
        return B

    def C(self, x: NDArray, u: NDArray) -> NDArray:  # noqa: D102
        batch = _batch(x, u)
        return np.broadcast_to(np.eye(2, 3), batch + (2, 3))

    def D(self, x: NDArray, u: NDArray) -> NDArray:  # noqa: D102
        batch = _batch(x, u)
        return np.zeros(batch + (2, 7))

    # -- direct evaluation --------------------------------------------------------------------
    def step(self, x: NDArray, u: NDArray) -> NDArray:
        """Explicit Euler step ``x + dt f(x, u)`` (no unknown input)."""
        x = np.asarray(x, dtype=float)
        return x + self.dt_s * sfm_rhs(x, np.asarray(u, dtype=float))

    def measure(self, x: NDArray, u: NDArray) -> NDArray:
        """``y = [s1, s2]``."""
        x = np.asarray(x, dtype=float)
        batch = _batch(x, u)
        if batch == x.shape[:-1]:
            return x[..., :2].copy()
        return np.broadcast_to(x[..., :2], batch + (2,)).copy()

    def step_jacobian(self, x: NDArray, u: NDArray) -> NDArray:
        """``I + dt df/ds`` of the Euler step, shape ``(..., 3, 3)``."""
        x = np.asarray(x, dtype=float)
        u = np.asarray(u, dtype=float)
        batch = _batch(x, u)
        s1, s2, s3 = x[..., 0], x[..., 1], x[..., 2]
        v1, v2, v3, w1, w2, w3 = (u[..., i] for i in range(6))
        dt = self.dt_s
        J = np.zeros(batch + (3, 3))
        J[..., 0, 0] = 1.0 + dt * (-2 * w2 * s1 + w1 * s2 + v3 * s3)
        J[..., 0, 1] = dt * (w3 + w1 * s1)
        J[..., 0, 2] = dt * (v3 * s1 - v1)
        J[..., 1, 0] = dt * (-w3 - w2 * s2)
        J[..., 1, 1] = 1.0 + dt * (-w2 * s1 + 2 * w1 * s2 + v3 * s3)
        J[..., 1, 2] = dt * (v3 * s2 - v2)
        J[..., 2, 0] = dt * (-w2 * s3)
        J[..., 2, 1] = dt * (w1 * s3)
        J[..., 2, 2] = 1.0 + dt * (2 * v3 * s3 - w2 * s1 + w1 * s2)
        return J

    def measure_jacobian(self, x: NDArray, u: NDArray) -> NDArray:  # noqa: D102
        return self.C(x, u)
