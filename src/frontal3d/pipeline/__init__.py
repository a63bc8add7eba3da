"""The pipeline wires the layers: frames -> observations -> batched estimation -> outputs.

* :mod:`~frontal3d.pipeline.estimation`: one estimator state per live track, stepped in one call.
* :mod:`~frontal3d.pipeline.framework`: the producer thread, the bounded queue, the estimation
  stage and the clean shutdown (:func:`run_pipeline`), observation sources.
* :mod:`~frontal3d.pipeline.outputs`: ``tracks.csv``, ``tracks.parquet``, the annotated MP4, plots.
"""

from frontal3d.pipeline.estimation import EstimatorConfig, TrackEstimates, TrackEstimatorBank
from frontal3d.pipeline.framework import (
    FrameResult,
    ObservationBatch,
    PipelineError,
    ResultSink,
    RunSummary,
    kitti_oracle_observations,
    make_bank,
    open_source,
    perception_observations,
    resolve_ego,
    run_pipeline,
    run_source,
)
from frontal3d.pipeline.outputs import TRACK_COLUMNS, make_output_sinks, read_tracks_csv

__all__ = [
    "EstimatorConfig",
    "TrackEstimates",
    "TrackEstimatorBank",
    "FrameResult",
    "ObservationBatch",
    "PipelineError",
    "ResultSink",
    "RunSummary",
    "kitti_oracle_observations",
    "make_bank",
    "open_source",
    "perception_observations",
    "resolve_ego",
    "run_pipeline",
    "run_source",
    "TRACK_COLUMNS",
    "make_output_sinks",
    "read_tracks_csv",
]
