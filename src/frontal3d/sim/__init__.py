"""The paper's simulation study (§IV): scenarios, the true system, batched runs, Monte Carlo.

:func:`load_study` reads the scenario file; :func:`run_scenario` runs a (small) scenario with the
four estimators in one batch; :func:`run_montecarlo` spreads a large study over worker processes
or Ray; :mod:`frontal3d.sim.reports` writes ``summary.json``, plots and ``claims.md``.

The synthetic drive of the demo: :func:`default_scenario` (and the queue drive,
:func:`frontal3d.sim.queue_scenario.queue_scenario`) and :func:`simulate_drive` (exact truth),
:class:`SceneRenderer` (OpenCV frames), :mod:`frontal3d.sim.visibility_class` (what of each vehicle
the camera sees: clear, hidden bottom, truncated); :func:`frontal3d.eval.demo.run_demo` runs it through the
framework (not imported here, and the drive and renderer only on first use, to keep Monte Carlo
workers light).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from frontal3d.sim.montecarlo import MonteCarloResult, run_montecarlo
from frontal3d.sim.scenario import Scenario, Study, load_study
from frontal3d.sim.study import FILTER_NAMES, BatchResult, RunningStats, run_scenario, simulate_batch
from frontal3d.sim.summary import summarize, validate_summary

if TYPE_CHECKING:
    from frontal3d.sim.drive import simulate_drive
    from frontal3d.sim.drive_scenario import default_scenario
    from frontal3d.sim.render import SceneRenderer

#: Exports loaded on first use: the drive and the renderer pull in ego-motion (SciPy, pandas) and
#: OpenCV, ~0.7 s and ~100 MB that every Monte Carlo worker would otherwise pay at start-up.
_LAZY = {"default_scenario": "drive_scenario", "simulate_drive": "drive", "SceneRenderer": "render"}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(f"frontal3d.sim.{_LAZY[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

__all__ = [
    "FILTER_NAMES",
    "Scenario",
    "Study",
    "load_study",
    "simulate_batch",
    "run_scenario",
    "BatchResult",
    "RunningStats",
    "run_montecarlo",
    "MonteCarloResult",
    "summarize",
    "validate_summary",
    "default_scenario",
    "simulate_drive",
    "SceneRenderer",
]
