"""Benchmark the full Monte Carlo study against a plain per-run Python loop.

The study: the ``montecarlo`` scenario of the packaged study file, 1000 runs x 10,000 samples x 4
estimators (UIO, SDRE, switched SDRE, EKF), batched (one vectorised step per estimator over all runs
of a chunk) and spread over ``--workers`` processes. The baseline, measured in the same process: the
same runs stepped one at a time with the stateful filter classes
(:func:`frontal3d.sim.reference.simulate_unbatched`); a few runs of it are timed and extrapolated to
the full study per run-sample.

Targets: full study < 30 s wall on 2 cores, >= 50x the per-run loop, bounded memory (peak RSS of
the main process and of the largest worker, from ``resource.getrusage``).

Prints one JSON line, then a one-line summary::

    /tmp/venv/bin/python bench/bench_montecarlo.py [--runs 1000] [--workers 2] [--repeats 1]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import sys
import time

import numpy as np

from frontal3d.sim.montecarlo import DEFAULT_CHUNK_SIZE, run_montecarlo
from frontal3d.sim.reference import simulate_unbatched
from frontal3d.sim.scenario import load_study

TARGET_WALL_S = 30.0
TARGET_SPEEDUP = 50.0


def _stats(xs: list[float]) -> dict[str, float]:
    return {
        "median": statistics.median(xs),
        "min": min(xs),
        "max": max(xs),
        "repeats": len(xs),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=1000)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--chunk-size", type=int, default=DEFAULT_CHUNK_SIZE)
    ap.add_argument("--backend", choices=("local", "ray"), default="local")
    ap.add_argument("--repeats", type=int, default=1, help="repeats of the full study (median and spread)")
    ap.add_argument("--loop-runs", type=int, default=2, help="runs of the per-run loop to time")
    ap.add_argument("--loop-steps", type=int, default=2000, help="samples per timed run of the loop")
    ap.add_argument("--loop-repeats", type=int, default=3)
    ap.add_argument("--seed", type=int, default=None)
    args = ap.parse_args(argv)

    sc = load_study().scenario("montecarlo")
    seed = sc.seed if args.seed is None else args.seed
    n_steps = sc.n_steps
    load_before = os.getloadavg()

    # baseline: plain per-run loop of the filter classes, same process
    loop_s = []
    for r in range(args.loop_repeats):
        t0 = time.perf_counter()
        simulate_unbatched(sc, args.loop_runs, np.random.SeedSequence([seed, r]), n_steps=args.loop_steps)
        loop_s.append(time.perf_counter() - t0)
    per_run_step = statistics.median(loop_s) / (args.loop_runs * args.loop_steps)
    loop_full_s = per_run_step * args.runs * n_steps

    # the batched study
    walls, cpu = [], []
    result = None
    for _ in range(args.repeats):
        c0 = os.times()
        result = run_montecarlo(
            sc,
            runs=args.runs,
            seed=seed,
            chunk_size=args.chunk_size,
            workers=args.workers,
            backend=args.backend,
            show_progress=False,
        )
        c1 = os.times()
        walls.append(result.wall_s)
        cpu.append((c1.user - c0.user) + (c1.children_user - c0.children_user))
    assert result is not None
    wall = statistics.median(walls)
    speedup = loop_full_s / wall
    rss_main = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    rss_child = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024.0
    diverged = {k: v for k, v in result.diverged.items() if "@" not in k}
    doc = {
        "bench": "montecarlo",
        "runs": args.runs,
        "samples": n_steps,
        "estimators": 4,
        "backend": args.backend,
        "workers": args.workers,
        "chunk_size": args.chunk_size,
        "n_chunks": result.n_chunks,
        "wall_s": _stats(walls),
        "cpu_s_median": statistics.median(cpu),
        "us_per_run_sample_batched_cpu": statistics.median(cpu) / (args.runs * n_steps) * 1e6,
        "loop": {
            "timed_runs": args.loop_runs,
            "timed_samples": args.loop_steps,
            "s": _stats(loop_s),
            "us_per_run_sample": per_run_step * 1e6,
            "extrapolated_full_study_s": loop_full_s,
        },
        "speedup_vs_loop": speedup,
        "speedup_vs_loop_per_core": speedup / args.workers,
        "peak_rss_mb": {"main": rss_main, "largest_worker": rss_child},
        "diverged_runs": diverged,
        "targets": {"wall_s": TARGET_WALL_S, "speedup": TARGET_SPEEDUP},
        "met": {"wall_s": wall < TARGET_WALL_S, "speedup": speedup >= TARGET_SPEEDUP},
        "machine": {
            "cpus": os.cpu_count(),
            "loadavg_1min_before": load_before[0],
            "python": sys.version.split()[0],
        },
    }
    print(json.dumps(doc))
    ok = all(doc["met"].values())
    print(
        f"montecarlo bench: {args.runs} runs x {n_steps} samples x 4 estimators in {wall:.1f} s "
        f"({args.workers} workers, chunks of {args.chunk_size}); "
        f"per-run loop extrapolated {loop_full_s:.0f} s "
        f"-> {speedup:.0f}x; peak RSS main {rss_main:.0f} MB, worker {rss_child:.0f} MB; "
        f"targets (<{TARGET_WALL_S:.0f} s, >={TARGET_SPEEDUP:.0f}x): {'met' if ok else 'MISSED'}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
