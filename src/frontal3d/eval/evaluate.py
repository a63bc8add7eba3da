"""``evaluate`` = the ``run`` pipeline with a truth source attached, then scoring (DESIGN.md §7).

:func:`evaluate` runs the very path ``frontal3d run`` runs
(:func:`frontal3d.pipeline.run.run_source`: the one observation builder and border rule, one bank
built by :func:`~frontal3d.pipeline.run.source_bank`, the one frame loop
:func:`~frontal3d.pipeline.runtime.run_pipeline`, the bank's one track-ending rule) for the first
filter, recording every frame's observation batch; every other filter and cue set then runs on
those very batches through :func:`~frontal3d.pipeline.runtime.run_pipeline` again (estimation only,
a bank from the same :func:`~frontal3d.pipeline.run.source_bank`). The estimates are matched to
the truth (:mod:`frontal3d.eval.truth`) and scored per range bin against each reference point.

Boxes
    ``"detector"``: the run's own detector + Median-flow tracks. ``"truth"``: the truth's boxes
    fed as 2-D tracks instead (:meth:`~frontal3d.eval.truth.GroundTruth.tracked_boxes`, an oracle
    detector and tracker: every labelled vehicle, occluded or not).
Matching
    Truth boxes carry the truth's ids; detector tracks are matched to truth boxes per frame by IoU
    (Hungarian, gate :data:`MATCH_IOU`); truth without boxes by its projected contact point
    (:func:`~frontal3d.eval.matching.match_by_contact`). All filters are scored on the same
    matches.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, field, fields, is_dataclass, replace
from pathlib import Path
from typing import Any, Literal

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike, NDArray

from frontal3d.egomotion import EgoMotion
from frontal3d.errors import InputDataError
from frontal3d.eval.consistency import BinnedConsistency, binned_consistency
from frontal3d.eval.matching import match_by_contact, match_by_id, match_by_iou
from frontal3d.eval.metrics import REFERENCE_LABELS, BinnedMetrics, json_float, score_references
from frontal3d.eval.mot import TrackingMetrics, tracking_metrics
from frontal3d.eval.truth import BOX_COLUMNS, GroundTruth
from frontal3d.eval.ttc import TtcScores, truth_ttc, ttc_scores
from frontal3d.models.observation import DoubleExponential, GroundPlane, VerticalModel
from frontal3d.models.planar import CUES
from frontal3d.pipeline.estimation import FILTERS, EstimatorConfig, TrackEstimatorBank
from frontal3d.pipeline.outputs import OutputPaths, ResultRecorder
from frontal3d.pipeline.run import run_source, source_bank
from frontal3d.pipeline.runtime import run_pipeline
from frontal3d.pipeline.sources import OpenedSource
from frontal3d.pipeline.types import FrameResult, ObservationBatch, RunSummary

__all__ = [
    "BoxSource",
    "MATCH_IOU",
    "CUE_SETS",
    "cue_set_name",
    "RunResult",
    "Evaluation",
    "evaluate",
    "score_recorded",
    "observation_table",
    "vertical_description",
    "config_doc",
]

BoxSource = Literal["detector", "truth"]

#: IoU gate for matching a detector track's box to a truth box.
MATCH_IOU = 0.5
#: The cue ablation: name -> vertical cues fused with the contact column.
CUE_SETS: Mapping[str, tuple[str, ...]] = {
    "contact": ("contact",),
    "height": ("height",),
    "contact+height": ("contact", "height"),
}
_OBS_COLUMNS = ("frame", "track_id", "class", *BOX_COLUMNS)


def cue_set_name(cues: Sequence[str]) -> str:
    """A cue set's name: ``"contact"``, ``"height"``, ``"contact+height"``, ``"contact+height+width"``."""
    cs = tuple(c for c in CUES if c in cues)
    if not cs or len(cs) != len(cues) or any(c not in CUES for c in cues):
        raise InputDataError(f"cues: expected a non-empty subset of {CUES}, got {list(cues)!r}")
    return "+".join(cs)


