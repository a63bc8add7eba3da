"""The pipeline wires the layers: frames -> observations -> batched estimation -> outputs.

* :mod:`~frontal3d.pipeline.types`: the values passed between the stages (:class:`ObservationBatch`,
  :class:`FrameResult`, :class:`RunSummary`).
* :mod:`~frontal3d.pipeline.observations`: the one observation builder and border rule, for the
  framework's own detector + Median-flow front end and for 2-D tracks made elsewhere.
* :mod:`~frontal3d.pipeline.estimation`: one estimator state per live track, stepped in one call.
* :mod:`~frontal3d.pipeline.runtime`: the producer thread, the bounded queue, the estimation stage
  and the clean shutdown (:func:`run_pipeline`).
* :mod:`~frontal3d.pipeline.sources`, :mod:`~frontal3d.pipeline.ego`: what a run reads (frames,
  camera, ego-motion).
* :mod:`~frontal3d.pipeline.run`: :func:`make_bank` and :func:`run_source`, the one run path of
  ``frontal3d run`` and ``frontal3d evaluate``.
* :mod:`~frontal3d.pipeline.outputs` (with :mod:`~frontal3d.pipeline.annotate` and
  :mod:`~frontal3d.pipeline.birdseye`): ``tracks.csv``, ``tracks.parquet``, the annotated MP4, plots;
  :mod:`~frontal3d.pipeline.track2d`: the perception-only run of ``frontal3d track``.
"""

from frontal3d.pipeline.ego import ego_input, resolve_ego
from frontal3d.pipeline.estimation import EstimatorConfig, TrackEstimates, TrackEstimatorBank
from frontal3d.pipeline.observations import (
    BOTTOM_MARGIN_PX,
    contact_visible,
    observation_batch,
    perception_observations,
    tracked_box_observations,
)
from frontal3d.pipeline.outputs import TRACK_COLUMNS, OutputPaths, make_output_sinks, read_tracks_csv
from frontal3d.pipeline.run import make_bank, run_source
from frontal3d.pipeline.runtime import run_pipeline
from frontal3d.pipeline.sources import OpenedSource, describe_vertical, is_kitti_sequence_dir, open_source
from frontal3d.pipeline.types import FrameResult, ObservationBatch, PipelineError, ResultSink, RunSummary

__all__ = [
    "EstimatorConfig",
    "TrackEstimates",
    "TrackEstimatorBank",
    "FrameResult",
    "ObservationBatch",
    "PipelineError",
    "ResultSink",
    "RunSummary",
    "BOTTOM_MARGIN_PX",
    "contact_visible",
    "observation_batch",
    "perception_observations",
    "tracked_box_observations",
    "make_bank",
    "run_source",
    "run_pipeline",
    "OpenedSource",
    "open_source",
    "is_kitti_sequence_dir",
    "describe_vertical",
    "ego_input",
    "resolve_ego",
    "TRACK_COLUMNS",
    "OutputPaths",
    "make_output_sinks",
    "read_tracks_csv",
]
