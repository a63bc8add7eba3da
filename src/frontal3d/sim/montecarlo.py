"""Monte Carlo studies: runs batched through the estimators, chunks spread over workers.

The runs are cut into chunks of ``chunk_size`` runs. A chunk is ONE batch of
:func:`~frontal3d.sim.study.simulate_chunk`: every estimator takes one vectorised step per sample
over all runs of the chunk. Chunk ``i`` draws its randomness from
``np.random.SeedSequence(seed).spawn(n_chunks)[i]``, so the numbers depend on ``seed`` and
``chunk_size`` only, never on the number of workers or the backend. Memory stays bounded: a
chunk returns running sums of ``e``, ``e²`` and ``|e|`` per (sample, estimator, state), not
trajectories, and the chunks are folded in index order (which also makes the floating-point sums
identical whatever order the workers finish in).

Backends:

``local``
    ``concurrent.futures.ProcessPoolExecutor`` with ``workers`` processes (``spawn`` start
    method); ``workers = 1`` runs the chunks in this process.
``ray``
    The same chunk function as Ray tasks (``pip install "frontal3d[ray]"``). Without an address
    a local Ray is started with ``ray.init(num_cpus=workers, include_dashboard=False)`` and shut
    down afterwards; with ``ray_address`` the driver connects to that cluster.
"""

from __future__ import annotations

import math
import multiprocessing
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass
from typing import Any

import numpy as np
from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

from frontal3d.errors import DependencyError, InputDataError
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
#: Execution backends.
BACKENDS = ("local", "ray")


@dataclass(frozen=True)
class Chunk:
    """One chunk of a Monte Carlo study: ``n_runs`` runs seeded by ``seed``."""

    index: int
    first_run: int
    n_runs: int
    seed: np.random.SeedSequence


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
                "vc_scale": None if self.scenario.vc_scale is None else self.scenario.vc_scale.tolist(),
                "vc_scale_range": None
                if self.scenario.vc_scale_range is None
                else list(self.scenario.vc_scale_range),
                "process_noise_std": self.scenario.process_noise_std.tolist(),
                "measurement_noise_std": self.scenario.measurement_noise_std.tolist(),
            },
        )


def plan_chunks(runs: int, seed: int, chunk_size: int) -> list[Chunk]:
    """Cut ``runs`` runs into chunks of at most ``chunk_size`` and give each its seed.

    Parameters
    ----------
    runs : int
        Total number of runs (>= 1).
    seed : int
        Root seed; chunk ``i`` gets ``SeedSequence(seed).spawn(n_chunks)[i]``.
    chunk_size : int
        Runs per chunk (>= 1); the last chunk may be smaller.

    Returns
    -------
    list of Chunk
    """
    if runs < 1:
        raise InputDataError(f"runs: expected >= 1, got {runs}")
    if chunk_size < 1:
        raise InputDataError(f"chunk_size: expected >= 1, got {chunk_size}")
    n_chunks = math.ceil(runs / chunk_size)
    seeds = np.random.SeedSequence(seed).spawn(n_chunks)
    return [
        Chunk(index=i, first_run=i * chunk_size, n_runs=min(chunk_size, runs - i * chunk_size), seed=seeds[i])
        for i in range(n_chunks)
    ]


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
    res = simulate_chunk(
        scenario,
        chunk.n_runs,
        chunk.seed,
        sweep_periods=sweep_periods,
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


class _Direct:
    """A stand-in queue for in-process chunks: ``put`` calls the progress callback at once."""

    def __init__(self, callback: Callable[[int, int], None]) -> None:
        self.callback = callback

    def put(self, item: tuple[int, int]) -> None:
        self.callback(*item)


def _local_results(
    scenario: Scenario,
    chunks: list[Chunk],
    workers: int,
    kwargs: dict[str, Any],
    on_samples: Callable[[int, int], None],
) -> Iterator[ChunkResult]:
    if workers == 1:
        for ch in chunks:
            yield run_chunk(scenario, ch, progress_queue=_Direct(on_samples), **kwargs)
        return
    ctx = multiprocessing.get_context("spawn")
    with (
        ctx.Manager() as manager,
        ProcessPoolExecutor(max_workers=min(workers, len(chunks)), mp_context=ctx) as pool,
    ):
        queue = manager.Queue()
        not_done = {pool.submit(run_chunk, scenario, ch, progress_queue=queue, **kwargs) for ch in chunks}

        def drain() -> None:
            while not queue.empty():
                on_samples(*queue.get_nowait())

        while not_done:
            done, not_done = wait(not_done, timeout=0.25, return_when=FIRST_COMPLETED)
            drain()
            for fut in done:
                yield fut.result()


def _ray_results(
    scenario: Scenario, chunks: list[Chunk], workers: int, address: str | None, kwargs: dict[str, Any]
) -> Iterator[ChunkResult]:
    try:
        import ray
    except ImportError as exc:
        raise DependencyError(
            'the ray backend needs Ray: pip install "frontal3d[ray]" (or use --backend local)'
        ) from exc
    started = False
    if not ray.is_initialized():
        if address:
            ray.init(address=address, log_to_driver=False)
        else:
            ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False)
        started = True
    try:
        task = ray.remote(num_cpus=1)(run_chunk)
        scen_ref = ray.put(scenario)
        pending = [task.remote(scen_ref, ch, **kwargs) for ch in chunks]
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            yield ray.get(done[0])
    finally:
        if started:
            ray.shutdown()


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
        Worker processes (local) or Ray CPUs (ray, without an address).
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
    if backend not in BACKENDS:
        raise InputDataError(f"backend: expected one of {list(BACKENDS)}, got {backend!r}")
    if workers < 1:
        raise InputDataError(f"workers: expected >= 1, got {workers}")
    if ray_address and backend != "ray":
        raise InputDataError(
            f"ray_address {ray_address!r} given, but backend is {backend!r} (use --backend ray)"
        )
    for p in sweep_periods:
        if int(p) != p or p < 1:
            raise InputDataError(f"sweep period: expected a positive integer number of steps, got {p!r}")
    runs = scenario.runs if runs is None else int(runs)
    seed = scenario.seed if seed is None else int(seed)
    if seed < 0:
        raise InputDataError(f"seed: expected a non-negative integer, got {seed}")
    scenario = scenario.replace(runs=runs, seed=seed)
    chunks = plan_chunks(runs, seed, chunk_size)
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
        TextColumn("{task.fields[done]}/{task.fields[n]} chunks of {task.fields[size]} runs"),
        TimeElapsedColumn(),
        console=console or Console(stderr=True),
        disable=not show_progress,
    )
    with progress:
        task = progress.add_task(
            f"{scenario.name} ({backend}, {workers} worker(s))",
            total=len(chunks),
            size=chunk_size,
            done=0,
            n=len(chunks),
        )

        def on_samples(index: int, n: int) -> None:
            samples[index] = min(samples[index] + n, n_steps)
            progress.update(task, completed=sum(samples.values()) / n_steps)

        if backend == "local":
            results = _local_results(scenario, chunks, workers, kwargs, on_samples)
        else:
            results = _ray_results(scenario, chunks, workers, ray_address, kwargs)
        for res in results:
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
        n_chunks=len(chunks),
        workers=workers,
        backend=backend,
        wall_s=time.perf_counter() - t0,
    )