def observation_table(batches: Sequence[ObservationBatch]) -> pd.DataFrame:
    """The observed (fed) rows of a run: ``frame, track_id, class`` and the box (px)."""
    parts = []
    for b in batches:
        if not len(b):
            continue
        box = b.box_xyxy if b.box_xyxy is not None else np.full((len(b), 4), np.nan)
        parts.append(pd.DataFrame({"frame": np.full(len(b), b.frame_index, np.int64), "track_id": b.track_ids,
                                   "class": list(b.class_names),
                                   **dict(zip(BOX_COLUMNS, box.T, strict=True))}))  # fmt: skip
    if not parts:
        return pd.DataFrame({c: pd.Series([], dtype=float) for c in _OBS_COLUMNS})
    return pd.concat(parts, ignore_index=True)


@dataclass(frozen=True)
class RunResult:
    """One filter with one cue set over the drive.

    Attributes
    ----------
    filter, cues : str
        Filter name and cue-set name (:func:`cue_set_name`).
    scored : pandas.DataFrame
        Estimates joined with their truth (``z_true_m``/``x_true_m`` the headline reference).
    metrics : dict of str to BinnedMetrics
        Per reference point of the truth (headline first).
    estimates : pandas.DataFrame
        Every estimate of the run (:data:`~frontal3d.pipeline.outputs.RECORD_COLUMNS`).
    n_reinit, n_dropped : int
        Re-initialisations of diverged tracks; tracks dropped after ``max_coast_s`` unobserved.
    """

    filter: str
    cues: str
    scored: pd.DataFrame
    metrics: dict[str, BinnedMetrics]
    estimates: pd.DataFrame
    n_reinit: int
    n_dropped: int

    @property
    def headline(self) -> BinnedMetrics:
        """The metrics against the headline reference point."""
        return next(iter(self.metrics.values()))

    @property
    def n_estimates(self) -> int:
        """Estimates the bank produced (scored or not)."""
        return len(self.estimates)


