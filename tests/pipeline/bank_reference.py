"""A seeded synthetic sequence through :class:`TrackEstimatorBank`, and its saved outputs.

``python tests/pipeline/bank_reference.py`` writes ``bank_reference.npz`` beside this file: every
column of every frame's :class:`~frontal3d.pipeline.estimation.TrackEstimates`, and the bank's
counters, for each configuration of :data:`CASES`. ``test_bank_reference.py`` runs the same
sequence and compares. The file was written by the bank as it was before its per-call costs were
cut (issue 14): the outputs must not change with how they are computed.

The sequence: cars on a flat road at 5-70 m (some closing, some receding), the camera at 12 m/s,
tracks born and ended at random frames, observations missing in some frames (open-loop steps) and a
call skipped now and then (catch-up), boxes cut by the border or hidden at the bottom at random
(masked rows, edge columns, the width learned), pixel noise, and a few gross outliers (a failed
step: re-initialised or ended).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from frontal3d.models.observation import GroundPlane
from frontal3d.pipeline.estimation import EstimatorConfig, TrackEstimates, TrackEstimatorBank
from frontal3d.pipeline.visibility import CUT_BOTTOM, CUT_LEFT, CUT_RIGHT, CUT_TOP, HIDDEN_BOTTOM, valid_rows

FX, FY, CX, CY, H_CAM, DT = 360.77, 360.77, 304.78, 86.43, 1.65, 0.1
GP = GroundPlane(fy_px=FY, cy_px=CY, camera_height_m=H_CAM)
PATH = Path(__file__).with_name("bank_reference.npz")
COLUMNS = tuple(TrackEstimates.__dataclass_fields__)
#: name -> (EstimatorConfig keywords, live tracks at a time, frames, seed)
CASES: dict[str, tuple[dict, int, int, int]] = {
    "switched_1": ({}, 1, 120, 1),
    "switched_4": ({}, 4, 100, 2),
    "switched_12": ({}, 12, 80, 3),
    "sdre_6": ({"filter": "sdre"}, 6, 80, 4),
    "ekf_6": ({"filter": "ekf"}, 6, 80, 5),
    "scene_5": ({"scene_horizon": True}, 5, 80, 6),
    "contact_height_3": ({"cues": ("contact", "height")}, 3, 80, 7),
    "fixed_horizon_3": ({"estimate_horizon": False, "cues": ("contact", "width")}, 3, 60, 8),
    "short_coast_4": ({"max_coast_s": 0.15}, 4, 60, 10),
    "geometry_4": ({"filter": "geometry"}, 4, 40, 9),
}
_FLAGS = np.array([0, 0, 0, 0, 0, 0, CUT_BOTTOM, HIDDEN_BOTTOM, CUT_LEFT, CUT_RIGHT, CUT_TOP,
                   CUT_BOTTOM | CUT_LEFT])  # fmt: skip


def make_bank(config: dict) -> TrackEstimatorBank:
    """The bank of one case."""
    return TrackEstimatorBank(fx_px=FX, fy_px=FY, cx_px=CX, vertical=GP, dt_s=DT,
                              config=EstimatorConfig(**config))  # fmt: skip


def _observe(
    bank: TrackEstimatorBank, truth: dict[str, np.ndarray], rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """Noisy rows of the bank's model for the true cars, an outlier now and then, random cuts."""
    x, z, h, w = truth["x"], truth["z"], truth["h"], truth["w"]
    uc = FX * x / z + CX
    v = GP.row(1.0 / z)
    hb = FY * h / z
    half = 0.5 * FX * w / z
    vals = {"u": uc, "v": v, "h": hb, "vt": v - hb, "w": 2 * half, "ul": uc - half, "ur": uc + half}
    y = np.stack([vals[r] for r in bank.model.rows], axis=1) + rng.normal(0.0, 1.5, (z.size, bank.model.n_y))
    outlier = rng.random(z.size) < 0.02
    y[outlier] *= rng.choice([0.05, 8.0], size=(int(outlier.sum()), 1))
    flags = rng.choice(_FLAGS, size=z.size)
    return y, valid_rows(flags, bank.model.rows)


def run_case(name: str) -> dict[str, np.ndarray]:
    """Every frame's estimates of case ``name`` (columns concatenated, with ``frame``) and the counters."""
    config, n_live, n_frames, seed = CASES[name]
    rng = np.random.default_rng(seed)
    bank = make_bank(config)
    classes = ("car", "van", "truck", "pedestrian", "bus")
    next_id = 0
    truth: dict[str, np.ndarray] = {k: np.zeros(0) for k in ("id", "x", "z", "vx", "vz", "h", "w")}
    cls: list[str] = []
    out: dict[str, list] = {c: [] for c in (*COLUMNS, "frame")}
    for k in range(n_frames):
        # births up to n_live, deaths at random
        n_new = max(n_live - truth["id"].size, 0) if k == 0 else int(rng.random() < 0.15)
        if truth["id"].size + n_new > n_live:
            n_new = 0
        if n_new:
            new = {"id": np.arange(next_id, next_id + n_new, dtype=float), "x": rng.uniform(-8, 8, n_new),
                   "z": rng.uniform(6, 70, n_new), "vx": rng.uniform(-0.6, 0.6, n_new),
                   "vz": rng.uniform(-4, 3, n_new), "h": rng.uniform(1.3, 3.2, n_new),
                   "w": rng.uniform(1.5, 2.6, n_new)}  # fmt: skip
            next_id += n_new
            truth = {c: np.concatenate([truth[c], new[c]]) for c in truth}
            cls += list(rng.choice(classes, size=n_new))
        truth["x"] = truth["x"] + truth["vx"] * DT
        truth["z"] = np.maximum(truth["z"] + truth["vz"] * DT, 4.0)
        end = (rng.random(truth["id"].size) < 0.02) | (truth["z"] <= 4.0)
        if k % 17 == 16:  # a call skipped: the bank catches up with the next
            continue
        seen = rng.random(truth["id"].size) > 0.1
        y, valid = _observe(bank, {c: truth[c][seen] for c in truth}, rng)
        ids = truth["id"][seen].astype(np.int64)
        u = np.array([rng.normal(0, 0.1), 0.0, 12.0 + rng.normal(0, 0.5), 0.0, rng.normal(0, 0.01), 0.0, 1.0])
        est = bank.update(k, ids, y, [c for c, s in zip(cls, seen, strict=True) if s], u, valid)
        for c in COLUMNS:
            out[c].append(np.asarray(getattr(est, c)))
        out["frame"].append(np.full(est.track_ids.size, k))
        if end.any():
            bank.remove(truth["id"][end].astype(np.int64))
            truth = {c: truth[c][~end] for c in truth}
            cls = [c for c, e in zip(cls, end, strict=True) if not e]
    res = {c: np.concatenate(v) for c, v in out.items()}
    res["cues"] = res["cues"].astype(str)
    res["counters"] = np.array([bank.n_reinit, bank.n_ended, bank.n_dropped])
    return res


def main() -> None:
    """Write :data:`PATH` from the bank as it is."""
    arrays = {f"{name}/{c}": v for name in CASES for c, v in run_case(name).items()}
    np.savez_compressed(PATH, **arrays)
    for name in CASES:
        print(name, arrays[f"{name}/track_ids"].size, "rows, counters", arrays[f"{name}/counters"].tolist())


if __name__ == "__main__":
    main()
