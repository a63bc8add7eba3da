"""resolve_ego: the ego-motion of an opened source and the note explaining the choice."""

from __future__ import annotations

import json

import numpy as np
import pytest
from pipeline_helpers import _image_folder

from frontal3d.errors import InputDataError
from frontal3d.pipeline import open_source, resolve_ego


def test_resolve_ego(tmp_path):
    d = _image_folder(tmp_path)
    cal = tmp_path / "cam.json"
    cal.write_text(json.dumps({"fx": 50.0, "fy": 50.0, "cx": 32.0, "cy": 24.0, "fps": 10}))
    src = open_source(d, calib=cal)
    ego, note = resolve_ego(src, no_ego=True)
    assert ego.source == "none" and "relative motion" in note
    ego, note = resolve_ego(src)
    assert ego.source == "none" and "no ego-motion given" in note
    with pytest.raises(InputDataError, match="at most one"):
        resolve_ego(src, no_ego=True, twist_csv=tmp_path / "x.csv")
    poses = tmp_path / "poses.txt"
    rows = [[1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0.5 * k] for k in range(3)]
    poses.write_text("\n".join(" ".join(map(str, r)) for r in rows))
    ego, note = resolve_ego(src, kitti_poses=poses)
    np.testing.assert_allclose(ego.at(0.05)[0], [0.0, 0.0, 5.0])
    assert note is None


def test_resolve_ego_kitti_defaults_to_its_poses(kitti_dir):
    src = open_source(kitti_dir)
    assert src.kind == "kitti" and src.dt_s == pytest.approx(0.1036, abs=0.002)
    ego, note = resolve_ego(src)
    assert ego.source.startswith("poses:") and note is None
