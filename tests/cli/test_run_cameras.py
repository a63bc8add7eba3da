"""The camera files users have, end to end through the command line; run.json in every output folder."""

from __future__ import annotations

import json
import math

import cv2
import numpy as np
import pytest
from cli_helpers import cli

from frontal3d.pipeline.outputs import read_tracks_csv

RAW_TIMES = "raw_2011_09_26_drive_0005_meta/2011_09_26_drive_0005_sync/image_03/timestamps.txt"


def _run_json(out) -> dict:
    doc = json.loads((out / "run.json").read_text())
    assert doc["format"] == "frontal3d-run"
    assert set(doc["versions"]) == {"frontal3d", "numpy", "opencv", "python"}
    assert doc["versions"]["opencv"] == cv2.__version__ and doc["versions"]["numpy"] == np.__version__
    return doc


def test_kitti_calib_txt_on_images_is_the_kitti_folder_run(kitti_dir, tmp_path, monkeypatch, capsys):
    """The tracking calib with --camera 3 (scaled to the half-size images by the 1/n rule) and the
    sequence's raw timestamps through --timestamps: the very rows of the run on the KITTI folder."""
    monkeypatch.setenv("COLUMNS", "250")
    common = ("--max-frames", "12", "--no-video", "--no-plots", "--no-ego")
    ref = tmp_path / "kitti"
    assert cli(monkeypatch, "run", str(kitti_dir), "--out", str(ref), *common) == 0
    capsys.readouterr()
    rows = {}
    for camera in ("3", "2"):
        out = tmp_path / f"images_{camera}"
        code = cli(monkeypatch, "run", str(kitti_dir / "image_03"), "--calib",
                   str(kitti_dir / "calib" / "0000.txt"), "--camera", camera,
                   "--timestamps", str(kitti_dir / RAW_TIMES), "--out", str(out), *common)  # fmt: skip
        cap = capsys.readouterr()
        assert code == 0, cap.err
        text = " ".join(cap.out.split())
        assert f"KITTI tracking calib 0000.txt, P{camera}, scaled 1/2" in text and "hfov 81.4°" in text
        assert "1.65 m (default: KITTI's 1.65 m; --camera-height-m to set)" in text
        assert "timestamps.txt (KITTI date-time lines, 154 stamps, in order)" in text
        doc = _run_json(out)
        assert (doc["command"], doc["status"], doc["options"]["camera"]) == ("run", "completed", int(camera))
        intr = doc["setup"]["intrinsics"]
        assert intr["fx_px"] == pytest.approx(721.5377 / 2) and intr["cy_px"] == pytest.approx(172.854 / 2)
        assert (intr["width_px"], intr["height_px"]) == (621, 187) and doc["setup"]["distortion"] is None
        rows[camera] = read_tracks_csv(out / "tracks.csv")
        if camera == "2":  # the folder is camera 3's: said, not refused (P2 and P3 share K)
            assert any("folder name says camera 3" in w for w in doc["warnings"])
            assert "folder name says camera 3" in cap.err
    kitti = read_tracks_csv(ref / "tracks.csv")
    assert len(kitti) > 0
    for df in rows.values():
        assert df.equals(kitti)


