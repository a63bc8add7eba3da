"""Reliability of the run's other inputs: ego-motion (twist CSV, poses, oxts) with missing rows,
NaN/inf, wrong columns, too short; calibration with a wrong shape, a non-positive focal length, a
camera height of zero."""

from __future__ import annotations

import json

import numpy as np
import pytest
from relhelpers import INTR, batches, camera_json, image_folder, kitti_sequence

from frontal3d.egomotion import (
    OXTS_FIELDS,
    TWIST_CSV_COLUMNS,
    EgoMotion,
    OxtsRecords,
    from_oxts,
    from_poses,
    read_pose_file,
    read_twist_csv,
)
from frontal3d.errors import CalibrationError, InputDataError
from frontal3d.io.camera_file import Calibration, calibration_to_dict, load_calibration, load_camera_file
from frontal3d.io.kitti import read_tracking_calib
from frontal3d.models.observation import GroundPlane
from frontal3d.pipeline import make_bank, open_source, resolve_ego, run_pipeline
from frontal3d.pipeline.outputs import make_output_sinks, read_tracks_csv

HEADER = ",".join(TWIST_CSV_COLUMNS)


def _csv(tmp_path, rows: list[str], header: str = HEADER):  # noqa: ANN001, ANN202
    p = tmp_path / "twist.csv"
    p.write_text(header + "\n" + "".join(r + "\n" for r in rows))
    return p


def _rows(n: int, *, vz: float = 10.0) -> list[str]:
    return [f"{0.1 * k:.1f},0,0,{vz},0,-0.01,0" for k in range(n)]


# ------------------------------------------------------------------------------- twist CSV
def test_twist_csv_missing_cells_raise_naming_the_row_or_are_interpolated(tmp_path):
    rows = _rows(5)
    rows[2] = "0.2,0,,,0,-0.01,0"
    p = _csv(tmp_path, rows)
    with pytest.raises(InputDataError, match=r"non-finite twist in row 2 \(t = 0.2 s\)"):
        read_twist_csv(p)
    ego = read_twist_csv(p, on_bad="interpolate")
    np.testing.assert_allclose(ego.v_cam_mps[:, 2], 10.0)


def test_twist_csv_with_rows_missing_in_time_holds_the_previous_sample(tmp_path):
    rows = [r for k, r in enumerate(_rows(10, vz=10.0)) if k not in (4, 5, 6)]
    rows[4] = "0.7,0,0,12.0,0,-0.01,0"  # after the gap
    ego = read_twist_csv(_csv(tmp_path, rows))
    v, _ = ego.at([0.35, 0.5, 0.65, 0.7])
    np.testing.assert_allclose(v[:, 2], [10.0, 10.0, 10.0, 12.0])


@pytest.mark.parametrize("cell", ["nan", "inf", "-inf", "1e400"])
def test_twist_csv_non_finite_values(tmp_path, cell):
    rows = _rows(4)
    rows[1] = f"0.1,0,0,{cell},0,-0.01,0"
    with pytest.raises(InputDataError, match=r"non-finite twist in row 1"):
        read_twist_csv(_csv(tmp_path, rows))
    rows[1] = f"{cell},0,0,10,0,-0.01,0"  # a non-finite time
    with pytest.raises(InputDataError, match=r"data row 1: t_s must be a finite number"):
        read_twist_csv(_csv(tmp_path, rows))


@pytest.mark.parametrize(
    ("header", "match"),
    [(HEADER.replace("vz_mps", "vz"), r"missing \['vz_mps'\], unexpected \['vz'\]"),
     (HEADER + ",extra", r"unexpected \['extra'\]"),
     (",".join(TWIST_CSV_COLUMNS[:-1]), r"missing \['wz_radps'\]")],
)  # fmt: skip
def test_twist_csv_wrong_columns(tmp_path, header, match):
    n_cols = header.count(",") + 1
    rows = [",".join(["0.1"] * n_cols)]
    with pytest.raises(InputDataError, match=match):
        read_twist_csv(_csv(tmp_path, rows, header))


def test_twist_csv_row_with_too_many_cells(tmp_path):
    rows = _rows(3)
    rows[1] += ",5"
    with pytest.raises(InputDataError, match="cannot parse as CSV"):
        read_twist_csv(_csv(tmp_path, rows))


def test_twist_csv_times_not_increasing(tmp_path):
    rows = _rows(4)
    rows[2] = rows[1]
    with pytest.raises(InputDataError, match=r"times must strictly increase"):
        read_twist_csv(_csv(tmp_path, rows))


