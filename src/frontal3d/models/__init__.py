"""Discrete-time models in state-dependent-coefficient form (DESIGN.md §2).

The contract is :class:`SDCModel`; :class:`LinearModel` is the LTI reference and
:class:`SFM3DModel` the paper's 3-D structure-from-motion model of a tracked point.
"""

from frontal3d.models.linear import LinearModel
from frontal3d.models.protocol import SDCModel
from frontal3d.models.sfm3d import (
    SFM3DModel,
    point_from_state,
    sfm_input,
    sfm_rhs,
    state_from_point,
    unknown_input_rhs,
)

__all__ = [
    "SDCModel",
    "LinearModel",
    "SFM3DModel",
    "sfm_input",
    "sfm_rhs",
    "unknown_input_rhs",
    "state_from_point",
    "point_from_state",
]
