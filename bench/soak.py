"""Soak: a long synthetic run through the framework, watching memory, threads and live tracks.

A program, not a test (STYLE.md §14)::

    python bench/soak.py [--frames 20000] [--objects 50] [--seed 7] [--filter switched_sdre]
                         [--csv] [--json-out FILE]

A seeded world of up to ``--objects`` cars on a flat road ahead of a level camera 1.65 m high
(10 Hz): each free slot gets a new car with probability 1/20 per frame, each car leaves with
probability 1/200 per frame (or when it drives out of 6-120 m or +-12 m sideways), a live car is
missed by the "detector" in 5 % of the frames, observations carry 1 px of noise. The batches go
through :func:`~frontal3d.pipeline.runtime.run_pipeline` as an external observation source
(producer thread, bounded queue, batched switched-SDRE bank); a car's end is reported in the
batch after its last frame. A sink counts rows and checks them for NaN (``--csv`` also writes
``tracks.csv`` to a temporary folder).

Measured at the start (before the run, after a 20-frame warm-up run so that lazily started thread
pools already exist), the middle (frame ``frames // 2``, from the progress callback) and the end
(after ``run_pipeline`` returned): resident memory (psutil if installed, else
``/proc/self/status``), Python threads (``threading.active_count``) and OS threads of the process
(``/proc/self/status``); peak RSS (``VmHWM``, else ``resource``); wall time, frame rate and
estimator cost from the run summary. Checks: the run completed every frame, the producer thread
was joined, the thread counts at the end equal those at the start, no NaN in any row, and the
tracks live in the bank at the end are exactly the cars alive at the last frame that were observed
(none leaked, none lost). Prints one JSON line and a one-line summary; exit code 1 when a check fails.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import resource
import sys
import tempfile
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from frontal3d.camera import CameraIntrinsics
from frontal3d.egomotion import none_egomotion
from frontal3d.pipeline import FrameResult, ObservationBatch, make_bank, run_pipeline
from frontal3d.pipeline.estimation import EstimatorConfig

INTR = CameraIntrinsics(fx=360.77, fy=360.77, cx=304.78, cy=86.43, width_px=621, height_px=187)
DT_S = 0.1
H_CAM_M = 1.65
CAR_H_M = 1.52
P_BIRTH = 1 / 20  # per free slot and frame
P_DEATH = 1 / 200  # per car and frame
P_MISS = 0.05  # a live car not observed in a frame
Z_RANGE_M = (6.0, 120.0)
X_MAX_M = 12.0


# ------------------------------------------------------------------------------ measurements
def _status_field(name: str) -> int | None:
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith(name + ":"):
                return int(line.split()[1])
    except (OSError, ValueError):
        return None
    return None


def rss_mb() -> float:
    """Current resident set size (MB): psutil, else /proc/self/status, else the peak (resource)."""
    try:
        import psutil

        return psutil.Process().memory_info().rss / 2**20
    except ImportError:
        pass
    kb = _status_field("VmRSS")
    if kb is not None:
        return kb / 1024
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # Linux: kB


def peak_rss_mb() -> float:
    """Peak resident set size (MB): /proc/self/status VmHWM, else resource's ru_maxrss."""
    kb = _status_field("VmHWM")
    return (kb if kb is not None else resource.getrusage(resource.RUSAGE_SELF).ru_maxrss) / 1024


def rss_source() -> str:
    try:
        import psutil  # noqa: F401

        return "psutil"
    except ImportError:
        return "/proc/self/status" if _status_field("VmRSS") is not None else "resource (peak)"


def snapshot(frame: int | None) -> dict:
    return {
        "frame": frame,
        "rss_mb": round(rss_mb(), 2),
        "python_threads": threading.active_count(),
        "os_threads": _status_field("Threads"),
    }