# ------------------------------------------------------------------------------ poses, oxts
def _pose_lines(n: int) -> list[str]:
    return [f"1 0 0 0 0 1 0 0 0 0 1 {1.0 * k}" for k in range(n)]  # 1 m forward per frame


def test_pose_file_wrong_column_count_names_the_line(tmp_path):
    lines = _pose_lines(4)
    lines[2] = lines[2] + " 7"
    p = tmp_path / "poses.txt"
    p.write_text("\n".join(lines) + "\n")
    with pytest.raises(InputDataError, match=r"poses.txt:3: expected 12 numbers \(a 3x4 pose\), got 13"):
        read_pose_file(p)


@pytest.mark.parametrize("token", ["nan", "inf"])
def test_poses_with_non_finite_values_raise_or_are_interpolated(tmp_path, token):
    lines = _pose_lines(5)
    lines[2] = lines[2].rsplit(" ", 1)[0] + f" {token}"
    p = tmp_path / "poses.txt"
    p.write_text("\n".join(lines) + "\n")
    T = read_pose_file(p)
    t = 0.1 * np.arange(5)
    with pytest.raises(InputDataError, match=r"T_world_cam\[2\] \(t = 0.2 s\) has non-finite values"):
        from_poses(T, t)
    ego = from_poses(T, t, on_bad="interpolate")
    np.testing.assert_allclose(ego.v_cam_mps[:, 2], 10.0)


def _image_source(tmp_path, n: int):  # noqa: ANN001, ANN202
    return open_source(image_folder(tmp_path / "imgs", n), calib=camera_json(tmp_path / "cam.json"))


def test_pose_sequence_shorter_than_the_video_holds_the_last_twist_with_a_warning(tmp_path):
    src = _image_source(tmp_path, 8)
    p = tmp_path / "poses.txt"
    p.write_text("\n".join(_pose_lines(5)) + "\n")
    ego, note = resolve_ego(src, kitti_poses=p)
    assert note is not None and "5 poses for 8 frames; the last twist is held" in note
    v, _ = ego.at(src.t_s)
    np.testing.assert_allclose(v[:, 2], 10.0)  # frames 4..7 use the last pose step
    sinks, paths = make_output_sinks(tmp_path / "out", video_fps=None, parquet=False, plots=False)
    s = run_pipeline(batches(8, tracks=[(1, 0, 7, 1.0, 20.0, -0.1)]), bank=make_bank(INTR, dt_s=0.1),
                     ego=ego, sinks=sinks)  # fmt: skip
    assert s.status == "completed" and len(read_tracks_csv(paths.csv)) == 8


def test_kitti_pose_file_of_another_length_is_an_input_error(tmp_path):
    from frontal3d.egomotion import from_kitti_sequence, kitti_camera_poses
    from frontal3d.io.kitti import KittiSequence

    root = kitti_sequence(tmp_path / "seq", 6)
    (root / "ego_poses_orbslam3").mkdir()
    (root / "ego_poses_orbslam3" / "CameraTrajectory.txt").write_text("\n".join(_pose_lines(4)) + "\n")
    with pytest.raises(InputDataError, match="4 poses for 6 frames"):
        from_kitti_sequence(KittiSequence.open(root))
    with pytest.raises(InputDataError, match="4 poses for 6 frames"):
        kitti_camera_poses(KittiSequence.open(root))


def test_oxts_with_nan_rows_raise_or_are_interpolated():
    a = np.zeros((4, len(OXTS_FIELDS)))
    a[:, OXTS_FIELDS.index("vf")] = 10.0
    a[2, OXTS_FIELDS.index("vf")] = np.nan
    rec = OxtsRecords.from_array(a)
    with pytest.raises(InputDataError, match=r"non-finite twist in row 2"):
        from_oxts(rec, 0.1 * np.arange(4), np.eye(4))
    ego = from_oxts(rec, 0.1 * np.arange(4), np.eye(4), on_bad="interpolate")
    np.testing.assert_allclose(ego.v_cam_mps[:, 0], 10.0)  # identity mount: forward is x


def test_ego_motion_starting_after_the_first_frame_fails_the_run_with_the_times(tmp_path):
    """Today: the run stops at the first frame (a one-line error at the CLI) with no rows written."""
    ego = EgoMotion(t_s=[0.25, 0.35], v_cam_mps=np.zeros((2, 3)), omega_cam_radps=np.zeros((2, 3)),
                    source="csv:late.csv")  # fmt: skip
    sinks, paths = make_output_sinks(tmp_path / "out", video_fps=None, parquet=False, plots=False)
    with pytest.raises(InputDataError, match=r"t_s: 0.0 s is before the first ego-motion sample at 0.25 s"):
        run_pipeline(batches(5, tracks=[(1, 0, 4, 1.0, 20.0, 0.0)]), bank=make_bank(INTR, dt_s=0.1),
                     ego=ego, sinks=sinks)  # fmt: skip
    assert len(read_tracks_csv(paths.csv)) == 0


