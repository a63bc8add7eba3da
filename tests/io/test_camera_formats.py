"""Every camera-file format `--calib` reads, round trip; the plausibility checks; command-line values."""

from __future__ import annotations

import json
import logging
from pathlib import Path

import cv2
import numpy as np
import pytest

from frontal3d.camera import CameraIntrinsics, Distortion
from frontal3d.errors import CalibrationError
from frontal3d.io.camera_file import camera_from_values, load_camera_file


def _list(v) -> str:
    return ", ".join(repr(float(x)) for x in np.asarray(v).reshape(-1))


K = np.array([[721.5377, 0.0, 609.5593], [0.0, 721.5377, 172.854], [0.0, 0.0, 1.0]])
RADTAN = Distortion("radtan", (-0.3691, 0.1969, 0.00135, 0.00057, -0.0677))
FISHEYE = Distortion("fisheye", (0.021, -0.004, 0.0011, -0.0002))


def _intr(w: int = 1242, h: int = 375, d: Distortion | None = None, f: float = 1.0) -> CameraIntrinsics:
    return CameraIntrinsics(fx=K[0, 0] * f, fy=K[1, 1] * f, cx=K[0, 2] * f, cy=K[1, 2] * f, width_px=w,
                            height_px=h, distortion=d)  # fmt: skip


def _row(M: np.ndarray) -> str:
    return " ".join(f"{v:.12e}" for v in np.asarray(M).reshape(-1))


def _tracking_calib(path: Path) -> Path:
    lines = []
    for c, tx in enumerate((0.0, -387.57, 44.857, -339.52)):
        P = np.c_[K, [tx, 0.0, 0.0]]
        P[1, 1] += c  # tell the cameras apart
        lines.append(f"P{c}: {_row(P)}")
    lines += [f"R0_rect: {_row(np.eye(3))}", f"Tr_velo_to_cam: {_row(np.eye(4)[:3])}"]
    path.write_text("\n".join(lines) + "\n")
    return path


# ------------------------------------------------------------------------------------------- KITTI
@pytest.mark.parametrize("camera", [2, 3])
def test_kitti_tracking_calib_round_trip_and_scaling(tmp_path, camera):
    cam = load_camera_file(_tracking_calib(tmp_path / "0000.txt"), camera=camera)
    assert cam.kind == "kitti_tracking" and cam.camera == camera and cam.width_px is None
    full = cam.resolve(1242, 375)
    assert full.intrinsics == CameraIntrinsics(fx=K[0, 0], fy=K[1, 1] + camera, cx=K[0, 2], cy=K[1, 2],
                                               width_px=1242, height_px=375)  # fmt: skip
    assert full.notes == () and full.description == f"KITTI tracking calib 0000.txt, P{camera}"
    half = cam.resolve(621, 187)  # the test data's half-resolution images: the first two rows of P halved
    assert half.intrinsics == full.intrinsics.scaled(0.5) and half.description.endswith("scaled 1/2")
    assert cam.intrinsics(414, 125) == full.intrinsics.scaled(1 / 3, image_size_px=(414, 125))
    assert cam.intrinsics(1241, 376).fx == K[0, 0]  # another recording day's full size
    crop = cam.resolve(620, 186)  # OpenCV's even-size crop of the half-size video
    assert crop.intrinsics.fx == half.intrinsics.fx and "1/2 of the KITTI size" in crop.notes[0]
    with pytest.raises(CalibrationError, match=r"1242x375.* not an integer fraction 1/n"):
        cam.resolve(700, 300)


def test_kitti_calib_needs_a_camera_and_refuses_others(tmp_path):
    p = _tracking_calib(tmp_path / "0000.txt")
    with pytest.raises(CalibrationError, match=r"holds the cameras \[0, 1, 2, 3\]: pass --camera N"):
        load_camera_file(p)
    p.write_text("\n".join(ln for ln in p.read_text().splitlines() if not ln.startswith("P1")))
    with pytest.raises(CalibrationError, match=r"--camera 1: this KITTI tracking calib holds .*\[0, 2, 3\]"):
        load_camera_file(p, camera=1)
    p.write_text(p.read_text().replace("P2: ", "P2: abc "))
    with pytest.raises(CalibrationError, match="P2: expected 12 numbers"):
        load_camera_file(p, camera=2)
    js = tmp_path / "c.json"
    js.write_text(json.dumps({"fx": 700, "fy": 700, "cx": 320, "cy": 240}))
    with pytest.raises(CalibrationError, match="--camera 2 selects a camera of a KITTI calib"):
        load_camera_file(js, camera=2)


