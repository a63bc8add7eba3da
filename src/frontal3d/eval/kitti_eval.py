"""Evaluation of the distance estimators on a KITTI tracking sequence (DESIGN.md §7).

The estimation bank (:class:`~frontal3d.pipeline.estimation.TrackEstimatorBank`) is driven frame by
frame with 2-D boxes and the camera's ego-motion, and its estimates are scored against the labels.

Boxes
    ``"oracle"``: the hand-drawn label boxes moved to the sequence's camera
    (:func:`frontal3d.io.kitti.ground_truth`), of the scored objects only; the observation is the
    bottom centre ``(u, v)`` and the height ``h`` of the box. ``"detector"``: the confirmed tracks of
    :class:`~frontal3d.perception.tracking.MultiObjectTracker` over SSD-MobileNet detections;
    tracks whose box touches the image border are not fed (their bottom edge is not the contact
    point); each estimate is matched per frame to a label box by IoU (Hungarian, gate
    :data:`MATCH_IOU`) and scored when that label is a scored object.
Scored objects
    :data:`SCORED_CLASSES` with ``occluded <= MAX_OCCLUDED`` and a 2-D box not clipped by the
    image border (:data:`SELECTION`).
Truth
    The midpoint of the footprint edge nearest the camera (``z_near_m``, ``x_near_m``: what the
    bottom of the box sees), and, reported too, the bottom centre of the 3-D box
    (``z_center_m``, ``x_center_m``); camera frame of the sequence's camera (x right, z forward, m).
Ego-motion
    The twist of the sequence's camera from its camera-0 poses (ORB-SLAM3), moved by the stereo
    baseline (:func:`frontal3d.egomotion.from_kitti_sequence`); input ``u(k)`` is the motion from
    frame ``k`` to ``k + 1``. Without ego-motion the object-velocity states carry the relative
    motion.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any, Literal

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from frontal3d.camera import CameraIntrinsics
from frontal3d.errors import InputDataError
from frontal3d.eval.matching import match_by_iou
from frontal3d.eval.metrics import TRUTH_COLUMNS, BinnedMetrics
from frontal3d.eval.metrics import score_references as score
from frontal3d.io.kitti import BOX2D_XYXY_COLUMNS, KittiSequence, ground_truth
from frontal3d.models.observation import DoubleExponential, GroundPlane, VerticalModel
from frontal3d.models.planar import CUES
from frontal3d.pipeline.estimation import FILTERS, EstimatorConfig, TrackEstimatorBank

__all__ = [
    "SCORED_CLASSES",
    "MAX_OCCLUDED",
    "SELECTION",
    "MATCH_IOU",
    "MAX_COAST_S",
    "CUE_SETS",
    "OBSERVATION_COLUMNS",
    "markdown_tables",
    "BoxSource",
    "scored_mask",
    "oracle_observations",
    "detector_observations",
    "ego_inputs",
    "run_estimator",
    "match_to_truth",
    "score",
    "RunResult",
    "KittiEvaluation",
    "evaluate_kitti",
    "cue_set_name",
    "write_outputs",
]

BoxSource = Literal["oracle", "detector"]

#: Label classes scored (KITTI names).
SCORED_CLASSES: tuple[str, ...] = ("Car", "Van")
#: Largest KITTI occlusion level scored (0 fully visible, 1 partly occluded, 2 largely occluded).
MAX_OCCLUDED = 1
#: The selection of scored objects, as written into metrics.json.
SELECTION = (
    f"type in {list(SCORED_CLASSES)}, occluded <= {MAX_OCCLUDED}, 2-D label box not clipped by the "
    "image border (box2d_clipped False)"
)
#: IoU gate for matching a detector track's box to a label box.
MATCH_IOU = 0.5
#: A track unobserved for longer than this (s) is dropped from the bank and re-initialised on its
#: return: half a second bridges a brief occlusion or a few missed detections, while the
#: open-loop prediction error it accumulates stays small (2 m/s of unmodelled relative speed move
#: a car 1 m, i.e. 5 % at 20 m).
MAX_COAST_S = 0.5
#: The cue ablation: name -> vertical cues fused with the contact column.
CUE_SETS: Mapping[str, tuple[str, ...]] = {
    "contact": ("contact",),
    "height": ("height",),
    "contact+height": ("contact", "height"),
}

#: Columns of an observation table (one row per track and frame).
_OBS_BOX_COLUMNS = ("box_x1_px", "box_y1_px", "box_x2_px", "box_y2_px")
OBSERVATION_COLUMNS: tuple[str, ...] = (
    "frame", "track_id", "class_name", "u_px", "v_px", "h_px", *_OBS_BOX_COLUMNS, "usable",
)  # fmt: skip


def cue_set_name(cues: Sequence[str]) -> str:
    """Canonical name of a cue set: ``"contact"``, ``"height"`` or ``"contact+height"``."""
    cs = tuple(c for c in CUES if c in cues)
    if not cs or len(cs) != len(cues) or any(c not in CUES for c in cues):
        raise InputDataError(f"cues: expected a non-empty subset of {CUES}, got {list(cues)!r}")
    return "+".join(cs)


# ====================================================================== observations
def scored_mask(gt: pd.DataFrame) -> NDArray[np.bool_]:
    """Rows of a ground-truth table that are scored (:data:`SELECTION`)."""
    return (
        gt["type"].isin(SCORED_CLASSES).to_numpy()
        & (gt["occluded"].to_numpy() <= MAX_OCCLUDED)
        & ~gt["box2d_clipped"].to_numpy(bool)
    )


def oracle_observations(gt: pd.DataFrame) -> pd.DataFrame:
    """Observations from the label boxes of the scored objects.

    Parameters
    ----------
    gt : pandas.DataFrame
        From :func:`frontal3d.io.kitti.ground_truth`.

    Returns
    -------
    pandas.DataFrame
        :data:`OBSERVATION_COLUMNS`; ``u_px`` is the box's bottom-centre column, ``v_px`` its
        bottom row, ``h_px`` its height (px); the track id is the label's.
    """
    g = gt[scored_mask(gt)]
    x1, y1 = g["box2d_x1_px"].to_numpy(float), g["box2d_y1_px"].to_numpy(float)
    x2, y2 = g["box2d_x2_px"].to_numpy(float), g["box2d_y2_px"].to_numpy(float)
    return pd.DataFrame({
        "frame": g["frame"].to_numpy(np.int64), "track_id": g["track_id"].to_numpy(np.int64),
        "class_name": g["type"].str.lower().to_numpy(), "u_px": 0.5 * (x1 + x2), "v_px": y2,
        "h_px": y2 - y1, "box_x1_px": x1, "box_y1_px": y1, "box_x2_px": x2, "box_y2_px": y2,
        "usable": np.ones(len(g), dtype=bool),
    })  # fmt: skip


def detector_observations(seq: KittiSequence, *, detect_every: int = 5) -> pd.DataFrame:
    """Observations from the detector + box-tracker tracks of the sequence's images.

    Runs :class:`~frontal3d.perception.detectors.ssd_mobilenet.SsdMobilenetDetector` inside a
    :class:`~frontal3d.perception.tracking.MultiObjectTracker` (defaults of both). Only confirmed
    tracks are kept; ``usable`` is False where the box touches the image border.

    Parameters
    ----------
    seq : KittiSequence
    detect_every : int, keyword-only
        Detector period in frames (box tracker in between).

    Returns
    -------
    pandas.DataFrame
        :data:`OBSERVATION_COLUMNS` (track ids are the tracker's).

    Raises
    ------
    DependencyError
        When the detector model files or OpenCV's contrib trackers are missing.
    """
    from frontal3d.perception.detectors.ssd_mobilenet import SsdMobilenetDetector
    from frontal3d.perception.tracking import MultiObjectTracker

    mot = MultiObjectTracker(SsdMobilenetDetector(), detect_every=detect_every)
    rows: list[dict[str, Any]] = []
    for f in range(seq.n_frames):
        st = mot.update(seq.image(f), f, float(seq.timestamps_s[f]))
        for i in np.flatnonzero(st.confirmed):
            x1, y1, x2, y2 = (float(v) for v in st.box_xyxy[i])
            rows.append({
                "frame": f, "track_id": int(st.track_id[i]),
                "class_name": str(st.class_names.get(int(st.class_id[i]), "vehicle")).lower(),
                "u_px": 0.5 * (x1 + x2), "v_px": y2, "h_px": y2 - y1,
                "box_x1_px": x1, "box_y1_px": y1, "box_x2_px": x2, "box_y2_px": y2,
                "usable": not bool(st.truncated[i]),
            })  # fmt: skip
    if not rows:
        return pd.DataFrame({c: pd.Series([], dtype=object) for c in OBSERVATION_COLUMNS})
    return pd.DataFrame(rows, columns=list(OBSERVATION_COLUMNS))


def ego_inputs(seq: KittiSequence, *, use_ego: bool) -> tuple[NDArray[np.float64], str]:
    """Model inputs ``u(k) = [v_cam (m/s), omega_cam (rad/s), 1]`` for every frame.

    Parameters
    ----------
    seq : KittiSequence
    use_ego : bool, keyword-only
        False gives zero twist (the object-velocity states then carry the relative motion).

    Returns
    -------
    (numpy.ndarray, shape (n_frames, 7), str)
        The inputs (camera frame of ``seq.camera``) and a description of their source.
    """
    u = np.zeros((seq.n_frames, 7))
    u[:, 6] = 1.0
    if not use_ego:
        return u, "none: zero camera twist, the object-velocity states carry the relative motion"
    from frontal3d.egomotion import from_kitti_sequence

    ego = from_kitti_sequence(seq)
    v, w = ego.at(seq.timestamps_s)  # sample k holds over [t_k, t_k+1): the motion k -> k+1
    u[:, 0:3], u[:, 3:6] = v, w
    return u, f"{ego.source}, moved to camera {seq.camera} by the stereo baseline"


# ====================================================================== estimation
def run_estimator(
    obs: pd.DataFrame,
    *,
    n_frames: int,
    dt_s: float,
    intrinsics: CameraIntrinsics,
    vertical: VerticalModel,
    config: EstimatorConfig,
    inputs: NDArray[np.float64],
    max_coast_frames: int,
) -> tuple[pd.DataFrame, int]:
    """Drive one :class:`TrackEstimatorBank` over a sequence's observations.

    Parameters
    ----------
    obs : pandas.DataFrame
        :data:`OBSERVATION_COLUMNS`; rows with ``usable`` False are not fed.
    n_frames : int, keyword-only
    dt_s : float, keyword-only
        Nominal frame interval (s).
    intrinsics : CameraIntrinsics, keyword-only
    vertical : VerticalModel, keyword-only
        Contact-row model.
    config : EstimatorConfig, keyword-only
        Filter and cues (the observation columns fed follow ``config.cues``).
    inputs : numpy.ndarray, shape (n_frames, 7), keyword-only
        From :func:`ego_inputs`.
    max_coast_frames : int, keyword-only
        Tracks unobserved for more frames than this are removed from the bank.

    Returns
    -------
    (pandas.DataFrame, int)
        Estimates with columns ``frame, track_id, z_long_m, x_lat_m, vz_mps, vx_mps, std_z_m,
        std_x_m, reinit`` (one row per fed observation the bank could use), and the number of
        re-initialisations of diverged tracks.
    """
    bank = TrackEstimatorBank(fx_px=intrinsics.fx, fy_px=intrinsics.fy, cx_px=intrinsics.cx,
                              vertical=vertical, dt_s=dt_s, config=config)
    cols = ["u_px"] + (["v_px"] if "contact" in config.cues else []) + (
        ["h_px"] if "height" in config.cues else [])
    fed = obs[obs["usable"].to_numpy(bool)]
    by_frame = {int(f): g for f, g in fed.groupby("frame", sort=True)}
    last_seen: dict[int, int] = {}
    out: list[pd.DataFrame] = []
    for f in range(n_frames):
        stale = [t for t, lf in last_seen.items() if f - lf > max_coast_frames]
        if stale:
            bank.remove(stale)
            for t in stale:
                del last_seen[t]
        g = by_frame.get(f)
        if g is None or len(g) == 0:
            continue
        ids = g["track_id"].to_numpy(np.int64)
        est = bank.update(f, ids, g[cols].to_numpy(float), g["class_name"].tolist(), inputs[f])
        for t in ids:
            last_seen[int(t)] = f
        out.append(pd.DataFrame({
            "frame": np.full(est.track_ids.size, f, dtype=np.int64), "track_id": est.track_ids,
            "z_long_m": est.z_long_m, "x_lat_m": est.x_lat_m, "vz_mps": est.vz_mps,
            "vx_mps": est.vx_mps, "std_z_m": est.std_z_m, "std_x_m": est.std_x_m,
            "reinit": est.reinit,
        }))  # fmt: skip
    empty = pd.DataFrame({c: pd.Series([], dtype=float) for c in (
        "frame", "track_id", "z_long_m", "x_lat_m", "vz_mps", "vx_mps", "std_z_m", "std_x_m", "reinit")})
    return (pd.concat(out, ignore_index=True) if out else empty), int(bank.n_reinit)


# ====================================================================== scoring
def match_to_truth(obs: pd.DataFrame, gt: pd.DataFrame, *, boxes: BoxSource) -> tuple[pd.DataFrame, dict]:
    """Which label each observed track is, per frame.

    Parameters
    ----------
    obs : pandas.DataFrame
        :data:`OBSERVATION_COLUMNS`.
    gt : pandas.DataFrame
        The full ground truth of the sequence (all vehicle labels).
    boxes : {"oracle", "detector"}, keyword-only
        Oracle observations carry the label's track id; detector tracks are matched to label boxes
        by IoU >= :data:`MATCH_IOU` (Hungarian per frame, all vehicle labels take part so that a
        track on an unscored label is ignored rather than counted as a false positive).

    Returns
    -------
    (pandas.DataFrame, dict)
        Rows ``frame, track_id, gt_track_id, z_near_m, x_near_m, z_center_m, x_center_m, z_low_m,
        x_low_m`` for the observations matched to a scored label, and counts ``{"n_observations",
        "n_matched_scored", "n_matched_unscored", "n_unmatched", "n_scored_labels",
        "n_scored_labels_missed"}``.
    """
    truth_cols = list(TRUTH_COLUMNS)
    sm = scored_mask(gt)
    g_scored = gt[sm]
    if boxes == "oracle":
        m = obs[["frame", "track_id"]].merge(
            g_scored[["frame", "track_id", *truth_cols]], on=["frame", "track_id"], how="inner")
        m["gt_track_id"] = m["track_id"]
        counts = {"n_observations": len(obs), "n_matched_scored": len(m), "n_matched_unscored": 0,
                  "n_unmatched": len(obs) - len(m), "n_scored_labels": int(sm.sum()),
                  "n_scored_labels_missed": int(sm.sum()) - len(m)}
        return m[["frame", "track_id", "gt_track_id", *truth_cols]], counts
    if boxes != "detector":
        raise InputDataError(f"boxes: expected 'oracle' or 'detector', got {boxes!r}")
    return match_by_iou(obs, gt, sm, track_box_columns=_OBS_BOX_COLUMNS,
                        truth_box_columns=BOX2D_XYXY_COLUMNS, truth_columns=truth_cols, iou_gate=MATCH_IOU)


# ====================================================================== the evaluation
@dataclass(frozen=True)
class RunResult:
    """One filter with one cue set over the sequence.

    Attributes
    ----------
    filter, cues : str
        Filter name and cue-set name (:func:`cue_set_name`).
    scored : pandas.DataFrame
        Estimates joined with their truth (see :func:`score`).
    near, center, low : BinnedMetrics
        Scored against the near-edge midpoint, the box centre and the lowest footprint corner (the
        one the box's bottom row shows, :func:`frontal3d.models.cuboid.lowest_corner`).
    n_estimates : int
        Estimates the bank produced (scored or not).
    n_reinit : int
        Re-initialisations of diverged tracks.
    """

    filter: str
    cues: str
    scored: pd.DataFrame
    near: BinnedMetrics
    center: BinnedMetrics
    low: BinnedMetrics
    n_estimates: int
    n_reinit: int


@dataclass(frozen=True)
class KittiEvaluation:
    """Everything :func:`evaluate_kitti` computes; :meth:`to_json` gives metrics.json."""

    sequence: str
    camera: int
    boxes: str
    cues: str
    filters: tuple[str, ...]
    runs: dict[tuple[str, str], RunResult]
    truth: pd.DataFrame
    matching: dict[str, int]
    ego_source: str
    vertical: dict[str, Any]
    config: EstimatorConfig
    dt_s: float
    t0_s: float
    timestamps_s: NDArray[np.float64] = field(repr=False)

    def main(self, filt: str) -> RunResult:
        """The run of ``filt`` with the main cue set."""
        return self.runs[(filt, self.cues)]

    def ablation_cues(self) -> list[str]:
        """Cue sets evaluated, in :data:`CUE_SETS` order."""
        have = {c for _, c in self.runs}
        return [c for c in CUE_SETS if c in have]

    def to_json(self) -> dict[str, Any]:
        """The metrics.json document."""
        cfg: dict[str, Any] = {}
        for fld in fields(self.config):
            if fld.name in ("filter", "cues"):
                continue
            val = getattr(self.config, fld.name)
            if isinstance(val, Mapping):
                val = {k: list(v) if isinstance(v, tuple) else v for k, v in val.items()}
            elif isinstance(val, tuple):
                val = list(val)
            cfg[fld.name] = val
        doc: dict[str, Any] = {
            "sequence": self.sequence,
            "camera": self.camera,
            "boxes": self.boxes,
            "cues": self.cues,
            "selection": SELECTION,
            "truth_reference": "midpoint of the footprint edge nearest the camera (z_near_m, x_near_m)",
            "ego_motion": self.ego_source,
            "vertical_model": self.vertical,
            "dt_s": self.dt_s,
            "estimator_config": cfg,
            "matching": self.matching,
            "results": {f: self.main(f).near.to_dict() for f in self.filters},
            "results_center": {f: self.main(f).center.to_dict() for f in self.filters},
            "results_low_corner": {f: self.main(f).low.to_dict() for f in self.filters},
            "counts": {f: {"n_estimates": self.main(f).n_estimates, "n_scored": len(self.main(f).scored),
                           "n_reinit": self.main(f).n_reinit} for f in self.filters},
        }
        cues = self.ablation_cues()
        if len(cues) > 1:
            doc["ablation"] = {
                f: {c: {**self.runs[(f, c)].near.to_dict(), "n_reinit": self.runs[(f, c)].n_reinit}
                    for c in cues} for f in self.filters
            }
        return doc


def _vertical_description(vertical: VerticalModel, config: EstimatorConfig, name: str) -> dict[str, Any]:
    if isinstance(vertical, GroundPlane):
        return {"kind": "ground_plane", "source": name, "camera_height_m": vertical.camera_height_m,
                "pitch_rad": vertical.pitch_rad, "horizon_row_px": float(vertical.horizon_row_px),
                "horizon_estimated_online": bool(config.estimate_horizon)}
    if isinstance(vertical, DoubleExponential):
        return {"kind": "double_exponential", "source": name, "a1_px": vertical.a1, "b1_per_m": vertical.b1,
                "a2_px": vertical.a2, "b2_per_m": vertical.b2, "c0_px": vertical.c0}
    return {"kind": type(vertical).__name__, "source": name}


def evaluate_kitti(
    seq: KittiSequence,
    *,
    vertical: VerticalModel,
    intrinsics: CameraIntrinsics | None = None,
    boxes: BoxSource = "oracle",
    filters: Sequence[str] = FILTERS,
    cues: Sequence[str] = ("contact", "height"),
    ablation: bool = True,
    use_ego: bool = True,
    config: EstimatorConfig | None = None,
    vertical_source: str = "",
    observations: pd.DataFrame | None = None,
) -> KittiEvaluation:
    """Run and score every filter (and, with ``ablation``, every cue set) on one sequence.

    Parameters
    ----------
    seq : KittiSequence
        With labels; rows and columns are in the pixels of its images.
    vertical : VerticalModel, keyword-only
        Contact-row model (e.g. ``GroundPlane(fy, cy, H)`` or a calibration's fitted model).
    intrinsics : CameraIntrinsics, optional, keyword-only
        Default ``seq.intrinsics``; a calibration's must describe the same image size.
    boxes : {"oracle", "detector"}, keyword-only
    filters : sequence of str, keyword-only
        Names from :data:`~frontal3d.pipeline.estimation.FILTERS`.
    cues : sequence of {"contact", "height"}, keyword-only
        The main cue set (reported under ``"results"``).
    ablation : bool, keyword-only
        Also run every cue set of :data:`CUE_SETS` (reported under ``"ablation"``).
    use_ego : bool, keyword-only
        Ego-motion from the sequence's poses (True) or none.
    config : EstimatorConfig, optional, keyword-only
        Base configuration (its ``filter`` and ``cues`` are replaced per run).
    vertical_source : str, keyword-only
        Where ``vertical`` came from (written into the JSON).
    observations : pandas.DataFrame, optional, keyword-only
        Precomputed observations (:data:`OBSERVATION_COLUMNS`), e.g. to reuse detector tracks.

    Returns
    -------
    KittiEvaluation

    Raises
    ------
    InputDataError
        Unknown filter, box source or cue; a sequence without labels or poses (with ``use_ego``).
    """
    if boxes not in ("oracle", "detector"):
        raise InputDataError(f"boxes: expected 'oracle' or 'detector', got {boxes!r}")
    bad = [f for f in filters if f not in FILTERS]
    if bad or not filters:
        raise InputDataError(f"filters: expected names from {FILTERS}, got {list(filters)!r}")
    main_cues = cue_set_name(cues)
    intr = intrinsics or seq.intrinsics
    if intr.image_size != seq.intrinsics.image_size:
        raise InputDataError(
            f"intrinsics are for {intr.width_px}x{intr.height_px} px images but the sequence's are "
            f"{seq.intrinsics.width_px}x{seq.intrinsics.height_px} px"
        )
    base = config or EstimatorConfig()
    gt = ground_truth(seq)
    if observations is None:
        observations = oracle_observations(gt) if boxes == "oracle" else detector_observations(seq)
    inputs, ego_source = ego_inputs(seq, use_ego=use_ego)
    t = seq.timestamps_s
    dt_s = float(np.median(np.diff(t))) if t.size > 1 else 0.1
    max_coast = max(1, int(math.floor(MAX_COAST_S / dt_s + 1e-9)))
    matches, counts = match_to_truth(observations, gt, boxes=boxes)
    cue_names = list(CUE_SETS) if ablation else [main_cues]
    if main_cues not in cue_names:
        cue_names.append(main_cues)
    runs: dict[tuple[str, str], RunResult] = {}
    for filt in filters:
        for cname in cue_names:
            cfg = replace(base, filter=filt, cues=tuple(cname.split("+")))
            est, n_reinit = run_estimator(observations, n_frames=seq.n_frames, dt_s=dt_s, intrinsics=intr,
                                          vertical=vertical, config=cfg, inputs=inputs,
                                          max_coast_frames=max_coast)
            joined, m = score(est, matches)
            joined["t_s"] = t[joined["frame"].to_numpy(np.int64)] - t[0]
            runs[(filt, cname)] = RunResult(filt, cname, joined, m["near"], m["center"], m["low"], len(est),
                                          n_reinit)
    truth = gt[scored_mask(gt)][["frame", "track_id", "type", "z_near_m", "x_near_m", "z_center_m",
                                 "x_center_m"]].copy()
    truth["t_s"] = t[truth["frame"].to_numpy(np.int64)] - t[0]
    return KittiEvaluation(
        sequence=seq.root.name if seq.calib_path is None else f"{seq.root.name}/{seq.calib_path.stem}",
        camera=seq.camera, boxes=boxes, cues=main_cues, filters=tuple(filters), runs=runs, truth=truth,
        matching=counts, ego_source=ego_source,
        vertical=_vertical_description(vertical, base, vertical_source), config=base, dt_s=dt_s,
        t0_s=float(t[0]), timestamps_s=t,
    )  # fmt: skip


# ====================================================================== outputs
def _cell(m: Any) -> str:
    if m.n == 0:
        return "–"
    return f"{100 * m.long_abs_rel:.1f} / {m.lat_mae_m:.2f}"


def markdown_tables(ev: KittiEvaluation) -> str:
    """The results as Markdown: per filter and range bin, depth abs-rel % / lateral MAE m.

    Two tables: against the near-edge midpoint (the reference of the targets) and against the
    lowest footprint corner; then the cue ablation when it was run. Empty bins are left out.
    """
    first = ev.main(ev.filters[0]).near
    keep = [i for i, (_, m) in enumerate(first.bins) if m.n > 0]
    heads = [f"{lo:g}-{hi:g} m (n {first.bins[i][1].n})" for i, ((lo, hi), _) in enumerate(first.bins)
             if i in keep]
    lines = [f"<!-- written by frontal3d evaluate: {ev.sequence}, camera {ev.camera}, {ev.boxes} boxes, "
             f"cues {ev.cues} -->", ""]

    def table(title: str, rows: list[tuple[str, BinnedMetrics]]) -> None:
        lines.extend([f"**{title}** — longitudinal abs-rel (%) / lateral MAE (m)", "",
                      "| | " + " | ".join(heads) + " | overall |",
                      "|---|" + "---|" * (len(heads) + 1)])
        for name, bm in rows:
            cells = [_cell(bm.bins[i][1]) for i in keep] + [_cell(bm.overall)]
            lines.append(f"| {name} | " + " | ".join(cells) + " |")
        lines.append("")

    table("vs near-edge midpoint", [(f, ev.main(f).near) for f in ev.filters])
    table("vs lowest footprint corner (what the box bottom shows)", [(f, ev.main(f).low) for f in ev.filters])
    if len(ev.ablation_cues()) > 1:
        table("cue ablation, vs near-edge midpoint",
              [(f"{f}, {c}", ev.runs[(f, c)].near) for f in ev.filters for c in ev.ablation_cues()])
    return "\n".join(lines)


def write_outputs(ev: KittiEvaluation, out_dir: str | Path, *, plots: bool = True) -> dict[str, Path]:
    """Write ``metrics.json``, ``estimates.csv`` and the figures into ``out_dir``.

    Files: ``metrics.json``; ``estimates.csv`` (every run's scored estimates with their truth);
    ``metrics.md`` (:func:`markdown_tables`);
    ``error_vs_range.png``; ``ablation.png`` (with more than one cue set); ``tracks/track_<id>.png``
    (z and x over time of each scored track, every filter, main cue set; for detector boxes the
    id is the label's).

    Returns
    -------
    dict of str to pathlib.Path
        What was written.
    """
    from frontal3d.eval.plots import plot_cue_ablation, plot_error_vs_range, plot_track_estimates

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written: dict[str, Path] = {}
    p = out / "metrics.json"
    p.write_text(json.dumps(ev.to_json(), indent=2, allow_nan=False) + "\n")
    written["metrics"] = p
    table = pd.concat(
        [r.scored.assign(filter=r.filter, cues=r.cues) for r in ev.runs.values()], ignore_index=True)
    p = out / "estimates.csv"
    table.to_csv(p, index=False, float_format="%.6g")
    written["estimates"] = p
    p = out / "metrics.md"
    p.write_text(markdown_tables(ev))
    written["markdown"] = p
    if not plots:
        return written
    label = f"{ev.sequence} cam {ev.camera}, {ev.boxes} boxes, cues {ev.cues}"
    written["error_vs_range"] = plot_error_vs_range(
        {f: ev.main(f).scored for f in ev.filters}, {f: ev.main(f).near for f in ev.filters},
        out / "error_vs_range.png", title=f"error vs range: {label}")
    if len(ev.ablation_cues()) > 1:
        written["ablation"] = plot_cue_ablation(
            {f: {c: ev.runs[(f, c)].near for c in ev.ablation_cues()} for f in ev.filters},
            out / "ablation.png", title=f"cue ablation: {ev.sequence}, {ev.boxes} boxes")
    for tid, tr in ev.truth.groupby("track_id"):
        ests = {}
        for f in ev.filters:
            s = ev.main(f).scored
            s = s[s["gt_track_id"] == tid]
            if len(s):
                ests[f] = s.sort_values("frame")
        if not ests:
            continue
        typ = str(tr["type"].iloc[0])
        written[f"track_{tid}"] = plot_track_estimates(
            tr.sort_values("frame"), ests, out / "tracks" / f"track_{int(tid):03d}.png",
            title=f"{label}: {typ} {int(tid)}")
    return written
