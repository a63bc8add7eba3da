"""Where the adaptive schedule's detector calls go on KITTI 0000, and trial rules that make fewer.

The 154 frames of KITTI 0000 (camera 3), the default SSD (2 tiles, no input conditioning, as in
``bench/bench_perception.py``), Median-flow, ``detect_every=5``, ``detect_mode="sync"``
(deterministic: the calls and the recall do not depend on the machine). Each detector frame is
counted under the first reason :meth:`~frontal3d.perception.tracking.MultiObjectTracker.detection_due`
has for it: ``grid`` (every 5th update), ``no_confirmed`` (no confirmed track in view),
``tentative`` (a track born on a grid frame awaits its confirmation), ``lost`` (a confirmed track
was lost in the last ``redetect_frames`` updates). Rules (a subclass here, not in the package):

* ``fixed`` (the baseline, measured in the same run) and ``adaptive`` (``frontal3d run``'s);
* ``cap1`` / ``cap2``: the adaptive rule, but at most 1 / 2 off-grid detector frames in a row;
* ``no_confirmed_every2``: with nothing confirmed in view, every 2nd frame instead of every frame;
* ``no_lost``: no detector frames after a loss.

Scored as ``bench_perception.py`` scores (confirmed track boxes against the unoccluded,
untruncated Car/Van labels taller than 20 px, IoU >= 0.5). The FPS of each rule is the median over
``--repeats``, the rules interleaved, as a ratio of the fixed schedule's.

Usage: ``python bench/bench_schedule.py [--data DIR] [--repeats 1] [--rules fixed,adaptive,cap2]``
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections import Counter
from pathlib import Path

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import bench_perception as bp  # noqa: E402
from frontal3d.io.video import KittiSequenceReader  # noqa: E402
from frontal3d.perception.detectors.ssd_mobilenet import SsdMobilenetDetector  # noqa: E402
from frontal3d.perception.tracking import MultiObjectTracker  # noqa: E402

RULES = ("fixed", "adaptive", "cap1", "cap2", "no_confirmed_every2", "no_lost")


class Logged(MultiObjectTracker):
    """The tracker with each detector frame's reason logged, and a trial rule applied."""

    def __init__(self, detector, *, rule: str, **kw):
        super().__init__(detector, schedule="fixed" if rule == "fixed" else "adaptive", **kw)
        self.rule, self.reasons, self._off_grid_run = rule, [], 0

    def _reason(self) -> str | None:
        if self._n_updates % self.detect_every == 0:
            return "grid"
        if self.schedule == "fixed":
            return None
        if not any(t.confirmed and not t.lost for t in self._tracks):
            return "no_confirmed"
        if any(not t.confirmed and t.born_update % self.detect_every == 0 for t in self._tracks):
            return "tentative"
        if self._last_loss is not None and self._n_updates - self._last_loss <= self.redetect_frames:
            return "lost"
        return None

    def _due_reason(self) -> str | None:
        r = self._reason()
        if r in (None, "grid"):
            return r
        if self.rule.startswith("cap") and self._off_grid_run >= int(self.rule[3:]):
            return None
        if self.rule == "no_confirmed_every2" and r == "no_confirmed" and self._n_updates % 2:
            return None
        if self.rule == "no_lost" and r == "lost":
            return None
        return r

    def detection_due(self) -> bool:
        return self._due_reason() is not None

    def update(self, frame_bgr, frame_index, t_s, *, detections=None):
        r = self._due_reason()
        self._off_grid_run = self._off_grid_run + 1 if r not in (None, "grid") else 0
        self.reasons.append(r)
        return super().update(frame_bgr, frame_index, t_s, detections=detections)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=bp.DEFAULT_DATA, help="KITTI sequence folder")
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--rules", default=",".join(RULES), help=f"comma-separated, of {', '.join(RULES)}")
    args = ap.parse_args()
    rules = [r.strip() for r in args.rules.split(",")]
    unknown = [r for r in rules if r not in RULES]
    if unknown:
        raise SystemExit(f"--rules: unknown {unknown}; expected some of {', '.join(RULES)}")
    if "fixed" not in rules:
        rules.insert(0, "fixed")  # the baseline of the FPS ratios
    cv2.setNumThreads(args.threads)
    load_start = os.getloadavg()[0]
    score = bp._scorer(args.data)
    fr = list(KittiSequenceReader(args.data))
    frames, times = [f.image_bgr for f in fr], [f.t_s for f in fr]
    ssd = SsdMobilenetDetector()
    for img in frames[:3]:
        ssd.detect(img)  # warm-up
    fps: dict[str, list[float]] = {r: [] for r in rules}
    acc: dict[str, dict[str, object]] = {}
    for _ in range(args.repeats):
        for rule in rules:
            det = bp.Counted(ssd)
            mot = Logged(det, rule=rule, detect_every=5, flow="medianflow")
            t0 = time.perf_counter()
            states = [mot.update(img, k, times[k]) for k, img in enumerate(frames)]
            fps[rule].append(len(frames) / (time.perf_counter() - t0))
            s = score(states)
            acc[rule] = {"detector_calls": det.calls, "reasons": dict(Counter(r for r in mot.reasons if r)),
                         "recall": round(s["recall"], 3), "precision": round(s["precision"], 3),
                         "id_switches": s["id_switches"]}  # fmt: skip
    base = float(np.median(fps["fixed"]))
    result = {
        "bench": "schedule", "frames": len(frames), "repeats": args.repeats, "threads": args.threads,
        "load_avg_1min_at_start": round(load_start, 2), "load_avg_1min_at_end": round(os.getloadavg()[0], 2),
        "rules": {r: {**acc[r], "fps_median": round(float(np.median(fps[r])), 2),
                      "fps_ratio_to_fixed": round(float(np.median(fps[r])) / base, 3)} for r in rules},
    }  # fmt: skip
    print(json.dumps(result))
    print("schedule rules (calls / recall / precision / id switches / FPS ratio to fixed): " + "; ".join(
        f"{r}: {a['detector_calls']} / {a['recall']:.3f} / {a['precision']:.3f} / {a['id_switches']:g} / "
        f"x{a['fps_ratio_to_fixed']:.2f}" for r, a in result["rules"].items())
        + f"; load {load_start:.1f} -> {os.getloadavg()[0]:.1f} on {os.cpu_count()} cpus")  # fmt: skip


if __name__ == "__main__":
    main()