def test_kitti_raw_calib_round_trip(tmp_path):
    p = tmp_path / "calib_cam_to_cam.txt"
    P = np.c_[K, [44.857, 0.2164, 0.0027]]
    p.write_text(f"calib_time: 09-Jan-2012 13:57:47\nS_02: 1.392e+03 5.12e+02\nK_02: {_row(K)}\n"
                 f"S_rect_02: 1.242000e+03 3.750000e+02\nP_rect_02: {_row(P)}\n")  # fmt: skip
    cam = load_camera_file(p, camera=2)
    assert cam.kind == "kitti_raw" and cam.scale_sizes == ((1242, 375),)
    assert cam.intrinsics(1242, 375) == _intr() and cam.intrinsics(621, 187) == _intr().scaled(0.5)
    with pytest.raises(CalibrationError, match="1226x370 px are not an integer fraction"):
        cam.intrinsics(1226, 370)  # the raw file states its own size (another day's is refused)
    with pytest.raises(CalibrationError, match=r"holds the cameras \[2\]"):
        load_camera_file(p, camera=3)


def test_kitti_files_of_the_test_data(kitti_dir):
    from frontal3d.io.kitti import KittiSequence

    seq = KittiSequence.open(kitti_dir, camera=3)
    for name in ("0000.txt", "calib_cam_to_cam.txt"):
        cam = load_camera_file(kitti_dir / "calib" / name, camera=3)
        np.testing.assert_allclose([getattr(cam.intrinsics(621, 187), k) for k in ("fx", "fy", "cx", "cy")],
                                   [getattr(seq.intrinsics, k) for k in ("fx", "fy", "cx", "cy")], atol=1e-6)


# ----------------------------------------------------------------------- OpenCV FileStorage and ROS
@pytest.mark.parametrize(("suffix", "d"),
                         [(".yaml", RADTAN), (".xml", RADTAN), (".yml", None), (".yaml", FISHEYE)])
def test_opencv_filestorage_round_trip(tmp_path, suffix, d):
    p = tmp_path / f"camera{suffix}"
    fs = cv2.FileStorage(str(p), cv2.FILE_STORAGE_WRITE)
    fs.write("image_width", 1242)
    fs.write("image_height", 375)
    fs.write("camera_matrix", K)
    fs.write("distortion_coefficients", np.zeros((5, 1)) if d is None else d.array.reshape(-1, 1))
    if d is not None and d.model == "fisheye":
        fs.write("fisheye_model", 1)  # as OpenCV's calibration sample writes it
    fs.write("avg_reprojection_error", 0.21)
    fs.release()
    cam = load_camera_file(p)
    assert cam.kind == "opencv" and (cam.width_px, cam.height_px) == (1242, 375)
    assert cam.intrinsics(1242, 375) == _intr(d=d)
    assert cam.distortion == d


ROS_YAML = """image_width: 1242
image_height: 375
camera_name: front
camera_matrix:
  rows: 3
  cols: 3
  data: [{k}]
distortion_model: {model}
distortion_coefficients:
  rows: 1
  cols: {n}
  data: [{d}]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]
projection_matrix:
  rows: 3
  cols: 4
  data: [700, 0, 600, 0, 0, 700, 170, 0, 0, 0, 1, 0]
"""


@pytest.mark.parametrize(("d", "model"), [(RADTAN, "plumb_bob"), (FISHEYE, "equidistant")])
def test_ros_camera_info_yaml_round_trip(tmp_path, d, model):
    p = tmp_path / "front.yaml"
    p.write_text(ROS_YAML.format(k=_list(K), model=model, n=len(d.coefficients), d=_list(d.coefficients)))
    cam = load_camera_file(p)
    assert cam.kind == "ros" and cam.intrinsics(1242, 375) == _intr(d=d)
    # the camera_info message (rostopic echo; ROS 2 writes k, d lower case)
    msg = tmp_path / "msg.yaml"
    msg.write_text(f"header:\n  frame_id: cam\nheight: 375\nwidth: 1242\ndistortion_model: \"{model}\"\n"
                   f"d: [{_list(d.coefficients)}]\nk: [{_list(K)}]\n"
                   "r: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]\n")  # fmt: skip
    assert load_camera_file(msg).intrinsics(1242, 375) == _intr(d=d)


