"""Monte Carlo studies: runs batched through the estimators, tasks spread over workers.

The runs are cut into chunks of ``chunk_size`` runs. Chunk ``i`` draws its randomness from
``np.random.SeedSequence(seed).spawn(n_chunks)[i]``, so every run's draws depend on ``seed`` and
``chunk_size`` only, never on the number of workers or the backend. A task is ONE batch of
:func:`~frontal3d.sim.study.simulate_chunk`: every estimator takes one vectorised step per sample
over all runs of the task. A task is a whole chunk when there are at least ``workers`` chunks;
otherwise each chunk is cut into parts so that there are at least ``workers`` tasks (or one per
run, with fewer runs than workers), and a part simulates its runs with the draws they have in the
whole chunk (:func:`plan_chunks`). Memory stays bounded: a task returns running sums of ``e``,
``e²`` and ``|e|`` per (sample, estimator, state), not trajectories, and the tasks are folded in
index order, which makes the floating-point sums identical whatever order the workers finish in and
whichever backend runs them. With a different number of workers the runs and their draws are the
same; the sums over runs are then added in another grouping when the tasks differ (equal to
floating-point rounding, not bit for bit; a test checks 1e-10 relative).

Backends (:mod:`frontal3d.parallel`):

``local``
    ``concurrent.futures.ProcessPoolExecutor`` with ``workers`` processes (``spawn`` start
    method); ``workers = 1`` runs the tasks in this process.
``ray``
    The same task function as Ray tasks (``pip install "frontal3d[ray]"``). Without an address
    a local Ray is started with ``ray.init(num_cpus=workers, include_dashboard=False)`` and shut
    down afterwards; with ``ray_address`` the driver connects to that cluster.
"""

from __future__ import annotations

import functools
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

from frontal3d.errors import InputDataError
from frontal3d.parallel import BACKENDS, check_backend, parallel_map
from frontal3d.sim.scenario import Scenario
from frontal3d.sim.study import DEFAULT_COND_EVERY, RunningStats, diverged_times, simulate_chunk
from frontal3d.sim.summary import summarize

__all__ = [
    "DEFAULT_CHUNK_SIZE",
    "BACKENDS",
    "Chunk",
    "ChunkResult",
    "MonteCarloResult",
    "plan_chunks",
    "run_chunk",
    "run_montecarlo",
]

#: Runs per chunk (batch size of one vectorised step). The per-sample Python overhead of a step is
#: about that of 100 runs' arithmetic, so larger chunks are faster; 500 gives one chunk per worker
#: for 1000 runs on 2 cores. It is part of the seed (see the module docstring): keep it fixed.
DEFAULT_CHUNK_SIZE = 500


@dataclass(frozen=True)
class Chunk:
    """One task of a Monte Carlo study: ``n_runs`` runs of a chunk seeded by ``seed``.

    Attributes
    ----------
    index : int
        Position of the task in the plan (the fold order).
    first_run : int
        Index of the task's first run in the study.
    n_runs : int
        Runs the task simulates.
    seed : numpy.random.SeedSequence
        Seed of the chunk the runs belong to.
    chunk_runs : int or None
        Runs of that chunk (its draws are made for all of them); None: ``n_runs`` (the task is
        the whole chunk).
    offset : int
        Position of the task's first run in its chunk.
    """

    index: int
    first_run: int
    n_runs: int
    seed: np.random.SeedSequence
    chunk_runs: int | None = None
    offset: int = 0


@dataclass
class ChunkResult:
    """What a worker sends back: running sums, diverged-run counts and their times, of one chunk."""

    index: int
    stats: RunningStats
    diverged: dict[str, int]
    wall_s: float
    diverged_at_s: dict[str, list[float]]


@dataclass
class MonteCarloResult:
    """A finished Monte Carlo study.

    Attributes
    ----------
    scenario : Scenario
        The scenario simulated (``runs`` = the runs done).
    seed : int
        Root seed.
    stats : RunningStats
        Sums over all runs that did not diverge, per estimator.
    diverged : dict of str to int
        Diverged runs per estimator column.
    diverged_at_s : dict of str to list of float
        Time (s) of the first divergence of each diverged run, per column.
    sweep_periods : tuple of int
        Switching periods of the sweep columns.
    chunk_size, n_chunks, workers : int
        ``n_chunks`` seeded chunks of ``chunk_size`` runs (the last may be smaller).
    n_tasks : int
        Batches run (one per chunk, or parts of chunks so that there are at least ``workers``).
    backend : str
    wall_s : float
        Wall time (s), including worker start-up.
    """

    scenario: Scenario
    seed: int
    stats: RunningStats
    diverged: dict[str, int]
    diverged_at_s: dict[str, list[float]]
    sweep_periods: tuple[int, ...]
    chunk_size: int
    n_chunks: int
    n_tasks: int
    workers: int
    backend: str
    wall_s: float

    def summary(self) -> dict[str, Any]:
        """The ``summary.json`` document (see :mod:`frontal3d.sim.summary`)."""
        return summarize(
            self.stats,
            scenario=self.scenario,
            seed=self.seed,
            diverged=self.diverged,
            diverged_at_s=self.diverged_at_s,
            wall_s=self.wall_s,
            sweep_periods=self.sweep_periods,
            extra={
                "backend": self.backend,
                "workers": self.workers,
                "chunk_size": self.chunk_size,
                "n_chunks": self.n_chunks,
                "n_tasks": self.n_tasks,
                "vc_scale": None if self.scenario.vc_scale is None else self.scenario.vc_scale.tolist(),
                "vc_scale_range": None
                if self.scenario.vc_scale_range is None
                else list(self.scenario.vc_scale_range),
                "process_noise_std": self.scenario.process_noise_std.tolist(),
                "measurement_noise_std": self.scenario.measurement_noise_std.tolist(),
            },
        )


