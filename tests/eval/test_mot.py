"""Tracking quality (MOTA, IDF1, HOTA) from motmetrics and TrackEval on hand-made cases with known values."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from frontal3d.errors import InputDataError
from frontal3d.eval.mot import HOTA_INSTALL, tracking_metrics

BOX = ["box_x1_px", "box_y1_px", "box_x2_px", "box_y2_px"]


def _rows(items) -> pd.DataFrame:
    """(frame, id, x1) -> a 40x30 px box at x1, y 50."""
    return pd.DataFrame([{"frame": f, "track_id": i, "box_x1_px": float(x), "box_y1_px": 50.0,
                          "box_x2_px": x + 40.0, "box_y2_px": 80.0} for f, i, x in items])  # fmt: skip


def _score(tracks, truth, scored=None, **kw):
    sc = np.ones(len(truth), bool) if scored is None else np.asarray(scored)
    return tracking_metrics(tracks, truth, scored=sc, **kw)


def _two_objects(n=10):
    return _rows([(f, 7, 100 + f) for f in range(n)] + [(f, 8, 300 - f) for f in range(n)])


def test_perfect_tracks():
    truth = _two_objects()
    tracks = truth.assign(track_id=truth["track_id"] + 100)  # the ids need not be the truth's
    m = _score(tracks, truth)
    assert m.mota == 1.0 and m.idf1 == 1.0 and m.motp == pytest.approx(0.0, abs=1e-12)
    assert (m.n_truth, m.n_matches, m.n_false_positives, m.n_misses, m.n_id_switches) == (20, 20, 0, 0, 0)
    assert m.mostly_tracked == 2 and m.n_truth_objects == 2
    if m.hota is not None:
        assert m.hota == pytest.approx(1.0) and m.deta == pytest.approx(1.0) and m.assa == pytest.approx(1.0)


def test_an_identity_switch_halfway():
    truth = _rows([(f, 7, 100) for f in range(10)])
    tracks = _rows([(f, 1 if f < 5 else 2, 100) for f in range(10)])
    m = _score(tracks, truth)
    assert m.n_id_switches == 1 and m.n_false_positives == 0 and m.n_misses == 0
    assert m.mota == pytest.approx(1 - 1 / 10)
    # the best one-to-one identity map keeps 5 of 10: IDF1 = 2*5 / (10 + 10)
    assert m.idf1 == pytest.approx(0.5)
    if m.hota is not None:
        # DetA 1; AssA: each matched box's track covers half its truth: 5 / (10 + 5 - 5) = 0.5
        assert m.deta == pytest.approx(1.0) and m.assa == pytest.approx(0.5)
        assert m.hota == pytest.approx(np.sqrt(0.5))


def test_false_positives_misses_and_the_iou_gate():
    truth = _two_objects(4)
    tracks = pd.concat([
        _rows([(f, 1, 100 + f) for f in range(4)]),  # object 7, exactly
        _rows([(f, 2, 300 - f + 25) for f in range(4)]),  # object 8 shifted 25 of 40 px: IoU 15/65
        _rows([(0, 3, 500)]),  # nothing there
    ])
    m = _score(tracks, truth)
    assert (m.n_matches, m.n_misses, m.n_false_positives) == (4, 4, 5)
    assert m.mota == pytest.approx(1 - (4 + 5) / 8) and m.recall == pytest.approx(0.5)
    assert m.precision == pytest.approx(4 / 9)
    # with a gate below IoU 15/65 the shifted track matches
    m2 = _score(tracks, truth, iou_gate=0.2)
    assert (m2.n_matches, m2.n_misses, m2.n_false_positives) == (8, 0, 1)
    assert m2.motp == pytest.approx(0.5 * (1 - 15 / 65))


def test_tracks_on_unscored_labels_are_ignored_not_false_positives():
    truth = _two_objects(3)
    scored = (truth["track_id"] == 7).to_numpy()  # object 8 is e.g. occluded: not scored
    tracks = truth.assign(track_id=truth["track_id"] + 10)
    m = _score(tracks, truth, scored)
    assert (m.n_truth, m.n_matches, m.n_false_positives, m.n_ignored) == (3, 3, 0, 3)
    assert m.mota == 1.0
    # without the unscored labels the same track boxes are false positives
    m2 = _score(tracks, truth[scored].reset_index(drop=True))
    assert m2.n_false_positives == 3 and m2.n_ignored == 0 and m2.mota == 0.0


def test_rows_without_boxes_are_left_out_and_the_dict_is_json():
    truth = _two_objects(3)
    tracks = truth.copy()
    tracks.loc[0, BOX] = np.nan  # a row without a box (e.g. a --boxes file of contact points)
    m = _score(tracks, truth)
    assert m.n_predictions == 5 and m.n_misses == 1
    d = m.to_dict()
    assert d["mota"] == pytest.approx(m.mota) and d["n_misses"] == 1 and "hota" in d
    assert d["library"].startswith("motmetrics ")


def test_motmetrics_and_trackeval_agree_on_mota_and_idf1():
    te = pytest.importorskip("trackeval", reason=f"HOTA needs trackeval: {HOTA_INSTALL}")
    rng = np.random.default_rng(0)
    truth = _rows([(f, i, 60 * i + 3 * f) for f in range(30) for i in range(4) if rng.random() < 0.9])
    swapped = np.where(truth["frame"] < 15, truth["track_id"], (truth["track_id"] + 1) % 4)
    noisy = truth.assign(track_id=swapped)
    noisy[BOX[0::2]] += rng.normal(0, 6, (len(noisy), 1))
    noisy = noisy[rng.random(len(noisy)) < 0.85]
    m = _score(noisy, truth)
    assert m.hota is not None and 0 < m.hota < 1 and m.library.endswith(f"trackeval {te.__version__}")
    # TrackEval's own CLEAR and Identity metrics on the same frames (ids 0..n-1, IoU similarity)
    from frontal3d.perception.association import iou_matrix

    frames = sorted(set(truth["frame"]) | set(noisy["frame"]))
    g_all, t_all = np.unique(truth["track_id"]), np.unique(noisy["track_id"])
    data = {"gt_ids": [], "tracker_ids": [], "similarity_scores": [], "num_timesteps": len(frames),
            "num_gt_ids": g_all.size, "num_tracker_ids": t_all.size, "num_gt_dets": len(truth),
            "num_tracker_dets": len(noisy)}  # fmt: skip
    for f in frames:
        g, t = truth[truth["frame"] == f], noisy[noisy["frame"] == f]
        data["gt_ids"].append(np.searchsorted(g_all, g["track_id"].to_numpy()))
        data["tracker_ids"].append(np.searchsorted(t_all, t["track_id"].to_numpy()))
        iou = iou_matrix(g[BOX].to_numpy(), t[BOX].to_numpy())
        data["similarity_scores"].append(iou.reshape(len(g), len(t)))
    clear = te.metrics.CLEAR().eval_sequence(data)
    ident = te.metrics.Identity().eval_sequence(data)
    assert m.mota == pytest.approx(clear["MOTA"], abs=1e-9)
    assert m.n_id_switches == clear["IDSW"] and m.n_false_positives == clear["CLR_FP"]
    assert m.idf1 == pytest.approx(ident["IDF1"], abs=1e-9)


def test_errors():
    truth = _two_objects(2)
    with pytest.raises(InputDataError, match="tracks lacks columns"):
        _score(truth.drop(columns=["box_x1_px"]), truth)
    with pytest.raises(InputDataError, match="3 scored flags for 4 truth rows"):
        _score(truth, truth, np.ones(3, bool))


def test_tracks_in_dontcare_regions_are_ignored():
    truth = _rows([(f, 7, 100) for f in range(4)])
    tracks = pd.concat([
        _rows([(f, 1, 100) for f in range(4)]),
        _rows([(f, 2, 400) for f in range(4)]),  # a far car nobody labelled, inside a region
        _rows([(f, 3, 520) for f in range(4)]),  # a quarter of it inside the region: a false positive
    ])
    regions = pd.DataFrame({"frame": [0, 1, 2, 3], "box_x1_px": 390.0, "box_y1_px": 40.0,
                            "box_x2_px": 530.0, "box_y2_px": 90.0})  # fmt: skip
    m = _score(tracks, truth, ignore_regions=regions)
    assert (m.n_matches, m.n_false_positives, m.n_ignored_regions, m.n_ignored) == (4, 4, 4, 0)
    assert m.mota == pytest.approx(1 - 4 / 4)
    # a track box matching a scored box is never ignored, even inside a region
    m2 = _score(tracks, truth, ignore_regions=regions.assign(box_x1_px=0.0))
    assert m2.n_matches == 4 and m2.n_ignored_regions == 4 and m2.n_false_positives == 4
    m3 = _score(tracks, truth, ignore_regions=regions, region_overlap=0.2)
    assert m3.n_ignored_regions == 8 and m3.n_false_positives == 0
    with pytest.raises(InputDataError, match="ignore_regions lacks columns"):
        _score(tracks, truth, ignore_regions=regions.drop(columns=["frame"]))


def test_nothing_to_score_is_undefined_not_perfect():
    empty = _rows([]).reindex(columns=["frame", "track_id", *BOX])
    for tracks in (empty, _rows([(0, 1, 100)])):
        d = _score(tracks, empty).to_dict()
        assert d["mota"] is None and d["n_truth"] == 0
        assert d["hota"] is None  # NaN (or not computed) -> null in metrics.json


def test_without_trackeval_hota_is_none_and_the_reports_say_how_to_get_it(monkeypatch):
    import sys
    from types import SimpleNamespace

    from frontal3d.eval.report import _tracking_table, tracking_line

    monkeypatch.setitem(sys.modules, "trackeval", None)  # as if not installed
    truth = _two_objects(3)
    m = _score(truth, truth)
    assert m.hota is None and m.deta is None and m.mota == 1.0 and "trackeval" not in m.library
    ev = SimpleNamespace(tracking=m, filters=("switched_sdre",))
    line = tracking_line(ev)
    assert line.startswith("MOTA 1.000, IDF1 1.000, HOTA not computed (pip install --no-deps")
    lines: list[str] = []
    _tracking_table(ev, lines)
    assert lines[-2].startswith("| 1.000 | 1.000 | – | – | – |") and HOTA_INSTALL in lines[0]