@dataclass(frozen=True)
class Evaluation:
    """Everything :func:`evaluate` computes; :meth:`to_json` gives metrics.json.

    Attributes
    ----------
    name : str
        The drive (source and truth).
    boxes : str
        What made the boxes: ``"detector"``, ``"truth"`` (or a label such as the demo's
        ``"simulated"``).
    cues : str
        The main cue set.
    filters : tuple of str
    runs : dict of (str, str) to RunResult
        Per ``(filter, cue set)``.
    truth : GroundTruth
    matching : dict of str to int
        Counts of the matching of observations to truth objects.
    ego_source : str
    vertical : dict
        The contact-row model (:func:`vertical_description`).
    config : EstimatorConfig
        Base configuration (its filter and cues are replaced per run).
    dt_s : float
    t_s : numpy.ndarray
        Frame times of the source (s).
    summary : RunSummary
        The main run's summary.
    paths : OutputPaths or None
        The main run's standard outputs (``tracks.csv``...), when an output folder was given.
    tracking : TrackingMetrics or None
        The main run's tracking quality (MOTA, IDF1...: :func:`~frontal3d.eval.mot.tracking_metrics`,
        its tracks against the truth's boxes); None when the truth has no boxes.
    """

    name: str
    boxes: str
    cues: str
    filters: tuple[str, ...]
    runs: dict[tuple[str, str], RunResult]
    truth: GroundTruth
    matching: dict[str, int]
    ego_source: str
    vertical: dict[str, Any]
    config: EstimatorConfig
    dt_s: float
    t_s: NDArray[np.float64]
    summary: RunSummary
    paths: OutputPaths | None
    tracking: TrackingMetrics | None = None
    _truth_ttc: pd.DataFrame | None = field(default=None, repr=False, compare=False)

    @property
    def references(self) -> tuple[str, ...]:
        """Reference points scored, headline first."""
        return self.truth.references

    def main(self, filt: str) -> RunResult:
        """The run of ``filt`` with the main cue set."""
        return self.runs[(filt, self.cues)]

    def consistency(self, filt: str, reference: str | None = None) -> BinnedConsistency:
        """Coverage of the 95 % intervals and NEES of ``filt`` (main cue set) against a reference.

        ``reference`` defaults to the headline one (:mod:`frontal3d.eval.consistency`).
        """
        return binned_consistency(self.main(filt).scored, reference=reference or self.references[0])

    def ttc(self, filt: str) -> TtcScores:
        """Time-to-collision scores of ``filt`` (main cue set) against the headline reference.

        The truth's TTC: :func:`~frontal3d.eval.ttc.truth_ttc`, the host's lane of
        :attr:`config`.
        """
        if self._truth_ttc is None:
            tt = truth_ttc(self.truth.table, self.t_s, reference=self.references[0],
                           lane_half_width_m=self.config.lane_half_width_m)  # fmt: skip
            object.__setattr__(self, "_truth_ttc", tt)
        return ttc_scores(self.main(filt).scored, self._truth_ttc)

    @property
    def label_recall(self) -> float | None:
        """Scored labels matched to an observed track over all scored labels (None without labels)."""
        n = self.matching.get("n_scored_labels", 0)
        return self.matching.get("n_matched_scored", 0) / n if n else None

    def ablation_cues(self) -> list[str]:
        """Cue sets evaluated, in :data:`CUE_SETS` order, then the run's own when it is not one of them."""
        have = {c for _, c in self.runs}
        return [c for c in CUE_SETS if c in have] + ([self.cues] if self.cues not in CUE_SETS else [])

    def to_json(self) -> dict[str, Any]:
        """The metrics.json document."""
        head, *others = self.references
        doc: dict[str, Any] = {
            "sequence": self.name,
            "truth": self.truth.source,
            "boxes": self.boxes,
            "cues": self.cues,
            "selection": self.truth.selection,
            "truth_reference": f"{REFERENCE_LABELS.get(head, head)} (z_{head}_m, x_{head}_m)",
            "references": list(self.references),
            "ego_motion": self.ego_source,
            "vertical_model": self.vertical,
            "dt_s": self.dt_s,
            "estimator_config": config_doc(self.config),
            "matching": self.matching,
            "label_recall": self.label_recall,
            "tracking": self.tracking.to_dict() if self.tracking is not None else None,
            "results": {f: self.main(f).headline.to_dict() for f in self.filters},
        }
        for ref in others:
            key = "results_low_corner" if ref == "low" else f"results_{ref}"
            doc[key] = {f: self.main(f).metrics[ref].to_dict() for f in self.filters}
        doc["consistency"] = {f: self.consistency(f).to_dict() for f in self.filters}
        doc["ttc"] = {f: self.ttc(f).to_dict() for f in self.filters}
        doc["counts"] = {f: {"n_estimates": self.main(f).n_estimates, "n_scored": len(self.main(f).scored),
                             "n_reinit": self.main(f).n_reinit, "n_dropped": self.main(f).n_dropped}
                         for f in self.filters}  # fmt: skip
        s = self.summary
        # fps and the estimator cost are NaN (null) for a run that estimated nothing
        doc["pipeline"] = {"status": s.status, "n_frames": s.n_frames, "n_tracks": s.n_tracks,
                           "n_rows": s.n_rows, "fps": json_float(s.fps),
                           "estimator_us_per_object_step": json_float(s.estimator_us_per_object_step)}
        cues = self.ablation_cues()
        if len(cues) > 1:
            doc["ablation"] = {
                f: {c: {**self.runs[(f, c)].headline.to_dict(), "n_reinit": self.runs[(f, c)].n_reinit}
                    for c in cues} for f in self.filters
            }  # fmt: skip
        return doc


def config_doc(config: EstimatorConfig) -> dict[str, Any]:
    """An estimator configuration as JSON values (its ``filter`` and ``cues`` left out)."""
    cfg: dict[str, Any] = {}
    for fld in fields(config):
        if fld.name in ("filter", "cues"):
            continue
        val = getattr(config, fld.name)
        if isinstance(val, Mapping):
            val = {k: list(v) if isinstance(v, tuple) else v for k, v in val.items()}
        elif isinstance(val, tuple):
            val = list(val)
        elif is_dataclass(val) and not isinstance(val, type):  # e.g. the heading thresholds
            val = asdict(val)
        elif isinstance(val, float) and not math.isfinite(val):
            val = str(val)  # e.g. max_coast_s = inf ("never dropped"): JSON has no infinity
        cfg[fld.name] = val
    return cfg


def vertical_description(vertical: VerticalModel, config: EstimatorConfig, name: str) -> dict[str, Any]:
    """The contact-row model of a run, as written into metrics.json."""
    if isinstance(vertical, GroundPlane):
        return {"kind": "ground_plane", "source": name, "camera_height_m": vertical.camera_height_m,
                "pitch_rad": vertical.pitch_rad, "horizon_row_px": float(vertical.horizon_row_px),
                "horizon_estimated_online": bool(config.estimate_horizon)}  # fmt: skip
    if isinstance(vertical, DoubleExponential):
        return {"kind": "double_exponential", "source": name, "a1_px": vertical.a1, "b1_per_m": vertical.b1,
                "a2_px": vertical.a2, "b2_per_m": vertical.b2, "c0_px": vertical.c0}  # fmt: skip
    return {"kind": type(vertical).__name__, "source": name}


