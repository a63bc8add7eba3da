"""Throughput of the perception front end on the 154 frames of KITTI 0000 (camera 3, 621x187).

Configurations (frames decoded once beforehand; decoding is not timed):

* ``detector_only``: the default SSD-MobileNet-v2 (2 tiles) on every frame, and as the baseline in
  the same run the single 300x300 whole-frame pass (``detector_full_frame``);
* ``medianflow_only``: the tracker fed with precomputed detections every 5 frames -- association,
  re-identification and one Median-flow update per live track per frame, no inference;
* ``combined_n1`` / ``combined_n5`` / ``combined_n10``: detector every n frames plus Median-flow,
  the detector inside the tracking loop (``detect_mode="sync"``, the baseline);
  ``combined_n5_klt``: the KLT fallback instead of Median-flow;
* ``combined_n5_ahead``: the detector in a worker thread on the frames ahead
  (:func:`~frontal3d.perception.lookahead.detections_ahead`; the tracks of ``combined_n5``);
* ``combined_n5_async``: the detector in a worker thread, its detections applied late, as soon as
  ready (``detect_mode="async"``); ``combined_n5_async_l1``: applied exactly one frame late;
* ``run_n5`` / ``run_n5_ahead``: what ``frontal3d run`` does at n=5 (but for its default input
  conditioning: every configuration here runs the SSD on the frames as they are, ``--enhance none``;
  ``bench/bench_adverse.py`` measures the conditioning) -- the adaptive schedule
  (``schedule="adaptive"``: every frame while no track is confirmed, while a track born on a grid
  frame is tentative and for 2 frames after a loss), sync and ahead; ``run_n5_extend``: the same
  with the two-threshold association (the detector at ``--extend-score 0.2``, a detection needs
  0.4 to start a track). The ``combined_*`` runs are the fixed schedule and one threshold (0.4),
  the baseline in the same run.

Each is repeated (``--repeats``), the configurations interleaved so they share the machine's load;
the median FPS and the spread (min..max) are reported as one JSON line, then a one-line summary,
with the load average before and after, and ``run_n5``'s FPS as a ratio of ``combined_n5``'s (and
``run_n5_ahead``'s of ``combined_n5_ahead``'s). Every n=5 configuration is also scored against the KITTI
labels (``tests/perception/kitti_helpers.py``: confirmed track boxes against unoccluded, untruncated
Car/Van taller than 20 px, IoU >= 0.5): recall, precision, id switches over all labelled vehicles
and the fraction of the van's 154 frames under its main id (medians over the repeats: the async
run's schedule depends on the machine), the first frame with a confirmed track and with any track
(tentative ones included), and the detector calls made. OpenCV runs on ``--threads`` threads (default 2).

``--only schedule`` runs only the five configurations that measure the schedule's cost and
accuracy (``combined_n5``, ``combined_n5_ahead``, ``run_n5``, ``run_n5_ahead``, ``run_n5_extend``).

Usage: ``python bench/bench_perception.py [--data DIR] [--repeats 3] [--threads 2] [--only schedule]``
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

import cv2
import numpy as np

from frontal3d.io.video import Frame, KittiSequenceReader
from frontal3d.perception.detectors import score_thresholds
from frontal3d.perception.detectors.ssd_mobilenet import SsdMobilenetDetector
from frontal3d.perception.lookahead import detections_ahead
from frontal3d.perception.scoring import match_detections, match_tracks, summarize_ids
from frontal3d.perception.tracking import MultiObjectTracker, TrackStates

DEFAULT_DATA = Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "kitti_tracking_0000"
TARGET_FPS = 30.0
EXTEND_SCORE = 0.2  # the floor of run_n5_extend


class Replay:
    """A 'detector' that returns precomputed detections of the current frame."""

    def __init__(self, dets, class_names):
        self.dets, self.class_names, self.k = dets, class_names, 0

    def detect(self, frame_bgr):
        return self.dets[self.k]


def _time_detector(det, frames) -> float:
    t0 = time.perf_counter()
    for img in frames:
        det.detect(img)
    return len(frames) / (time.perf_counter() - t0)


def _time_tracker(
    frames, times, *, detector, n, flow="medianflow", replay=None, mode="sync", latency=None,
    schedule="fixed", start_score=0.0,
) -> tuple[float, float, list[TrackStates], list[int]]:
    mot = MultiObjectTracker(detector, detect_every=n, flow=flow, detect_latency_frames=latency,
                             detect_mode="async" if mode == "async" else "sync", schedule=schedule,
                             start_score=start_score)  # fmt: skip
    out: list[TrackStates] = []
    t0 = time.perf_counter()
    if mode == "ahead":
        seq = (Frame(k, times[k], img) for k, img in enumerate(frames))
        for f, d in detections_ahead(seq, detector, detect_every=n, due=mot.is_detector_frame):
            out.append(mot.update(f.image_bgr, f.index, f.t_s, detections=d))
    else:
        for k, img in enumerate(frames):
            if replay is not None:
                replay.k = k
            out.append(mot.update(img, k, times[k]))
    fps = len(frames) / (time.perf_counter() - t0)
    mot.close()
    return fps, sum(len(s) for s in out) / len(frames), out, mot.detection_latencies_frames


class Counted:
    """A detector that counts its calls."""

    def __init__(self, detector):
        self.detector, self.class_names, self.calls = detector, detector.class_names, 0

    def detect(self, frame_bgr):
        self.calls += 1
        return self.detector.detect(frame_bgr)


def _scorer(data: Path):
    """Recall, precision, id switches and the van's main-id fraction of a run's track states."""
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "perception"))
    from kitti_helpers import frame_truth

    truth = None

    def score(states: list[TrackStates]) -> dict[str, float]:
        nonlocal truth
        if truth is None:
            truth = [frame_truth(data, k) for k in range(len(states))]
        tp = fp = fn = 0
        per_gt: dict[int, list[int]] = {}
        for st, g in zip(states, truth, strict=True):
            st = st.select(st.confirmed)
            m = match_detections(st.box_xyxy, np.ones(len(st)), g.boxes_xyxy, g.eligible,
                                 dontcare_xyxy=g.dontcare_xyxy)  # fmt: skip
            tp, fp, fn = tp + m.tp, fp + m.fp, fn + m.fn
            for gi, ti in enumerate(match_tracks(st.box_xyxy, g.boxes_xyxy, iou_threshold=0.5)):
                per_gt.setdefault(int(g.track_id[gi]), []).append(int(st.track_id[ti]) if ti >= 0 else -1)
        first = [k for k, st in enumerate(states) if st.confirmed.any()]
        return {
            "first_confirmed_frame": float(first[0]) if first else float("nan"),
            "first_output_frame": float(next((k for k, st in enumerate(states) if len(st)), -1)),
            "recall": tp / max(tp + fn, 1),
            "precision": tp / max(tp + fp, 1),
            "id_switches": float(sum(summarize_ids(v).id_switches for v in per_gt.values())),
            "van_main_id_fraction": summarize_ids(per_gt.get(0, [])).main_id_fraction,
        }

    return score


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=DEFAULT_DATA, help="KITTI sequence folder")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--only", choices=("all", "schedule"), default="all")
    args = ap.parse_args()
    full = args.only == "all"
    cv2.setNumThreads(args.threads)
    load_start = os.getloadavg()[0]
    score = _scorer(args.data)
    reader = KittiSequenceReader(args.data)
    fr = list(reader)
    frames, times = [f.image_bgr for f in fr], [f.t_s for f in fr]
    ssd, ssd_full = SsdMobilenetDetector(), SsdMobilenetDetector(layout="full")
    start, floor = score_thresholds("ssd", extend_score=EXTEND_SCORE)  # --extend-score 0.2
    ssd_floor = SsdMobilenetDetector(score_threshold=floor)
    for img in frames[:3]:  # warm-up (first inference allocates)
        ssd.detect(img)
        ssd_full.detect(img)
        ssd_floor.detect(img)
    replay = Replay([ssd.detect(img) for img in frames], ssd.class_names) if full else None

    runs: dict[str, list[float]] = {k: [] for k in (
        "detector_only", "detector_full_frame", "medianflow_only", "combined_n1", "combined_n5",
        "combined_n10", "combined_n5_klt", "combined_n5_ahead", "combined_n5_async",
        "combined_n5_async_l1", "run_n5", "run_n5_ahead", "run_n5_extend")}  # fmt: skip
    run_kw = {"schedule": "adaptive"}
    modes = {"combined_n5": {}, "combined_n5_ahead": {"mode": "ahead"},
             "combined_n5_async": {"mode": "async"},
             "combined_n5_async_l1": {"mode": "async", "latency": 1},
             "run_n5": run_kw, "run_n5_ahead": {"mode": "ahead", **run_kw},
             "run_n5_extend": {**run_kw, "start_score": start}}  # fmt: skip
    if not full:
        modes = {k: v for k, v in modes.items() if "async" not in k}
        runs = {k: v for k, v in runs.items() if k in modes}
    scores: dict[str, list[dict[str, float]]] = {k: [] for k in modes}
    tracks: dict[str, float] = {}
    for _ in range(args.repeats):
        for name, kw in modes.items():
            det = Counted(ssd_floor if name == "run_n5_extend" else ssd)
            fps, tracks[name], states, lat = _time_tracker(frames, times, detector=det, n=5, **kw)
            runs[name].append(fps)
            scores[name].append({**score(states), "latency_frames": float(np.median(lat)) if lat else 0.0,
                                 "detector_calls": float(det.calls)})  # fmt: skip
        if not full:
            continue
        runs["detector_only"].append(_time_detector(ssd, frames))
        runs["detector_full_frame"].append(_time_detector(ssd_full, frames))
        fps, tracks["medianflow_only"], _, _ = _time_tracker(frames, times, detector=replay, n=5,
                                                             replay=replay)  # fmt: skip
        runs["medianflow_only"].append(fps)
        for n in (1, 10):
            fps, tracks[f"combined_n{n}"], _, _ = _time_tracker(frames, times, detector=ssd, n=n)
            runs[f"combined_n{n}"].append(fps)
        fps, tracks["combined_n5_klt"], _, _ = _time_tracker(frames, times, detector=ssd, n=5, flow="klt")
        runs["combined_n5_klt"].append(fps)

    result = {
        "bench": "perception",
        "frames": len(frames),
        "image_wh": [frames[0].shape[1], frames[0].shape[0]],
        "threads": args.threads,
        "cpus": os.cpu_count(),
        "repeats": args.repeats,
        "python": sys.version.split()[0],
        "opencv": cv2.__version__,
        "machine": platform.machine(),
        "load_avg_1min_at_start": round(load_start, 2),
        "load_avg_1min_at_end": round(os.getloadavg()[0], 2),
        "ssd_windows": ssd.windows(frames[0].shape[1], frames[0].shape[0]).tolist(),
        "fps": {
            k: {"median": round(float(np.median(v)), 2), "min": round(min(v), 2), "max": round(max(v), 2)}
            for k, v in runs.items()
        },
        "mean_tracks_per_frame": {k: round(v, 2) for k, v in tracks.items()},
        "accuracy_n5": {k: {m: round(float(np.median([r[m] for r in v])), 3) for m in v[0]}
                        for k, v in scores.items()},  # fmt: skip
        "target_fps_combined_n5": TARGET_FPS,
        "run_n5_extend_thresholds": {"start_score": start, "extend_score": floor},
        # the run's cost: ratios of medians, each against its baseline measured in the same repeats
        "fps_ratio_run_to_fixed": {
            "sync": round(float(np.median(runs["run_n5"]) / np.median(runs["combined_n5"])), 3),
            "ahead": round(float(np.median(runs["run_n5_ahead"]) / np.median(runs["combined_n5_ahead"])), 3),
            "extend": round(float(np.median(runs["run_n5_extend"]) / np.median(runs["combined_n5"])), 3),
        },
    }
    med = {k: v["median"] for k, v in result["fps"].items()}
    result["target_met"] = {k: med[k] >= TARGET_FPS for k in modes}
    print(json.dumps(result))
    print(
        "" if not full else
        f"perception FPS (median of {args.repeats}, {args.threads} threads): "
        f"detector {med['detector_only']:.1f} (full-frame baseline {med['detector_full_frame']:.1f}), "
        f"median-flow only {med['medianflow_only']:.0f}, combined n=1 {med['combined_n1']:.1f} / "
        f"n=5 {med['combined_n5']:.1f} / n=10 {med['combined_n10']:.1f}, "
        f"n=5 KLT {med['combined_n5_klt']:.1f}; n=5 detector ahead {med['combined_n5_ahead']:.1f}, "
        f"async {med['combined_n5_async']:.1f} (1 frame late {med['combined_n5_async_l1']:.1f}); "
        f"target {TARGET_FPS:.0f} at n=5: "
        + ", ".join(f"{k.removeprefix('combined_n5_') if k != 'combined_n5' else 'sync'} "
                    f"{'met' if v else 'NOT met'}" for k, v in result["target_met"].items())
        + f"; load {load_start:.1f} -> {os.getloadavg()[0]:.1f} on {os.cpu_count()} cpus"
    )
    r = result["fps_ratio_run_to_fixed"]
    print(f"run's schedule and thresholds at n=5: FPS {med['run_n5']:.1f} sync / {med['run_n5_ahead']:.1f} "
          f"ahead, x{r['sync']:.2f} / x{r['ahead']:.2f} of the fixed schedule's (median of "
          f"{args.repeats}; load {load_start:.1f} -> {os.getloadavg()[0]:.1f} on {os.cpu_count()} cpus)")
    acc = result["accuracy_n5"]
    print("accuracy at n=5 (recall / precision / id switches / van main id / first confirmed frame / "
          "detector calls): " + "; ".join(
        f"{k}: {a['recall']:.3f} / {a['precision']:.3f} / {a['id_switches']:g} / "
        f"{a['van_main_id_fraction']:.3f} / {a['first_confirmed_frame']:g} / {a['detector_calls']:g}"
        for k, a in acc.items()))  # fmt: skip

if __name__ == "__main__":
    main()
