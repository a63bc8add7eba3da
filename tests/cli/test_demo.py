"""``frontal3d demo``: runs offline, writes every output, and its metrics hold the golden floors."""

from __future__ import annotations

import json
import socket
from pathlib import Path

import cv2
import pandas as pd
import pytest
from cli_helpers import cli

from frontal3d.eval.demo import DemoOptions, run_demo
from frontal3d.pipeline.estimation import FILTERS
from frontal3d.pipeline.outputs import TRACK_COLUMNS, read_tracks_csv

GOLDEN = json.loads((Path(__file__).parents[1] / "sim" / "golden_demo.json").read_text())

#: The keys of `frontal3d evaluate`'s metrics.json (eval.evaluate.Evaluation.to_json, without the
#: ablation block), which the demo's metrics.json has too (it is scored by the same path).
EVALUATE_KEYS = {"sequence", "truth", "boxes", "cues", "selection", "truth_reference", "references",
                 "ego_motion", "vertical_model", "dt_s", "estimator_config", "matching", "label_recall",
                 "results", "results_near", "results_center", "results_low_corner", "consistency", "ttc",
                 "counts", "pipeline", "tracking"}  # fmt: skip


@pytest.fixture
def offline(monkeypatch, tmp_path):
    """No network (any connect raises) and a working folder without ../shared/data."""

    def refuse(*args, **kwargs):
        raise OSError("network access attempted during the demo")

    monkeypatch.setattr(socket.socket, "connect", refuse)
    monkeypatch.setattr(socket.socket, "connect_ex", refuse)
    monkeypatch.setattr(socket, "create_connection", refuse)
    monkeypatch.chdir(tmp_path)
    return tmp_path


@pytest.mark.slow  # about 7 s
def test_short_demo_runs_offline_and_writes_every_output(offline, monkeypatch, capsys):
    code = cli(monkeypatch, "demo", "--frames", "40", "--out", "demo")
    cap = capsys.readouterr()
    assert code == 0, cap.err
    out = offline / "demo"
    for name in ("range m", "overall", *FILTERS, "completed", "metrics.json"):
        assert name in cap.out, name
    df = read_tracks_csv(out / "tracks.csv")
    assert tuple(df.columns) == TRACK_COLUMNS and len(df) > 20 and df.frame.max() <= 39
    assert set(df["filter"]) == {"switched_sdre"} and (df.z_long_m > 0).all()
    assert len(pd.read_parquet(out / "tracks.parquet")) == len(df)
    video = cv2.VideoCapture(str(out / "annotated.mp4"))
    n = 0
    while True:
        ok, frame = video.read()
        if not ok:
            break
        n += 1
        assert frame.shape[:2] == (540, 960)
    video.release()
    assert n == 40
    doc = json.loads((out / "metrics.json").read_text())
    assert EVALUATE_KEYS | {"demo", "camera"} == set(doc)
    assert list(doc["results"]) == list(FILTERS) and doc["boxes"] == "simulated"
    assert doc["results"]["switched_sdre"]["overall"]["n"] > 20
    # the tracking quality of the simulated detector's tracks (measured on 40 frames: MOTA 0.88, IDF1 0.93,
    # no false positive, no identity switch)
    t = doc["tracking"]
    assert t["mota"] > 0.7 and t["idf1"] > 0.8 and t["n_id_switches"] == 0 and t["n_truth"] > 50
    assert [b["range_m"] for b in doc["results"]["sdre"]["bins"]][0] == [0.0, 10.0]
    for p in ("estimates.csv", "truth.csv", "error_vs_range.png", "metrics.md"):
        assert (out / p).is_file(), p
    assert list((out / "vs_truth").glob("vehicle_*.png")) and list((out / "plots").glob("track_*.png"))


