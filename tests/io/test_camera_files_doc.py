"""docs/camera_files.md: every example camera file on the page is read, and gives what the page says."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from frontal3d.io.camera_file import load_camera_file

DOC = Path(__file__).parents[2] / "docs" / "camera_files.md"
_EXAMPLE = re.compile(r"<!-- example: (\S+)((?: \w+=\S+)*) -->\n```\w*\n(.*?)```", re.DOTALL)
EXAMPLES = [(m.group(1), dict(kv.split("=") for kv in m.group(2).split()), m.group(3))
            for m in _EXAMPLE.finditer(DOC.read_text())]  # fmt: skip


KINDS = {"calib.json": "calibration", "cam.json": "intrinsics", "k.json": "intrinsics",
         "0000.txt": "kitti_tracking", "calib_cam_to_cam.txt": "kitti_raw", "camera.yaml": "opencv",
         "camera.xml": "opencv", "ost.yaml": "ros", "camera_info.yaml": "ros"}  # fmt: skip


def test_the_page_has_an_example_of_every_format():
    assert [e[0] for e in EXAMPLES] == list(KINDS)
    formats = {"calibration", "intrinsics", "kitti_tracking", "kitti_raw", "opencv", "ros"}
    assert set(KINDS.values()) == formats  # every file format of load_camera_file


def _load(tmp: Path, name: str, opts: dict, text: str):
    p = tmp / name
    p.write_text(text)
    cam = load_camera_file(p, camera=int(opts["camera"]) if "camera" in opts else None)
    w, h = (int(v) for v in opts["size"].split("x"))
    return cam, cam.resolve(w, h)


@pytest.mark.parametrize(("name", "opts", "text"), EXAMPLES, ids=[e[0] for e in EXAMPLES])
def test_every_example_is_read(tmp_path, name, opts, text):
    cam, r = _load(tmp_path, name, opts, text)
    assert r.notes == ()  # the examples are plausible for their size
    kind = KINDS[name]
    assert cam.kind == kind
    if kind.startswith("kitti"):  # the page's rule: 621x187 is 1/2 of 1242x375
        assert r.intrinsics.fx == pytest.approx(721.5377 / 2) and r.description.endswith("scaled 1/2")
    if name in ("cam.json", "camera.yaml", "camera.xml"):
        assert r.intrinsics.distortion is not None and r.intrinsics.distortion.coefficients[0] == -0.28
    if name == "camera_info.yaml":
        assert r.intrinsics.distortion.model == "fisheye"