def test_opencv_yaml_with_distortion_runs_end_to_end(kitti_dir, tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("COLUMNS", "250")
    K = np.array([[360.76885, 0.0, 304.77965], [0.0, 360.76885, 86.427], [0.0, 0.0, 1.0]])
    D = np.array([-0.05, 0.01, 0.0, 0.0, 0.0])
    yaml = tmp_path / "camera.yaml"
    fs = cv2.FileStorage(str(yaml), cv2.FILE_STORAGE_WRITE)
    for key, value in (("image_width", 621), ("image_height", 187), ("camera_matrix", K),
                       ("distortion_coefficients", D)):  # fmt: skip
        fs.write(key, value)
    fs.release()
    runs = {}
    for name, calib in (("distorted", yaml), ("plain", None)):
        out = tmp_path / name
        args = ["--calib", str(yaml)] if calib else ["--fx", "360.76885", "--cx", "304.77965", "--cy",
                                                     "86.427"]  # fmt: skip
        code = cli(monkeypatch, "run", str(kitti_dir / "image_03"), *args, "--fps", "10", "--max-frames",
                   "10", "--no-video", "--no-plots", "--no-ego", "--pitch-deg", "0.5", "--camera-height-m",
                   "1.7", "--out", str(out))  # fmt: skip
        cap = capsys.readouterr()
        assert code == 0, cap.err
        doc = _run_json(out)
        setup = doc["setup"]
        assert setup["camera_height_m"] == {"value": 1.7, "source": "--camera-height-m"}
        assert setup["pitch"]["deg"] == pytest.approx(0.5)
        assert setup["pitch"]["source"].startswith("--pitch-deg")
        runs[name] = (read_tracks_csv(out / "tracks.csv"), setup, " ".join(cap.out.split()))
    df, setup, text = runs["distorted"]
    assert setup["distortion"] == {"model": "radtan", "coefficients": D.tolist()}
    assert "OpenCV FileStorage camera.yaml" in setup["intrinsics"]["source"]
    assert "radtan -0.05 0.01 0 0 0 (boxes undistorted)" in text
    plain, plain_setup, _ = runs["plain"]
    assert plain_setup["distortion"] is None and "--fx 360.769" in plain_setup["intrinsics"]["source"]
    assert len(df) > 0 and df[["frame", "track_id"]].equals(plain[["frame", "track_id"]])
    # barrel distortion: undistorting moves every contact point away from the principal point
    r_d = np.hypot(df.u_px - 304.77965, df.v_px - 86.427)
    r_p = np.hypot(plain.u_px - 304.77965, plain.v_px - 86.427)
    assert (r_d >= r_p - 1e-6).all() and (r_d > r_p + 0.05).any()


def _images(tmp_path, n=3, size=(128, 96)):
    d = tmp_path / "imgs"
    d.mkdir(parents=True)
    for k in range(n):
        cv2.imwrite(str(d / f"{k:04d}.png"), np.full((size[1], size[0], 3), 120, np.uint8))
    return d


def test_phone_video_route_hfov_and_run_json_warnings(tmp_path, monkeypatch, capsys):
    out = tmp_path / "o"
    code = cli(monkeypatch, "-q", "run", str(_images(tmp_path)), "--hfov-deg", "70", "--fps", "30",
               "--no-ego", "--filter", "geometry", "--out", str(out))  # fmt: skip
    cap = capsys.readouterr()
    assert code == 0, cap.err
    assert "warning" not in cap.err  # -q hides them on the terminal, run.json keeps them
    doc = _run_json(out)
    intr = doc["setup"]["intrinsics"]
    assert intr["fx_px"] == pytest.approx(64.0 / math.tan(math.radians(35.0)))
    assert (intr["cx_px"], intr["cy_px"]) == (63.5, 47.5) and intr["hfov_deg"] == pytest.approx(70.0)
    assert "--hfov-deg 70 (principal point at the image centre)" == intr["source"]
    assert any("every distance scales with the focal length" in w for w in doc["warnings"])
    assert any(w.startswith("--no-ego: without ego-motion") for w in doc["warnings"])
    assert doc["setup"]["frame_times"]["source"] == "30 fps (frame k at k / fps)"
    assert doc["options"]["hfov_deg"] == 70.0 and doc["argv"][:2] == ["-q", "run"]
    code = cli(monkeypatch, "run", str(_images(tmp_path / "b")), "--hfov-deg", "70", "--fps", "30",
               "--no-ego", "--filter", "geometry", "--out", str(tmp_path / "o2"))  # fmt: skip
    assert code == 0 and "warning: --hfov-deg 70 gives fx = fy = 91.4 px" in capsys.readouterr().err


@pytest.mark.parametrize(("args", "match"), [
    (["--calib", "{cal}", "--fx", "100"], "give --calib or --fx, not both"),
    (["--calib", "{cal}", "--camera", "2"], "--camera 2 selects a camera of a KITTI calib"),
    (["--cx", "10"], "--cx: give the focal length too"),
    (["--calib", "{bad}"], "did you mean 'camera_height_m'"),
    (["--calib", "{cal}", "--pitch-deg", "40"], "--pitch-deg: expected |pitch| < 28.6 deg"),
    (["--calib", "{cal}", "--timestamps", "{cal}"], "give --fps or --timestamps, not both"),
])  # fmt: skip
def test_camera_option_errors_are_one_line(tmp_path, monkeypatch, capsys, args, match):
    cal = tmp_path / "cam.json"
    cal.write_text(json.dumps({"fx": 100.0, "fy": 100.0, "cx": 64.0, "cy": 48.0}))
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"fx": 100.0, "fy": 100.0, "cx": 64.0, "cy": 48.0, "camera_height": 1.2}))
    args = [a.format(cal=cal, bad=bad) for a in args]
    code = cli(monkeypatch, "run", str(_images(tmp_path)), *args, "--fps", "10", "--out", str(tmp_path / "o"))
    err = capsys.readouterr().err
    assert code == 2 and match in err and len(err.strip().splitlines()) == 1, err
    assert not (tmp_path / "o" / "run.json").exists()  # refused before the folder was claimed


