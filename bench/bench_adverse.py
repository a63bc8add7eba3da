"""Track recall under synthetic haze on KITTI 0000, per detector input conditioning (``--enhance``).

Conditions (:mod:`frontal3d.sim.haze`, airlight A = 200): the clean frames; uniform transmission
t = 0.3, 0.4, 0.5, 0.6; and t rising from 0.2 at the horizon row (the principal point's row, 86.4
px) to 0.6 at the image bottom. Conditionings (:mod:`frontal3d.perception.detectors.conditioned`):
none, clahe, gamma, stretch, dehaze, auto; ``tiles3``: the SSD on 3 windows instead of 2
(``--tiles 3``: each window upscaled more to the 300x300 input); ``dehaze+gamma``: dehazing, then
the gamma step (names joined by ``+`` are applied left to right).

Each cell is one run of the tracker of ``bench/bench_perception.py`` (SSD every 5 frames plus
Median-flow, ``detect_mode="sync"``) over the hazy frames (the tracker sees the hazy frames; only
the detector's input is conditioned), scored with its protocol: confirmed track boxes against the
unoccluded, untruncated Car/Van labels taller than 20 px, IoU >= 0.5. The runs are deterministic
(no random draw, sync detector), so one run per cell.

Detector cost: the detector (conditioning + inference) on the first ``--fps-frames`` hazy frames
(t = 0.4), repeated ``--repeats`` times interleaved across conditionings; the median FPS of each is
divided by the median FPS of ``none`` measured in the same run (ratio < 1: slower); and the
conditioning alone, ms per frame (median of the repeats).

Prints one JSON line, then the table as markdown (conditions x conditionings, track recall; last
row the FPS ratio). Usage: ``python bench/bench_adverse.py [--data DIR] [--frames N]
[--conditions clean,t0.4,...] [--enhance none,dehaze,...] [--repeats 3] [--threads 2]``
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_perception import DEFAULT_DATA, _scorer  # noqa: E402
from frontal3d.io.video import KittiSequenceReader  # noqa: E402
from frontal3d.perception.detectors import build_detector  # noqa: E402
from frontal3d.perception.detectors.conditioned import ConditionedDetector, condition_frame  # noqa: E402
from frontal3d.perception.tracking import MultiObjectTracker  # noqa: E402
from frontal3d.sim.haze import DEFAULT_AIRLIGHT, add_haze, rising_transmission, uniform_transmission  # noqa: E402

CONDITIONS = ("clean", "t0.3", "t0.4", "t0.5", "t0.6", "rise0.2-0.6")
CONDITIONINGS = ("none", "clahe", "gamma", "stretch", "dehaze", "auto", "tiles3", "dehaze+gamma")


def hazy_frames(frames: list[np.ndarray], condition: str, horizon_row_px: float) -> list[np.ndarray]:
    """The frames of one condition (``clean``, ``t<value>``, ``rise<t_h>-<t_b>``)."""
    if condition == "clean":
        return frames
    shape = frames[0].shape[:2]
    if condition.startswith("rise"):
        t_h, t_b = (float(v) for v in condition.removeprefix("rise").split("-"))
        t = rising_transmission(shape, horizon_row_px=horizon_row_px, t_horizon=t_h, t_bottom=t_b)
    else:
        t = uniform_transmission(shape, float(condition.removeprefix("t")))
    return [add_haze(f, t, airlight=DEFAULT_AIRLIGHT) for f in frames]


def make_detector(conditioning: str):
    """The SSD of one conditioning: ``--enhance`` names joined by ``+``, applied left to right
    (``dehaze+gamma``), and ``tiles3`` for 3 SSD windows instead of 2."""
    tokens = conditioning.split("+")
    ops = [t for t in tokens if t != "tiles3"] or ["none"]
    det = build_detector("ssd", enhance=ops[-1], tiles=3 if "tiles3" in tokens else None)
    for op in reversed(ops[:-1]):
        det = ConditionedDetector(det, op)
    return det


def _conditioning_ms(conditioning: str, frames: list[np.ndarray], repeats: int) -> float:
    """Median time of the conditioning alone (no inference), ms per frame."""
    ops = [t for t in conditioning.split("+") if t != "tiles3"] or ["none"]
    runs = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for img in frames:
            for op in ops:
                img = condition_frame(img, op)
        runs.append(1e3 * (time.perf_counter() - t0) / len(frames))
    return float(np.median(runs))


def track_states(frames, times, detector):
    mot = MultiObjectTracker(detector, detect_every=5, detect_mode="sync")
    out = [mot.update(img, k, times[k]) for k, img in enumerate(frames)]
    mot.close()
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=DEFAULT_DATA, help="KITTI sequence folder")
    ap.add_argument("--frames", type=int, default=None, help="first N frames only (default all 154)")
    ap.add_argument("--conditions", default=",".join(CONDITIONS))
    ap.add_argument("--enhance", default=",".join(CONDITIONINGS), help="conditionings (columns)")
    ap.add_argument("--fps-frames", type=int, default=20)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--threads", type=int, default=2)
    args = ap.parse_args()
    cv2.setNumThreads(args.threads)
    conditions, conditionings = args.conditions.split(","), args.enhance.split(",")
    load_start = os.getloadavg()[0]
    reader = KittiSequenceReader(args.data)
    fr = list(reader)[: args.frames]
    frames, times = [f.image_bgr for f in fr], [f.t_s for f in fr]
    horizon_row_px = float(reader.intrinsics.cy) if hasattr(reader, "intrinsics") else 86.427
    score = _scorer(args.data)
    detectors = {c: make_detector(c) for c in dict.fromkeys(["none", *conditionings])}

    recall: dict[str, dict[str, float]] = {}
    precision: dict[str, dict[str, float]] = {}
    for cond in conditions:
        imgs = hazy_frames(frames, cond, horizon_row_px)
        recall[cond], precision[cond] = {}, {}
        for c in conditionings:
            s = score(track_states(imgs, times, detectors[c]))
            recall[cond][c], precision[cond][c] = round(s["recall"], 3), round(s["precision"], 3)
            print(f"{cond} {c}: recall {s['recall']:.3f} precision {s['precision']:.3f}", file=sys.stderr)

    fps_imgs = hazy_frames(frames[: args.fps_frames], "t0.4", horizon_row_px)
    for det in detectors.values():
        det.detect(fps_imgs[0])  # warm-up
    fps: dict[str, list[float]] = {c: [] for c in detectors}
    for _ in range(args.repeats):
        for c, det in detectors.items():
            t0 = time.perf_counter()
            for img in fps_imgs:
                det.detect(img)
            fps[c].append(len(fps_imgs) / (time.perf_counter() - t0))
    med = {c: float(np.median(v)) for c, v in fps.items()}
    ratio = {c: round(med[c] / med["none"], 3) for c in conditionings}
    cond_ms = {c: round(_conditioning_ms(c, fps_imgs, args.repeats), 2) for c in conditionings}

    result = {
        "bench": "adverse",
        "frames": len(frames),
        "airlight": DEFAULT_AIRLIGHT,
        "horizon_row_px": round(horizon_row_px, 2),
        "threads": args.threads,
        "cpus": os.cpu_count(),
        "repeats": args.repeats,
        "opencv": cv2.__version__,
        "load_avg_1min_at_start": round(load_start, 2),
        "load_avg_1min_at_end": round(os.getloadavg()[0], 2),
        "track_recall": recall,
        "track_precision": precision,
        "detector_fps_none_median": round(med["none"], 2),
        "detector_fps_ratio": ratio,
        "conditioning_ms_per_frame": cond_ms,
    }
    print(json.dumps(result))
    print("\n| condition | " + " | ".join(conditionings) + " |")
    print("|---|" + "---|" * len(conditionings))
    for cond in conditions:
        print(f"| {cond} | " + " | ".join(f"{recall[cond][c]:.3f}" for c in conditionings) + " |")
    print("| detector FPS ratio | " + " | ".join(f"{ratio[c]:.2f}" for c in conditionings) + " |")
    print("| conditioning, ms/frame | " + " | ".join(f"{cond_ms[c]:.1f}" for c in conditionings) + " |")
    print(f"\ntrack recall on {len(frames)} frames; detector FPS of none {med['none']:.1f} "
          f"(median of {args.repeats} on {len(fps_imgs)} frames); load {load_start:.1f} -> "
          f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} cpus")  # fmt: skip


if __name__ == "__main__":
    main()
