"""The one model contract every filter of frontal3d works with.

A model is discrete-time, already discretised with its sample period ``dt_s``, and written in
state-dependent-coefficient (SDC) form (DESIGN.md §2-3)::

    x(k+1) = A(x, u) x + B(x, u) u          (step)
    y(k)   = C(x, u) x + D(x, u) u          (measure)

Every method works over leading batch dimensions: ``x`` has shape ``(..., n_x)``, ``u`` has shape
``(..., n_u)`` (broadcast against ``x``), matrices come back as ``(..., rows, cols)``. The analytic
Jacobians of ``step`` and ``measure`` with respect to ``x`` serve the EKF baseline.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

from numpy.typing import NDArray

__all__ = ["SDCModel"]


@runtime_checkable
class SDCModel(Protocol):
    """A discrete-time model in SDC form with analytic Jacobians.

    Attributes
    ----------
    n_x, n_u, n_y : int
        Numbers of states, known inputs and outputs.
    dt_s : float
        Sample period (s) the model was discretised with.
    """

    n_x: int
    n_u: int
    n_y: int
    dt_s: float

    def A(self, x: NDArray, u: NDArray) -> NDArray:
        """State matrix ``(..., n_x, n_x)`` evaluated at ``(x, u)``."""
        ...

    def B(self, x: NDArray, u: NDArray) -> NDArray:
        """Input matrix ``(..., n_x, n_u)`` evaluated at ``(x, u)``."""
        ...

    def C(self, x: NDArray, u: NDArray) -> NDArray:
        """Output matrix ``(..., n_y, n_x)`` evaluated at ``(x, u)``."""
        ...

    def D(self, x: NDArray, u: NDArray) -> NDArray:
        """Feed-through matrix ``(..., n_y, n_u)`` evaluated at ``(x, u)``."""
        ...

    def step(self, x: NDArray, u: NDArray) -> NDArray:
        """Next state ``(..., n_x)``; equals ``A(x,u) x + B(x,u) u``."""
        ...

    def measure(self, x: NDArray, u: NDArray) -> NDArray:
        """Output ``(..., n_y)``; equals ``C(x,u) x + D(x,u) u``."""
        ...

    def step_jacobian(self, x: NDArray, u: NDArray) -> NDArray:
        """``d step / d x``, shape ``(..., n_x, n_x)``."""
        ...

    def measure_jacobian(self, x: NDArray, u: NDArray) -> NDArray:
        """``d measure / d x``, shape ``(..., n_y, n_x)``."""
        ...
