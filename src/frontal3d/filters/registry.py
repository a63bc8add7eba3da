"""Filter name -> its one step function: the composition every caller uses.

The estimator bank of the framework (:mod:`frontal3d.pipeline.estimation`), the simulation study
(:mod:`frontal3d.sim.study`), the stateful filter classes and the tests all step a filter through
:data:`FILTERS`; each entry's ``step`` is the filter's one composition, with the signature of
:class:`~frontal3d.filters.step.StepFunction`:

``"sdre"``
    :func:`frontal3d.filters.sdre.sdre`: the SDRE predictor step (DESIGN.md §3, paper eqs 5-7),
    :func:`~frontal3d.filters.sdre.sdre_terms` into the Riccati update;
``"switched_sdre"``
    :func:`frontal3d.filters.switched.switched_sdre`: the same step, then ``P(k+1) := P0`` where
    ``k + 1`` is a reset instant (period ``N_s``; the paper's filter);
``"ekf"``
    :func:`frontal3d.filters.ekf.ekf`: the Riccati update on the model's Jacobians;
``"uio"``
    :func:`uio`: the unknown input observer (:func:`~frontal3d.filters.uio.uio_step`), 3-D SFM
    model only; its state is the observer's ``z``.

Each Riccati entry also has its open-loop step (``predict``: a frame without a measurement, with
the switched filter's reset schedule running on).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from frontal3d.errors import InputDataError
from frontal3d.filters.ekf import ekf, ekf_predict
from frontal3d.filters.sdre import sdre, sdre_predict
from frontal3d.filters.step import ObserverOptions, PredictFunction, StepFunction, StepResult
from frontal3d.filters.switched import switched_sdre, switched_sdre_predict
from frontal3d.filters.uio import _plan, uio_step
from frontal3d.models.protocol import SDCModel

__all__ = ["RegisteredFilter", "FILTERS", "get_filter", "uio", "observer_state", "observer_estimate"]


def uio(
    model: SDCModel, x: NDArray, P: NDArray | None, y: NDArray, u: NDArray, *,
    Q: NDArray | None = None, R: NDArray | None = None, k: ArrayLike = 0, P0: NDArray | None = None,
    period: int | ArrayLike | None = None, schedule: NDArray | None = None,
    observer: ObserverOptions | None = None, filtered: bool = False,
) -> StepResult:  # fmt: skip
    """The UIO's step (:class:`~frontal3d.filters.step.StepFunction`).

    ``x`` is the observer state ``z(k)``; the result's ``x`` is ``z(k+1)`` and ``x_now`` the
    estimate ``x̂(k) = z(k) − E y(k)`` (it uses ``y(k)``), ``P`` None. ``observer`` gives the
    design (default :class:`~frontal3d.filters.step.ObserverOptions` ``()``); ``P``, ``Q``, ``R``,
    ``k``, ``P0``, ``period``, ``schedule`` and ``filtered`` are not used.
    """
    o = observer or ObserverOptions()
    res = uio_step(model, x, y, u, D_dir=o.D_dir, poles_ct=o.poles_ct, poles=o.poles,
                   parallax_floor_mps=o.parallax_floor_mps)  # fmt: skip
    return StepResult(res.z, None, res.ok, res.x_hat, None, np.zeros(res.ok.shape, dtype=bool))


def observer_state(x_hat: ArrayLike, y: ArrayLike, observer: ObserverOptions | None = None) -> NDArray:
    """The UIO state ``z = x̂ + E y`` whose estimate at the measurement ``y`` is ``x̂`` (a (re)start).

    Parameters
    ----------
    x_hat : array_like, shape (..., 3)
    y : array_like, shape (..., 2)
    observer : ObserverOptions, optional
        Its ``D_dir`` fixes ``E``.
    """
    E = _plan((observer or ObserverOptions()).D_dir).E
    return np.asarray(x_hat, dtype=float) + np.asarray(y, dtype=float) @ E.T


def observer_estimate(z: ArrayLike, y: ArrayLike, observer: ObserverOptions | None = None) -> NDArray:
    """The UIO's estimate ``x̂ = z − E y`` at a measurement ``y`` without stepping."""
    E = _plan((observer or ObserverOptions()).D_dir).E
    return np.asarray(z, dtype=float) - np.asarray(y, dtype=float) @ E.T


@dataclass(frozen=True)
class RegisteredFilter:
    """One entry of :data:`FILTERS`.

    Attributes
    ----------
    name : str
        The key (``"sdre"``, ``"switched_sdre"``, ``"ekf"``, ``"uio"``).
    label : str
        For tables and plots.
    family : {"riccati", "observer"}
        Riccati filters carry ``P`` and report one-step predictions (and ``x(k|k)`` when
        ``filtered``); the observer carries ``z`` and estimates at the measurement's instant.
    step : StepFunction
        The one composition of this filter.
    predict : PredictFunction or None
        Its open-loop step for a frame without a measurement (Riccati filters; None for the UIO).
    """

    name: str
    label: str
    family: Literal["riccati", "observer"]
    step: StepFunction
    predict: PredictFunction | None


#: Filter name -> its one step function.
FILTERS: Mapping[str, RegisteredFilter] = MappingProxyType({
    "sdre": RegisteredFilter("sdre", "SDRE", "riccati", sdre, sdre_predict),
    "switched_sdre": RegisteredFilter("switched_sdre", "switched SDRE", "riccati", switched_sdre,
                                      switched_sdre_predict),
    "ekf": RegisteredFilter("ekf", "EKF", "riccati", ekf, ekf_predict),
    "uio": RegisteredFilter("uio", "UIO", "observer", uio, None),
})  # fmt: skip


def get_filter(name: str) -> RegisteredFilter:
    """The registered filter ``name``; an :class:`~frontal3d.errors.InputDataError` naming the known ones."""
    try:
        return FILTERS[name]
    except (KeyError, TypeError):
        raise InputDataError(f"filter: expected one of {', '.join(FILTERS)}, got {name!r}") from None
