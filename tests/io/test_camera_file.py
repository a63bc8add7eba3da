"""Tests of frontal3d.io.camera_file: JSON round trip, malformed files, the camera file of `run --calib`."""

from __future__ import annotations

import copy
import json
import math

import pytest

from frontal3d.camera import CameraIntrinsics
from frontal3d.errors import CalibrationError, InputDataError
from frontal3d.io.camera_file import (
    CALIBRATION_FORMAT,
    Calibration,
    calibration_from_dict,
    calibration_to_dict,
    load_calibration,
    load_camera_file,
    save_calibration,
)
from frontal3d.models.observation import DoubleExponential

INTR = CameraIntrinsics(fx=360.0, fy=362.0, cx=310.0, cy=90.0, width_px=621, height_px=187)
TRUE_DE = DoubleExponential(a1=120.0, b1=0.12, a2=60.0, b2=0.01, c0=95.0)


# ---------------------------------------------------------------------------------- JSON
def _cal() -> Calibration:
    return Calibration(intrinsics=INTR, camera_height_m=1.65, pitch_rad=-0.007,
                       double_exponential=TRUE_DE, depth_range_m=(6.0, 40.0), source="test")


def test_json_round_trip(tmp_path):
    cal = _cal()
    p = save_calibration(cal, tmp_path / "sub" / "calib.json", report={"rmse_px": 3.0})
    back = load_calibration(p)
    assert back == cal
    doc = json.loads(p.read_text())
    assert doc["format"] == CALIBRATION_FORMAT and doc["report"] == {"rmse_px": 3.0}
    assert doc["ground_plane"]["horizon_row_px"] == pytest.approx(cal.ground_plane.horizon_row_px)
    assert back.vertical_model("fitted") == TRUE_DE
    assert back.vertical_model("ground_plane").pitch_rad == -0.007


def test_json_round_trip_without_fitted_model(tmp_path):
    cal = Calibration(intrinsics=INTR, camera_height_m=1.3)
    back = load_calibration(save_calibration(cal, tmp_path / "c.json"))
    assert back == cal and back.double_exponential is None and back.depth_range_m is None
    with pytest.raises(CalibrationError, match="no fitted"):
        back.vertical_model("fitted")
    with pytest.raises(CalibrationError, match="kind"):
        back.vertical_model("spline")  # type: ignore[arg-type]


@pytest.mark.parametrize(("model", "coefficients"), [("radtan", (-0.28, 0.09, 0.001, -0.002, -0.01)),
                                                     ("fisheye", (0.02, -0.004, 0.001, -0.0002))])
def test_json_round_trip_with_distortion(tmp_path, model, coefficients):
    """A calibration of distorted frames (e.g. self-calibrated on them) keeps their distortion."""
    from frontal3d.camera import Distortion

    intr = CameraIntrinsics(fx=910.0, fy=910.0, cx=640.0, cy=360.0, width_px=1280, height_px=720,
                            distortion=Distortion(model=model, coefficients=coefficients))  # fmt: skip
    cal = Calibration(intrinsics=intr, camera_height_m=1.3, pitch_rad=0.01)
    p = save_calibration(cal, tmp_path / "d.json")
    back = load_calibration(p)
    assert back == cal and back.intrinsics.distortion == intr.distortion
    assert load_camera_file(p).distortion == intr.distortion
    doc = json.loads(p.read_text())
    doc["intrinsics"]["distortion_model"] = "fish"
    p.write_text(json.dumps(doc))
    with pytest.raises(CalibrationError, match="distortion_model: expected radtan or fisheye"):
        load_calibration(p)


def _mutated(path, edit) -> None:  # noqa: ANN001
    doc = calibration_to_dict(_cal())
    doc = copy.deepcopy(doc)
    edit(doc)
    path.write_text(json.dumps(doc))


