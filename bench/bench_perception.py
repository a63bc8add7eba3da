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
  ready (``detect_mode="async"``); ``combined_n5_async_l1``: applied exactly one frame late.

Each is repeated (``--repeats``), the configurations interleaved so they share the machine's load;
the median FPS and the spread (min..max) are reported as one JSON line, then a one-line summary,
with the load average before and after. Every n=5 configuration is also scored against the KITTI
labels (``tests/perception/kitti_helpers.py``: confirmed track boxes against unoccluded, untruncated
Car/Van taller than 20 px, IoU >= 0.5): recall, precision, id switches over all labelled vehicles
and the fraction of the van's 154 frames under its main id (medians over the repeats: the async
run's schedule depends on the machine). OpenCV runs on ``--threads`` threads (default 2).

Usage: ``python bench/bench_perception.py [--data DIR] [--repeats 3] [--threads 2]``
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
from frontal3d.perception.detectors.ssd_mobilenet import SsdMobilenetDetector
from frontal3d.perception.lookahead import detections_ahead
from frontal3d.perception.scoring import match_detections, match_tracks, summarize_ids
from frontal3d.perception.tracking import MultiObjectTracker, TrackStates

DEFAULT_DATA = Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "kitti_tracking_0000"
TARGET_FPS = 30.0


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
    frames, times, *, detector, n, flow="medianflow", replay=None, mode="sync", latency=None
) -> tuple[float, float, list[TrackStates], list[int]]:
    mot = MultiObjectTracker(detector, detect_every=n, flow=flow, detect_latency_frames=latency,
                             detect_mode="async" if mode == "async" else "sync")  # fmt: skip
    out: list[TrackStates] = []
    t0 = time.perf_counter()
    if mode == "ahead":
        seq = (Frame(k, times[k], img) for k, img in enumerate(frames))
        for f, d in detections_ahead(seq, detector, detect_every=n):
            out.append(mot.update(f.image_bgr, f.index, f.t_s, detections=d))
    else:
        for k, img in enumerate(frames):
            if replay is not None:
                replay.k = k
            out.append(mot.update(img, k, times[k]))
    fps = len(frames) / (time.perf_counter() - t0)
    mot.close()
    return fps, sum(len(s) for s in out) / len(frames), out, mot.detection_latencies_frames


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
        return {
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
    args = ap.parse_args()
    cv2.setNumThreads(args.threads)
    load_start = os.getloadavg()[0]
    score = _scorer(args.data)
    reader = KittiSequenceReader(args.data)
    fr = list(reader)
    frames, times = [f.image_bgr for f in fr], [f.t_s for f in fr]
    ssd, ssd_full = SsdMobilenetDetector(), SsdMobilenetDetector(layout="full")
    for img in frames[:3]:  # warm-up (first inference allocates)
        ssd.detect(img)
        ssd_full.detect(img)
    dets = [ssd.detect(img) for img in frames]
    replay = Replay(dets, ssd.class_names)

    runs: dict[str, list[float]] = {k: [] for k in (
        "detector_only", "detector_full_frame", "medianflow_only", "combined_n1", "combined_n5",
        "combined_n10", "combined_n5_klt", "combined_n5_ahead", "combined_n5_async",
        "combined_n5_async_l1")}  # fmt: skip
    modes = {"combined_n5": {}, "combined_n5_ahead": {"mode": "ahead"},
             "combined_n5_async": {"mode": "async"},
             "combined_n5_async_l1": {"mode": "async", "latency": 1}}  # fmt: skip
    scores: dict[str, list[dict[str, float]]] = {k: [] for k in modes}
    tracks: dict[str, float] = {}
    for _ in range(args.repeats):
        runs["detector_only"].append(_time_detector(ssd, frames))
        runs["detector_full_frame"].append(_time_detector(ssd_full, frames))
        fps, tracks["medianflow_only"], _, _ = _time_tracker(frames, times, detector=replay, n=5,
                                                             replay=replay)  # fmt: skip
        runs["medianflow_only"].append(fps)
        for n in (1, 10):
            fps, tracks[f"combined_n{n}"], _, _ = _time_tracker(frames, times, detector=ssd, n=n)
            runs[f"combined_n{n}"].append(fps)
        for name, kw in modes.items():
            fps, tracks[name], states, lat = _time_tracker(frames, times, detector=ssd, n=5, **kw)
            runs[name].append(fps)
            scores[name].append({**score(states), "latency_frames": float(np.median(lat)) if lat else 0.0})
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
    }
    med = {k: v["median"] for k, v in result["fps"].items()}
    result["target_met"] = {k: med[k] >= TARGET_FPS for k in modes}
    print(json.dumps(result))
    print(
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
    acc = result["accuracy_n5"]
    print("accuracy at n=5 (recall / precision / id switches / van main id): " + "; ".join(
        f"{k}: {a['recall']:.3f} / {a['precision']:.3f} / {a['id_switches']:g} / "
        f"{a['van_main_id_fraction']:.3f}" for k, a in acc.items()))  # fmt: skip

if __name__ == "__main__":
    main()
