"""Cost of the framework: estimator per object-step inside it, and end-to-end FPS of ``run``.

A program, not a test (STYLE.md §14)::

    python bench/bench_pipeline.py [--repeats 5] [--quick] [--only {all,estimator,kitti}]
                                   [--kitti DIR] [--threads 2]

1. **Estimator inside the framework.** A seeded synthetic observation source (cars at random
   positions on a flat road, exact pinhole contact points and box heights, no image) with 1, 10 and
   100 live tracks is run through :func:`~frontal3d.pipeline.runtime.run_pipeline` (producer
   thread, bounded queue, estimation stage; no sink). Reported: the switched-SDRE bank's cost per
   object-step (wall time of the estimation stage's call -- ego input, the batch's measurement
   rows and valid rows, ``bank.update``, ``bank.remove`` -- over object-steps) and the framework's
   frame rate. The baseline, measured in the same run through the same framework, is the paper's
   layout (Remark 17): one estimator per object, stepped one after the other (a bank per track).
   The wall time includes whatever else the machine runs meanwhile, the producer thread's turns at
   the interpreter among them (at one track they are of the bank's own size), so the same calls
   are also timed **alone** (``bank_alone``): the batches made beforehand, the calls in the main
   thread, the thread's CPU time (``time.thread_time``) per object-step -- the bank's own cost,
   the figure of issue 14's targets (<= 50 µs at 1 track, <= 10 µs at 10). ``--only estimator``
   skips part 2.
2. **End to end on KITTI.** ``run`` on the KITTI sequence (SSD-MobileNet-v2 detector every 5
   frames, Median-flow in between, switched SDRE, all outputs: CSV, Parquet, annotated MP4, plots)
   with the detector in each place -- ``sync`` (inside the perception thread, the baseline),
   ``ahead`` (its own thread on the frames ahead; the default) and ``async`` (its own thread,
   applied late), each with the default adaptive schedule, and ``ahead_fixed`` (``ahead`` with
   ``schedule="fixed"``: the detector on every 5th frame only, the baseline of the schedule's cost,
   reported as the ratio ``ahead / ahead_fixed``): frames per second of the pipeline (first frame
   in to last frame estimated; excludes loading the model and the final Parquet/plot writing,
   reported separately), plus the perception front end alone, the ``ahead`` run without video and
   plots, and one detector call, to show where the time goes. The modes are interleaved in every
   repeat. Target: >= 30 FPS.

Prints one JSON line (medians, min, max and IQR over the repeats) and a one-line summary.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from frontal3d.camera import CameraIntrinsics
from frontal3d.egomotion import none_egomotion
from frontal3d.pipeline import ObservationBatch, make_bank, run_pipeline
from frontal3d.pipeline.estimation import EstimatorConfig

TARGET_FPS = 30.0
SIZES = (1, 10, 100)
INTR = CameraIntrinsics(fx=360.77, fy=360.77, cx=304.78, cy=86.43, width_px=621, height_px=187)
DT_S = 0.1
H_CAM = 1.65
DEFAULT_KITTI = Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "kitti_tracking_0000"


def synthetic(n_tracks: int, n_frames: int, seed: int):
    """Seeded batches of ``n_tracks`` cars moving on a flat road (exact observations)."""
    rng = np.random.default_rng(seed)
    x0 = rng.uniform(-8, 8, n_tracks)
    z0 = rng.uniform(8, 60, n_tracks)
    vx = rng.uniform(-0.5, 0.5, n_tracks)
    vz = rng.uniform(-2, 2, n_tracks)
    ids = np.arange(n_tracks)
    names = ("car",) * n_tracks
    for k in range(n_frames):
        x, z = x0 + vx * k * DT_S, np.maximum(z0 + vz * k * DT_S, 5.0)
        u = INTR.fx * x / z + INTR.cx
        v = INTR.fy * H_CAM / z + INTR.cy
        h = INTR.fy * 1.52 / z
        yield ObservationBatch(k, k * DT_S, ids, names, np.stack([u, v], 1), h)


class PerObjectBanks:
    """The paper's layout: one estimator per object, stepped one by one (same interface as a bank)."""

    def __init__(self) -> None:
        self._banks: dict[int, object] = {}
        self.template = make_bank(INTR, dt_s=DT_S, camera_height_m=H_CAM)
        self.config, self.model = self.template.config, self.template.model

    def update(self, frame_index, track_ids, y, class_names, u, valid=None):
        from frontal3d.pipeline.estimation import TrackEstimates

        parts = []
        for i, t in enumerate(np.asarray(track_ids)):
            b = self._banks.get(int(t))
            if b is None:
                b = self._banks[int(t)] = make_bank(INTR, dt_s=DT_S, camera_height_m=H_CAM)
            v = None if valid is None else valid[i : i + 1]
            parts.append(b.update(frame_index, [t], y[i : i + 1], [class_names[i]], u, v))
        if not parts:
            return self.template.update(frame_index, [], np.zeros((0, y.shape[1])), [], u)
        return TrackEstimates(*[np.concatenate([getattr(p, f) for p in parts]) for f in
                                TrackEstimates.__dataclass_fields__])  # fmt: skip

    def remove(self, track_ids):
        for t in np.asarray(track_ids).reshape(-1):
            self._banks.pop(int(t), None)

    def __len__(self) -> int:
        return len(self._banks)