# -------------------------------------------------------------------------------- the world
@dataclass
class World:
    """The seeded synthetic world: slots of cars, their births, deaths and observations."""

    n_slots: int
    seed: int
    rng: np.random.Generator = field(init=False)
    next_id: int = 0
    alive: dict[int, np.ndarray] = field(default_factory=dict)  # id -> [x, z, vx, vz] (m, m/s)
    seen: set[int] = field(default_factory=set)  # ids observed at least once
    n_born: int = 0
    n_died: int = 0
    max_alive: int = 0

    def __post_init__(self) -> None:
        self.rng = np.random.default_rng(self.seed)

    def step(self, k: int) -> ObservationBatch:
        rng = self.rng
        # deaths (random, or driven out of range), reported in this batch (they were last seen before)
        ended: list[int] = []
        for tid, s in list(self.alive.items()):
            s[0] += s[2] * DT_S
            s[1] += s[3] * DT_S
            out = not (Z_RANGE_M[0] <= s[1] <= Z_RANGE_M[1] and abs(s[0]) <= X_MAX_M)
            if out or rng.random() < P_DEATH:
                del self.alive[tid]
                ended.append(tid)
                self.n_died += 1
        # births into free slots
        for _ in range(self.n_slots - len(self.alive)):
            if rng.random() < P_BIRTH:
                lo, hi = (-8.0, 10.0, -0.3, -1.5), (8.0, 80.0, 0.3, 1.5)  # x, z (m), vx, vz (m/s)
                self.alive[self.next_id] = rng.uniform(lo, hi)
                self.next_id += 1
                self.n_born += 1
        self.max_alive = max(self.max_alive, len(self.alive))
        ids = np.array([t for t in self.alive if rng.random() >= P_MISS], dtype=np.int64)
        self.seen.update(int(t) for t in ids)
        st = np.array([self.alive[int(t)] for t in ids]).reshape(-1, 4)
        x, z = st[:, 0], st[:, 1]
        noise = rng.normal(0.0, 1.0, (ids.size, 3))
        u = INTR.fx * x / z + INTR.cx + noise[:, 0]
        v = INTR.fy * H_CAM_M / z + INTR.cy + noise[:, 1]
        h = INTR.fy * CAR_H_M / z + noise[:, 2]
        return ObservationBatch(
            frame_index=k, t_s=k * DT_S, track_ids=ids, class_names=("car",) * ids.size,
            contact_uv_px=np.stack([u, v], axis=1), box_height_px=h,
            ended_track_ids=np.array(sorted(ended), dtype=np.int64),
        )  # fmt: skip

    def batches(self, n_frames: int) -> Iterator[ObservationBatch]:
        for k in range(n_frames):
            yield self.step(k)


class CheckingSink:
    """Counts rows and non-finite values (and writes them on to another sink, if given)."""

    def __init__(self, inner: object | None = None) -> None:
        self.inner = inner
        self.n_rows = 0
        self.n_nonfinite = 0
        self.closed = 0

    def write(self, result: FrameResult) -> None:
        self.n_rows += len(result)
        cols = (result.z_long_m, result.x_lat_m, result.vz_mps, result.vx_mps, result.std_z_m, result.std_x_m)
        self.n_nonfinite += int(sum((~np.isfinite(c)).sum() for c in cols))
        if self.inner is not None:
            self.inner.write(result)

    def close(self) -> None:
        self.closed += 1
        if self.inner is not None:
            self.inner.close()