def _match(
    obs: pd.DataFrame, truth: GroundTruth, boxes: BoxSource,
    project: Callable[[NDArray, NDArray], NDArray] | None,
) -> tuple[pd.DataFrame, dict[str, int]]:  # fmt: skip
    t = truth.table
    scored = t["scored"].to_numpy(bool)
    cols = truth.truth_columns
    if boxes == "truth":
        return match_by_id(obs, t, scored, truth_columns=cols)
    if truth.has_boxes:
        return match_by_iou(obs, t, scored, track_box_columns=BOX_COLUMNS, truth_box_columns=BOX_COLUMNS,
                            truth_columns=cols, iou_gate=MATCH_IOU)  # fmt: skip
    if project is None:
        raise InputDataError("the truth has no boxes and no camera to project it with: cannot match tracks")
    head = truth.references[0]
    uv = project(t[f"z_{head}_m"].to_numpy(float), t[f"x_{head}_m"].to_numpy(float))
    return match_by_contact(obs, t, scored, track_box_columns=BOX_COLUMNS, truth_uv_px=uv, truth_columns=cols)


def evaluate(
    source: OpenedSource,
    truth: GroundTruth,
    *,
    ego: EgoMotion,
    boxes: BoxSource = "detector",
    filters: Sequence[str] = FILTERS,
    cues: Sequence[str] = ("contact", "height", "width"),
    ablation: bool = True,
    config: EstimatorConfig | None = None,
    vertical: Literal["ground_plane", "fitted"] = "ground_plane",
    camera_height_m: float | None = None,
    out_dir: str | Path | None = None,
    video: bool = False,
    plots: bool = False,
    detect_every: int = 5,
    schedule: Literal["adaptive", "fixed"] = "adaptive",
    detect_mode: Literal["sync", "ahead", "async"] = "ahead",
    detector: Any = None,
    classes: Sequence[str] | None = None,
    score_threshold: float | None = None,
    extend_score: float | None = None,
    start_score: float | None = None,
    tiles: int | None = None,
    enhance: str | None = None,
    tentative_min_score: float | None = None,
    max_frames: int | None = None,
    formats: Sequence[str] = (),
    rerun: str | Path | None = None,
    stop_event: threading.Event | None = None,
    progress: Callable[[FrameResult], None] | None = None,
    handle_sigint: bool = True,
) -> Evaluation:
    """Run the ``run`` pipeline on ``source``, every filter on its observations, and score them.

    Parameters
    ----------
    source : OpenedSource
        Any source ``frontal3d run`` takes (:func:`~frontal3d.pipeline.sources.open_source`).
    truth : GroundTruth
        Of the same frames (:func:`~frontal3d.eval.truth.kitti_truth`,
        :func:`~frontal3d.eval.truth.read_truth_csv`).
    ego : EgoMotion, keyword-only
        As for the run (:func:`~frontal3d.pipeline.ego.resolve_ego`).
    boxes : {"detector", "truth"}, keyword-only
        The run's detector and tracker, or the truth's boxes as 2-D tracks.
    filters : sequence of str, keyword-only
        Names from :data:`~frontal3d.pipeline.estimation.FILTERS`; the first is run with the
        detector (and writes the run's outputs), the others on its observations.
    cues : sequence of {"contact", "height", "width"}, keyword-only
        The main cue set.
    ablation : bool, keyword-only
        Also run every cue set of :data:`CUE_SETS` (reported under ``"ablation"``).
    config : EstimatorConfig, optional, keyword-only
        Base configuration (its ``filter`` and ``cues`` are replaced per run).
    vertical, camera_height_m : keyword-only
        The contact-row model (:meth:`~frontal3d.pipeline.sources.OpenedSource.vertical_model`).
    out_dir : path, optional, keyword-only
        Write the main run's standard outputs there (``tracks.csv``, ``tracks.parquet``; the MP4
        with ``video``, the per-track plots with ``plots``).
    detect_every, schedule, detect_mode, detector, max_frames : keyword-only
        As :func:`~frontal3d.pipeline.run.run_source`.
    stop_event, progress, handle_sigint : keyword-only
        As :func:`~frontal3d.pipeline.run.run_source` (``progress`` sees the main run's frames).
    formats, rerun : keyword-only
        The main run's result formats and Rerun recording (``--format``, ``--rerun``), as
        :func:`~frontal3d.pipeline.run.run_source`; need ``out_dir``.
    classes, score_threshold, extend_score, start_score, tiles, enhance, tentative_min_score : optional
        ``boxes="detector"`` only: the detector's and tracker's options, as
        :func:`~frontal3d.pipeline.run.run_source`
        (the classes the truth scores are chosen when it is built:
        :func:`~frontal3d.eval.truth.kitti_truth` ``classes``).

    Returns
    -------
    Evaluation

    Raises
    ------
    InputDataError
        Unknown filter, box source or cue; ``boxes="truth"`` with a truth that has no boxes, or with
        detector options.
    PipelineError
        When the observation stage failed.
    """
    if boxes not in ("detector", "truth"):
        raise InputDataError(f"boxes: expected 'detector' or 'truth', got {boxes!r}")
    bad = [f for f in filters if f not in FILTERS]
    if bad or not filters:
        raise InputDataError(f"filters: expected names from {FILTERS}, got {list(filters)!r}")
    if len(set(filters)) != len(filters):
        raise InputDataError(f"filters: each at most once, got {list(filters)!r}")
    main_cues = tuple(cue_set_name(cues).split("+"))
    base = config or EstimatorConfig()
    options = {"detector": detector, "classes": classes, "score_threshold": score_threshold, "tiles": tiles,
               "enhance": enhance, "extend_score": extend_score, "start_score": start_score,
               "tentative_min_score": tentative_min_score}  # fmt: skip
    given = [k for k, v in options.items() if v is not None]
    if boxes == "truth" and given:
        raise InputDataError(f"{', '.join(given)}: detector options, not used with boxes='truth' (the "
                             "truth's boxes replace the detector)")  # fmt: skip
    tracks = truth.tracked_boxes() if boxes == "truth" else None
    recorder = ResultRecorder(keep_batches=True)
    summary, paths = run_source(
        source, ego=ego, out_dir=out_dir, config=replace(base, filter=filters[0], cues=main_cues),
        detect_every=detect_every, schedule=schedule, detect_mode=detect_mode,
        camera_height_m=camera_height_m,
        vertical=vertical, max_frames=max_frames, video=video, plots=plots, detector=detector, tracks=tracks,
        classes=classes, score_threshold=score_threshold, extend_score=extend_score, start_score=start_score,
        tiles=tiles, enhance=enhance, sinks=[recorder],
        tentative_min_score=tentative_min_score, formats=formats, rerun=rerun,
        stop_event=stop_event, progress=progress, handle_sigint=handle_sigint,
    )  # fmt: skip
    model = source.vertical_model(vertical, camera_height_m=camera_height_m)
    cam = source.camera_file
    vsrc = (f"{cam.path} ({vertical})" if cam is not None else
            f"{vertical} from the source's intrinsics")  # fmt: skip
    return score_recorded(
        recorder, summary, truth,
        bank_for=lambda c: source_bank(source, config=c, vertical=vertical, camera_height_m=camera_height_m),
        ego=ego, boxes=boxes, filters=filters, cues=cues, ablation=ablation, config=base,
        name=f"{source.path.name} ({source.kind})", vertical=vertical_description(model, base, vsrc),
        dt_s=source.dt_s, t_s=source.t_s, paths=paths,
        project=lambda z, x: _project(source.intrinsics.fx, source.intrinsics.cx, model, z, x),
        handle_sigint=handle_sigint,
    )  # fmt: skip


