"""The tracker on the 154 consecutive frames of KITTI 0000 (camera 3), detector every 5 frames.

Ground truth: projected 3-D label boxes (``kitti_helpers``); a track is assigned to a labelled object
at IoU >= 0.5 (Hungarian, per frame). Contact-point errors are against the bottom centre of the
projected box, for unoccluded, untruncated objects taller than 20 px, on tracker-only frames.
"""

from __future__ import annotations

import threading
from collections import defaultdict
from dataclasses import dataclass

import numpy as np
import pytest

from frontal3d.perception.detections import Detections
from frontal3d.perception.scoring import IdSummary, match_detections, match_tracks, summarize_ids
from frontal3d.perception.tracking import MultiObjectTracker

pytestmark = [pytest.mark.data, pytest.mark.slow]

VAN = 0  # KITTI track id of the van visible in all 154 frames (13-43 m)


class CachedDetector:
    """Runs the wrapped detector once per frame (found by its pixels: the asynchronous tracker
    calls it from its worker on a copy), so every tracker sees the same detections."""

    def __init__(self, inner, frames):
        self.inner, self.class_names, self.cache = inner, inner.class_names, {}
        self.index = {hash(f.tobytes()): k for k, f in enumerate(frames)}
        self.lock = threading.Lock()

    def detect(self, frame_bgr) -> Detections:
        k = self.index[hash(frame_bgr.tobytes())]
        with self.lock:
            if k not in self.cache:
                self.cache[k] = self.inner.detect(frame_bgr)
            return self.cache[k]


@dataclass
class Run:
    van: IdSummary
    total_switches: int
    merged_tracks: int
    err_tracker_px: np.ndarray
    err_detector_px: np.ndarray
    recall: float  # confirmed track boxes of every frame against eligible labels (IoU >= 0.5)
    precision: float


def _run(flow, detector, kitti_dir, frames, **kw) -> Run:
    from kitti_helpers import frame_truth, open_sequence

    seq, _, _ = open_sequence(kitti_dir)
    mot = MultiObjectTracker(detector, detect_every=5, flow=flow, **kw)
    per_gt: dict[int, list[int]] = defaultdict(list)
    per_track: dict[int, set[int]] = defaultdict(set)
    err: dict[str, list[float]] = {"tracker": [], "detector": []}
    tp = fp = fn = 0
    for k, img in enumerate(frames):
        st = mot.update(img, k, float(seq.timestamps_s[k]))
        st = st.select(st.confirmed)
        g = frame_truth(kitti_dir, k)
        m = match_detections(st.box_xyxy, np.ones(len(st)), g.boxes_xyxy, g.eligible,
                             dontcare_xyxy=g.dontcare_xyxy)  # fmt: skip
        tp, fp, fn = tp + m.tp, fp + m.fp, fn + m.fn
        for gi, ti in enumerate(match_tracks(st.box_xyxy, g.boxes_xyxy, iou_threshold=0.5)):
            per_gt[int(g.track_id[gi])].append(int(st.track_id[ti]) if ti >= 0 else -1)
            if ti < 0:
                continue
            per_track[int(st.track_id[ti])].add(int(g.track_id[gi]))
            if g.eligible[gi] and not st.truncated[ti]:
                b = g.boxes_xyxy[gi]
                e = np.hypot(st.contact_uv_px[ti, 0] - 0.5 * (b[0] + b[2]), st.contact_uv_px[ti, 1] - b[3])
                err[str(st.source[ti])].append(float(e))
    return Run(
        van=summarize_ids(per_gt[VAN]),
        total_switches=sum(summarize_ids(v).id_switches for v in per_gt.values()),
        merged_tracks=sum(len(v) > 1 for v in per_track.values()),
        err_tracker_px=np.array(err["tracker"]),
        err_detector_px=np.array(err["detector"]),
        recall=tp / max(tp + fn, 1),
        precision=tp / max(tp + fp, 1),
    )


@pytest.fixture(scope="module")
def cached_detector(ssd_detector, kitti_frames):
    return CachedDetector(ssd_detector, kitti_frames)


@pytest.fixture(scope="module")
def medianflow_run(kitti_dir, kitti_frames, cached_detector) -> Run:
    return _run("medianflow", cached_detector, kitti_dir, kitti_frames)


def _report(name: str, r: Run) -> None:
    t, d = r.err_tracker_px, r.err_detector_px
    print(
        f"\n{name}: van switches={r.van.id_switches} main id={r.van.main_id} covers "
        f"{r.van.main_id_fraction:.3f} of {r.van.n_frames} frames (matched {r.van.n_matched}); "
        f"all objects: switches={r.total_switches}, tracks on >1 object={r.merged_tracks}; "
        f"recall={r.recall:.3f} precision={r.precision:.3f}; "
        f"contact error tracker frames n={t.size} median={np.median(t):.2f} "
        f"p90={np.percentile(t, 90):.2f} px; "
        f"detector frames n={d.size} median={np.median(d):.2f} p90={np.percentile(d, 90):.2f} px"
    )