@pytest.mark.parametrize(
    ("edit", "match"),
    [
        (lambda d: d.pop("camera_height_m"), "missing key 'camera_height_m'"),
        (lambda d: d["intrinsics"].pop("fy_px"), r"intrinsics: missing key 'fy_px'"),
        (lambda d: d["double_exponential"].pop("b2_per_m"), "missing key 'b2_per_m'"),
        (lambda d: d.pop("ground_plane"), "missing key 'ground_plane'"),
        (lambda d: d.update(camera_height_m=0.0), "camera_height_m: expected a positive height"),
        (lambda d: d.update(camera_height_m=-1.65), "camera_height_m: expected a positive height"),
        (lambda d: d.update(camera_height_m="1.65"), r"camera_height_m: expected a number, got '1.65'"),
        (lambda d: d.update(camera_height_m=True), "camera_height_m: expected a number"),
        (lambda d: d["intrinsics"].update(fx_px=0.0), "fx_px: expected a positive focal length"),
        (lambda d: d["intrinsics"].update(fy_px=-360.0), "fy_px: expected a positive focal length"),
        (lambda d: d["intrinsics"].update(width_px=621.5), "width_px: expected an integer"),
        (lambda d: d["intrinsics"].update(height_px=0), "positive image size"),
        (lambda d: d.update(intrinsics=[1, 2, 3]), "intrinsics: expected an object"),
        (lambda d: d["ground_plane"].update(pitch_rad=0.7), "pitch_rad: expected .pitch. < 0.5"),
        (lambda d: d["ground_plane"].update(horizon_row_px=10.0), "horizon_row_px: 10.0 disagrees"),
        (lambda d: d["double_exponential"].update(a1_px=-5.0), "a1: expected >= 0"),
        (lambda d: d["double_exponential"].update(b1_per_m=0.0, b2_per_m=0.0), "not invertible"),
        (lambda d: d.update(double_exponential=3), "double_exponential: expected an object or null"),
        (lambda d: d.update(depth_range_m=[40.0, 6.0]), "depth_range_m"),
        (lambda d: d.update(depth_range_m="6-40"), "depth_range_m: expected null or"),
        (lambda d: d.update(format="kitti"), "format: expected 'frontal3d-calibration'"),
        (lambda d: d.update(version=2), "version: expected 1, got 2"),
        (lambda d: d.update(source=5), "source: expected a string"),
    ],
)
def test_malformed_json_is_a_calibration_error(tmp_path, edit, match):
    p = tmp_path / "bad.json"
    _mutated(p, edit)
    with pytest.raises(CalibrationError, match=match):
        load_calibration(p)


def test_non_json_and_missing_files(tmp_path):
    p = tmp_path / "x.json"
    p.write_text("{not json")
    with pytest.raises(CalibrationError, match="not valid JSON"):
        load_calibration(p)
    p.write_text("[1, 2]")
    with pytest.raises(CalibrationError, match="expected a JSON object, got list"):
        load_calibration(p)
    p.write_text(json.dumps(calibration_to_dict(_cal())).replace("1.65", "NaN"))
    with pytest.raises(CalibrationError, match="finite"):
        load_calibration(p)
    with pytest.raises(InputDataError, match="not found"):
        load_calibration(tmp_path / "absent.json")
    with pytest.raises(CalibrationError, match="where.x"):
        calibration_from_dict({"format": CALIBRATION_FORMAT, "version": 1}, where="where.x")