def plan_chunks(runs: int, seed: int, chunk_size: int, *, min_tasks: int = 1) -> list[Chunk]:
    """Cut ``runs`` runs into chunks of at most ``chunk_size``, give each its seed, cut into tasks.

    Parameters
    ----------
    runs : int
        Total number of runs (>= 1).
    seed : int
        Root seed; chunk ``i`` gets ``SeedSequence(seed).spawn(n_chunks)[i]``.
    chunk_size : int
        Runs per chunk (>= 1); the last chunk may be smaller.
    min_tasks : int, default 1
        Fewest tasks wanted (the workers). With fewer chunks, each chunk of ``n`` runs is cut
        into ``ceil(n / (runs // min_tasks))`` near-equal parts: at least ``min_tasks`` tasks,
        or ``runs`` tasks of one run when ``runs < min_tasks``.

    Returns
    -------
    list of Chunk
        The tasks in run order; each chunk's parts share its seed.
    """
    if runs < 1:
        raise InputDataError(f"runs: expected >= 1, got {runs}")
    if chunk_size < 1:
        raise InputDataError(f"chunk_size: expected >= 1, got {chunk_size}")
    if min_tasks < 1:
        raise InputDataError(f"min_tasks: expected >= 1, got {min_tasks}")
    n_chunks = math.ceil(runs / chunk_size)
    seeds = np.random.SeedSequence(seed).spawn(n_chunks)
    sizes = [min(chunk_size, runs - i * chunk_size) for i in range(n_chunks)]
    if n_chunks >= min_tasks:
        return [Chunk(index=i, first_run=i * chunk_size, n_runs=n, seed=seeds[i])
                for i, n in enumerate(sizes)]  # fmt: skip
    per_task = max(1, runs // min_tasks)
    tasks: list[Chunk] = []
    for i, n in enumerate(sizes):
        parts = math.ceil(n / per_task)
        offset = 0
        for k in range(parts):
            m = n // parts + (k < n % parts)
            tasks.append(Chunk(index=len(tasks), first_run=i * chunk_size + offset, n_runs=m, seed=seeds[i],
                               chunk_runs=n, offset=offset))  # fmt: skip
            offset += m
    return tasks


def run_chunk(
    scenario: Scenario,
    chunk: Chunk,
    *,
    sweep_periods: Sequence[int] = (),
    cond_every: int = DEFAULT_COND_EVERY,
    progress_queue: Any | None = None,
) -> ChunkResult:
    """Simulate one chunk (the function every backend runs).

    Parameters
    ----------
    scenario : Scenario
    chunk : Chunk
    sweep_periods : sequence of int, optional
        Switching periods of extra switched-SDRE columns.
    cond_every : int, default 20
        Samples between records of the covariance eigenvalue ratio.
    progress_queue : queue-like, optional
        Gets ``(chunk.index, samples_advanced)`` every 500 samples (anything with ``put``).

    Returns
    -------
    ChunkResult
    """
    t0 = time.perf_counter()
    report = None if progress_queue is None else (lambda n: progress_queue.put((chunk.index, n)))
    whole = chunk.chunk_runs is None
    res = simulate_chunk(
        scenario,
        chunk.n_runs if whole else chunk.chunk_runs,  # type: ignore[arg-type]
        chunk.seed,
        sweep_periods=sweep_periods,
        select=None if whole else range(chunk.offset, chunk.offset + chunk.n_runs),
        cond_every=cond_every,
        progress=report,
    )
    diverged = {c: int(n) for c, n in zip(res.stats.columns, res.diverged.sum(axis=1), strict=True)}
    at = diverged_times(res)
    return ChunkResult(
        index=chunk.index,
        stats=res.stats,
        diverged=diverged,
        wall_s=time.perf_counter() - t0,
        diverged_at_s=at,
    )


def run_montecarlo(
    scenario: Scenario,
    *,
    runs: int | None = None,
    seed: int | None = None,
    chunk_size: int = DEFAULT_CHUNK_SIZE,
    workers: int = 1,
    backend: str = "local",
    ray_address: str | None = None,
    sweep_periods: Sequence[int] = (),
    cond_every: int = DEFAULT_COND_EVERY,
    console: Console | None = None,
    show_progress: bool = True,
    on_chunk: Callable[[ChunkResult], None] | None = None,
) -> MonteCarloResult:
    """Run a Monte Carlo study of ``scenario``.

    Parameters
    ----------
    scenario : Scenario
        E.g. the ``montecarlo`` scenario of the study file.
    runs : int, optional
        Number of runs (default ``scenario.runs``).
    seed : int, optional
        Root seed (default ``scenario.seed``).
    chunk_size : int, default :data:`DEFAULT_CHUNK_SIZE`
        Runs per chunk; with ``seed`` it fixes the numbers.
    workers : int, default 1
        Worker processes (local) or Ray CPUs (ray, without an address); the runs are cut into at
        least this many tasks (:func:`plan_chunks`), the same for both backends.
    backend : {"local", "ray"}, default "local"
    ray_address : str, optional
        Address of a running Ray cluster (ray backend only).
    sweep_periods : sequence of int, optional
        Also run the switched SDRE filter at each of these switching periods (steps).
    cond_every : int, default 20
        Samples between records of ``λmax(P) / λmin(P)``.
    console : rich.console.Console, optional
        Where the progress bar goes (default: a new stderr console).
    show_progress : bool, default True
        Show a progress bar over the chunks (advanced every 500 samples of each chunk with the
        local backend, per finished chunk with Ray).
    on_chunk : callable, optional
        Called with each :class:`ChunkResult` as it arrives.

    Returns
    -------
    MonteCarloResult

    Raises
    ------
    InputDataError
        On a bad number of runs, workers, chunk size, backend or sweep period.
    DependencyError
        When the ray backend is asked for and Ray is not installed.
    """
    check_backend(backend, workers, ray_address)
    for p in sweep_periods:
        if int(p) != p or p < 1:
            raise InputDataError(f"sweep period: expected a positive integer number of steps, got {p!r}")
    runs = scenario.runs if runs is None else int(runs)
    seed = scenario.seed if seed is None else int(seed)
    if seed < 0:
        raise InputDataError(f"seed: expected a non-negative integer, got {seed}")
    scenario = scenario.replace(runs=runs, seed=seed)
    chunks = plan_chunks(runs, seed, chunk_size, min_tasks=workers)
    n_seed_chunks = math.ceil(runs / chunk_size)
    kwargs = {"sweep_periods": tuple(int(p) for p in sweep_periods), "cond_every": cond_every}
    t0 = time.perf_counter()
    folded: RunningStats | None = None
    diverged: dict[str, int] = {}
    diverged_at: dict[str, list[float]] = {}
    pending: dict[int, ChunkResult] = {}
    next_index = 0
    n_steps = scenario.n_steps
    samples = dict.fromkeys(range(len(chunks)), 0)
    progress = Progress(
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        TextColumn("{task.fields[done]}/{task.fields[n]} tasks of {task.fields[size]} runs"),
        TimeElapsedColumn(),
        console=console or Console(stderr=True),
        disable=not show_progress,
    )
    with progress:
        task = progress.add_task(
            f"{scenario.name} ({backend}, {workers} worker(s))",
            total=len(chunks),
            size=max(c.n_runs for c in chunks),
            done=0,
            n=len(chunks),
        )

        def on_samples(item: tuple[int, int]) -> None:
            index, n = item
            samples[index] = min(samples[index] + n, n_steps)
            progress.update(task, completed=sum(samples.values()) / n_steps)

        job = functools.partial(run_chunk, scenario, **kwargs)
        results = parallel_map(job, chunks, workers=workers, backend=backend, ray_address=ray_address,
                               on_progress=on_samples if backend == "local" else None)  # fmt: skip
        for _, res in results:
            assert isinstance(res, ChunkResult)
            pending[res.index] = res
            if on_chunk is not None:
                on_chunk(res)
            samples[res.index] = n_steps
            progress.update(
                task,
                completed=sum(samples.values()) / n_steps,
                done=len(chunks) - sum(v < n_steps for v in samples.values()),
            )
            while next_index in pending:  # fold in index order: same sums whatever the order
                r = pending.pop(next_index)
                folded = r.stats if folded is None else folded.merged(r.stats)
                for col, n in r.diverged.items():
                    diverged[col] = diverged.get(col, 0) + n
                for col, times in r.diverged_at_s.items():
                    diverged_at.setdefault(col, []).extend(times)
                next_index += 1
    assert folded is not None and not pending
    return MonteCarloResult(
        scenario=scenario,
        seed=seed,
        stats=folded,
        diverged=diverged,
        diverged_at_s=diverged_at,
        sweep_periods=tuple(kwargs["sweep_periods"]),
        chunk_size=chunk_size,
        n_chunks=n_seed_chunks,
        n_tasks=len(chunks),
        workers=workers,
        backend=backend,
        wall_s=time.perf_counter() - t0,
    )