def test_evaluate_track_and_demo_write_run_json(kitti_dir, tmp_path, monkeypatch, capsys):
    ev = tmp_path / "ev"
    code = cli(monkeypatch, "evaluate", str(kitti_dir), "--boxes", "truth", "--filter", "geometry",
               "--no-ablation", "--max-frames", "15", "--no-plots", "--camera-height", "1.6",
               "--out", str(ev))  # fmt: skip
    cap = capsys.readouterr()
    assert code == 0, cap.err
    doc = _run_json(ev)
    assert doc["command"] == "evaluate" and doc["status"] == "completed"
    assert doc["setup"]["camera_height_m"] == {"value": 1.6, "source": "--camera-height-m"}
    assert doc["setup"]["intrinsics"]["source"] == "KITTI sequence 0000.txt, P3, scaled 0.5"
    assert doc["ego_motion"].startswith("poses:") and "camera height: 1.6 m (--camera-height-m)" in cap.out
    tr = tmp_path / "tr"
    assert cli(monkeypatch, "track", str(kitti_dir), "--max-frames", "3", "--no-video", "--out", str(tr)) == 0
    capsys.readouterr()
    doc = _run_json(tr)
    assert doc["command"] == "track" and doc["setup"]["frame_times"]["source"] == "KITTI timestamps.txt"
    demo = tmp_path / "demo"
    assert cli(monkeypatch, "demo", "--frames", "6", "--filter", "geometry", "--no-video", "--no-plots",
               "--out", str(demo)) == 0  # fmt: skip
    capsys.readouterr()
    doc = _run_json(demo)
    assert doc["command"] == "demo" and doc["setup"]["camera"]["height_m"] > 0
    # an earlier run's run.json claims the folder like its other outputs; --overwrite replaces it
    (tr / "tracks_2d.csv").unlink()
    assert cli(monkeypatch, "track", str(kitti_dir), "--max-frames", "2", "--no-video", "--out", str(tr)) == 2
    assert "holds the outputs of an earlier run (run.json)" in capsys.readouterr().err
    assert cli(monkeypatch, "track", str(kitti_dir), "--max-frames", "2", "--no-video", "--out", str(tr),
               "--overwrite") == 0  # fmt: skip
    capsys.readouterr()
    assert _run_json(tr)["options"]["max_frames"] == 2
