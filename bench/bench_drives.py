"""Wall time of ``run --drives`` on two drives with 1 worker vs ``--workers`` (default 2).

A program, not a test (STYLE.md §14)::

    python bench/bench_drives.py [--repeats 3] [--frames 60] [--workers 2] [--backend local] [--threads T]
                                 [--kitti DIR]

The two drives are the KITTI sequence listed twice (SSD-MobileNet-v2 every 5 frames, the first
``--frames`` frames, no video, no plots). Each repeat runs ``frontal3d run --drives`` as a
subprocess with 1 worker (the baseline, measured in the same run) and with ``--workers``, in
alternating order, from process start to exit (Python start-up, model loading and Ray start-up
included), with the CPU time of all its processes. The machine's load average is recorded with
every run: on a shared machine the ratio says little beyond that machine at that time.

Prints one JSON line (medians, min, max over the repeats, the ratio of the medians) and a one-line
summary.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

DEFAULT_KITTI = Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "kitti_tracking_0000"


def one(list_file: Path, out: Path, *, workers: int, backend: str, frames: int,
        threads: int | None) -> tuple[float, float, float]:
    """Wall time and CPU time (s, every process of it) of one ``run --drives``; the load average."""
    exe = Path(sys.executable).with_name("frontal3d")  # the console script of this environment
    cmd = [str(exe), "-q", "run", "--drives", str(list_file), "--out", str(out),
           "--workers", str(workers), "--backend", backend, "--max-frames", str(frames), "--no-video",
           "--no-plots", *([] if threads is None else ["--threads", str(threads)])]  # fmt: skip
    cpu0 = _children_cpu_s()
    t0 = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if r.returncode != 0:
        raise SystemExit(f"run --drives failed ({r.returncode}): {r.stderr.strip()[-500:]}")
    return wall, _children_cpu_s() - cpu0, os.getloadavg()[0]


def _children_cpu_s() -> float:
    """User + system CPU time of the finished child processes (and theirs, waited for)."""
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru.ru_utime + ru.ru_stime


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--frames", type=int, default=60)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--backend", default="local")
    ap.add_argument("--threads", type=int, default=None, help="OpenCV threads of each drive (run --threads)")
    ap.add_argument("--kitti", type=Path, default=DEFAULT_KITTI)
    args = ap.parse_args()
    if not args.kitti.is_dir():
        raise SystemExit(f"no KITTI sequence at {args.kitti} (--kitti DIR)")
    walls: dict[int, list[float]] = {1: [], args.workers: []}
    cpus: dict[int, list[float]] = {1: [], args.workers: []}
    loads: list[float] = []
    with tempfile.TemporaryDirectory() as tmp:
        lst = Path(tmp) / "two.txt"
        lst.write_text(f"{args.kitti.resolve()}\n{args.kitti.resolve()}\n")
        for rep in range(args.repeats):
            order = (1, args.workers) if rep % 2 == 0 else (args.workers, 1)
            for w in order:
                wall, cpu, load = one(lst, Path(tmp) / f"out_{rep}_{w}", workers=w, backend=args.backend,
                                 frames=args.frames, threads=args.threads)  # fmt: skip
                walls[w].append(wall)
                cpus[w].append(cpu)
                loads.append(load)
                print(f"repeat {rep} workers {w}: {wall:.1f} s wall, {cpu:.1f} s CPU (load {load:.1f})",
                      file=sys.stderr)  # fmt: skip
    med = {w: float(np.median(v)) for w, v in walls.items()}
    doc = {
        "bench": "drives", "drives": 2, "frames": args.frames, "backend": args.backend,
        "threads": args.threads,
        "repeats": args.repeats, "cpus": os.cpu_count(), "python": platform.python_version(),
        "wall_s": {str(w): {"median": med[w], "min": min(v), "max": max(v), "all": v}
                   for w, v in walls.items()},
        "cpu_s_median": {str(w): float(np.median(v)) for w, v in cpus.items()},
        "ratio_1_over_k": med[1] / med[args.workers],
        "load_avg_1min": {"min": min(loads), "max": max(loads)},
    }  # fmt: skip
    print(json.dumps(doc))
    print(f"2 drives x {args.frames} frames: 1 worker {med[1]:.1f} s, {args.workers} workers "
          f"{med[args.workers]:.1f} s (median of {args.repeats}; CPU {np.median(cpus[1]):.1f} vs "
          f"{np.median(cpus[args.workers]):.1f} s); ratio {doc['ratio_1_over_k']:.2f}x "
          f"({args.backend}; load average {min(loads):.1f}-{max(loads):.1f} on {os.cpu_count()} "
          "CPUs)")  # fmt: skip


if __name__ == "__main__":
    main()
