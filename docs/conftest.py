"""The doctests of docs/api.md run from the repository root and need ../shared/data for the KITTI example."""

from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(autouse=True)
def _from_the_repository_root(monkeypatch, request):
    monkeypatch.chdir(ROOT)
    if not (ROOT / ".." / "shared" / "data" / "kitti_tracking_0000").is_dir():
        pytest.skip("docs/api.md's KITTI example needs ../shared/data/kitti_tracking_0000")


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """The doctests of this folder read ../shared/data: mark them ``data``."""
    for item in items:
        if Path(str(item.fspath)).parent == Path(__file__).parent:
            item.add_marker(pytest.mark.data)
