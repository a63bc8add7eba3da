"""Fixtures of the simulation-study tests: the packaged study and short scenarios."""

from __future__ import annotations

import numpy as np
import pytest

from frontal3d.sim.scenario import Study, load_study


@pytest.fixture(scope="session")
def study() -> Study:
    """The study file shipped with the package."""
    return load_study()


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20240401)
