"""The class size priors: one home, every detector class covered, used by the estimator per class."""

from __future__ import annotations

import numpy as np
import pytest

from frontal3d.errors import InputDataError
from frontal3d.models.observation import GroundPlane
from frontal3d.models.priors import (
    CLASS_PRIORS,
    FALLBACK_CLASS,
    HEIGHT_PRIORS_M,
    WIDTH_PRIORS_M,
    SizePrior,
    size_prior,
)


def test_every_detector_class_has_a_height_and_a_width():
    for name in ("car", "bus", "truck", "van", "motorcycle", "person", "bicycle", FALLBACK_CLASS):
        p = CLASS_PRIORS[name]
        assert p.height_m[0] > 0 and p.height_m[1] > 0 and p.width_m[0] > 0 and p.width_m[1] > 0
        assert HEIGHT_PRIORS_M[name] == p.height_m and WIDTH_PRIORS_M[name] == p.width_m
    # plausible orders: people and riders are narrower than cars, buses the tallest
    assert WIDTH_PRIORS_M["person"][0] < WIDTH_PRIORS_M["bicycle"][0] < WIDTH_PRIORS_M["car"][0]
    assert HEIGHT_PRIORS_M["bus"][0] == max(h for h, _ in HEIGHT_PRIORS_M.values())
    assert 1.6 <= HEIGHT_PRIORS_M["person"][0] <= 1.8 and 1.5 <= HEIGHT_PRIORS_M["bicycle"][0] <= 1.9


def test_lookup_is_case_insensitive_with_a_fallback():
    assert size_prior("Person") is CLASS_PRIORS["person"]
    assert size_prior("tram") is CLASS_PRIORS[FALLBACK_CLASS]
    with pytest.raises(InputDataError, match=r"height_m: expected \(mean > 0, std > 0\)"):
        SizePrior(height_m=(1.7, 0.0), width_m=(0.5, 0.1))


def test_the_estimator_uses_the_one_home():
    from frontal3d.pipeline import estimation
    from frontal3d.pipeline.estimation import EstimatorConfig, TrackEstimatorBank

    assert estimation.HEIGHT_PRIORS_M is HEIGHT_PRIORS_M  # still importable from estimation
    assert EstimatorConfig().height_priors_m is HEIGHT_PRIORS_M
    with pytest.raises(InputDataError, match="expected an entry 'vehicle'"):
        EstimatorConfig(height_priors_m={"car": (1.5, 0.1)})
    gp = GroundPlane(fy_px=360.0, cy_px=86.0, camera_height_m=1.65)
    bank = TrackEstimatorBank(fx_px=360.0, fy_px=360.0, cx_px=305.0, vertical=gp, dt_s=0.1,
                              config=EstimatorConfig(cues=("height",)))  # fmt: skip
    # the same 90 px box: a person is read at 1.70 m / 90 px * fy, a bus at 3.1 m: farther
    names = ["person", "bicycle", "motorcycle", "car", "bus", "tram"]
    y = np.tile([305.0, 90.0], (len(names), 1))
    _, s3, _, prior_h, _ = bank.invert(y, names)
    expect = [HEIGHT_PRIORS_M[n if n != "tram" else FALLBACK_CLASS][0] for n in names]
    np.testing.assert_allclose(prior_h, expect)
    np.testing.assert_allclose(1.0 / s3, 360.0 * np.array(expect) / 90.0)