def score_recorded(
    recorder: ResultRecorder,
    summary: RunSummary,
    truth: GroundTruth,
    *,
    bank_for: Callable[[EstimatorConfig], TrackEstimatorBank],
    ego: EgoMotion,
    boxes: BoxSource,
    filters: Sequence[str],
    cues: Sequence[str],
    ablation: bool,
    config: EstimatorConfig,
    name: str,
    vertical: dict[str, Any],
    dt_s: float,
    t_s: ArrayLike,
    paths: OutputPaths | None = None,
    project: Callable[[NDArray, NDArray], NDArray] | None = None,
    boxes_label: str | None = None,
    handle_sigint: bool = True,
) -> Evaluation:
    """Score a recorded run and every other filter and cue set on its very observations.

    The second half of :func:`evaluate` (and of the demo): ``recorder`` holds the first filter's
    run (its batches and estimates); every other ``(filter, cue set)`` runs on those batches
    through :func:`~frontal3d.pipeline.runtime.run_pipeline` with a bank from ``bank_for``; the
    observed tracks are matched to ``truth`` once and every run is scored on those matches. The
    recorded run's tracks also get their tracking quality against the truth's boxes
    (:func:`~frontal3d.eval.mot.tracking_metrics`, :attr:`Evaluation.tracking`).

    Parameters
    ----------
    recorder : ResultRecorder
        With ``keep_batches``; the sink of the first filter's run.
    summary : RunSummary
        That run's summary.
    truth : GroundTruth
    bank_for : callable, keyword-only
        ``EstimatorConfig -> TrackEstimatorBank`` (the run's camera and contact-row model).
    ego, boxes, filters, cues, ablation, config : keyword-only
        As :func:`evaluate` (``filters[0]`` with ``cues`` is the recorded run).
    name, vertical, dt_s, t_s, paths : keyword-only
        Written into the :class:`Evaluation`.
    project : callable, optional, keyword-only
        ``(z_m, x_m) -> (N, 2) px``: the image point of a truth position, to match truth without
        boxes (:func:`~frontal3d.eval.matching.match_by_contact`).
    boxes_label : str, optional, keyword-only
        What made the boxes, for the reports (default ``boxes``; the demo's ``"simulated"``).
    handle_sigint : bool, keyword-only

    Returns
    -------
    Evaluation
    """
    main_cues = cue_set_name(cues)
    cue_names = list(CUE_SETS) if ablation else [main_cues]
    if main_cues not in cue_names:
        cue_names.append(main_cues)
    results: dict[tuple[str, str], tuple[pd.DataFrame, int, int]] = {
        (filters[0], main_cues): (recorder.table(), summary.n_reinit, summary.n_dropped)}
    for filt in filters:
        for cname in cue_names:
            if (filt, cname) in results:
                continue
            bank = bank_for(replace(config, filter=filt, cues=tuple(cname.split("+"))))
            rec = ResultRecorder()
            run_pipeline(iter(recorder.batches), bank=bank, ego=ego, sinks=[rec], handle_sigint=handle_sigint)
            results[(filt, cname)] = (rec.table(), bank.n_reinit, bank.n_dropped)
    obs = observation_table(recorder.batches)
    matches, counts = _match(obs, truth, boxes, project)
    main_est = results[(filters[0], main_cues)][0]
    tracking = (tracking_metrics(main_est, truth.table, scored=truth.table["scored"].to_numpy(bool),
                                 iou_gate=MATCH_IOU, ignore_regions=truth.ignore_regions)
                if truth.has_boxes else None)  # fmt: skip
    times = np.asarray(t_s, dtype=np.float64)
    t0 = float(times[0]) if times.size else 0.0
    runs: dict[tuple[str, str], RunResult] = {}
    for filt in filters:
        for cname in cue_names:
            est, n_reinit, n_dropped = results[(filt, cname)]
            joined, metrics = score_references(est, matches, references=truth.references)
            joined["t_s"] = joined["t_s"] - t0
            runs[(filt, cname)] = RunResult(filt, cname, joined, metrics, est, n_reinit, n_dropped)
    return Evaluation(
        name=name, boxes=boxes_label or boxes, cues=main_cues, filters=tuple(filters), runs=runs, truth=truth,
        matching=counts, ego_source=ego.source, vertical=vertical, config=config, dt_s=float(dt_s),
        t_s=times, summary=summary, paths=paths, tracking=tracking,
    )  # fmt: skip


def _project(fx: float, cx: float, vertical: VerticalModel, z: NDArray, x: NDArray) -> NDArray:
    """Image point ``(u, v)`` (px) of ground points at depth ``z``, lateral ``x`` (m)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        s3 = np.where(z > 0, 1.0 / z, np.nan)
        return np.stack([fx * x * s3 + cx, vertical.row(s3)], axis=1)