def test_filter_options(offline, monkeypatch, capsys):
    code = cli(monkeypatch, "demo", "--frames", "15", "--filter", "geometry", "--filter", "ekf", "--no-video",
               "--no-plots", "--no-horizon-state", "--out", "d")
    assert code == 0, capsys.readouterr().err
    doc = json.loads((offline / "d" / "metrics.json").read_text())
    assert list(doc["results"]) == ["geometry", "ekf"] and doc["demo"]["main_filter"] == "geometry"
    assert doc["vertical_model"]["horizon_estimated_online"] is False
    assert not (offline / "d" / "annotated.mp4").exists()
    assert set(read_tracks_csv(offline / "d" / "tracks.csv")["filter"]) <= {"geometry"}
    code = cli(monkeypatch, "demo", "--frames", "15", "--filter", "kalman", "--out", "e")
    assert code == 2 and "--filter" in capsys.readouterr().err
    code = cli(monkeypatch, "demo", "--filter", "sdre", "--all-filters", "--out", "e")
    assert code == 2 and "--all-filters" in capsys.readouterr().err
    code = cli(monkeypatch, "demo", "--frames", "301", "--out", "e")
    assert code == 2 and "300 frames" in capsys.readouterr().err


def _within(measured: dict, golden: dict, where: str) -> None:
    tol = GOLDEN["tolerance"]
    assert abs(measured["n"] - golden["n"]) <= max(3, tol["n_rel"] * golden["n"]), f"{where} n"
    for key in ("long_abs_rel", "lat_mae_m", "long_mae_m", "long_rmse_m"):
        if key in golden:
            worse = f"{where} {key}: {measured[key]:.4f} > {golden[key]}"
            assert measured[key] <= golden[key] + tol[key], worse
    if "delta_1_25" in golden:
        assert measured["delta_1_25"] >= golden["delta_1_25"] - 0.01, f"{where} delta"


@pytest.mark.slow  # about 14 s
def test_golden_demo_metrics(offline):
    res = run_demo(DemoOptions(out_dir=offline / "g", video=False, plots=False), handle_sigint=False)
    doc = res.doc
    summary = res.evaluation.summary
    assert summary.status == "completed" and summary.thread_joined
    assert set(doc["results"]) == set(GOLDEN["results"])
    for key in ("results", "results_near"):
        for f, g in GOLDEN[key].items():
            r = doc[key][f]
            _within(r["overall"], g["overall"], f"{key} {f} overall")
            bins = {f"{b['range_m'][0]:g}-{b['range_m'][1]:g}": b for b in r["bins"]}
            for name, gb in g["bins"].items():
                _within(bins[name], gb, f"{key} {f} {name} m")
    for f in GOLDEN["results"]:
        curly = doc["demo"]["per_vehicle"][f][str(doc["demo"]["curly_vehicle_id"])]
        _within(curly, GOLDEN["curly"][f], f"{f} curly car")
    # every filter saw the very same observations: the filters estimate each, and score the same rows;
    # the geometry may have fewer estimates (a box cut at the bottom whose roof is near the camera's
    # height gives the per-frame inversion no depth; a filter predicts through it)
    counts = doc["counts"]
    assert len({c["n_estimates"] for f, c in counts.items() if f != "geometry"}) == 1
    assert len({c["n_scored"] for c in counts.values()}) == 1
    assert counts["geometry"]["n_estimates"] <= counts["sdre"]["n_estimates"]


def test_a_drive_too_short_to_estimate_anything_writes_valid_outputs(offline):
    # 3 frames: every track is still tentative, nothing is estimated; the scores are empty, not an error
    res = run_demo(DemoOptions(out_dir=offline / "short", n_frames=3, video=False, plots=False),
                   handle_sigint=False)  # fmt: skip
    doc = json.loads((offline / "short" / "metrics.json").read_text())
    assert res.evaluation.summary.status == "completed"
    assert all(doc["results"][f]["overall"]["n"] == 0 for f in doc["results"])
    assert doc["pipeline"]["estimator_us_per_object_step"] is None  # no estimate, no cost: null, not NaN
    assert all(doc["ttc"][f]["n_estimated"] == 0 for f in doc["ttc"])
