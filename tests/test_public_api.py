"""The curated public API of frontal3d.filters and frontal3d.models resolves to the module objects."""

from __future__ import annotations

import importlib

import pytest

import frontal3d.filters
import frontal3d.models


@pytest.mark.parametrize("package", [frontal3d.filters, frontal3d.models])
def test_every_exported_name_is_the_defining_modules_object(package):
    assert len(set(package.__all__)) == len(package.__all__)
    for name in package.__all__:
        obj = getattr(package, name)
        home = getattr(obj, "__module__", None)
        if home is not None and home.startswith(package.__name__ + "."):
            assert getattr(importlib.import_module(home), name) is obj
            assert name in importlib.import_module(home).__all__


def test_filters_export_every_filter():
    expected = {"sdre_step", "SDREFilter", "switched_sdre_step", "SwitchedSDREFilter", "ekf_step",
                "ExtendedKalmanFilter", "FilterStep", "uio_step", "UnknownInputObserver"}
    assert expected <= set(frontal3d.filters.__all__)


def test_top_level_api_is_curated_and_lazy():
    import subprocess
    import sys

    import frontal3d as f3d

    assert f3d.__version__ and f3d.__version__ != "0+unknown"
    assert set(f3d.__all__) == {"__version__", *f3d._EXPORTS}
    for name in f3d._EXPORTS:
        obj = getattr(f3d, name)
        assert getattr(importlib.import_module(f3d._EXPORTS[name]), name) is obj
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        f3d.nope  # noqa: B018
    # importing the package loads none of the heavy layers (the command line stays fast)
    heavy = "('frontal3d.pipeline', 'cv2')"
    code = f"import sys, frontal3d; print(any(m.startswith({heavy}) for m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "False"
