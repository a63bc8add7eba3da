"""Fuzz the calibration JSON readers: ``io.camera_file.load_calibration``, ``load_camera_file``
(the camera file of ``frontal3d run --calib``, both formats); ``calibration_from_dict`` on documents.

Both files are owned elsewhere. The bugs this fuzzing found in files (huge and 5000-digit integers,
deep nesting, a non-numeric ``K``) were fixed there in 7352982; the tests at the end pin them. The last
one, ``calibration_from_dict`` on a document holding an integer of more than 4300 digits (only
possible through the dict API), was fixed in db12d8d; its test now passes plainly.
"""

from __future__ import annotations

import json
import math

import pytest
from fuzzlib import FUZZ, any_input, json_values, mutated_doc, outcome, write
from hypothesis import given
from hypothesis import strategies as st

from frontal3d.camera import CameraIntrinsics
from frontal3d.errors import CalibrationError
from frontal3d.io.camera_file import (
    Calibration,
    CameraFile,
    calibration_from_dict,
    calibration_to_dict,
    load_calibration,
    load_camera_file,
)
from frontal3d.models.observation import DoubleExponential

CAL = Calibration(
    intrinsics=CameraIntrinsics(fx=360.8, fy=360.8, cx=304.8, cy=86.4, width_px=621, height_px=187),
    camera_height_m=1.65, pitch_rad=0.012,
    double_exponential=DoubleExponential(a1=150.0, b1=0.12, a2=60.0, b2=0.01, c0=90.0),
    depth_range_m=(5.0, 60.0), source="fuzz",
)  # fmt: skip
CAL_DOC = calibration_to_dict(CAL)
CAL_TEXT = json.dumps(CAL_DOC, indent=2)
CAMERA_DOC = {"fx": 721.5, "fy": 721.5, "cx": 609.6, "cy": 172.9, "width_px": 1242, "height_px": 375,
              "camera_height_m": 1.65, "pitch_rad": 0.0, "fps": 10.0}  # fmt: skip
CAMERA_K_DOC = {"K": [[721.5, 0.0, 609.6], [0.0, 721.5, 172.9], [0.0, 0.0, 1.0]], "camera_height_m": 1.65}
CAMERA_TEXT = json.dumps(CAMERA_DOC, indent=2)


def _doc_bytes(doc: object) -> bytes:
    return json.dumps(doc, allow_nan=True).encode()


def _check_calibration(cal: Calibration) -> None:
    assert cal.camera_height_m > 0 and cal.intrinsics.fx > 0 and cal.intrinsics.fy > 0
    assert math.isfinite(cal.ground_plane.gain_px_m) and math.isfinite(cal.ground_plane.horizon_row_px)


# -------------------------------------------------------------------------------- fuzz tests
@FUZZ
@given(data=any_input(CAL_TEXT) | mutated_doc(CAL_DOC).map(_doc_bytes) | json_values().map(_doc_bytes))
def test_load_calibration_any_input(tmp_path, data):
    cal = outcome("camera_file.load_calibration", load_calibration, write(tmp_path, data, "cal.json"))
    if cal is not None:
        _check_calibration(cal)


@FUZZ
@given(doc=mutated_doc(CAL_DOC, giant=True) | json_values(giant=True))
def test_calibration_from_dict_any_document(doc):
    cal = outcome("camera_file.calibration_from_dict", calibration_from_dict, doc, where="fuzz", about=doc)
    if cal is not None:
        _check_calibration(cal)


_CAMERA_INPUTS = st.one_of(
    any_input(CAMERA_TEXT), any_input(CAL_TEXT), mutated_doc(CAMERA_DOC).map(_doc_bytes),
    mutated_doc(CAMERA_K_DOC).map(_doc_bytes), mutated_doc(CAL_DOC).map(_doc_bytes),
    json_values().map(_doc_bytes),
)  # fmt: skip


@FUZZ
@given(data=_CAMERA_INPUTS)
def test_load_camera_file_any_input(tmp_path, data):
    p = write(tmp_path, data, "cam.json")
    cam = outcome("camera_file.load_camera_file", load_camera_file, p)
    if cam is not None:
        assert isinstance(cam, CameraFile) and cam.fx_px > 0 and cam.fy_px > 0
        assert all(math.isfinite(v) for v in (cam.fx_px, cam.fy_px, cam.cx_px, cam.cy_px))
        intr = outcome("camera_file.CameraFile.intrinsics", cam.intrinsics, cam.width_px or 640,
                       cam.height_px or 480)  # fmt: skip
        assert intr is None or isinstance(intr, CameraIntrinsics)


# ------------------------------------- the bugs found (fixed by the owner in 7352982; regressions)
def _with(doc: dict, path: tuple, value: object) -> str:
    doc = json.loads(json.dumps(doc))
    node = doc
    for k in path[:-1]:
        node = node[k]
    node[path[-1]] = value
    return json.dumps(doc)


@pytest.mark.parametrize("path", [("camera_height_m",), ("intrinsics", "fx_px"), ("depth_range_m",)])
def test_load_calibration_huge_integer_is_a_calibration_error(tmp_path, path):
    value = [1, 10**400] if path == ("depth_range_m",) else 10**400
    p = write(tmp_path, _with(CAL_DOC, path, value).encode())
    with pytest.raises(CalibrationError):
        load_calibration(p)


def test_load_calibration_integer_of_5000_digits_is_a_calibration_error(tmp_path):
    p = write(tmp_path, CAL_TEXT.replace("1.65", "1" * 5000).encode())
    with pytest.raises(CalibrationError):
        load_calibration(p)


def test_load_calibration_deeply_nested_json_is_a_calibration_error(tmp_path):
    p = write(tmp_path, b"[" * 100_000)
    with pytest.raises(CalibrationError):
        load_calibration(p)


@pytest.mark.parametrize("K", ["abc", [[1, 2], [3]], [[{"a": 1}] * 3] * 3])
def test_camera_json_non_numeric_K_is_a_calibration_error(tmp_path, K):
    p = write(tmp_path, json.dumps({"K": K}).encode())
    with pytest.raises(CalibrationError):
        load_camera_file(p)


def test_camera_json_huge_integer_is_a_calibration_error(tmp_path):
    p = write(tmp_path, _with(CAMERA_DOC, ("fx",), 10**400).encode())
    with pytest.raises(CalibrationError):
        load_camera_file(p)


def test_camera_json_integer_of_5000_digits_is_a_calibration_error(tmp_path):
    p = write(tmp_path, CAMERA_TEXT.replace("721.5", "7" * 5000, 1).encode())
    with pytest.raises(CalibrationError):
        load_camera_file(p)


def test_camera_json_deeply_nested_json_is_a_calibration_error(tmp_path):
    p = write(tmp_path, b'{"K": ' + b"[" * 100_000)
    with pytest.raises(CalibrationError):
        load_camera_file(p)


@pytest.mark.parametrize("key", ["format", "version", "camera_height_m", "source"])
def test_calibration_from_dict_integer_of_5000_digits_is_a_calibration_error(key):
    doc = json.loads(CAL_TEXT)
    doc[key] = 10**5000
    with pytest.raises(CalibrationError):
        calibration_from_dict(doc)
