"""A small soak (bench/soak.py, 2000 frames, 50 cars coming and going): no leaked tracks or threads.

Timing and memory are the program's to report (``python bench/soak.py``), not asserted here.
"""

from __future__ import annotations

import importlib.util
import sys
import threading
from pathlib import Path

import pytest

SOAK = Path(__file__).resolve().parents[2] / "bench" / "soak.py"


@pytest.fixture(scope="module")
def soak_module():  # noqa: ANN201
    spec = importlib.util.spec_from_file_location("frontal3d_bench_soak", SOAK)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # dataclasses resolve annotations through sys.modules
    spec.loader.exec_module(mod)
    yield mod
    del sys.modules[spec.name]


@pytest.mark.slow  # about 6 s
def test_small_soak_leaks_no_tracks_and_no_threads(soak_module):
    before = {t.ident for t in threading.enumerate()}
    doc = soak_module.soak(frames=2000, objects=50, seed=11, csv=True)
    assert doc["checks"] == {k: True for k in doc["checks"]}, doc["checks"]
    assert doc["live_tracks_end"] == doc["live_objects_end"] > 0
    assert doc["objects_born"] > 200 and doc["objects_died"] > 150  # the births and deaths happened
    assert doc["n_rows"] == doc["n_object_steps"]  # every observed car got a finite estimate
    assert doc["bank_ended"] == 0
    assert {t.ident for t in threading.enumerate()} == before
