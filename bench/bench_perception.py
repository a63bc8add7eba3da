"""Throughput of the perception front end on the 154 frames of KITTI 0000 (camera 3, 621x187).

Configurations (frames decoded once beforehand; decoding is not timed):

* ``detector_only``: the default SSD-MobileNet-v2 (2 tiles) on every frame, and as the baseline in
  the same run the single 300x300 whole-frame pass (``detector_full_frame``);
* ``medianflow_only``: the tracker fed with precomputed detections every 5 frames -- association,
  re-identification and one Median-flow update per live track per frame, no inference;
* ``combined_n1`` / ``combined_n5`` / ``combined_n10``: detector every n frames plus Median-flow;
  ``combined_n5_klt``: the KLT fallback instead of Median-flow.

Each is repeated (``--repeats``); the median FPS and the spread (min..max) are reported as one JSON
line, then a one-line summary. OpenCV runs on 2 threads (``cv2.setNumThreads(2)``).

Usage: ``python bench/bench_perception.py [--data DIR] [--repeats 3]``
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

from frontal3d.io.video import KittiSequenceReader
from frontal3d.perception.detectors.ssd_mobilenet import SsdMobilenetDetector
from frontal3d.perception.tracking import MultiObjectTracker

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


def _time_tracker(frames, times, *, detector, n, flow="medianflow", replay=None) -> tuple[float, float]:
    mot = MultiObjectTracker(detector, detect_every=n, flow=flow)
    live = 0
    t0 = time.perf_counter()
    for k, img in enumerate(frames):
        if replay is not None:
            replay.k = k
        live += len(mot.update(img, k, times[k]))
    return len(frames) / (time.perf_counter() - t0), live / len(frames)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=DEFAULT_DATA, help="KITTI sequence folder")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--threads", type=int, default=2)
    args = ap.parse_args()
    cv2.setNumThreads(args.threads)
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
        "combined_n10", "combined_n5_klt")}  # fmt: skip
    tracks: dict[str, float] = {}
    for _ in range(args.repeats):
        runs["detector_only"].append(_time_detector(ssd, frames))
        runs["detector_full_frame"].append(_time_detector(ssd_full, frames))
        fps, tracks["medianflow_only"] = _time_tracker(frames, times, detector=replay, n=5, replay=replay)
        runs["medianflow_only"].append(fps)
        for n in (1, 5, 10):
            fps, tracks[f"combined_n{n}"] = _time_tracker(frames, times, detector=ssd, n=n)
            runs[f"combined_n{n}"].append(fps)
        fps, tracks["combined_n5_klt"] = _time_tracker(frames, times, detector=ssd, n=5, flow="klt")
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
        "load_avg_1min_at_end": round(os.getloadavg()[0], 2),
        "ssd_windows": ssd.windows(frames[0].shape[1], frames[0].shape[0]).tolist(),
        "fps": {
            k: {"median": round(float(np.median(v)), 2), "min": round(min(v), 2), "max": round(max(v), 2)}
            for k, v in runs.items()
        },
        "mean_tracks_per_frame": {k: round(v, 2) for k, v in tracks.items()},
        "target_fps_combined_n5": TARGET_FPS,
    }
    med = {k: v["median"] for k, v in result["fps"].items()}
    result["target_met"] = med["combined_n5"] >= TARGET_FPS
    print(json.dumps(result))
    print(
        f"perception FPS (median of {args.repeats}, {args.threads} threads): "
        f"detector {med['detector_only']:.1f} (full-frame baseline {med['detector_full_frame']:.1f}), "
        f"median-flow only {med['medianflow_only']:.0f}, combined n=1 {med['combined_n1']:.1f} / "
        f"n=5 {med['combined_n5']:.1f} / n=10 {med['combined_n10']:.1f}, "
        f"n=5 KLT {med['combined_n5_klt']:.1f}; "
        f"target {TARGET_FPS:.0f} at n=5 {'met' if result['target_met'] else 'NOT met'}"
    )

if __name__ == "__main__":
    main()
