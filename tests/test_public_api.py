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
