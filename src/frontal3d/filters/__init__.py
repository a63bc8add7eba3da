"""Batched estimation filters (DESIGN.md §3): pure step functions and thin stateful classes.

Every ``*_step`` function takes ``(..., n)`` states and ``(..., n, n)`` covariances and returns a
:class:`FilterStep`; the classes wrap one step function and keep ``x``, ``P`` and the step count.
"""

from frontal3d.filters.ekf import ExtendedKalmanFilter, ekf_step
from frontal3d.filters.riccati import FilterStep
from frontal3d.filters.sdre import SDREFilter, sdre_step
from frontal3d.filters.switched import SwitchedSDREFilter, switched_sdre_step
from frontal3d.filters.uio import (
    D_Q1,
    D_Q1Q2,
    D_Q2,
    UIODesign,
    UIOStep,
    UnknownInputObserver,
    design_uio,
    uio_step,
    uio_update,
)

# The UIO's lower-level pieces (sfm_uio_gain, sfm_uio_design, discrete_poles, the DEFAULT_*
# constants) stay in frontal3d.filters.uio.

__all__ = [
    "FilterStep",
    "sdre_step",
    "SDREFilter",
    "switched_sdre_step",
    "SwitchedSDREFilter",
    "ekf_step",
    "ExtendedKalmanFilter",
    "uio_step",
    "UnknownInputObserver",
    "UIOStep",
    "design_uio",
    "uio_update",
    "UIODesign",
    "D_Q1",
    "D_Q2",
    "D_Q1Q2",
]