FRAMEWORK = "pipeline/framework.py (resolve_ego) is owned by another engineer: "


def test_twist_csv_ending_before_the_video_warns(tmp_path):
    src = _image_source(tmp_path, 10)
    ego, note = resolve_ego(src, twist_csv=_csv(tmp_path, _rows(4)))
    assert note is not None and "held" in note


def test_twist_csv_starting_after_the_video_is_refused_before_the_run(tmp_path):
    src = _image_source(tmp_path, 10)
    late = [r for k, r in enumerate(_rows(10)) if k >= 3]
    with pytest.raises(InputDataError, match="before the first"):
        resolve_ego(src, twist_csv=_csv(tmp_path, late))


# ----------------------------------------------------------------------------------- calibration
@pytest.mark.parametrize(
    ("doc", "match"),
    [({"K": [[360.0, 0.0], [0.0, 360.0]]}, "K"),
     ({"K": [[360.0, 0.0, 300.0], [0.0, 360.0, 90.0]]}, "K"),
     ({"fx": 0.0, "fy": 360.0, "cx": 300.0, "cy": 90.0}, "fx"),
     ({"fx": 360.0, "fy": -360.0, "cx": 300.0, "cy": 90.0}, "fy"),
     ({"K": [[0.0, 0.0, 300.0], [0.0, 360.0, 90.0], [0.0, 0.0, 1.0]]}, "fx"),
     ({"fx": 360.0, "fy": 360.0, "cx": 300.0, "cy": 90.0, "camera_height_m": 0.0}, "camera_height_m")],
    ids=["K_2x2", "K_2x3", "fx_zero", "fy_negative", "K_fx_zero", "height_zero"],
)  # fmt: skip
def test_camera_file_wrong_shape_non_positive_focal_length_or_zero_height(tmp_path, doc, match):
    p = tmp_path / "cam.json"
    p.write_text(json.dumps(doc))
    src = image_folder(tmp_path / "imgs", 2)
    with pytest.raises(CalibrationError, match=match):
        cam = load_camera_file(p)
        open_source(src, calib=p)
        make_bank(cam.intrinsics(621, 187), dt_s=0.1, camera_height_m=cam.camera_height_m or 1.65)


@pytest.mark.parametrize(
    ("key", "values"),
    [("P3", "7.2e2 0 6.1e2 0 0 7.2e2 1.7e2 0 0 0 1"), ("P3", "0 0 6.1e2 0 0 7.2e2 1.7e2 0 0 0 1 0"),
     ("P2", "7.2e2 0 6.1e2 0 0 -7.2e2 1.7e2 0 0 0 1 0"), ("R0_rect", "1 0 0 0 1 0 0 0")],
    ids=["P3_11_values", "P3_fx_zero", "P2_fy_negative", "R0_rect_8_values"],
)  # fmt: skip
def test_kitti_calibration_wrong_shape_or_non_positive_focal_length(tmp_path, key, values):
    root = kitti_sequence(tmp_path / "seq", 2)
    calib = root / "calib" / "0000.txt"
    calib.write_text("".join(f"{key}: {values}\n" if ln.startswith(key + ":") else ln + "\n"
                             for ln in calib.read_text().splitlines()))  # fmt: skip
    with pytest.raises(CalibrationError, match=rf"{key}"):
        read_tracking_calib(calib)


@pytest.mark.parametrize("height", [0.0, -1.65, float("nan"), float("inf")])
def test_camera_height_zero_or_invalid_is_a_calibration_error(tmp_path, height):
    with pytest.raises(CalibrationError, match="camera_height_m: expected a positive height"):
        make_bank(INTR, dt_s=0.1, camera_height_m=height)
    with pytest.raises(CalibrationError, match="camera_height_m"):
        GroundPlane(fy_px=INTR.fy, cy_px=INTR.cy, camera_height_m=height)
    doc = calibration_to_dict(Calibration(intrinsics=INTR, camera_height_m=1.65))
    doc["camera_height_m"] = height
    p = tmp_path / "cal.json"
    p.write_text(json.dumps(doc))
    with pytest.raises(CalibrationError, match="camera_height_m"):
        load_calibration(p)
