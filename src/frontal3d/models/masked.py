"""Per-element valid measurement rows: a model whose invalid rows carry no information.

A frame's observations do not all have every cue (a box cut by the image border has no contact
row, one whose bottom is hidden by a nearer object neither). :class:`MaskedRows` wraps an SDC model
with a boolean ``valid`` array of shape ``(..., n_y)``: an invalid row gets a zero row in ``C``
(and the Jacobian), zero ``D`` and a zero prediction, so with the measurement set to 0 there its
innovation is 0. With a diagonal ``R`` the Riccati update is then **exactly** the update with the
invalid rows removed: the gain ``A P Cᵀ S⁻¹`` has a zero column for such a row and ``S`` has the
row's own variance alone on its diagonal, with no coupling to the others. The batch keeps one
shape whatever rows each element has, so one batched step still serves every track of a frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from frontal3d.errors import ShapeError
from frontal3d.models.protocol import SDCModel

__all__ = ["MaskedRows", "masked_measurement"]


def masked_measurement(y: ArrayLike, valid: ArrayLike) -> NDArray[np.float64]:
    """``y`` with its invalid entries set to 0 (what :class:`MaskedRows` predicts there).

    Parameters
    ----------
    y : array_like, shape (..., n_y)
        Measurements (px); invalid entries may be NaN.
    valid : array_like of bool, shape (..., n_y)

    Returns
    -------
    numpy.ndarray, shape (..., n_y)
    """
    y = np.asarray(y, dtype=np.float64)
    return np.where(np.asarray(valid, dtype=bool), y, 0.0)


@dataclass(frozen=True)
class MaskedRows:
    """An SDC model whose measurement rows are valid per batch element.

    Parameters
    ----------
    model : SDCModel
        The model (dynamics unchanged).
    valid : array_like of bool, shape (..., n_y)
        Which rows each element observes; broadcast against the batch of the states.
    """

    model: SDCModel
    valid: NDArray[np.bool_]

    def __post_init__(self) -> None:
        v = np.asarray(self.valid, dtype=bool)
        if v.ndim < 1 or v.shape[-1] != self.model.n_y:
            raise ShapeError(f"valid: expected shape (..., {self.model.n_y}), a flag per row, got {v.shape}")
        object.__setattr__(self, "valid", v)

    @property
    def n_x(self) -> int:  # noqa: D102
        return self.model.n_x

    @property
    def n_u(self) -> int:  # noqa: D102
        return self.model.n_u

    @property
    def n_y(self) -> int:  # noqa: D102
        return self.model.n_y

    @property
    def dt_s(self) -> float:  # noqa: D102
        return self.model.dt_s

    def A(self, x: NDArray, u: NDArray) -> NDArray:  # noqa: D102
        return self.model.A(x, u)

    def B(self, x: NDArray, u: NDArray) -> NDArray:  # noqa: D102
        return self.model.B(x, u)

    def step(self, x: NDArray, u: NDArray) -> NDArray:  # noqa: D102
        return self.model.step(x, u)

    def step_jacobian(self, x: NDArray, u: NDArray) -> NDArray:  # noqa: D102
        return self.model.step_jacobian(x, u)

    def C(self, x: NDArray, u: NDArray) -> NDArray:  # noqa: D102
        return self.model.C(x, u) * self.valid[..., :, None]

    def D(self, x: NDArray, u: NDArray) -> NDArray:  # noqa: D102
        return self.model.D(x, u) * self.valid[..., :, None]

    def measure(self, x: NDArray, u: NDArray) -> NDArray:  # noqa: D102
        return np.where(self.valid, self.model.measure(x, u), 0.0)

    def measure_jacobian(self, x: NDArray, u: NDArray) -> NDArray:  # noqa: D102
        return self.model.measure_jacobian(x, u) * self.valid[..., :, None]
