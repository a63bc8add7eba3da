"""Run one function over many items on worker processes or Ray tasks: the backends of the package.

The Monte Carlo study (one item per chunk of runs) and the commands over many drives (one item per
drive) use :func:`parallel_map`. It yields ``(index, result)`` pairs in the order the items finish;
a caller that needs a fixed order (the Monte Carlo folds its sums in chunk order) restores it with
the index.

Backends (:data:`BACKENDS`):

``local``
    ``concurrent.futures.ProcessPoolExecutor`` with ``min(workers, len(items))`` processes
    (``spawn`` start method: no state of the parent is inherited); ``workers = 1`` runs the items
    in this process, one after the other.
``ray``
    Each item is one Ray task of one CPU (``pip install "frontal3d[ray]"``). Without an address a
    local Ray is started with ``ray.init(num_cpus=workers, include_dashboard=False)`` and shut down
    afterwards; with ``ray_address`` the driver connects to that cluster (whose nodes must see the
    same files: the drives' paths are passed as they are).

This module imports only the standard library (Ray on use): a spawned worker pays nothing for it.
"""

from __future__ import annotations

import contextlib
import multiprocessing
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from typing import Any, TypeVar

from frontal3d.errors import DependencyError, InputDataError

__all__ = ["BACKENDS", "check_backend", "parallel_map"]

#: Execution backends.
BACKENDS = ("local", "ray")

T = TypeVar("T")
R = TypeVar("R")


def check_backend(backend: str, workers: int, ray_address: str | None = None) -> None:
    """Refuse an unknown backend, fewer than one worker or an address without Ray.

    Raises
    ------
    InputDataError
        Naming the bad value and what is expected.
    """
    if backend not in BACKENDS:
        raise InputDataError(f"backend: expected one of {list(BACKENDS)}, got {backend!r}")
    if isinstance(workers, bool) or int(workers) != workers or workers < 1:
        raise InputDataError(f"workers: expected an integer >= 1, got {workers!r}")
    if ray_address and backend != "ray":
        raise InputDataError(
            f"ray_address {ray_address!r} given, but backend is {backend!r} (use --backend ray)"
        )


class _Direct:
    """A stand-in queue for items run in this process: ``put`` calls the progress callback at once."""

    def __init__(self, callback: Callable[[Any], None]) -> None:
        self.callback = callback

    def put(self, item: Any) -> None:
        self.callback(item)


def _call(fn: Callable[..., R], item: Any, progress_queue: Any | None) -> R:
    return fn(item) if progress_queue is None else fn(item, progress_queue=progress_queue)


def _outcome(get: Callable[[], R], return_exceptions: bool) -> R | BaseException:
    if not return_exceptions:
        return get()
    try:
        return get()
    except Exception as exc:  # handed to the caller, which reports it for that item
        return exc


def parallel_map(
    fn: Callable[..., R],
    items: Sequence[T],
    *,
    workers: int = 1,
    backend: str = "local",
    ray_address: str | None = None,
    on_progress: Callable[[Any], None] | None = None,
    return_exceptions: bool = False,
) -> Iterator[tuple[int, R | BaseException]]:
    """Call ``fn(item)`` for every item on ``workers`` processes or Ray tasks.

    Parameters
    ----------
    fn : callable
        A module-level function (it is pickled for the workers), ``fn(item) -> result``; with
        ``on_progress`` it is called as ``fn(item, progress_queue=q)`` and may ``q.put(x)``.
    items : sequence
        The work; each item and each result must be picklable.
    workers : int, default 1
        Processes (local) or the CPUs of the local Ray (ray without an address).
    backend : {"local", "ray"}, default "local"
    ray_address : str, optional
        Address of a running Ray cluster (ray backend only).
    on_progress : callable, optional
        Called in this process with each ``x`` a running item puts (local backend; Ray tasks get
        no queue: they are called as ``fn(item)``).
    return_exceptions : bool, default False
        Yield an item's exception as its result instead of raising it (the other items go on).
        A local worker process that dies (e.g. killed) breaks the pool: every item not finished
        by then gives ``concurrent.futures.process.BrokenProcessPool``.

    Yields
    ------
    (int, object)
        The index of the item in ``items`` and its result, in the order the items finish.

    Raises
    ------
    InputDataError
        On a bad backend, worker count or address (before anything runs).
    DependencyError
        When the ray backend is asked for and Ray is not installed.
    """
    check_backend(backend, workers, ray_address)
    if not items:
        return
    if backend == "ray":
        yield from _ray_map(fn, items, workers, ray_address, return_exceptions)
    else:
        yield from _local_map(fn, items, workers, on_progress, return_exceptions)


def _local_map(
    fn: Callable[..., R],
    items: Sequence[T],
    workers: int,
    on_progress: Callable[[Any], None] | None,
    return_exceptions: bool,
) -> Iterator[tuple[int, R | BaseException]]:
    if workers == 1 or len(items) == 1:
        queue = None if on_progress is None else _Direct(on_progress)
        for i, item in enumerate(items):
            yield i, _outcome(lambda item=item: _call(fn, item, queue), return_exceptions)
        return
    ctx = multiprocessing.get_context("spawn")
    # the progress queue's manager is one more process: started only when progress is wanted
    manager = ctx.Manager() if on_progress is not None else contextlib.nullcontext()
    with manager, ProcessPoolExecutor(max_workers=min(workers, len(items)), mp_context=ctx) as pool:
        queue = None if on_progress is None else manager.Queue()  # type: ignore[union-attr]
        futures = {pool.submit(_call, fn, item, queue): i for i, item in enumerate(items)}
        not_done = set(futures)

        def drain() -> None:
            while queue is not None and on_progress is not None and not queue.empty():
                on_progress(queue.get_nowait())

        try:
            while not_done:
                done, not_done = wait(not_done, timeout=0.25, return_when=FIRST_COMPLETED)
                drain()
                for fut in sorted(done, key=futures.__getitem__):
                    yield futures[fut], _outcome(fut.result, return_exceptions)
        finally:
            for fut in not_done:  # a consumer that stops early (or Ctrl-C): start nothing more
                fut.cancel()


def _ray_map(
    fn: Callable[..., R],
    items: Sequence[T],
    workers: int,
    address: str | None,
    return_exceptions: bool,
) -> Iterator[tuple[int, R | BaseException]]:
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
        task = ray.remote(num_cpus=1)(_apply)
        fn_ref = ray.put(fn)  # once, not once per task (a partial may hold a scenario)
        refs = {task.remote(fn_ref, item): i for i, item in enumerate(items)}
        pending = list(refs)
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            ref = done[0]
            yield refs[ref], _outcome(lambda ref=ref: _ray_get(ray, ref), return_exceptions)
    finally:
        if started:
            ray.shutdown()


def _apply(fn: Callable[[T], R], item: T) -> R:
    """The Ray task: ``fn(item)`` (``fn`` may be any picklable callable, e.g. a ``functools.partial``)."""
    return fn(item)


def _ray_get(ray: Any, ref: Any) -> Any:
    """``ray.get(ref)``, with a task's own exception raised as itself (not as Ray's wrapper)."""
    try:
        return ray.get(ref)
    except ray.exceptions.RayTaskError as exc:
        cause = exc.as_instanceof_cause()
        raise cause from None
