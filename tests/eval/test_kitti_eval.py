"""Tests of frontal3d.eval.kitti_eval and ``frontal3d evaluate``: units on synthetic tables, and a
golden regression on KITTI sequence 0000 (skipped when the shared data is absent)."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest
from typer.testing import CliRunner

from frontal3d.cli import app
from frontal3d.errors import DependencyError, InputDataError
from frontal3d.eval.kitti_eval import (
    CUE_SETS,
    OBSERVATION_COLUMNS,
    cue_set_name,
    match_to_truth,
    oracle_observations,
    score,
    scored_mask,
)
from frontal3d.eval.metrics import METRIC_KEYS, RANGE_BINS_M
from frontal3d.pipeline.estimation import FILTERS

GOLDEN = json.loads((Path(__file__).parent / "golden_kitti_0000_oracle.json").read_text())


def _gt() -> pd.DataFrame:
    """Three labels in frame 0: a scored car, an occluded van (not scored), a clipped car."""
    return pd.DataFrame({
        "frame": [0, 0, 0], "track_id": [1, 2, 3], "type": ["Car", "Van", "Car"],
        "occluded": [0, 2, 1], "truncated": [0.0, 0.0, 0.0], "box2d_clipped": [False, False, True],
        "box2d_x1_px": [100.0, 300.0, 0.0], "box2d_y1_px": [80.0, 70.0, 90.0],
        "box2d_x2_px": [140.0, 360.0, 30.0], "box2d_y2_px": [110.0, 120.0, 150.0],
        "z_near_m": [20.0, 12.0, 8.0], "x_near_m": [-3.0, 2.0, -4.0],
        "z_center_m": [22.0, 14.0, 10.0], "x_center_m": [-3.2, 2.3, -4.1],
        "z_low_m": [19.8, 11.5, 7.9], "x_low_m": [-2.2, 1.2, -3.5],
    })  # fmt: skip


def test_selection_and_oracle_observations():
    gt = _gt()
    assert scored_mask(gt).tolist() == [True, False, False]
    obs = oracle_observations(gt)
    assert list(obs.columns) == list(OBSERVATION_COLUMNS)
    assert len(obs) == 1
    row = obs.iloc[0]
    assert (row.u_px, row.v_px, row.h_px) == (120.0, 110.0, 30.0)
    assert row.class_name == "car" and row.usable


def test_detector_matching_ignores_unscored_labels_and_counts_false_positives():
    gt = _gt()
    obs = pd.DataFrame({
        "frame": [0, 0, 0], "track_id": [10, 11, 12], "class_name": ["car"] * 3,
        "u_px": [121.0, 331.0, 500.0], "v_px": [111.0, 121.0, 100.0], "h_px": [30.0, 50.0, 10.0],
        "box_x1_px": [101.0, 302.0, 490.0], "box_y1_px": [81.0, 71.0, 90.0],
        "box_x2_px": [141.0, 361.0, 510.0], "box_y2_px": [111.0, 121.0, 100.0],
        "usable": [True, True, True],
    })  # fmt: skip
    m, counts = match_to_truth(obs, gt, boxes="detector")
    assert m["track_id"].tolist() == [10] and m["gt_track_id"].tolist() == [1]
    assert m["z_near_m"].tolist() == [20.0] and m["x_center_m"].tolist() == [-3.2]
    assert counts == {"n_observations": 3, "n_matched_scored": 1, "n_matched_unscored": 1,
                      "n_unmatched": 1, "n_scored_labels": 1, "n_scored_labels_missed": 0}
    mo, co = match_to_truth(oracle_observations(gt), gt, boxes="oracle")
    assert mo["gt_track_id"].tolist() == [1] and co["n_matched_scored"] == 1
    with pytest.raises(InputDataError, match="boxes"):
        match_to_truth(obs, gt, boxes="lidar")  # type: ignore[arg-type]


def test_score_against_every_reference():
    matches = pd.DataFrame({"frame": [0, 1], "track_id": [1, 1], "gt_track_id": [1, 1],
                            "z_near_m": [20.0, 10.0], "x_near_m": [1.0, 1.0],
                            "z_center_m": [22.0, 12.0], "x_center_m": [1.5, 1.5],
                            "z_low_m": [19.0, 9.0], "x_low_m": [0.5, 0.5]})
    est = pd.DataFrame({"frame": [0, 1, 2], "track_id": [1, 1, 1], "z_long_m": [21.0, 10.5, 9.0],
                        "x_lat_m": [1.2, 0.9, 1.0]})
    j, m = score(est, matches)
    assert len(j) == 2  # frame 2 has no truth
    assert m["near"].overall.long_abs_rel == pytest.approx(0.05)
    assert m["near"].overall.lat_mae_m == pytest.approx(0.15)
    assert m["center"].overall.long_mae_m == pytest.approx(1.25)
    assert m["low"].overall.long_mae_m == pytest.approx(1.75)
    assert m["low"].overall.lat_mae_m == pytest.approx(0.55)
    assert m["near"].bin(10, 20).n == 1 and m["near"].bin(20, 30).n == 1


def test_cue_set_names():
    assert cue_set_name(["height", "contact"]) == "contact+height"
    assert list(CUE_SETS) == ["contact", "height", "contact+height"]
    for bad in ([], ["depth"], ["contact", "contact"]):
        with pytest.raises(InputDataError, match="cues"):
            cue_set_name(bad)


# ---------------------------------------------------------------------------------- KITTI
def _check_schema(doc: dict, filters: tuple[str, ...]) -> None:
    assert isinstance(doc["sequence"], str) and doc["boxes"] in ("oracle", "detector")
    assert "Car" in doc["selection"] and "occluded <= 1" in doc["selection"]
    assert set(doc["results"]) == set(filters)
    for res in (doc["results"], doc["results_center"], doc["results_low_corner"]):
        for f in filters:
            bins = res[f]["bins"]
            assert [b["range_m"] for b in bins] == [list(map(float, r)) for r in RANGE_BINS_M]
            for rec in [*bins, res[f]["overall"]]:
                assert set(METRIC_KEYS) <= set(rec)
                assert isinstance(rec["n"], int)
                for k in METRIC_KEYS[1:]:
                    assert rec[k] is None or isinstance(rec[k], float)


def _within(measured: dict, golden: dict, where: str) -> None:
    """Fail when a metric is worse than its golden value beyond the tolerance."""
    tol = {"long_abs_rel": 0.003, "lat_mae_m": 0.02, "long_mae_m": 0.05, "long_rmse_m": 0.06}
    assert measured["n"] == golden["n"], where
    for k, t in tol.items():
        if k in golden:
            assert measured[k] <= golden[k] + t, f"{where} {k}: {measured[k]:.4f} > {golden[k]} + {t}"
    assert measured["delta_1_25"] >= golden["delta_1_25"] - 0.01, where


@pytest.fixture(scope="module")
def oracle_run(kitti_dir, tmp_path_factory) -> tuple[dict, Path]:
    out = tmp_path_factory.mktemp("eval_oracle")
    r = CliRunner().invoke(app, ["evaluate", "--kitti", str(kitti_dir), "--boxes", "oracle",
                                 "--all-filters", "--out", str(out), "--no-plots"])
    assert r.exit_code == 0, r.output
    return json.loads((out / "metrics.json").read_text()), out


def test_oracle_metrics_json_is_valid(oracle_run):
    doc, out = oracle_run
    _check_schema(doc, FILTERS)
    assert doc["boxes"] == "oracle" and doc["cues"] == "contact+height"
    assert doc["matching"]["n_scored_labels"] == 262 and doc["matching"]["n_scored_labels_missed"] == 0
    assert set(doc["ablation"]) == set(FILTERS)
    assert set(doc["ablation"]["ekf"]) == set(CUE_SETS)
    assert doc["ego_motion"].startswith("poses:")
    assert (out / "estimates.csv").is_file()
    md = (out / "metrics.md").read_text()
    for f in FILTERS:  # the Markdown tables carry the same numbers as metrics.json
        o = doc["results"][f]["overall"]
        assert f"| {f} | " in md and f"{100 * o['long_abs_rel']:.1f} / {o['lat_mae_m']:.2f} |" in md
    assert md.count("\n| ") == 2 * (1 + len(FILTERS)) + 1 + len(FILTERS) * len(CUE_SETS)
    est = pd.read_csv(out / "estimates.csv")
    assert set(est["filter"]) == set(FILTERS) and len(est) == 262 * len(FILTERS) * len(CUE_SETS)


def test_oracle_metrics_do_not_regress(oracle_run):
    doc, _ = oracle_run
    for f in FILTERS:
        g = GOLDEN["results"][f]
        _within(doc["results"][f]["overall"], g["overall"], f"{f} overall")
        for b in doc["results"][f]["bins"]:
            key = f"{int(b['range_m'][0])}-{int(b['range_m'][1])}"
            if key in g["bins"]:
                _within(b, g["bins"][key], f"{f} {key} m")
            else:
                assert b["n"] == 0, key
        for ref in ("results_center", "results_low_corner"):
            assert doc[ref][f]["overall"]["long_abs_rel"] <= GOLDEN[ref][f]["long_abs_rel"] + 0.003, ref
        for cue, ga in GOLDEN["ablation"][f].items():
            m = doc["ablation"][f][cue]["overall"]
            assert m["long_abs_rel"] <= ga["long_abs_rel"] + 0.005, (f, cue)
            assert m["lat_mae_m"] <= ga["lat_mae_m"] + 0.03, (f, cue)


@pytest.mark.slow  # about 5.5 s
def test_evaluate_with_calibration_plots_and_no_ego(kitti_dir, tmp_path):
    runner = CliRunner()
    calib = tmp_path / "calib.json"
    assert runner.invoke(app, ["calibrate", "--kitti", str(kitti_dir), "--out", str(calib)]).exit_code == 0
    out = tmp_path / "ev"
    r = runner.invoke(app, ["evaluate", "--kitti", str(kitti_dir), "--filter", "switched_sdre",
                            "--filter", "geometry", "--calib", str(calib), "--no-ego", "--no-ablation",
                            "--out", str(out)])
    assert r.exit_code == 0, r.output
    doc = json.loads((out / "metrics.json").read_text())
    _check_schema(doc, ("switched_sdre", "geometry"))
    assert "ablation" not in doc
    assert doc["vertical_model"]["kind"] == "double_exponential"
    assert doc["ego_motion"].startswith("none")
    # measured: switched SDRE 6.6 %, geometry 6.6 % overall (in-sample fit, no ego-motion)
    assert doc["results"]["switched_sdre"]["overall"]["long_abs_rel"] < 0.075
    assert (out / "error_vs_range.png").stat().st_size > 10_000
    assert len(list((out / "tracks").glob("track_*.png"))) == 10


def test_evaluate_cli_errors(kitti_dir, tmp_path):
    runner = CliRunner()
    base = ["evaluate", "--kitti", str(kitti_dir), "--out", str(tmp_path / "x"), "--no-plots"]
    r = runner.invoke(app, [*base, "--filter", "kalman"])
    assert r.exit_code != 0 and "filters" in str(r.exception)
    r = runner.invoke(app, [*base, "--filter", "ekf", "--all-filters"])
    assert r.exit_code != 0 and "not both" in str(r.exception)
    r = runner.invoke(app, [*base, "--vertical", "fitted"])
    assert r.exit_code != 0 and "needs --calib" in str(r.exception)
    r = runner.invoke(app, [*base, "--cues", "depth"])
    assert r.exit_code != 0 and "cues" in str(r.exception)


@pytest.mark.slow
def test_evaluate_with_detector_boxes(kitti_dir, tmp_path):
    from frontal3d.perception.detectors.ssd_mobilenet import find_ssd_model_files

    try:
        find_ssd_model_files()
    except DependencyError as exc:
        pytest.skip(f"detector model files not installed: {exc}")
    out = tmp_path / "det"
    r = CliRunner().invoke(app, ["evaluate", "--kitti", str(kitti_dir), "--boxes", "detector",
                                 "--filter", "switched_sdre", "--no-ablation", "--no-plots",
                                 "--out", str(out)])
    assert r.exit_code == 0, r.output
    doc = json.loads((out / "metrics.json").read_text())
    _check_schema(doc, ("switched_sdre",))
    m = doc["matching"]
    # measured: 180 of the 262 scored labels matched (IoU >= 0.5), depth abs-rel 13.1 %, lateral 0.65 m
    assert m["n_matched_scored"] >= 170
    assert doc["results"]["switched_sdre"]["overall"]["long_abs_rel"] < 0.14
    assert doc["results"]["switched_sdre"]["overall"]["lat_mae_m"] < 0.70
