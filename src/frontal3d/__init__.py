"""frontal3d: 3-D tracking of the vehicles in front of a car with one camera.

The curated public API (``import frontal3d as f3d``); every name is documented in ``docs/api.md``:

* the camera and its motion: :class:`CameraIntrinsics`, :class:`Distortion`, :data:`DEFAULT_CAMERA_HEIGHT_M`,
  :class:`EgoMotion`, :func:`none_egomotion`, :func:`from_poses`, :func:`read_twist_csv`;
* distances of your own tracked boxes: :class:`DistanceEstimator` (boxes and ids per frame), or
  :class:`TrackedBoxes` for a whole sequence;
* a whole source: :func:`open_source`, :func:`resolve_ego`, :func:`run_source` (the ``frontal3d run``
  path, with its files), :func:`estimate_distances` (the same, to a DataFrame);
* the estimator: :class:`EstimatorConfig`, :class:`TrackEstimatorBank`, :func:`make_bank`;
* results: :class:`FrameResult`, :class:`RunSummary`; scoring against truth: :func:`evaluate`,
  :func:`read_truth_csv`;
* errors: :class:`Frontal3dError` and its family (:class:`InputDataError`, :class:`ShapeError`,
  :class:`CalibrationError`).

The subpackages show the architecture (README "Layout"). Names are loaded on first use, so that
``import frontal3d`` and the command line stay fast.
"""

from __future__ import annotations

import importlib
from importlib.metadata import PackageNotFoundError, version
from typing import TYPE_CHECKING, Any

try:
    __version__: str = version("frontal3d")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0+unknown"

#: Public name -> the module that defines it.
_EXPORTS: dict[str, str] = {
    "CameraIntrinsics": "frontal3d.camera",
    "Distortion": "frontal3d.camera",
    "DEFAULT_CAMERA_HEIGHT_M": "frontal3d.camera",
    "EgoMotion": "frontal3d.egomotion",
    "none_egomotion": "frontal3d.egomotion",
    "from_poses": "frontal3d.egomotion",
    "read_twist_csv": "frontal3d.egomotion",
    "DistanceEstimator": "frontal3d.pipeline.distances",
    "estimate_distances": "frontal3d.pipeline.distances",
    "TrackedBoxes": "frontal3d.perception.tracked_boxes",
    "open_source": "frontal3d.pipeline.sources",
    "resolve_ego": "frontal3d.pipeline.ego",
    "run_source": "frontal3d.pipeline.run",
    "make_bank": "frontal3d.pipeline.run",
    "EstimatorConfig": "frontal3d.pipeline.estimation",
    "TrackEstimatorBank": "frontal3d.pipeline.estimation",
    "FrameResult": "frontal3d.pipeline.types",
    "RunSummary": "frontal3d.pipeline.types",
    "evaluate": "frontal3d.eval.evaluate",
    "read_truth_csv": "frontal3d.eval.truth",
    "Frontal3dError": "frontal3d.errors",
    "InputDataError": "frontal3d.errors",
    "ShapeError": "frontal3d.errors",
    "CalibrationError": "frontal3d.errors",
}

__all__ = [
    "__version__",
    "CameraIntrinsics",
    "Distortion",
    "DEFAULT_CAMERA_HEIGHT_M",
    "EgoMotion",
    "none_egomotion",
    "from_poses",
    "read_twist_csv",
    "DistanceEstimator",
    "estimate_distances",
    "TrackedBoxes",
    "open_source",
    "resolve_ego",
    "run_source",
    "make_bank",
    "EstimatorConfig",
    "TrackEstimatorBank",
    "FrameResult",
    "RunSummary",
    "evaluate",
    "read_truth_csv",
    "Frontal3dError",
    "InputDataError",
    "ShapeError",
    "CalibrationError",
]

if TYPE_CHECKING:
    from frontal3d.camera import DEFAULT_CAMERA_HEIGHT_M, CameraIntrinsics, Distortion
    from frontal3d.egomotion import EgoMotion, from_poses, none_egomotion, read_twist_csv
    from frontal3d.errors import CalibrationError, Frontal3dError, InputDataError, ShapeError
    from frontal3d.eval.evaluate import evaluate
    from frontal3d.eval.truth import read_truth_csv
    from frontal3d.perception.tracked_boxes import TrackedBoxes
    from frontal3d.pipeline.distances import DistanceEstimator, estimate_distances
    from frontal3d.pipeline.ego import resolve_ego
    from frontal3d.pipeline.estimation import EstimatorConfig, TrackEstimatorBank
    from frontal3d.pipeline.run import make_bank, run_source
    from frontal3d.pipeline.sources import open_source
    from frontal3d.pipeline.types import FrameResult, RunSummary


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'frontal3d' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value  # the next lookup is a plain attribute
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_EXPORTS))
