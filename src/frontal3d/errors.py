"""The exception family of frontal3d.

Every error the library raises on purpose is a :class:`Frontal3dError`; each child also derives
from the standard exception a caller would expect (``ValueError`` for bad input, ``RuntimeError``
for numerical trouble), so ``except ValueError`` keeps working.
"""

from __future__ import annotations

__all__ = [
    "Frontal3dError",
    "ShapeError",
    "InputDataError",
    "CalibrationError",
    "DesignError",
    "NumericalError",
    "DependencyError",
    "OutputError",
]


class Frontal3dError(Exception):
    """Base class of every error frontal3d raises on purpose."""


class ShapeError(Frontal3dError, ValueError):
    """An array has the wrong shape, dtype or non-finite values."""


class InputDataError(Frontal3dError, ValueError):
    """A file, frame, row or value supplied by the user cannot be used."""


class CalibrationError(Frontal3dError, ValueError):
    """Camera calibration or an observation-model fit is missing, malformed or impossible."""


class DesignError(Frontal3dError, ValueError):
    """A filter or observer cannot be designed for the given matrices (e.g. UIO rank condition)."""


class NumericalError(Frontal3dError, RuntimeError):
    """A numerical failure: singular or non-finite innovation covariance, divergence."""


class DependencyError(Frontal3dError, RuntimeError):
    """An optional dependency (an extra, a model file) is not installed."""


class OutputError(Frontal3dError, OSError):
    """An output cannot be written: the folder is taken, read-only or full, a name is too long."""