# ------------------------------------------------------------- the camera file of `run --calib`
def test_camera_file_reads_a_calibration(tmp_path):
    cal = _cal()
    cam = load_camera_file(save_calibration(cal, tmp_path / "calib.json", report={"n": 1}))
    assert cam.kind == "calibration" and cam.calibration == cal
    assert (cam.fx_px, cam.fy_px, cam.cx_px, cam.cy_px) == (INTR.fx, INTR.fy, INTR.cx, INTR.cy)
    assert (cam.width_px, cam.height_px, cam.camera_height_m, cam.pitch_rad) == (621, 187, 1.65, -0.007)
    assert cam.fps is None and cam.intrinsics(621, 187) == INTR
    assert cam.vertical_model("fitted", intrinsics=INTR, camera_height_m=1.65) == TRUE_DE
    gp = cam.vertical_model("ground_plane", intrinsics=INTR, camera_height_m=1.65)
    assert gp == cal.ground_plane
    with pytest.raises(CalibrationError, match="width_px = 621 but the frames are 1242x374"):
        cam.intrinsics(1242, 374)
    with pytest.raises(CalibrationError, match="vertical: expected"):
        cam.vertical_model("spline", intrinsics=INTR, camera_height_m=1.65)  # type: ignore[arg-type]
    bare = Calibration(intrinsics=INTR, camera_height_m=1.3)
    bare = load_camera_file(save_calibration(bare, tmp_path / "b.json"))
    with pytest.raises(CalibrationError, match="a calibration without one"):
        bare.vertical_model("fitted", intrinsics=INTR, camera_height_m=1.3)


def test_camera_file_reads_plain_intrinsics(tmp_path):
    p = tmp_path / "cam.json"
    p.write_text(json.dumps({"fx": 721.5, "fy": 720.0, "cx": 609.6, "cy": 172.9, "fps": 10,
                             "camera_height_m": 1.4, "pitch_rad": 0.01}))  # fmt: skip
    cam = load_camera_file(p)
    assert cam.kind == "intrinsics" and cam.calibration is None
    assert (cam.fx_px, cam.fy_px, cam.cx_px, cam.cy_px, cam.fps) == (721.5, 720.0, 609.6, 172.9, 10.0)
    assert cam.width_px is None and cam.intrinsics(1242, 375).width_px == 1242
    gp = cam.vertical_model("ground_plane", intrinsics=cam.intrinsics(1242, 375), camera_height_m=1.4)
    assert gp.pitch_rad == 0.01 and gp.camera_height_m == 1.4
    with pytest.raises(CalibrationError, match="plain intrinsics file"):
        cam.vertical_model("fitted", intrinsics=cam.intrinsics(1242, 375), camera_height_m=1.4)
    p.write_text(json.dumps({"K": [[700, 0, 600], [0, 710, 180], [0, 0, 1]], "width_px": 1200}))
    cam = load_camera_file(p)
    assert (cam.fx_px, cam.fy_px, cam.cx_px, cam.cy_px, cam.width_px) == (700, 710, 600, 180, 1200)
    assert cam.pitch_rad is None and cam.camera_height_m is None


def test_camera_file_checks_intrinsics_against_the_images(tmp_path):
    cam = load_camera_file(save_calibration(_cal(), tmp_path / "c.json"))
    cam.check_intrinsics(INTR)
    other = CameraIntrinsics(fx=INTR.fx, fy=INTR.fy, cx=INTR.cx + 3.0, cy=INTR.cy, width_px=621,
                             height_px=187)  # fmt: skip
    with pytest.raises(CalibrationError, match=r"another camera or image scale: cx 310\.000 px vs 313\.000"):
        cam.check_intrinsics(other)
    bigger = CameraIntrinsics(fx=INTR.fx, fy=INTR.fy, cx=INTR.cx, cy=INTR.cy, width_px=622, height_px=187)
    with pytest.raises(CalibrationError, match="width_px = 621"):
        cam.check_intrinsics(bigger)


