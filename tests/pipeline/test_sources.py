"""open_source over image folders, videos and KITTI sequences, with camera and calibration files."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest
from pipeline_helpers import _image_folder

from frontal3d.camera import CameraIntrinsics
from frontal3d.errors import CalibrationError, InputDataError
from frontal3d.io.camera_file import load_camera_file
from frontal3d.pipeline import make_bank, open_source


def test_open_source_needs_calib_for_images_and_video(tmp_path):
    d = _image_folder(tmp_path)
    with pytest.raises(CalibrationError, match="--calib"):
        open_source(d)
    cal = tmp_path / "cam.json"
    cal.write_text(json.dumps({"fx": 50.0, "fy": 50.0, "cx": 32.0, "cy": 24.0}))
    with pytest.raises(InputDataError, match="--fps"):
        open_source(d, calib=cal)
    src = open_source(d, calib=cal, fps=5.0)
    assert src.kind == "images" and src.n_frames == 3 and src.dt_s == pytest.approx(0.2)
    assert src.intrinsics.width_px == 64 and src.intrinsics.height_px == 48
    assert [f.index for f in src.frames(max_frames=2)] == [0, 1]
    cal.write_text(json.dumps({"fx": 50.0, "fy": 50.0, "cx": 32.0, "cy": 24.0, "width_px": 128}))
    with pytest.raises(CalibrationError, match="width_px = 128"):
        open_source(d, calib=cal, fps=5.0)
    with pytest.raises(InputDataError, match="source not found"):
        open_source(tmp_path / "nothing")


@pytest.mark.parametrize(
    ("content", "match"),
    [("{", "not valid JSON"), ('{"fx": 1, "fy": 1}', "missing intrinsics"),
     ('{"fx": "a", "fy": 1, "cx": 1, "cy": 1}', "fx: expected a number"), ("[1]", "JSON object")],
)
def test_camera_file_errors(tmp_path, content, match):
    p = tmp_path / "c.json"
    p.write_text(content)
    with pytest.raises(CalibrationError, match=match):
        load_camera_file(p)


def test_camera_file_accepts_K(tmp_path):
    p = tmp_path / "c.json"
    p.write_text(json.dumps({"K": [[700, 0, 600], [0, 710, 180], [0, 0, 1]], "camera_height_m": 1.4}))
    c = load_camera_file(p)
    assert (c.fx_px, c.fy_px, c.cx_px, c.cy_px, c.camera_height_m) == (700, 710, 600, 180, 1.4)


def _calibration_file(tmp_path: Path, intr: CameraIntrinsics, *, fitted: bool = True) -> Path:
    from frontal3d.io.camera_file import Calibration, save_calibration
    from frontal3d.models.observation import DoubleExponential

    de = DoubleExponential(a1=120.0, b1=0.12, a2=60.0, b2=0.01, c0=30.0) if fitted else None
    cal = Calibration(intrinsics=intr, camera_height_m=1.4, pitch_rad=-0.01, double_exponential=de,
                      depth_range_m=(5.0, 40.0), source="test")  # fmt: skip
    return save_calibration(cal, tmp_path / "calib.json")


def test_open_source_reads_a_calibration_file_and_its_vertical_models(tmp_path):
    from frontal3d.models.observation import DoubleExponential, GroundPlane

    d = _image_folder(tmp_path)
    intr = CameraIntrinsics(fx=50.0, fy=51.0, cx=32.0, cy=24.0, width_px=64, height_px=48)
    cal = _calibration_file(tmp_path, intr)
    src = open_source(d, calib=cal, fps=5.0)
    assert src.intrinsics == intr and src.camera_file is not None and src.camera_file.kind == "calibration"
    assert (src.camera_height_m, src.pitch_rad) == (1.4, -0.01)
    gp = src.vertical_model()
    assert isinstance(gp, GroundPlane) and (gp.camera_height_m, gp.pitch_rad, gp.fy_px) == (1.4, -0.01, 51.0)
    assert isinstance(src.vertical_model("fitted"), DoubleExponential)
    assert src.vertical_model(camera_height_m=1.4) == gp
    with pytest.raises(CalibrationError, match="--camera-height 1.6 m disagrees with the calibration's 1.4"):
        src.vertical_model(camera_height_m=1.6)
    with pytest.raises(InputDataError, match="vertical: expected"):
        src.vertical_model("spline")  # type: ignore[arg-type]
    b = make_bank(src.intrinsics, dt_s=0.2, vertical=src.vertical_model("fitted"))
    assert isinstance(b.model.vertical, DoubleExponential)
    c = load_camera_file(cal)
    assert (c.fx_px, c.fy_px, c.cx_px, c.cy_px, c.width_px, c.height_px, c.camera_height_m, c.pitch_rad) == (
        50.0, 51.0, 32.0, 24.0, 64, 48, 1.4, -0.01)
    wrong = _calibration_file(tmp_path, CameraIntrinsics(fx=50.0, fy=51.0, cx=32.0, cy=24.0, width_px=128,
                                                         height_px=96))  # fmt: skip
    with pytest.raises(CalibrationError, match="width_px = 128 but the frames are 64x48 px"):
        open_source(d, calib=wrong, fps=5.0)
    # a plain intrinsics file: the level (or its pitched) ground plane; no fitted model
    plain = tmp_path / "cam.json"
    plain.write_text(json.dumps({"fx": 50.0, "fy": 50.0, "cx": 32.0, "cy": 24.0, "camera_height_m": 1.2}))
    src = open_source(d, calib=plain, fps=5.0)
    assert src.vertical_model().pitch_rad == 0.0 and src.vertical_model().camera_height_m == 1.2
    assert src.vertical_model(camera_height_m=1.7).camera_height_m == 1.7  # overrides a plain file's
    with pytest.raises(CalibrationError, match="plain intrinsics file"):
        src.vertical_model("fitted")


def test_open_source_on_kitti_takes_a_calibration_for_its_own_camera(kitti_dir, tmp_path):
    from frontal3d.io.kitti import KittiSequence

    seq = KittiSequence.open(kitti_dir, camera=3)
    src = open_source(kitti_dir, calib=_calibration_file(tmp_path, seq.intrinsics))
    assert src.intrinsics == seq.intrinsics and src.camera_height_m == 1.4
    assert src.vertical_model().pitch_rad == -0.01
    i = seq.intrinsics
    other = CameraIntrinsics(fx=i.fx, fy=i.fy, cx=i.cx + 2.0, cy=i.cy, width_px=i.width_px,
                             height_px=i.height_px)  # e.g. another camera of the rig  # fmt: skip
    with pytest.raises(CalibrationError, match="another camera or image scale"):
        open_source(kitti_dir, calib=_calibration_file(tmp_path, other))
    with pytest.raises(CalibrationError, match="needs --calib"):
        open_source(kitti_dir).vertical_model("fitted")


def test_open_source_on_a_video(tmp_path):
    vid = tmp_path / "v.mp4"
    w = cv2.VideoWriter(str(vid), cv2.VideoWriter_fourcc(*"mp4v"), 25.0, (64, 48))
    for k in range(4):
        w.write(np.full((48, 64, 3), 30 * k, np.uint8))
    w.release()
    cal = tmp_path / "cam.json"
    cal.write_text(json.dumps({"fx": 50.0, "fy": 50.0, "cx": 32.0, "cy": 24.0, "camera_height_m": 1.3}))
    src = open_source(vid, calib=cal)
    assert src.kind == "video" and src.dt_s == pytest.approx(0.04) and src.camera_height_m == 1.3
    assert src.n_frames == 4 and (src.intrinsics.width_px, src.intrinsics.height_px) == (64, 48)
    frames = list(src.frames())
    assert [f.index for f in frames] == [0, 1, 2, 3] and frames[3].t_s == pytest.approx(0.12)
    # --fps re-times the frames: k / fps
    slow = open_source(vid, calib=cal, fps=10.0)
    assert slow.dt_s == pytest.approx(0.1) and list(slow.frames())[3].t_s == pytest.approx(0.3)
    with pytest.raises(CalibrationError, match="video"):
        open_source(vid)
    with pytest.raises(InputDataError, match="fps"):
        open_source(vid, calib=cal, fps=-1.0)


def test_open_source_on_an_empty_folder(tmp_path):
    cal = tmp_path / "cam.json"
    cal.write_text(json.dumps({"fx": 50.0, "fy": 50.0, "cx": 32.0, "cy": 24.0}))
    (tmp_path / "empty").mkdir()
    with pytest.raises(InputDataError, match="no images"):
        open_source(tmp_path / "empty", calib=cal, fps=10)


def test_open_source_mounting_from_options_file_or_defaults_and_where_from(tmp_path):
    import math

    from frontal3d.io.camera_file import camera_from_values
    from frontal3d.pipeline.runinfo import describe_setup

    d = _image_folder(tmp_path)
    plain = tmp_path / "cam.json"
    plain.write_text(json.dumps({"fx": 50.0, "fy": 50.0, "cx": 32.0, "cy": 24.0, "camera_height_m": 1.2}))
    src = open_source(d, calib=plain, fps=5.0)
    assert (src.camera_height_m, src.camera_height_source, src.pitch_rad, src.pitch_source) == (
        1.2, "cam.json", None, "default")
    src = open_source(d, calib=plain, fps=5.0, camera_height_m=1.5, pitch_rad=0.01)
    gp = src.vertical_model()
    assert (gp.camera_height_m, gp.pitch_rad) == (1.5, 0.01)
    setup = describe_setup(src, gp)
    assert setup["camera_height_m"] == {"value": 1.5, "source": "--camera-height-m"}
    assert setup["pitch"]["deg"] == pytest.approx(math.degrees(0.01))
    assert "--pitch-deg" in setup["pitch"]["source"]
    assert setup["intrinsics"]["source"] == "intrinsics JSON cam.json" and setup["distortion"] is None
    assert setup["frame_times"] == {"source": "5 fps (frame k at k / fps)", "dt_s": 0.2}
    bare = open_source(d, calib=camera_from_values(fx=50.0), fps=5.0)
    s = describe_setup(bare, bare.vertical_model())
    assert s["camera_height_m"]["source"].startswith("default: KITTI's 1.65 m")
    assert s["pitch"]["source"].startswith("default: level")
    cal = _calibration_file(tmp_path, CameraIntrinsics(fx=50.0, fy=51.0, cx=32.0, cy=24.0, width_px=64,
                                                       height_px=48))  # fmt: skip
    with pytest.raises(CalibrationError, match="--pitch-deg 1 deg disagrees with the calibration's -0.57"):
        open_source(d, calib=cal, fps=5.0, pitch_rad=math.radians(1.0))
    with pytest.raises(CalibrationError, match="--camera-height-m 1.6 m disagrees with the calibration"):
        open_source(d, calib=cal, fps=5.0, camera_height_m=1.6)
    with pytest.raises(InputDataError, match="--pitch-deg: expected"):
        open_source(d, calib=plain, fps=5.0, pitch_rad=0.6)


def test_open_source_kitti_calib_camera_from_the_folder_name(kitti_dir, tmp_path):
    from frontal3d.io.camera_file import camera_from_values
    from frontal3d.io.kitti import KittiSequence

    seq = KittiSequence.open(kitti_dir, camera=3)
    src = open_source(kitti_dir / "image_03", calib=kitti_dir / "calib" / "0000.txt", fps=10.0)
    assert src.camera == 3 and src.intrinsics == seq.intrinsics
    assert src.intrinsics_source == "KITTI tracking calib 0000.txt, P3, scaled 1/2"
    d = _image_folder(tmp_path)  # no camera in its name
    with pytest.raises(CalibrationError, match="pass --camera N"):
        open_source(d, calib=kitti_dir / "calib" / "0000.txt", fps=5.0)
    with pytest.raises(InputDataError, match="a KITTI folder's intrinsics come from its calib/"):
        open_source(kitti_dir, calib=camera_from_values(fx=700.0))
    src = open_source(kitti_dir, calib=kitti_dir / "calib" / "0000.txt")  # its own calib, its camera
    assert src.intrinsics == seq.intrinsics and src.camera_file.camera == 3


def test_open_source_on_an_odd_sized_video_accepts_opencvs_even_crop(tmp_path, caplog):
    import logging

    vid = tmp_path / "odd.mp4"
    w = cv2.VideoWriter(str(vid), cv2.VideoWriter_fourcc(*"mp4v"), 10.0, (621, 187))
    for k in range(3):
        w.write(np.full((187, 621, 3), 40 * k, np.uint8))
    w.release()
    cal = tmp_path / "cam.json"
    cal.write_text(json.dumps({"fx": 360.77, "fy": 360.77, "cx": 304.78, "cy": 86.43, "width_px": 621,
                               "height_px": 187}))  # fmt: skip
    with caplog.at_level(logging.WARNING, logger="frontal3d"):
        src = open_source(vid, calib=cal)
    size = (src.intrinsics.width_px, src.intrinsics.height_px)
    if size == (621, 187):
        pytest.skip("this OpenCV build decodes the odd size as it is")
    assert size == (620, 186) and src.intrinsics.fx == 360.77 and src.intrinsics.cx == 304.78
    assert "the frames are 620x186 px, the file says 621x187 px: accepted as a crop" in caplog.text
    assert src.timing == "the container's frame times (10 fps nominal)"
