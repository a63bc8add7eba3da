"""Detection recall under synthetic haze on every 4th frame of KITTI 0000, with and without
``--enhance auto``: a fast stand-in for ``bench/bench_adverse.py``, which measures the track recall
of the detector plus Median-flow on all 154 frames.

The SSD (2 tiles) on the hazy frames (A = 200: uniform t = 0.4; t rising from 0.2 at the horizon
row to 0.6 at the bottom) and on the clear ones; boxes against the unoccluded, untruncated Car/Van
labels taller than 20 px, IoU >= 0.5 (``kitti_helpers``). The floors are the values measured on
this subset, less a margin of about one object.
"""

from __future__ import annotations

import numpy as np
import pytest

from frontal3d.perception.detectors.conditioned import ConditionedDetector
from frontal3d.perception.scoring import match_detections
from frontal3d.sim.haze import add_haze, rising_transmission

pytestmark = [pytest.mark.data, pytest.mark.slow]

STEP = 4
HORIZON_ROW_PX = 86.427  # KITTI 0000 camera 3 at 621x187: the principal point's row


def _recall(kitti_dir, frames: dict[int, np.ndarray], detector) -> tuple[float, int]:
    from kitti_helpers import frame_truth

    tp = fn = 0
    for k, img in frames.items():
        d = detector.detect(img)
        g = frame_truth(kitti_dir, k)
        m = match_detections(d.boxes_xyxy, d.scores, g.boxes_xyxy, g.eligible, dontcare_xyxy=g.dontcare_xyxy)
        tp, fn = tp + m.tp, fn + m.fn
    return tp / max(tp + fn, 1), tp + fn


def test_auto_raises_recall_under_haze_and_keeps_it_in_clear_air(kitti_dir, kitti_frames, ssd_detector):
    """Measured (recall of the 34 eligible objects): t = 0.4 none 0.853 / auto 0.882; rising
    none 0.676 / auto 0.941; clear none 0.912 / auto 0.941 (auto: dehazed, gamma on clear frames).
    At t = 0.4 the detections gain one object here; the track recall on all 154 frames gains more
    (0.68 -> 0.81, docs/adverse.md)."""
    clear = {k: kitti_frames[k] for k in range(0, len(kitti_frames), STEP)}
    rising = rising_transmission(kitti_frames[0].shape, horizon_row_px=HORIZON_ROW_PX)
    cases = {"t0.4": {k: add_haze(f, 0.4) for k, f in clear.items()},
             "rise": {k: add_haze(f, rising) for k, f in clear.items()}, "clear": clear}  # fmt: skip
    auto = ConditionedDetector(ssd_detector, "auto")
    r = {(c, m): _recall(kitti_dir, frames, det) for c, frames in cases.items()
         for m, det in (("none", ssd_detector), ("auto", auto))}  # fmt: skip
    print("\nrecall: " + "; ".join(f"{c} {m} {v:.3f} of {n}" for (c, m), (v, n) in r.items()))
    rec = {key: v for key, (v, _) in r.items()}
    assert all(n == 34 for _, n in r.values())
    assert rec["t0.4", "auto"] >= 0.85 and rec["t0.4", "auto"] >= rec["t0.4", "none"]
    assert rec["rise", "auto"] >= 0.91 and rec["rise", "auto"] >= rec["rise", "none"] + 0.2
    assert rec["clear", "auto"] >= 0.91 and rec["clear", "auto"] >= rec["clear", "none"]
