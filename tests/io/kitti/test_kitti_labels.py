"""KITTI tracking labels (frontal3d.io.kitti.labels)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from frontal3d.errors import InputDataError
from frontal3d.io.kitti import LABEL_COLUMNS, read_labels, select_labels


def test_labels_parse(labels: pd.DataFrame) -> None:
    assert list(labels.columns) == list(LABEL_COLUMNS)
    assert len(labels) == 1089
    assert labels["frame"].dtype == np.int64 and labels["track_id"].dtype == np.int64
    assert labels["frame"].min() == 0 and labels["frame"].max() == 153
    first = labels[(labels.frame == 0) & (labels.track_id == 0)].iloc[0]
    assert first["type"] == "Van"
    assert first["z"] == pytest.approx(13.410495)
    assert first["rotation_y"] == pytest.approx(-2.115488)
    dontcare = labels[labels["type"] == "DontCare"]
    assert len(dontcare) == 378 and (dontcare["track_id"] == -1).all()


def test_select_labels(labels: pd.DataFrame) -> None:
    veh = select_labels(labels)
    assert set(veh["type"]) == {"Car", "Van"}
    assert veh["track_id"].nunique() == 12
    assert len(veh) == 243 + 292
    assert len(select_labels(labels, classes=None)) == 1089 - 378
    with_dc = select_labels(labels, classes=("Car",), include_dontcare=True)
    assert len(with_dc) == 243 + 378
    assert select_labels(labels, frames=[0])["track_id"].tolist() == [0]
    assert len(labels) == 1089  # not modified


def test_labels_errors(tmp_path: Path) -> None:
    f = tmp_path / "lab.txt"
    with pytest.raises(InputDataError, match=str(f)):
        read_labels(f)
    f.write_text("0 1 Car 0 0 -1 1 2 3 4 1.5 1.6 3.9 1 1.6 10\n")
    with pytest.raises(InputDataError, match=r":1: expected 17 fields .* got 16"):
        read_labels(f)
    f.write_text("0 x Car 0 0 -1 1 2 3 4 1.5 1.6 3.9 1 1.6 10 0\n")
    with pytest.raises(InputDataError, match=r"field 'track_id': expected an integer, got 'x'"):
        read_labels(f)
    f.write_text("\n")
    empty = read_labels(f)
    assert empty.empty and list(empty.columns) == list(LABEL_COLUMNS)

