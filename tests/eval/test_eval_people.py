"""Pedestrians and cyclists on KITTI 0000: the truth of ``--classes person,bicycle`` and its scores.

Floors and ceilings from the measured values (docs/evaluation.md, "Pedestrians and cyclists").
"""

from __future__ import annotations

import numpy as np
import pytest

from frontal3d.errors import InputDataError
from frontal3d.eval.truth import KITTI_SCORED_CLASSES, kitti_truth, kitti_types_for


def test_kitti_types_of_the_detector_classes():
    assert kitti_types_for(("car", "bus", "truck")) == (KITTI_SCORED_CLASSES, ("Car", "Van", "Truck"))
    people = (("Pedestrian", "Cyclist"), ("Pedestrian", "Person_sitting", "Cyclist"))
    assert kitti_types_for(("person", "bicycle")) == people
    assert kitti_types_for(("bicycle", "motorcycle"))[0] == ("Cyclist",)
    with pytest.raises(InputDataError, match="no KITTI label type to score them against.*no motorcycle"):
        kitti_types_for(("motorcycle",))


@pytest.mark.data
def test_kitti_truth_of_people(kitti_dir):
    from frontal3d.io.kitti import KittiSequence

    seq = KittiSequence.open(kitti_dir)
    gt = kitti_truth(seq, classes=("person", "bicycle"))
    t = gt.table
    assert set(t["class"]) == {"person", "bicycle"} and set(t["type"]) == {"Pedestrian", "Cyclist"}
    assert (t["class"] == np.where(t["type"] == "Cyclist", "bicycle", "person")).all()
    scored = gt.scored_rows()
    assert len(scored) == 135 and (scored["type"] == "Pedestrian").sum() == 7  # of 22 and 154 labels
    assert "Pedestrian" in gt.selection and gt.has_boxes
    assert len(kitti_truth(seq).scored_rows()) == 262  # the vehicles, as before
    assert len(kitti_truth(seq, classes=("person",)).scored_rows()) == 7


@pytest.mark.data
@pytest.mark.slow  # about 10 s
def test_detector_recall_and_distance_of_people(kitti_dir):
    from frontal3d.eval.evaluate import evaluate
    from frontal3d.pipeline.ego import resolve_ego
    from frontal3d.pipeline.sources import open_source

    src = open_source(kitti_dir)
    gt = kitti_truth(src.kitti, classes=("person", "bicycle"))
    ego, _ = resolve_ego(src)
    ev = evaluate(src, gt, ego=ego, classes=("person", "bicycle"), filters=("switched_sdre", "geometry"),
                  ablation=False, handle_sigint=False)  # fmt: skip
    # measured (the API's default: confirmed rows only, so one label fewer than the CLI's 108): 107 of
    # 135 scored labels observed (0.79; with enhance="none" 96, 0.71; with the rider's box alone, before
    # the rider and its bicycle were joined into one cyclist box, and the fixed schedule: 71, 0.53); the
    # issue's target for labels >= 40 px tall (all of them): 0.6
    assert ev.label_recall >= 0.76
    assert ev.summary.warnings == ()
    # measured overall longitudinal abs-rel vs the nearest point: switched SDRE 0.157, geometry 0.066
    # (enhance="none": 0.093 and 0.076; the rider's box alone, fixed schedule: 0.121 and 0.086). The
    # switched SDRE drifts far on the one long cyclist track the conditioned frames keep whole
    # (docs/evaluation.md §7)
    assert ev.main("switched_sdre").headline.overall.long_abs_rel < 0.17
    assert ev.main("geometry").headline.overall.long_abs_rel < 0.075