# ----------------------------------------------------------------------------------- the run
def soak(
    *, frames: int = 20_000, objects: int = 50, seed: int = 7, filter_name: str = "switched_sdre",
    csv: bool = False,
) -> dict:
    """Run the soak; return the measurements and checks as a JSON-ready dict."""
    world = World(objects, seed)
    bank = make_bank(INTR, dt_s=DT_S, camera_height_m=H_CAM_M, config=EstimatorConfig(filter=filter_name))
    tmp = tempfile.TemporaryDirectory(prefix="frontal3d-soak-") if csv else None
    inner = None
    if tmp is not None:
        from frontal3d.pipeline.outputs import make_output_sinks

        (inner,), _ = make_output_sinks(tmp.name, video_fps=None, parquet=False, plots=False)
    sink = CheckingSink(inner)
    # warm-up: lazily started thread pools (BLAS, OpenCV) exist before the start snapshot
    warm = make_bank(INTR, dt_s=DT_S, camera_height_m=H_CAM_M, config=EstimatorConfig(filter=filter_name))
    run_pipeline(World(objects, seed + 1).batches(20), bank=warm, ego=none_egomotion([0.0]),
                 handle_sigint=False)  # fmt: skip
    start = snapshot(None)
    middle: dict = {}
    half = frames // 2

    def progress(result: FrameResult) -> None:
        if result.frame_index == half:
            middle.update(snapshot(half), live_tracks=len(bank))

    t0 = time.perf_counter()
    summary = run_pipeline(world.batches(frames), bank=bank, ego=none_egomotion([0.0]), sinks=[sink],
                           progress=progress, handle_sigint=False)  # fmt: skip
    wall = time.perf_counter() - t0
    end = snapshot(frames - 1)
    if tmp is not None:
        tmp.cleanup()
    expected = sorted(t for t in world.alive if t in world.seen)
    live = sorted(int(t) for t in bank.ids)
    producer_alive = any(t.name == "frontal3d-producer" and t.is_alive() for t in threading.enumerate())
    checks = {
        "completed": summary.status == "completed" and summary.n_frames == frames,
        "producer_joined": summary.thread_joined and not producer_alive,
        "threads_back_to_start": end["python_threads"] == start["python_threads"]
        and end["os_threads"] == start["os_threads"],
        "no_nonfinite_rows": sink.n_nonfinite == 0,
        "sink_closed_once": sink.closed == 1,
        "live_tracks_equal_live_objects": live == expected,
    }
    return {
        "bench": "soak",
        "frames": frames,
        "objects": objects,
        "seed": seed,
        "filter": filter_name,
        "csv": csv,
        "python": platform.python_version(),
        "machine": platform.machine(),
        "cpus": os.cpu_count(),
        "rss_source": rss_source(),
        "start": start,
        "middle": middle,
        "end": end,
        "peak_rss_mb": round(peak_rss_mb(), 2),
        "rss_growth_middle_to_end_mb": round(end["rss_mb"] - middle.get("rss_mb", math.nan), 2),
        "wall_s": round(wall, 2),
        "fps": round(summary.fps, 1),
        "estimator_us_per_object_step": round(summary.estimator_us_per_object_step, 2),
        "n_rows": sink.n_rows,
        "n_object_steps": summary.n_object_steps,
        "max_live_tracks": summary.max_live_tracks,
        "objects_born": world.n_born,
        "objects_died": world.n_died,
        "max_objects_alive": world.max_alive,
        "live_objects_end": len(expected),
        "live_tracks_end": len(live),
        "bank_reinit": bank.n_reinit,
        "bank_ended": bank.n_ended,
        "checks": checks,
        "ok": all(checks.values()),
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=20_000)
    ap.add_argument("--objects", type=int, default=50)
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--filter", default="switched_sdre")
    ap.add_argument("--csv", action="store_true", help="also write tracks.csv (temporary folder)")
    ap.add_argument("--json-out", type=Path, default=None)
    a = ap.parse_args()
    doc = soak(frames=a.frames, objects=a.objects, seed=a.seed, filter_name=a.filter, csv=a.csv)
    line = json.dumps(doc)
    print(line)
    if a.json_out is not None:
        a.json_out.write_text(line + "\n")
    s, m, e = doc["start"], doc["middle"], doc["end"]
    threads = " -> ".join(f"{d.get('python_threads')}/{d.get('os_threads')}" for d in (s, m, e))
    verdict = "OK" if doc["ok"] else "FAILED " + str(doc["checks"])
    print(
        f"soak {doc['frames']} frames, {doc['objects_born']} cars born ({doc['max_objects_alive']} at "
        f"most at once), {doc['wall_s']} s ({doc['fps']} FPS, {doc['estimator_us_per_object_step']} "
        f"us/object-step); RSS {s['rss_mb']} -> {m.get('rss_mb')} -> {e['rss_mb']} MB (peak "
        f"{doc['peak_rss_mb']}); threads (python/os) {threads}; live tracks {doc['live_tracks_end']} "
        f"= live cars {doc['live_objects_end']}: {verdict}",
        file=sys.stderr,
    )
    return 0 if doc["ok"] else 1


if __name__ == "__main__":
    raise SystemExit(main())
