"""Batched estimation filters (DESIGN.md §3): pure step functions and thin stateful classes.

Every ``*_step`` function takes ``(..., n)`` states and ``(..., n, n)`` covariances and returns a
:class:`FilterStep`; the classes wrap one step function and keep ``x``, ``P`` and the step count.
"""

from frontal3d.filters.ekf import ExtendedKalmanFilter, ekf_step
from frontal3d.filters.riccati import FilterStep
from frontal3d.filters.sdre import SDREFilter, sdre_step
from frontal3d.filters.switched import SwitchedSDREFilter, switched_sdre_step

# UIO baseline (filters/uio.py, written separately): import and list its public names here once
# the module exists.

__all__ = [
    "FilterStep",
    "sdre_step",
    "SDREFilter",
    "switched_sdre_step",
    "SwitchedSDREFilter",
    "ekf_step",
    "ExtendedKalmanFilter",
]
