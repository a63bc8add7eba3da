"""A linear time-invariant model in the SDC contract (reference model for tests and baselines)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from frontal3d.validation import as_array

__all__ = ["LinearModel"]


def _bcast(M: NDArray, x: NDArray, u: NDArray) -> NDArray:
    batch = np.broadcast_shapes(x.shape[:-1], u.shape[:-1])
    return np.broadcast_to(M, batch + M.shape)


@dataclass(frozen=True)
class LinearModel:
    """``x(k+1) = A x + B u``, ``y = C x + D u`` with constant matrices.

    Parameters
    ----------
    A, B, C, D : array_like
        Shapes ``(n, n)``, ``(n, m)``, ``(p, n)``, ``(p, m)``.
    dt_s : float, default 1.0
        Sample period (s), informational.
    """

    A_: ArrayLike
    B_: ArrayLike
    C_: ArrayLike
    D_: ArrayLike
    dt_s: float = 1.0
    n_x: int = field(init=False)
    n_u: int = field(init=False)
    n_y: int = field(init=False)

    def __post_init__(self) -> None:
        A = as_array(self.A_, name="A", shape=("n", "n"))
        n = A.shape[0]
        B = as_array(self.B_, name="B", shape=(n, None))
        C = as_array(self.C_, name="C", shape=(None, n))
        D = as_array(self.D_, name="D", shape=(C.shape[0], B.shape[1]))
        for k, v in {"A_": A, "B_": B, "C_": C, "D_": D}.items():
            v = v.copy()  # freeze a private copy, never the caller's array
            v.setflags(write=False)
            object.__setattr__(self, k, v)
        object.__setattr__(self, "n_x", n)
        object.__setattr__(self, "n_u", B.shape[1])
        object.__setattr__(self, "n_y", C.shape[0])

    def A(self, x: NDArray, u: NDArray) -> NDArray:  # noqa: D102
        return _bcast(self.A_, np.asarray(x), np.asarray(u))

    def B(self, x: NDArray, u: NDArray) -> NDArray:  # noqa: D102
        return _bcast(self.B_, np.asarray(x), np.asarray(u))

    def C(self, x: NDArray, u: NDArray) -> NDArray:  # noqa: D102
        return _bcast(self.C_, np.asarray(x), np.asarray(u))

    def D(self, x: NDArray, u: NDArray) -> NDArray:  # noqa: D102
        return _bcast(self.D_, np.asarray(x), np.asarray(u))

    def step(self, x: NDArray, u: NDArray) -> NDArray:  # noqa: D102
        return np.asarray(x) @ self.A_.T + np.asarray(u) @ self.B_.T

    def measure(self, x: NDArray, u: NDArray) -> NDArray:  # noqa: D102
        return np.asarray(x) @ self.C_.T + np.asarray(u) @ self.D_.T

    def step_jacobian(self, x: NDArray, u: NDArray) -> NDArray:  # noqa: D102
        return self.A(x, u)

    def measure_jacobian(self, x: NDArray, u: NDArray) -> NDArray:  # noqa: D102
        return self.C(x, u)