BIG = "1" + "0" * 400


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("{", "not valid JSON"),
        ("[1]", "expected a JSON object"),
        ('{"fx": 1, "fy": 1}', "missing intrinsics"),
        ('{"fx": "700", "fy": 1, "cx": 1, "cy": 1}', "fx: expected a number, got '700'"),
        ('{"fx": true, "fy": 1, "cx": 1, "cy": 1}', "fx: expected a number, got True"),
        ('{"fx": -7, "fy": 1, "cx": 1, "cy": 1}', "fx: expected a positive focal length"),
        ('{"fx": NaN, "fy": 1, "cx": 1, "cy": 1}', "fx: expected a finite number"),
        ('{"fx": ' + BIG + ', "fy": 1, "cx": 1, "cy": 1}', "fx: expected a finite number, got an integer"),
        ('{"fx": ' + "7" * 5000 + ', "fy": 1, "cx": 1, "cy": 1}', "not valid JSON"),
        ('{"K": ' + "[" * 100_000, "nested too deeply"),
        ('{"K": "abc"}', "K: expected a 3x3 matrix"),
        ('{"K": [[1, 2], [3]]}', "K: expected a 3x3 matrix"),
        ('{"K": [[{"a": 1}, 0, 0], [0, 1, 0], [0, 0, 1]]}', r"K\[0\]\[0\]: expected a number"),
        ('{"fx": 1, "fy": 1, "cx": 1, "cy": 1, "width_px": 10.5}', "width_px: expected a positive integer"),
        ('{"fx": 1, "fy": 1, "cx": 1, "cy": 1, "height_px": 1e12}', "height_px: expected a positive integer"),
        ('{"fx": 1, "fy": 1, "cx": 1, "cy": 1, "camera_height_m": 0}', "camera_height_m: expected a posi"),
        ('{"fx": 1, "fy": 1, "cx": 1, "cy": 1, "fps": -5}', "fps: expected a positive frame rate"),
        ('{"fx": 1, "fy": 1, "cx": 1, "cy": 1, "pitch_rad": 0.6}', r"pitch_rad: expected \|pitch\| < 0"),
        ('{"format": "other", "fx": 1, "fy": 1, "cx": 1, "cy": 1}', "format: expected 'frontal3d-calib"),
    ],
)
def test_camera_file_errors(tmp_path, text, match):
    p = tmp_path / "cam.json"
    p.write_text(text)
    with pytest.raises(CalibrationError, match=match):
        load_camera_file(p)


def test_camera_file_missing_and_calibration_edge_values(tmp_path):
    with pytest.raises(InputDataError, match="not found"):
        load_camera_file(tmp_path / "absent.json")
    p = tmp_path / "c.json"
    for edit, match in ((lambda d: d.update(camera_height_m=10**400), "camera_height_m: expected a finite"),
                        (lambda d: d["intrinsics"].update(fx_px=10**400), "fx_px: expected a finite"),
                        (lambda d: d.update(depth_range_m=[1, 10**400]), r"depth_range_m\[1\]: expected"),
                        ):  # fmt: skip
        _mutated(p, edit)
        for load in (load_calibration, load_camera_file):
            with pytest.raises(CalibrationError, match=match):
                load(p)
    p.write_text("[" * 100_000)
    with pytest.raises(CalibrationError, match="nested too deeply"):
        load_calibration(p)
    p.write_text(json.dumps(calibration_to_dict(_cal())).replace("1.65", "1" * 5000))
    with pytest.raises(CalibrationError, match="not valid JSON"):
        load_calibration(p)


@pytest.mark.parametrize("path", [("format",), ("version",), ("camera_height_m",), ("source",),
                                  ("intrinsics",), ("intrinsics", "width_px"), ("depth_range_m",),
                                  ("ground_plane", "pitch_rad")])  # fmt: skip
def test_integers_too_long_to_print_are_calibration_errors(path):
    """Python refuses to print integers of more than 4300 digits; the messages must not try."""
    doc = calibration_to_dict(_cal())
    node = doc
    for k in path[:-1]:
        node = node[k]
    node[path[-1]] = 10**5000 if path[-1] != "depth_range_m" else [1, 10**5000]
    with pytest.raises(CalibrationError, match=r"integer of (about \d+|thousands of) digits|at most"):
        calibration_from_dict(doc)


def test_calibration_value_checks():
    with pytest.raises(CalibrationError, match="camera_height_m"):
        Calibration(intrinsics=INTR, camera_height_m=0.0)
    with pytest.raises(CalibrationError, match="CameraIntrinsics"):
        Calibration(intrinsics="K", camera_height_m=1.0)  # type: ignore[arg-type]
    assert math.isfinite(Calibration(intrinsics=INTR, camera_height_m=1.0).ground_plane.gain_px_m)