def test_plain_json_with_distortion_round_trip(tmp_path):
    p = tmp_path / "cam.json"
    p.write_text(json.dumps({"K": K.tolist(), "width_px": 1242, "height_px": 375,
                             "distortion_model": "fisheye", "distortion": list(FISHEYE.coefficients),
                             "camera_height_m": 1.4}))  # fmt: skip
    cam = load_camera_file(p)
    assert cam.intrinsics(1242, 375) == _intr(d=FISHEYE) and cam.camera_height_m == 1.4
    p.write_text(json.dumps({"fx": K[0, 0], "fy": K[1, 1], "cx": K[0, 2], "cy": K[1, 2],
                             "distortion": list(RADTAN.coefficients)}))  # fmt: skip
    assert load_camera_file(p).intrinsics(1242, 375) == _intr(d=RADTAN)


@pytest.mark.parametrize(("name", "text"), [
    ("notes.txt", "hello world\n"), ("cam.yaml", "%YAML:1.0\nfoo: [1, 2\n"), ("cam.json", "fx = 700\n"),
    ("cam.yaml", "image_width: 640\nimage_height: 480\n"),
])  # fmt: skip
def test_an_unreadable_camera_file_lists_the_accepted_formats(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(text)
    with pytest.raises(CalibrationError, match=r"accepted: the JSON of `frontal3d calibrate`; .*KITTI "
                       r"tracking calib .*OpenCV FileStorage .*ROS camera_info .*docs/camera_files.md"):
        load_camera_file(p)


# ------------------------------------------------------------------------- keys, skew, plausibility
def test_misspelt_keys_are_refused_other_unknown_keys_warned(tmp_path, caplog):
    p = tmp_path / "cam.json"
    base = {"fx": 700.0, "fy": 700.0, "cx": 320.0, "cy": 240.0}
    for key, match in (("camera_height", "did you mean 'camera_height_m'"),
                       ("widht_px", "did you mean 'width_px'"),
                       ("k1", r"give the distortion as \"distortion\""), ("pitch_deg", "pitch in rad")):
        p.write_text(json.dumps({**base, key: 1.2}))
        with pytest.raises(CalibrationError, match=f"unknown key '{key}'.*{match}"):
            load_camera_file(p)
    p.write_text(json.dumps({**base, "comment": "my dash camera"}))
    with caplog.at_level(logging.WARNING, logger="frontal3d"):
        cam = load_camera_file(p)
    assert cam.fx_px == 700.0 and "unknown key 'comment' ignored" in caplog.text


def test_misspelt_keys_of_a_calibration_file(tmp_path):
    from frontal3d.io.camera_file import Calibration, calibration_to_dict

    doc = calibration_to_dict(Calibration(intrinsics=_intr(621, 187, f=0.5), camera_height_m=1.65))
    doc["ground_plane"]["pich_rad"] = doc["ground_plane"].pop("pitch_rad")
    p = tmp_path / "calib.json"
    p.write_text(json.dumps(doc))
    with pytest.raises(CalibrationError, match="ground_plane: unknown key 'pich_rad'; did you mean 'pitch_"):
        load_camera_file(p)


def test_skew_is_dropped_with_a_warning_or_refused(tmp_path, caplog):
    p = tmp_path / "cam.json"
    skewed = K.copy()
    skewed[0, 1] = 0.5
    p.write_text(json.dumps({"K": skewed.tolist()}))
    with caplog.at_level(logging.WARNING, logger="frontal3d"):
        cam = load_camera_file(p)
    assert cam.fx_px == K[0, 0] and "skew K[0][1] = 0.5 px dropped" in caplog.text
    skewed[0, 1] = 30.0  # 4 % of fx
    p.write_text(json.dumps({"K": skewed.tolist()}))
    with pytest.raises(CalibrationError, match=r"skew K\[0\]\[1\] = 30 px is 4.2% of fx"):
        load_camera_file(p)


def test_image_size_off_by_a_pixel_or_two_is_accepted_with_a_warning(tmp_path):
    p = tmp_path / "cam.json"
    p.write_text(json.dumps({"fx": 360.8, "fy": 360.8, "cx": 304.8, "cy": 86.4, "width_px": 621,
                             "height_px": 187}))
    cam = load_camera_file(p)
    crop = cam.resolve(620, 186)
    assert (crop.intrinsics.fx, crop.intrinsics.cx, crop.intrinsics.width_px) == (360.8, 304.8, 620)
    assert "frames are 620x186 px, the file says 621x187 px: accepted as a crop" in crop.notes[0]
    assert cam.resolve(621, 187).notes == ()
    with pytest.raises(CalibrationError, match="width_px = 621 but the frames are 618x187 px"):
        cam.resolve(618, 187)


def test_plausibility_warnings_and_errors(tmp_path):
    p = tmp_path / "cam.json"

    def notes(w, h, **k):
        p.write_text(json.dumps({"fx": 700.0, "fy": 700.0, "cx": (w - 1) / 2, "cy": (h - 1) / 2, **k}))
        return load_camera_file(p).resolve(w, h).notes

    assert notes(1242, 375) == ()
    full = notes(621, 187, cx=609.6, cy=172.9)  # full-resolution KITTI intrinsics on half-size frames
    assert len(full) == 1 and "from the centre" in full[0]
    assert "divided by 2 it would be near the centre" in full[0]
    with pytest.raises(CalibrationError, match="more than an image size from the centre"):
        notes(640, 480, cx=2000.0)
    assert "outside the usual 20-150 deg" in notes(640, 480, fx=3000.0, fy=3000.0)[0]  # 12 deg
    assert "outside the usual 20-150 deg" in notes(640, 480, fx=80.0, fy=80.0)[0]  # 152 deg
    with pytest.raises(CalibrationError, match=r"fx 4.2 px .*178.5 deg.* in other units \(mm\?\)"):
        notes(640, 480, fx=4.2, fy=4.2)  # a phone's focal length in mm
    with pytest.raises(CalibrationError, match="outside 2-175 deg"):
        notes(640, 480, fx=20000.0, fy=20000.0)
    p.write_text(json.dumps({"fx": 200.0, "fy": 200.0, "cx": 319.5, "cy": 239.5,
                             "distortion_model": "fisheye", "distortion": [0.01, 0.0, 0.0, 0.0]}))
    assert load_camera_file(p).resolve(640, 480).notes == ()  # 183 deg: fine for a fisheye


def test_values_from_the_command_line():
    cam = camera_from_values(hfov_deg=90.0)
    r = cam.resolve(1280, 720)
    assert r.intrinsics.fx == pytest.approx(640.0) and r.intrinsics.fy == r.intrinsics.fx
    assert (r.intrinsics.cx, r.intrinsics.cy) == (639.5, 359.5)
    assert "every distance scales with the focal length" in r.notes[0]
    assert "principal point at the image centre" in r.description and cam.path is None
    r = camera_from_values(fx=700.0, cy=300.0).resolve(1280, 720)
    assert (r.intrinsics.fy, r.intrinsics.cx, r.intrinsics.cy, r.notes) == (700.0, 639.5, 300.0, ())
    for kw, match in (({"cx": 3.0}, "give the focal length too"),
                      ({"fx": 700.0, "hfov_deg": 60.0}, "not both"),
                      ({"hfov_deg": 60.0, "fy": 700.0}, "sets fx = fy"),
                      ({"fx": -1.0}, "--fx: expected a positive"),
                      ({"hfov_deg": 180.0}, r"--hfov-deg: expected a field of view in \(0, 180\)"),
                      ({"fx": float("nan")}, "--fx: expected a finite number")):  # fmt: skip
        with pytest.raises(CalibrationError, match=match):
            camera_from_values(**kw)


@pytest.mark.parametrize(("name", "text", "match"), [
    ("c.yaml", "%YAML:1.0\n- 1\n- 2\n", "expected a YAML/XML map of keys"),
    ("c.yaml", "K: 5\n", "K: expected 9 numbers"),
    ("c.yaml", "height: 480\nwidth: K640\nK: [1, 0, 0, 0, 1, 0, 0, 0, 1]\n",
     "width: expected a positive image size"),
    ("c.json", '{"forma": "frontal3d-calibration", "intrinsics": {}}',
     "unknown key 'forma'; did you mean 'format'"),
])  # fmt: skip
def test_malformed_files_of_each_format_are_calibration_errors(tmp_path, name, text, match):
    """Found by mutating the examples of docs/camera_files.md (4000 inputs, none other than a
    CalibrationError after these fixes)."""
    p = tmp_path / name
    p.write_text(text)
    with pytest.raises(CalibrationError, match=match):
        load_camera_file(p)
