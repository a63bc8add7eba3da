"""``frontal3d demo --scenario``: the queue drive, scored per visibility class; a bad name exits 2."""

from __future__ import annotations

import json

from cli_helpers import cli

from frontal3d.pipeline.estimation import FILTERS


def test_an_unknown_scenario_is_a_one_line_error(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    code = cli(monkeypatch, "demo", "--scenario", "jam", "--frames", "5", "--out", "d")
    err = capsys.readouterr().err
    assert code == 2 and "--scenario" in err and "queue" in err and "Traceback" not in err
    assert not (tmp_path / "d" / "metrics.json").exists()


def test_the_queue_scenario_writes_its_scores_by_visibility_class(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    code = cli(monkeypatch, "demo", "--scenario", "queue", "--frames", "30", "--filter", "sdre", "--filter",
               "geometry", "--no-video", "--no-plots", "--out", "q")  # fmt: skip
    out = capsys.readouterr().out
    assert code == 0
    assert "(queue)" in out and "visibility" in out and "the lead car" in out
    doc = json.loads((tmp_path / "q" / "metrics.json").read_text())
    d = doc["demo"]
    assert d["scenario"] == "queue" and d["detection_boxes"] == "visible" and d["key_vehicle_id"] == 1
    assert "cut by the image border included" in doc["selection"]
    assert list(d["per_visibility"]) == ["sdre", "geometry"]
    classes = d["per_visibility"]["sdre"]
    assert list(classes) == ["clear", "hidden_bottom", "truncated"]
    n = sum(c["overall"]["n"] for c in classes.values())
    assert n == doc["results"]["sdre"]["overall"]["n"] > 0
    assert d["visibility_counts"]["hidden_bottom"] > 0  # the van over the lead car's roof
    lead = d["coverage"]["sdre"]["1"]
    assert 0 < lead["n_estimated"] <= lead["n_visible"]
    md = (tmp_path / "q" / "metrics.md").read_text()
    assert "By visibility class" in md and "hidden_bottom" in md and "Coverage" in md
    assert set(FILTERS) >= set(doc["results"])
