"""Shared fixtures, the hypothesis profiles and the data marker. Keep this file small: one fixture
per shared resource."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from hypothesis import is_hypothesis_test, settings

#: ../shared/data relative to the repository root (read-only KITTI test data, never copied here).
SHARED_DATA_DIR = (Path(__file__).parents[1] / ".." / "shared" / "data").resolve()

#: Fixtures that read SHARED_DATA_DIR; every test using one (directly or through another fixture)
#: is marked ``data`` at collection, so ``-m "not data"`` runs without the shared folder.
DATA_FIXTURES = frozenset({"kitti_dir"})

# Hypothesis profiles (loaded here, before any test module builds its @settings, which inherit
# from the loaded profile):
# - "ci", the default: derandomized (the examples are a function of the test, so every run tries
#   the same ones and a failure reproduces), no deadline (a shared 2-core machine), and a failing
#   example printed with its reproduction blob;
# - "fuzz": random examples on every run, for the long fuzz sessions of tests/fuzz; loaded by
#   HYPOTHESIS_PROFILE=fuzz, or whenever FRONTAL3D_FUZZ_EXAMPLES is set (tests/fuzz/fuzzlib.py).
# HYPOTHESIS_PROFILE=<name> loads any registered profile and wins over FRONTAL3D_FUZZ_EXAMPLES.
settings.register_profile("ci", derandomize=True, deadline=None, print_blob=True)
settings.register_profile("fuzz", derandomize=False, deadline=None, print_blob=True)
settings.load_profile(
    os.environ.get("HYPOTHESIS_PROFILE") or ("fuzz" if os.environ.get("FRONTAL3D_FUZZ_EXAMPLES") else "ci")
)


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Mark ``data`` the tests that need ../shared/data; refuse a test that overrides derandomize."""
    for item in items:
        if DATA_FIXTURES.intersection(getattr(item, "fixturenames", ())):
            item.add_marker(pytest.mark.data)
        fn = getattr(item, "obj", None)
        if fn is not None and is_hypothesis_test(fn):
            own = getattr(fn, "_hypothesis_internal_use_settings", settings.default)
            if own.derandomize != settings.default.derandomize:
                raise pytest.UsageError(
                    f"{item.nodeid}: its @settings sets derandomize={own.derandomize}, the loaded "
                    f"hypothesis profile {settings.get_current_profile_name()!r} "
                    f"derandomize={settings.default.derandomize}; leave derandomize to the profile"
                )


@pytest.fixture(scope="session")
def kitti_dir() -> Path:
    """The KITTI tracking sequence 0000 folder, or skip when the shared data is absent."""
    seq = SHARED_DATA_DIR / "kitti_tracking_0000"
    if not seq.is_dir():
        pytest.skip(f"KITTI test data not found at {seq}")
    return seq
