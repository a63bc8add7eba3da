"""The paper's simulation study (§IV): scenarios, the true system, batched runs, Monte Carlo.

:func:`load_study` reads the scenario file; :func:`run_scenario` runs a (small) scenario with the
four estimators in one batch; :func:`run_montecarlo` spreads a large study over worker processes
or Ray; :mod:`frontal3d.sim.reports` writes ``summary.json``, plots and ``claims.md``.

The synthetic drive of the demo: :func:`default_scenario` and :func:`simulate_drive` (exact truth),
:class:`SceneRenderer` (OpenCV frames); :func:`frontal3d.sim.demo.run_demo` runs it through the
framework (not imported here, to keep Monte Carlo workers light).
"""

from frontal3d.sim.drive import default_scenario, simulate_drive
from frontal3d.sim.montecarlo import MonteCarloResult, run_montecarlo
from frontal3d.sim.render import SceneRenderer
from frontal3d.sim.scenario import Scenario, Study, load_study
from frontal3d.sim.study import FILTER_NAMES, BatchResult, RunningStats, run_scenario, simulate_batch
from frontal3d.sim.summary import summarize, validate_summary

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
