"""Tests of parallel.py: every item once, its own result or exception, the same on every backend."""

from __future__ import annotations

import importlib.util
import math
import sys

import pytest

from frontal3d.errors import DependencyError, InputDataError
from frontal3d.parallel import parallel_map

HAS_RAY = importlib.util.find_spec("ray") is not None
NO_RAY = 'ray is not installed (pip install "frontal3d[ray]"); the local backend is tested without it'


def _collect(**kwargs):
    return dict(parallel_map(math.sqrt, [4.0, -1.0, 9.0, 16.0], return_exceptions=True, **kwargs))


def _check(out):
    assert sorted(out) == [0, 1, 2, 3]  # each item once, by its index
    assert out[0] == 2.0 and out[2] == 3.0 and out[3] == 4.0
    assert isinstance(out[1], ValueError) and "math domain error" in str(out[1])


def test_in_process_map_gives_each_result_and_the_failing_items_exception():
    _check(_collect(workers=1))


def test_two_worker_processes_give_the_same(tmp_path):
    _check(_collect(workers=2))


def test_an_exception_is_raised_without_return_exceptions():
    with pytest.raises(ValueError, match="math domain"):
        list(parallel_map(math.sqrt, [1.0, -1.0]))


def test_progress_reaches_the_caller_in_process():
    seen = []
    out = dict(parallel_map(_with_progress, [1, 2, 3], on_progress=seen.append))
    assert out == {0: 2, 1: 4, 2: 6} and sorted(seen) == [1, 2, 3]


def _with_progress(x, progress_queue=None):
    progress_queue.put(x)
    return 2 * x


def test_no_items_yield_nothing():
    assert list(parallel_map(math.sqrt, [], workers=3)) == []


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"backend": "dask"}, "backend: expected one of"),
    ({"workers": 0}, "workers: expected an integer >= 1, got 0"),
    ({"workers": 1.5}, "workers"),
    ({"ray_address": "auto"}, "backend is 'local'"),
])  # fmt: skip
def test_bad_options_are_refused_before_anything_runs(kwargs, match):
    with pytest.raises(InputDataError, match=match):
        list(parallel_map(math.sqrt, [1.0], **kwargs))


def test_ray_backend_without_ray_says_how_to_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray -> ImportError
    with pytest.raises(DependencyError, match=r"frontal3d\[ray\]"):
        list(parallel_map(math.sqrt, [1.0], backend="ray"))


@pytest.mark.slow  # a local Ray starts (~10-30 s)
@pytest.mark.skipif(not HAS_RAY, reason=NO_RAY)
def test_ray_backend_gives_the_same_and_the_tasks_own_exception():
    _check(_collect(workers=2, backend="ray"))
