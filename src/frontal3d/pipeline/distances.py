"""The programmatic front door: your tracked boxes -> distances; a whole source -> a table.

:class:`DistanceEstimator` takes, frame by frame, 2-D boxes and track ids from any tracker
(Ultralytics, supervision, your own) and returns each object's longitudinal and lateral distance
(a :class:`~frontal3d.pipeline.types.FrameResult`): the same observation builder, border rule and
estimator bank as ``frontal3d run``. :func:`estimate_distances` runs the whole ``run`` pipeline on a
source (a video, an image folder, a KITTI sequence) and returns its rows as a DataFrame instead of
writing files.

Frames and units: pixels of your frames; distances in the camera frame (x right, z forward, m);
the camera twist in the camera frame (m/s, rad/s).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, Literal

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike

from frontal3d.camera import DEFAULT_CAMERA_HEIGHT_M, CameraIntrinsics
from frontal3d.egomotion import EgoMotion
from frontal3d.errors import InputDataError, ShapeError
from frontal3d.perception.tracked_boxes import TrackedBoxes
from frontal3d.pipeline.ego import resolve_ego
from frontal3d.pipeline.estimation import EstimatorConfig
from frontal3d.pipeline.observations import observation_batch
from frontal3d.pipeline.outputs import TRACK_COLUMNS, ResultRecorder
from frontal3d.pipeline.run import make_bank, run_source
from frontal3d.pipeline.sources import OpenedSource
from frontal3d.pipeline.types import FrameResult
from frontal3d.pipeline.visibility import BottomCutMemory

__all__ = ["DistanceEstimator", "estimate_distances"]


class DistanceEstimator:
    """Distances of your own tracked boxes, one frame at a time.

    Parameters
    ----------
    camera : CameraIntrinsics
        Of the frames the boxes are in (px). With :attr:`~CameraIntrinsics.distortion`, the boxes
        are taken as measured in the recorded (distorted) frames: their contact point and height
        are undistorted before estimation (:func:`~frontal3d.pipeline.observations.observation_batch`).
    dt_s : float, keyword-only
        Frame interval (s).
    camera_height_m : float, keyword-only
        Height of the camera above the road (m); default
        :data:`~frontal3d.camera.DEFAULT_CAMERA_HEIGHT_M` (KITTI's).
    pitch_rad : float, keyword-only
        Camera pitch, positive looking down (rad).
    config : EstimatorConfig, optional, keyword-only
        Filter and noise settings (default: the switched SDRE filter).

    Examples
    --------
    See ``docs/api.md``.
    """

    def __init__(
        self,
        camera: CameraIntrinsics,
        *,
        dt_s: float,
        camera_height_m: float = DEFAULT_CAMERA_HEIGHT_M,
        pitch_rad: float = 0.0,
        config: EstimatorConfig | None = None,
    ) -> None:
        if not isinstance(camera, CameraIntrinsics):
            raise InputDataError(f"camera: expected a CameraIntrinsics, got {type(camera).__name__}")
        if not (isinstance(dt_s, int | float) and math.isfinite(dt_s) and dt_s > 0):
            raise InputDataError(f"dt_s: expected a positive frame interval in s, got {dt_s!r}")
        self.camera = camera
        self.dt_s = float(dt_s)
        self.bank = make_bank(camera, dt_s=self.dt_s, camera_height_m=camera_height_m, pitch_rad=pitch_rad,
                              config=config)  # fmt: skip
        self.frame_index = -1
        self._cut = BottomCutMemory()  # the tracks cut at the image bottom before

    def update(
        self,
        boxes_xyxy: ArrayLike,
        track_ids: ArrayLike,
        class_names: Sequence[str] | None = None,
        *,
        v_cam_mps: ArrayLike = (0.0, 0.0, 0.0),
        omega_cam_radps: ArrayLike = (0.0, 0.0, 0.0),
        ended_track_ids: ArrayLike = (),
    ) -> FrameResult:
        """Take the next frame's boxes; return the distances of the tracks observed in it.

        Parameters
        ----------
        boxes_xyxy : array_like, shape (N, 4)
            Boxes ``[x1, y1, x2, y2]`` (px), e.g. ``supervision.Detections.xyxy`` or
            ``ultralytics`` ``result.boxes.xyxy``.
        track_ids : array_like of int, shape (N,)
            The tracker's ids, unique in the frame, stable over frames.
        class_names : sequence of str, length N, optional
            ``"car"``, ``"van"``, ``"truck"``... (selects the height prior); default ``"car"``.
        v_cam_mps, omega_cam_radps : array_like, shape (3,), keyword-only
            The camera's own linear and angular velocity over this frame (camera frame); zero
            without ego-motion (the filter's object velocity then carries the relative motion).
        ended_track_ids : array_like of int, keyword-only
            Tracks your tracker has ended (their state is dropped).

        Returns
        -------
        FrameResult
            ``z_long_m``, ``x_lat_m`` (m), ``std_z_m``, ``std_x_m``... per observed track, with the
            cues that entered each (``cues``; a box whose bottom touches the image's lower border
            shows no ground contact and is observed through its top row and width).

        Raises
        ------
        ShapeError
            ``boxes_xyxy`` not ``(N, 4)``, track ids or class names of another length, a twist
            not of 3 numbers.
        """
        try:
            boxes = np.asarray(boxes_xyxy, dtype=np.float64)
            ids = np.asarray(track_ids)
        except (TypeError, ValueError) as exc:
            raise ShapeError(f"boxes_xyxy and track_ids must be numbers: {exc}") from None
        if boxes.size == 0:
            boxes = boxes.reshape(0, 4)
        if boxes.ndim != 2 or boxes.shape[1] != 4:
            raise ShapeError(f"boxes_xyxy: expected shape (N, 4), [x1, y1, x2, y2] in px, got {boxes.shape}")
        n = boxes.shape[0]
        if ids.shape != (n,):
            raise ShapeError(f"track_ids: expected shape ({n},), one id per box, got {ids.shape}")
        names = ["car"] * n if class_names is None else [str(c) for c in class_names]
        if len(names) != n:
            raise ShapeError(f"class_names: expected {n} names, one per box, got {len(names)}")
        v = np.asarray(v_cam_mps, dtype=np.float64).reshape(-1)
        w = np.asarray(omega_cam_radps, dtype=np.float64).reshape(-1)
        if v.shape != (3,) or w.shape != (3,):
            raise ShapeError(
                f"v_cam_mps, omega_cam_radps: expected 3 numbers each, got {v.shape} and {w.shape}"
            )
        self.frame_index += 1
        k = self.frame_index
        batch = observation_batch(
            k, k * self.dt_s, track_ids=ids, box_xyxy=boxes, class_names=names,
            image_size=(self.camera.width_px, self.camera.height_px), ended_track_ids=ended_track_ids,
            camera=self.camera, memory=self._cut,
        )  # fmt: skip
        u = np.concatenate([v, w, [1.0]])
        bank = self.bank
        cues = bank.model.cues
        est = bank.update(k, batch.track_ids, batch.measurements(cues), list(batch.class_names), u,
                          batch.cue_validity(cues))  # fmt: skip
        if batch.ended_track_ids.size:
            bank.remove(batch.ended_track_ids)
        return FrameResult.from_estimates(batch, est, bank.config.filter)


def estimate_distances(
    source: OpenedSource,
    *,
    ego: EgoMotion | None = None,
    config: EstimatorConfig | None = None,
    tracks: TrackedBoxes | None = None,
    detect_every: int = 5,
    schedule: Literal["adaptive", "fixed"] = "adaptive",
    vertical: Literal["ground_plane", "fitted"] = "ground_plane",
    camera_height_m: float | None = None,
    max_frames: int | None = None,
    detector: Any = None,
    classes: Sequence[str] | None = None,
    score_threshold: float | None = None,
    tiles: int | None = None,
    enhance: str | None = None,
) -> pd.DataFrame:
    """Run the ``frontal3d run`` pipeline on a source and return its rows instead of writing files.

    Parameters
    ----------
    source : OpenedSource
        From :func:`~frontal3d.pipeline.sources.open_source` (a video, an image folder, a KITTI
        sequence).
    ego : EgoMotion, optional, keyword-only
        Default: what :func:`~frontal3d.pipeline.ego.resolve_ego` gives the source (a KITTI
        sequence's poses, else none).
    config, tracks, detect_every, schedule, vertical, camera_height_m : keyword-only
        As :func:`~frontal3d.pipeline.run.run_source`.
    max_frames, detector : keyword-only
        As :func:`~frontal3d.pipeline.run.run_source`.
    classes, score_threshold, tiles, enhance : optional, keyword-only
        The detector spec's options, as :func:`~frontal3d.pipeline.run.run_source` (e.g.
        ``classes=("car", "person", "bicycle")``).

    Returns
    -------
    pandas.DataFrame
        The columns of ``tracks.csv`` (:data:`~frontal3d.pipeline.outputs.TRACK_COLUMNS`), one row
        per track and frame.
    """
    if ego is None:
        ego, _ = resolve_ego(source)
    rec = ResultRecorder()
    run_source(source, ego=ego, out_dir=None, config=config, tracks=tracks, detect_every=detect_every,
               schedule=schedule, vertical=vertical, camera_height_m=camera_height_m, max_frames=max_frames,
               detector=detector,
               classes=classes, score_threshold=score_threshold, tiles=tiles, enhance=enhance, sinks=[rec],
               handle_sigint=False)  # fmt: skip
    return rec.table()[list(TRACK_COLUMNS)]