def stats(values: list[float]) -> dict[str, float]:
    a = np.asarray(values, dtype=float)
    q1, q3 = np.percentile(a, [25, 75])
    return {"median": float(np.median(a)), "min": float(a.min()), "max": float(a.max()),
            "iqr": float(q3 - q1)}  # fmt: skip


def bench_estimator(repeats: int, n_frames: int) -> dict[str, dict]:
    ego = none_egomotion([0.0])
    out: dict[str, dict] = {}
    for n in SIZES:
        row: dict[str, dict] = {}
        for name in ("batched", "per_object"):
            us, fps = [], []
            frames = n_frames if name == "batched" or n <= 10 else max(20, n_frames // 4)
            for r in range(repeats):
                bank = make_bank(INTR, dt_s=DT_S, camera_height_m=H_CAM,
                                 config=EstimatorConfig(filter="switched_sdre")) if name == "batched" \
                    else PerObjectBanks()  # fmt: skip
                s = run_pipeline(synthetic(n, frames, seed=r), bank=bank, ego=ego, handle_sigint=False)
                us.append(s.estimator_us_per_object_step)
                fps.append(s.fps)
            row[name] = {"us_per_object_step": stats(us), "framework_fps": stats(fps), "frames": frames}
        row["speedup"] = row["per_object"]["us_per_object_step"]["median"] / row["batched"][
            "us_per_object_step"]["median"]
        out[str(n)] = row
    return out


def bench_bank_alone(repeats: int, n_frames: int) -> dict[str, dict]:
    """The estimation stage's calls on batches made beforehand, thread CPU time per object-step."""
    from frontal3d.pipeline.ego import ego_input

    ego = none_egomotion([0.0])
    out: dict[str, dict] = {}
    for n in SIZES:
        us = []
        for r in range(repeats):
            batches = list(synthetic(n, n_frames, seed=r))
            bank = make_bank(INTR, dt_s=DT_S, camera_height_m=H_CAM,
                             config=EstimatorConfig(filter="switched_sdre"))  # fmt: skip
            cues = bank.model.cues
            t = time.thread_time()
            for b in batches:
                bank.update(b.frame_index, b.track_ids, b.measurements(cues), list(b.class_names),
                            ego_input(ego, b.t_s), b.cue_validity(cues))  # fmt: skip
                if b.ended_track_ids.size:
                    bank.remove(b.ended_track_ids)
            us.append((time.thread_time() - t) / (n * n_frames) * 1e6)
        out[str(n)] = {"us_per_object_step_cpu": stats(us), "frames": n_frames}
    return out


MODES = ("sync", "ahead", "async", "ahead_fixed")


def bench_kitti(seq_dir: Path, repeats: int, max_frames: int | None) -> dict:
    """``run`` on KITTI with the detector in each place (``run_source(detect_mode=...)``)."""
    from frontal3d.egomotion import from_kitti_sequence
    from frontal3d.perception.detectors.ssd_mobilenet import SsdMobilenetDetector
    from frontal3d.perception.tracking import MultiObjectTracker
    from frontal3d.pipeline import open_source, perception_observations, run_source

    src = open_source(seq_dir)
    ego = from_kitti_sequence(src.kitti)
    t0 = time.perf_counter()
    det = SsdMobilenetDetector()
    load_s = time.perf_counter() - t0
    img = src.kitti.image(0)
    det.detect(img)
    det_s = []
    for k in range(5):
        t = time.perf_counter()
        det.detect(src.kitti.image(k))
        det_s.append(time.perf_counter() - t)
    fps: dict[str, list[float]] = {m: [] for m in MODES}
    front_fps: dict[str, list[float]] = {m: [] for m in MODES}
    latency: list[float] = []
    close_s, rows, frames, us, fps_no_video = [], {m: [] for m in MODES}, [], [], []
    calls: dict[str, list[float]] = {m: [] for m in MODES}
    for _ in range(repeats):
        for mode in MODES:  # interleaved: the modes share the machine's load
            place = mode.removesuffix("_fixed")
            schedule = "fixed" if mode.endswith("_fixed") else "adaptive"
            with tempfile.TemporaryDirectory() as d:
                summary, _ = run_source(src, ego=ego, out_dir=d, detect_every=5, max_frames=max_frames,
                                        detector=det, handle_sigint=False, detect_mode=place,
                                        schedule=schedule)  # fmt: skip
            fps[mode].append(summary.fps)
            rows[mode].append(summary.n_rows)
            if mode == "async" and summary.detection_latency_frames is not None:
                latency.append(summary.detection_latency_frames)
            if mode == "ahead":
                close_s.append(summary.close_s)
                frames.append(summary.n_frames)
                us.append(summary.estimator_us_per_object_step)
            tracker = MultiObjectTracker(det, detect_every=5, schedule=schedule,
                                         detect_mode="async" if place == "async" else "sync")  # fmt: skip
            t = time.perf_counter()
            n = sum(1 for _ in perception_observations(src.frames(max_frames=max_frames), tracker,
                                                       detect_ahead=place == "ahead"))  # fmt: skip
            calls[mode].append(tracker.n_detector_frames)
            front_fps[mode].append(n / (time.perf_counter() - t))
            tracker.close()
        with tempfile.TemporaryDirectory() as d:
            nv, _ = run_source(src, ego=ego, out_dir=d, detect_every=5, max_frames=max_frames,
                               detector=det, handle_sigint=False, video=False, plots=False)  # fmt: skip
        fps_no_video.append(nv.fps)
    return {
        "frames": frames[0], "detect_every": 5, "modes": list(MODES),
        "fps": {m: stats(v) for m, v in fps.items()},
        "perception_only_fps": {m: stats(v) for m, v in front_fps.items()},
        "rows": {m: stats(v) for m, v in rows.items()},
        "async_latency_frames": stats(latency) if latency else None,
        "fps_ahead_csv_parquet_only": stats(fps_no_video),
        "close_s": stats(close_s), "estimator_us_per_object_step": stats(us),
        "detector_call_s": stats(det_s), "model_load_s": load_s,
        "meets_target": {m: bool(np.median(v) >= TARGET_FPS) for m, v in fps.items()},
        "detector_calls": {m: stats(v) for m, v in calls.items()},
        "fps_ratio_adaptive_to_fixed": float(np.median(fps["ahead"]) / np.median(fps["ahead_fixed"])),
    }  # fmt: skip


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--frames", type=int, default=200, help="frames per synthetic run")
    ap.add_argument("--quick", action="store_true", help="2 repeats, 60 frames, 60 KITTI frames")
    ap.add_argument("--kitti", type=Path, default=DEFAULT_KITTI)
    ap.add_argument("--only", choices=("all", "estimator", "kitti"), default="all")
    ap.add_argument("--threads", type=int, default=2, help="cv2.setNumThreads")
    args = ap.parse_args()
    import cv2

    cv2.setNumThreads(args.threads)
    load_start = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    repeats = 2 if args.quick else args.repeats
    frames = 60 if args.quick else args.frames
    est = bench_estimator(repeats, frames) if args.only != "kitti" else {}
    alone = bench_bank_alone(repeats, frames) if args.only != "kitti" else {}
    kitti = None
    if args.kitti.is_dir() and args.only != "estimator":
        kitti = bench_kitti(args.kitti, max(1, min(repeats, 3)), 60 if args.quick else None)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    doc = {
        "bench": "pipeline", "python": sys.version.split()[0], "machine": platform.machine(),
        "cpus": os.cpu_count(), "load_avg_1min_at_start": load_start, "load_avg_1min": load,
        "opencv_threads": args.threads, "repeats": repeats, "target_fps": TARGET_FPS,
        "estimator_in_framework": est, "bank_alone": alone, "kitti_run": kitti,
    }  # fmt: skip
    print(json.dumps(doc))
    parts = []
    for key, row in est.items():
        b = row["batched"]["us_per_object_step"]["median"]
        p = row["per_object"]["us_per_object_step"]["median"]
        parts.append(f"{key} tracks {b:.0f} µs/object-step (per-object {p:.0f}, x{row['speedup']:.1f})")
    line = "estimator in framework: " + ("; ".join(parts) or "skipped")
    if alone:
        line += " | bank alone (CPU): " + ", ".join(
            f"{k} tracks {v['us_per_object_step_cpu']['median']:.0f} µs" for k, v in alone.items())
    if kitti is not None:
        f, p = kitti["fps"], kitti["perception_only_fps"]
        line += (f" | KITTI run ({kitti['frames']} frames, detect every 5), FPS (perception alone): "
                 + ", ".join(f"{m} {f[m]['median']:.1f} ({p[m]['median']:.1f})"
                             f"{'' if kitti['meets_target'][m] else ' MISSES 30'}" for m in MODES)
                 + f"; adaptive / fixed schedule x{kitti['fps_ratio_adaptive_to_fixed']:.2f} (detector calls "
                 f"{kitti['detector_calls']['ahead']['median']:.0f} / "
                 f"{kitti['detector_calls']['ahead_fixed']['median']:.0f})"
                 + f"; ahead without video {kitti['fps_ahead_csv_parquet_only']['median']:.1f}; detector "
                 f"{1e3 * kitti['detector_call_s']['median']:.0f} ms/call; "
                 f"load {load_start:.1f} -> {load:.1f} on {os.cpu_count()} cpus")  # fmt: skip
    else:
        line += " | KITTI run " + ("not measured (--only estimator)" if args.only == "estimator"
                                   else f"skipped: no data at {args.kitti}")  # fmt: skip
    print(line)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