def test_van_keeps_one_id(medianflow_run):
    """Measured: 0 switches, id 0 on 108 of 154 frames (0.701); the van is hidden behind a passing
    van around frames 78-94 (re-identified afterwards) and is under 20 px tall from frame ~131."""
    r = medianflow_run
    _report("median-flow", r)
    assert r.van.main_id == 0  # the first id it got
    assert r.van.id_switches == 0
    assert r.van.main_id_fraction >= 0.68
    assert r.total_switches <= 1  # measured 1 over all labelled vehicles
    assert r.merged_tracks <= 2  # measured 2 (tracks that jumped to a neighbouring object)


def test_contact_point_error_on_tracker_frames(medianflow_run):
    """Measured on 88 tracker-only samples: median 3.45 px, p90 7.74 px (detector frames: median
    3.65 px, p90 7.2 px on 23 samples) -- Median-flow adds no visible error over 4 frames."""
    t = medianflow_run.err_tracker_px
    assert t.size >= 80
    assert np.median(t) <= 3.8
    assert np.percentile(t, 90) <= 8.5


def test_klt_fallback_on_kitti(kitti_dir, kitti_frames, cached_detector, medianflow_run):
    """The hand-written KLT tracker, same detections. Measured: van 2 switches, main id 0.578;
    all objects 4 switches, 4 tracks on >1 object (it jumps between neighbours more often than
    OpenCV's Median-flow); tracker-frame contact error n=73, median 3.40 px, p90 7.62 px."""
    r = _run("klt", cached_detector, kitti_dir, kitti_frames)
    _report("KLT", r)
    assert r.van.id_switches <= 2
    assert r.van.main_id_fraction >= 0.55
    assert r.total_switches <= 4
    t = r.err_tracker_px
    assert t.size >= 65
    assert np.median(t) <= 3.7
    assert np.percentile(t, 90) <= 8.4


@pytest.mark.parametrize("latency", [1, 5])
def test_async_detection_on_kitti(kitti_dir, kitti_frames, cached_detector, medianflow_run, latency):
    """The detector in its own thread, its detections applied ``latency`` frames late (fixed, so the
    result does not depend on the machine; offline runs have 5: the tracker waits for the detector
    at its next frame). Measured, sync / latency 1 / latency 5: recall 0.799 / 0.784 / 0.669,
    precision 0.712 / 0.699 / 0.544; id switches over all objects 1 / 1 / 0, van main-id fraction
    0.701 / 0.688 / 0.604; tracker-frame contact error median 3.45 / 3.94 / 5.56 px, p90 7.74 /
    8.57 / 14.1 px. Latency costs what a later start, a later end and more frames of flow between
    corrections cost."""
    r = _run("medianflow", cached_detector, kitti_dir, kitti_frames, detect_mode="async",
             detect_latency_frames=latency)  # fmt: skip
    _report(f"async, latency {latency}", r)
    s = medianflow_run
    _report("sync", s)
    if latency == 1:
        assert r.recall >= s.recall - 0.03 and r.precision >= s.precision - 0.04
        assert r.total_switches <= 2 and r.van.main_id_fraction >= 0.62
    else:
        assert r.recall >= 0.64 and r.precision >= 0.50
        assert r.total_switches <= 4 and r.van.main_id_fraction >= 0.40


class CountingDetector:
    """Counts the calls made to a (cached) detector."""

    def __init__(self, inner):
        self.inner, self.class_names, self.calls = inner, inner.class_names, 0

    def detect(self, frame_bgr) -> Detections:
        self.calls += 1
        return self.inner.detect(frame_bgr)


@pytest.fixture(scope="module")
def adaptive_run(kitti_dir, kitti_frames, cached_detector):
    det = CountingDetector(cached_detector)
    return _run("medianflow", det, kitti_dir, kitti_frames, schedule="adaptive"), det.calls


def test_adaptive_schedule_on_kitti(adaptive_run, medianflow_run):
    """``schedule="adaptive"`` (what ``frontal3d run`` does), same detections. Measured: recall
    0.957 against 0.799 for the fixed schedule, precision 0.630 / 0.712, 73 detector calls in 154
    frames against 31, id switches 4 over all objects (van 1, main id 0.552 of its frames)."""
    r, calls = adaptive_run
    _report("adaptive", r)
    assert r.recall >= 0.93 and r.recall >= medianflow_run.recall + 0.12
    assert r.precision >= 0.60
    assert r.van.id_switches <= 2
    assert r.total_switches <= 6
    assert calls <= 80


def test_adaptive_schedule_outputs_from_the_first_frames(kitti_dir, kitti_frames, cached_detector):
    """The van is detected at 0.79 in frame 0: reported there as a tentative track (the run's
    ``--tentative-score 0.7``), confirmed at frame 1 (the fixed schedule: frame 5)."""
    from kitti_helpers import open_sequence

    seq, _, _ = open_sequence(kitti_dir)
    first = {}
    for schedule in ("adaptive", "fixed"):
        mot = MultiObjectTracker(cached_detector, detect_every=5, flow="medianflow", schedule=schedule)
        for k, img in enumerate(kitti_frames[:6]):
            st = mot.update(img, k, float(seq.timestamps_s[k]))
            if len(st) and "tentative" not in first:
                first["tentative"] = (k, float(st.score.max()))
            if st.confirmed.any() and schedule not in first:
                first[schedule] = k
    assert first["tentative"][0] == 0 and first["tentative"][1] >= 0.7
    assert first["adaptive"] == 1 and first["fixed"] == 5
