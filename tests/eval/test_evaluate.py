"""``evaluate`` is the ``run`` pipeline plus scoring: units, the one-path tests, a golden on KITTI 0000."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from frontal3d.cli import app
from frontal3d.errors import DependencyError, InputDataError
from frontal3d.eval.consistency import CONSISTENCY_KEYS
from frontal3d.eval.evaluate import CUE_SETS, cue_set_name, observation_table
from frontal3d.eval.metrics import METRIC_KEYS, RANGE_BINS_M, REFERENCES
from frontal3d.pipeline import observation_batch
from frontal3d.pipeline.estimation import FILTERS

GOLDEN = json.loads((Path(__file__).parent / "golden_kitti_0000_truth_boxes.json").read_text())
RESULT_KEYS = ("results", "results_near", "results_center", "results_low_corner")


def test_cue_set_names():
    assert cue_set_name(["height", "contact"]) == "contact+height"
    assert list(CUE_SETS) == ["contact", "height", "contact+height"]
    for bad in ([], ["depth"], ["contact", "contact"]):
        with pytest.raises(InputDataError, match="cues"):
            cue_set_name(bad)


def test_observation_table_holds_the_fed_rows():
    b0 = observation_batch(
        0,
        0.0,
        track_ids=[4, 5],
        box_xyxy=[[10, 10, 30, 40], [50, 20, 80, 99.5]],
        class_names=["Car", "van"],
        image_size=(100, 100),
    )
    b1 = observation_batch(
        1, 0.1, track_ids=[], box_xyxy=np.zeros((0, 4)), class_names=[], image_size=(100, 100)
    )
    t = observation_table([b0, b1])
    # 5 touches the bottom: observed too (through its roof row and width)
    assert t[["frame", "track_id", "class"]].values.tolist() == [[0, 4, "car"], [0, 5, "van"]]
    assert t[["box_x1_px", "box_y2_px"]].values.tolist() == [[10.0, 40.0], [50.0, 99.5]]
    assert len(observation_table([b1])) == 0


# ---------------------------------------------------------------------------------- KITTI
def _check_schema(doc: dict, filters: tuple[str, ...]) -> None:
    assert isinstance(doc["sequence"], str) and doc["boxes"] in ("truth", "detector")
    assert "Car" in doc["selection"] and "occluded <= 1" in doc["selection"]
    assert doc["references"] == list(REFERENCES) and "nearest footprint point" in doc["truth_reference"]
    assert set(doc["results"]) == set(filters)
    for key in RESULT_KEYS:
        for f in filters:
            bins = doc[key][f]["bins"]
            assert [b["range_m"] for b in bins] == [list(map(float, r)) for r in RANGE_BINS_M]
            for rec in [*bins, doc[key][f]["overall"]]:
                assert set(METRIC_KEYS) <= set(rec)
                assert isinstance(rec["n"], int)
                for k in METRIC_KEYS[1:]:
                    assert rec[k] is None or isinstance(rec[k], float)
    assert set(doc["consistency"]) == set(filters)
    for f in filters:
        c = doc["consistency"][f]
        assert [b["range_m"] for b in c["bins"]] == [list(map(float, r)) for r in RANGE_BINS_M]
        assert set(c["overall"]) == set(CONSISTENCY_KEYS)
        for rec in [*c["bins"], c["overall"]]:
            assert set(rec) - {"range_m"} == set(CONSISTENCY_KEYS)
            assert rec["n"] == 0 or 0.0 <= rec["coverage_z"] <= 1.0 and rec["nees"] >= 0.0
    assert set(doc["ttc"]) == set(filters)
    for f in filters:
        t = doc["ttc"][f]
        assert 0 <= t["n_estimated"] <= t["n_truth"] and t["horizon_s"] == 6.0


def _within(measured: dict, golden: dict, where: str) -> None:
    """Fail when a metric is worse than its golden value beyond the tolerance."""
    tol = {"long_abs_rel": 0.003, "lat_mae_m": 0.02, "long_mae_m": 0.05, "long_rmse_m": 0.06}
    assert measured["n"] == golden["n"], where
    for k, t in tol.items():
        if k in golden:
            assert measured[k] <= golden[k] + t, f"{where} {k}: {measured[k]:.4f} > {golden[k]} + {t}"
    if "delta_1_25" in golden:
        assert measured["delta_1_25"] >= golden["delta_1_25"] - 0.01, where


@pytest.fixture(scope="module")
def truth_box_run(kitti_dir, tmp_path_factory) -> tuple[dict, Path]:
    out = tmp_path_factory.mktemp("eval_truth_boxes")
    # --kitti DIR and --boxes oracle: the older spelling of SOURCE and --boxes truth
    r = CliRunner().invoke(
        app,
        [
            "evaluate",
            "--kitti",
            str(kitti_dir),
            "--boxes",
            "oracle",
            "--all-filters",
            "--out",
            str(out),
            "--no-plots",
        ],
    )
    assert r.exit_code == 0, r.output
    return json.loads((out / "metrics.json").read_text()), out


def test_truth_box_metrics_json_is_valid(truth_box_run):
    doc, out = truth_box_run
    _check_schema(doc, FILTERS)
    assert doc["boxes"] == "truth" and doc["cues"] == "contact+height+width"
    # 262 scored labels, all observed: the one whose bottom is within 2 px of the lower border is
    # observed through its roof row and width (the old border rule dropped it)
    assert doc["matching"]["n_scored_labels"] == 262 and doc["matching"]["n_scored_labels_missed"] == 0
    assert set(doc["ablation"]) == set(FILTERS)
    assert set(doc["ablation"]["ekf"]) == {*CUE_SETS, "contact+height+width"}
    assert doc["ego_motion"].startswith("poses:")
    md = (out / "metrics.md").read_text()
    for f in FILTERS:  # the Markdown tables carry the same numbers as metrics.json
        o = doc["results"][f]["overall"]
        assert f"| {f} | " in md and f"{100 * o['long_abs_rel']:.1f} / {o['lat_mae_m']:.2f} |" in md
    # the tracking quality, one table per reference, the intervals' and the TTC tables, the ablation
    n_rows = 2 + (len(REFERENCES) + 2) * (1 + len(FILTERS)) + 1 + len(FILTERS) * (len(CUE_SETS) + 1)
    assert md.count("\n| ") == n_rows
    # tracking quality of the truth boxes: every scored box (the one at the lower border is observed
    # through its roof row), no false positive (the truck and occluded labels' boxes are ignored),
    # no identity switch
    t = doc["tracking"]
    assert (t["n_truth"], t["n_matches"], t["n_misses"]) == (262, 262, 0)
    assert t["n_false_positives"] == 0 and t["n_id_switches"] == 0 and t["n_ignored"] > 0
    assert t["mota"] == pytest.approx(1.0) and t["library"].startswith("motmetrics ")
    assert f"| {t['mota']:.3f} | {t['idf1']:.3f} |" in md.split("Tracking quality")[1]
    for f in FILTERS:
        t = doc["ttc"][f]
        assert f"| {f} | {t['n_truth']} | {t['n_estimated']} | " in md.split("Time to collision")[1]
    for f in FILTERS:  # the intervals' table too
        c = doc["consistency"][f]["overall"]
        cell = f"{100 * c['coverage_z']:.0f} / {100 * c['coverage_x']:.0f} / {c['nees']:.3g} |"
        assert cell in md.split("95 % intervals")[1].split(f"| {f} |")[1].splitlines()[0]
    est = pd.read_csv(out / "estimates.csv")
    # the main cue set estimates all 262; the ablation's sets without the width cue 261 (no depth cue
    # in the box cut at the bottom)
    assert set(est["filter"]) == set(FILTERS) and len(est) == (262 + 261 * len(CUE_SETS)) * len(FILTERS)
    # the run's own outputs are there too
    assert (out / "tracks.csv").is_file() and (out / "tracks.parquet").is_file()


def test_truth_box_metrics_do_not_regress(truth_box_run):
    doc, _ = truth_box_run
    for f in FILTERS:
        for key in ("results", "results_near"):
            g = GOLDEN[key][f]
            _within(doc[key][f]["overall"], g["overall"], f"{key} {f} overall")
            for b in doc[key][f]["bins"]:
                name = f"{int(b['range_m'][0])}-{int(b['range_m'][1])}"
                if name in g["bins"]:
                    _within(b, g["bins"][name], f"{key} {f} {name} m")
                else:
                    assert b["n"] == 0, name
        for key in ("results_center", "results_low_corner"):
            assert doc[key][f]["overall"]["long_abs_rel"] <= GOLDEN[key][f]["long_abs_rel"] + 0.003, key
        for cue, ga in GOLDEN["ablation"][f].items():
            m = doc["ablation"][f][cue]["overall"]
            assert m["long_abs_rel"] <= ga["long_abs_rel"] + 0.005, (f, cue)
            assert m["lat_mae_m"] <= ga["lat_mae_m"] + 0.03, (f, cue)


def test_evaluate_estimates_equal_run_on_the_same_boxes(kitti_dir, tmp_path, truth_box_run):
    """The one path: `run --boxes FILE` with the truth boxes writes exactly the tracks.csv that
    `evaluate --boxes truth` writes for its first filter (switched SDRE), and those are the estimates
    evaluate scores."""
    from frontal3d.eval.truth import kitti_truth
    from frontal3d.io.kitti import KittiSequence

    boxes = kitti_truth(KittiSequence.open(kitti_dir)).tracked_boxes().write_csv(tmp_path / "boxes.csv")
    out = tmp_path / "run"
    r = CliRunner().invoke(
        app, ["run", str(kitti_dir), "--boxes", str(boxes), "--out", str(out), "--no-video", "--no-plots"]
    )
    assert r.exit_code == 0, r.output
    _, ev_out = truth_box_run
    assert (out / "tracks.csv").read_bytes() == (ev_out / "tracks.csv").read_bytes()
    run = pd.read_csv(out / "tracks.csv")
    est = pd.read_csv(ev_out / "estimates.csv")
    est = est[(est["filter"] == "switched_sdre") & (est["cues"] == "contact+height+width")]
    j = est.merge(run, on=["frame", "track_id"], suffixes=("", "_run"))
    assert len(j) == len(est) > 250
    np.testing.assert_allclose(j["z_long_m"], j["z_long_m_run"], atol=5e-5)  # the CSV's 4 decimals
    np.testing.assert_allclose(j["x_lat_m"], j["x_lat_m_run"], atol=5e-5)


@pytest.mark.slow  # about 15 s: the detector, twice
def test_evaluate_with_detector_boxes_is_the_run(kitti_dir, tmp_path):
    from frontal3d.perception.detectors.ssd_mobilenet import find_ssd_model_files

    try:
        find_ssd_model_files()
    except DependencyError as exc:
        pytest.skip(f"detector model files not installed: {exc}")
    runner = CliRunner()
    out = tmp_path / "det"
    r = runner.invoke(
        app,
        [
            "evaluate",
            str(kitti_dir),
            "--boxes",
            "detector",
            "--filter",
            "switched_sdre",
            "--no-ablation",
            "--no-plots",
            "--format",
            "kitti",
            "--format",
            "mot",
            "--out",
            str(out),
        ],
    )
    assert r.exit_code == 0, r.output
    doc = json.loads((out / "metrics.json").read_text())
    _check_schema(doc, ("switched_sdre",))
    # the main run's formats are written too, one line per row of its tracks.csv
    n_rows = len(pd.read_csv(out / "tracks.csv"))
    for name in ("tracks_kitti.txt", "tracks_mot.txt"):
        assert len((out / name).read_text().splitlines()) == n_rows > 0, name
    m = doc["matching"]
    # measured (adaptive schedule, tentative rows from 0.7, --enhance auto): 237 of the 262 scored
    # labels matched (IoU >= 0.5; 226 with --enhance none, 180 with the fixed schedule); depth abs-rel
    # vs the nearest footprint point 11.3 %, lateral 0.85 m (vs the near-edge midpoint 12.1 %, 0.66 m;
    # --enhance none: 12.4 %, 0.90 m and 13.0 %, 0.70 m)
    assert m["n_matched_scored"] >= 230
    assert doc["results"]["switched_sdre"]["overall"]["long_abs_rel"] < 0.125
    assert doc["results_near"]["switched_sdre"]["overall"]["long_abs_rel"] < 0.13
    assert doc["results_near"]["switched_sdre"]["overall"]["lat_mae_m"] < 0.72
    # tracking quality (measured with the adaptive schedule and --enhance auto: MOTA -0.011, IDF1 0.511,
    # recall 0.905, 237 false positives, 315 track boxes in DontCare regions; --enhance none: MOTA
    # -0.126, IDF1 0.511, recall 0.863; the fixed schedule and none: MOTA 0.053, IDF1 0.590, recall
    # 0.69); the same numbers from the tracks.csv written (its box columns) and the KITTI truth: one path
    from frontal3d.eval.mot import tracking_metrics
    from frontal3d.eval.truth import kitti_truth
    from frontal3d.io.kitti import KittiSequence

    t = doc["tracking"]
    assert t["mota"] > -0.05 and t["idf1"] > 0.48 and t["recall"] > 0.88 and t["n_ignored_regions"] > 250
    gt = kitti_truth(KittiSequence.open(kitti_dir))
    again = tracking_metrics(pd.read_csv(out / "tracks.csv"), gt.table, scored=gt.table["scored"].to_numpy(),
                             ignore_regions=gt.ignore_regions).to_dict()  # fmt: skip
    for k in ("mota", "idf1", "hota", "motp"):
        assert again[k] == pytest.approx(t[k], abs=2e-3) if t[k] is not None else again[k] is None, k
    for k in ("n_matches", "n_false_positives", "n_misses", "n_id_switches", "n_ignored_regions"):
        assert again[k] == t[k], k
    run = tmp_path / "run"
    r = runner.invoke(app, ["run", str(kitti_dir), "--out", str(run), "--no-video", "--no-plots"])
    assert r.exit_code == 0, r.output
    assert (run / "tracks.csv").read_bytes() == (out / "tracks.csv").read_bytes()


@pytest.mark.slow  # about 9 s: the detector over the sequence
def test_evaluate_a_users_drive_with_a_truth_csv(kitti_dir, tmp_path, truth_box_run):
    """A drive of one's own: KITTI's images as a plain image folder, a camera JSON, the pose file and
    a truth CSV (the nearest footprint points, with boxes). Scores as the KITTI-folder run does."""
    from frontal3d.eval.truth import kitti_truth
    from frontal3d.io.kitti import KittiSequence

    seq = KittiSequence.open(kitti_dir)
    gt = kitti_truth(seq)
    t = gt.scored_rows()
    csv = tmp_path / "truth.csv"
    pd.DataFrame(
        {
            "frame": t["frame"],
            "object_id": t["track_id"],
            "class": t["class"],
            "z_m": t["z_nearest_m"],
            "x_m": t["x_nearest_m"],
            "x1_px": t["box_x1_px"],
            "y1_px": t["box_y1_px"],
            "x2_px": t["box_x2_px"],
            "y2_px": t["box_y2_px"],
        }
    ).to_csv(csv, index=False)
    i = seq.intrinsics
    cam = tmp_path / "cam.json"
    cam.write_text(json.dumps({"fx": i.fx, "fy": i.fy, "cx": i.cx, "cy": i.cy, "camera_height_m": 1.65}))
    out = tmp_path / "own"
    fps = 1.0 / float(np.median(np.diff(seq.timestamps_s)))
    r = CliRunner().invoke(
        app,
        [
            "evaluate",
            str(kitti_dir / "image_03"),
            "--calib",
            str(cam),
            "--fps",
            str(fps),
            "--truth",
            str(csv),
            "--boxes",
            "detector",
            "--filter",
            "sdre",
            "--no-ablation",
            "--ego-kitti-poses",
            str(seq.pose_path),
            "--no-plots",
            "--out",
            str(out),
        ],
    )
    if r.exit_code != 0 and "DependencyError" in str(r.exception):
        pytest.skip(f"detector model files not installed: {r.exception}")
    assert r.exit_code == 0, r.output
    doc = json.loads((out / "metrics.json").read_text())
    assert doc["references"] == ["given"] and doc["matching"]["n_scored_labels"] == 262
    # measured: 180 matched, depth abs-rel 12.3 % vs the KITTI folder's 12.3 % (SDRE, nearest point)
    assert doc["matching"]["n_matched_scored"] >= 170
    assert doc["results"]["sdre"]["overall"]["long_abs_rel"] < 0.135


@pytest.mark.slow  # about 9 s: calibrate, evaluate, plots
def test_evaluate_with_calibration_plots_and_no_ego(kitti_dir, tmp_path):
    runner = CliRunner()
    calib = tmp_path / "calib.json"
    assert runner.invoke(app, ["calibrate", "--kitti", str(kitti_dir), "--out", str(calib)]).exit_code == 0
    out = tmp_path / "ev"
    r = runner.invoke(
        app,
        [
            "evaluate",
            str(kitti_dir),
            "--boxes",
            "truth",
            "--filter",
            "switched_sdre",
            "--filter",
            "geometry",
            "--calib",
            str(calib),
            "--no-ego",
            "--no-ablation",
            "--out",
            str(out),
        ],
    )
    assert r.exit_code == 0, r.output
    doc = json.loads((out / "metrics.json").read_text())
    _check_schema(doc, ("switched_sdre", "geometry"))
    assert "ablation" not in doc
    assert doc["vertical_model"]["kind"] == "double_exponential"
    assert doc["ego_motion"].startswith("none")
    # measured: switched SDRE 6.5 %, geometry 6.3 % vs the nearest point (in-sample fit, no ego)
    assert doc["results"]["switched_sdre"]["overall"]["long_abs_rel"] < 0.075
    assert (out / "error_vs_range.png").stat().st_size > 10_000
    assert len(list((out / "tracks").glob("track_*.png"))) == 10


def test_evaluate_cli_errors(kitti_dir, tmp_path):
    runner = CliRunner()
    base = ["evaluate", str(kitti_dir), "--out", str(tmp_path / "x"), "--no-plots", "--boxes", "truth"]
    cases = [
        ([*base, "--filter", "kalman"], "--filter"),
        ([*base, "--filter", "ekf", "--all-filters"], "not both"),
        ([*base, "--vertical", "fitted"], "needs --calib"),
        ([*base, "--cues", "depth"], "cues"),
        ([*base, "--boxes", "lidar"], "--boxes"),
        ([*base, "--kitti", str(kitti_dir)], "give the source once"),
        (["evaluate", str(kitti_dir / "image_03"), "--out", str(tmp_path / "y")], "--calib"),
    ]
    for args, match in cases:
        r = runner.invoke(app, args)
        assert r.exit_code != 0 and match in str(r.exception), (args, r.exception)
    cam = tmp_path / "cam.json"
    cam.write_text(json.dumps({"fx": 360.0, "fy": 360.0, "cx": 310.0, "cy": 93.0}))
    r = runner.invoke(
        app,
        [
            "evaluate",
            str(kitti_dir / "image_03"),
            "--calib",
            str(cam),
            "--fps",
            "10",
            "--out",
            str(tmp_path / "z"),
        ],
    )
    assert r.exit_code != 0 and "--truth FILE" in str(r.exception)


def test_config_doc_is_json_also_with_an_infinite_coasting_limit():
    import math

    from frontal3d.eval.evaluate import config_doc
    from frontal3d.pipeline.estimation import EstimatorConfig

    doc = config_doc(EstimatorConfig(max_coast_s=math.inf))
    assert doc["max_coast_s"] == "inf" and "filter" not in doc
    json.dumps(doc, allow_nan=False)
