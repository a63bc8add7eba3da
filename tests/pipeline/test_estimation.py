"""Tests of TrackEstimatorBank: accuracy on a synthetic straight road, track lifecycle, bad inputs.

The synthetic scenario: a straight, flat road; the camera (1.65 m high, level) drives at 15 m/s
behind a car 30 m ahead and 1.8 m to the right that drives at 13.5 m/s (closing at 1.5 m/s), for
8 s at 10 Hz. Observations come from the same observation model the bank assumes (pinhole ground
plane for the contact row, ``h = fy h_obj / Z`` for the box height) plus 1.5 px of Gaussian noise
(the configured pixel noise). Errors are scored after a 2 s transient, over 5 seeds.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from frontal3d.errors import InputDataError
from frontal3d.models.observation import GroundPlane
from frontal3d.pipeline.estimation import FILTERS, HEIGHT_PRIORS_M, EstimatorConfig, TrackEstimatorBank

FX = FY = 360.0
CX, CY, H, DT = 305.0, 86.0, 1.65, 0.1
GP = GroundPlane(fy_px=FY, cy_px=CY, camera_height_m=H)
CAR_PRIOR_M = HEIGHT_PRIORS_M["car"][0]  # the configured class prior of a car's height (m)


def _bank(filt: str, **cfg) -> TrackEstimatorBank:  # noqa: ANN003
    cfg.setdefault("cues", ("contact", "height"))  # the rows [u, v, h] these tests build
    return TrackEstimatorBank(fx_px=FX, fy_px=FY, cx_px=CX, vertical=GP, dt_s=DT,
                              config=EstimatorConfig(filter=filt, **cfg))


def _obs(z: float, x: float, h_obj: float) -> np.ndarray:
    s3 = 1.0 / z
    return np.array([FX * x * s3 + CX, GP.row(s3), FY * h_obj * s3])


def _scenario(filt: str, seed: int, *, h_obj: float, n: int = 80, **cfg) -> tuple[float, float]:  # noqa: ANN003
    """(mean |z - z*| / z*, mean |x - x*|) after the 2 s transient."""
    rng = np.random.default_rng(seed)
    bank = _bank(filt, **cfg)
    v3, q3, z0, x0 = 15.0, 13.5, 30.0, 1.8
    u = np.array([0.0, 0.0, v3, 0.0, 0.0, 0.0, 1.0])
    rel, lat = [], []
    for k in range(n):
        z = z0 - (v3 - q3) * k * DT
        y = _obs(z, x0, h_obj) + rng.normal(0.0, 1.5, 3)
        est = bank.update(k, [7], y[None], ["car"], u)
        if k >= 20:
            rel.append(abs(est.z_long_m[0] - z) / z)
            lat.append(abs(est.x_lat_m[0] - x0))
    return float(np.mean(rel)), float(np.mean(lat))


def _mean_over_seeds(filt: str, **kw) -> tuple[float, float]:  # noqa: ANN003
    r = np.array([_scenario(filt, s, **kw) for s in range(5)])
    return float(r[:, 0].mean()), float(r[:, 1].mean())


@pytest.fixture(scope="module")
def matched_height() -> dict[str, tuple[float, float]]:
    return {f: _mean_over_seeds(f, h_obj=CAR_PRIOR_M) for f in FILTERS}


# Measured (5 seeds, frames 20-79): depth abs-rel switched 3.23 %, SDRE 3.11 %, EKF 2.92 %,
# geometry 4.45 %; lateral MAE 0.081, 0.078, 0.077 and 0.109 m. Floors just beyond.
MATCHED_FLOORS = {"switched_sdre": 0.034, "sdre": 0.033, "ekf": 0.031}


@pytest.mark.parametrize("filt", ["switched_sdre", "sdre", "ekf"])
def test_filters_beat_geometry_on_depth_when_the_model_matches(matched_height, filt):
    rel, lat = matched_height[filt]
    geo_rel, _ = matched_height["geometry"]
    geo_lat = matched_height["geometry"][1]
    assert rel < MATCHED_FLOORS[filt]
    assert rel < 0.8 * geo_rel
    assert lat < 0.085
    assert lat < 0.8 * geo_lat


def test_geometry_baseline_is_what_it_was(matched_height):
    rel, lat = matched_height["geometry"]
    assert 0.040 < rel < 0.047
    assert lat < 0.115


def test_filters_learn_the_height_with_a_known_horizon():
    """A car 5 % taller than the class prior, horizon fixed at its (true) calibrated row: the
    contact cue then pins the scale, the filters learn the height and beat geometry by 3x.

    Measured: switched 1.82 %, SDRE 1.56 %, EKF 1.50 %, geometry 5.07 %."""
    res = {f: _mean_over_seeds(f, h_obj=1.60, estimate_horizon=False)[0] for f in FILTERS}
    for f, floor in (("switched_sdre", 0.020), ("sdre", 0.017), ("ekf", 0.017)):
        assert res[f] < floor, res
        assert res[f] < 0.5 * res["geometry"], res


def test_height_mismatch_with_an_online_horizon_is_a_known_limitation():
    """With the horizon estimated online, the contact row cannot pin the scale within 8 s at 30 m:
    a car 5 % taller than the prior biases every estimator toward it (closer). Measured:
    switched 6.23 %, SDRE 6.34 %, EKF 4.02 %, geometry 5.07 %: here only the EKF beats geometry.
    A regression floor, not a target (see docs/evaluation.md)."""
    res = {f: _mean_over_seeds(f, h_obj=1.60)[0] for f in ("switched_sdre", "ekf", "geometry")}
    assert res["switched_sdre"] < 0.066
    assert res["ekf"] < 0.043
    assert res["geometry"] < 0.053


# ---------------------------------------------------------------------------------- lifecycle
U = np.array([0.0, 0.0, 10.0, 0.0, 0.0, 0.0, 1.0])


def test_tracks_are_born_stepped_and_removed():
    bank = _bank("switched_sdre")
    e0 = bank.update(0, [1], _obs(20.0, 1.0, 1.5)[None], ["car"], U)
    assert len(bank) == 1 and e0.reinit.tolist() == [True]
    assert e0.z_long_m[0] == pytest.approx(20.0, rel=0.03)
    y = np.stack([_obs(19.9, 1.0, 1.5), _obs(35.0, -3.0, 2.1)])
    e1 = bank.update(1, [1, 2], y, ["car", "van"], U)
    assert len(bank) == 2 and sorted(bank.ids.tolist()) == [1, 2]
    assert e1.track_ids.tolist() == [1, 2]  # the order of the call
    assert e1.reinit.tolist() == [False, True]
    assert e1.height_m[1] == pytest.approx(2.1, abs=0.3)  # van prior
    bank.remove([1])
    assert bank.ids.tolist() == [2] and bank.x.shape[0] == bank.P.shape[0] == 1
    e2 = bank.update(2, [1, 2], np.stack([_obs(19.8, 1.0, 1.5), _obs(35.0, -3.0, 2.1)]), ["car", "van"], U)
    assert e2.reinit.tolist() == [True, False]  # 1 is reborn
    bank.remove([99])  # unknown ids are ignored
    assert len(bank) == 2


def test_missing_frames_get_open_loop_predictions():
    bank = _bank("sdre")
    bank.update(0, [1], _obs(20.0, 1.0, 1.5)[None], ["car"], U)
    P_before = bank.P[0].copy()
    e = bank.update(5, [1], _obs(20.0, 1.0, 1.5)[None], ["car"], U)
    assert not e.reinit[0]
    assert bank.last_frame[0] == 5
    assert np.trace(bank.P[0]) > 0 and not np.allclose(bank.P[0], P_before)


def test_non_finite_observations_are_skipped():
    bank = _bank("ekf")
    y = np.stack([_obs(20.0, 1.0, 1.5), _obs(30.0, 2.0, 1.5)])
    bank.update(0, [1, 2], y, ["car", "car"], U)
    x2 = bank.x[1].copy()
    bad = y.copy()
    bad[1, 2] = np.nan
    e = bank.update(1, [1, 2], bad, ["car", "car"], U)
    assert e.track_ids.tolist() == [1]
    np.testing.assert_array_equal(bank.x[1], x2)  # not updated
    # a track first seen with a non-finite observation is not born
    bad_new = np.array([[np.inf, 120.0, 30.0]])
    e = bank.update(2, [3], bad_new, ["car"], U)
    assert e.track_ids.size == 0 and 3 not in bank.ids
    # the skipped track continues on its next good observation (no re-initialisation)
    e = bank.update(3, [1, 2], y, ["car", "car"], U)
    assert e.reinit.tolist() == [False, False]


def test_diverged_estimates_are_reinitialised_from_the_observation():
    # the fixed velocity prior: a wide one lets the update pull an inverse depth of -0.05 back
    bank = _bank("switched_sdre", oncoming_prior_fraction=0.0)
    y = _obs(20.0, 1.0, CAR_PRIOR_M)[None]
    bank.update(0, [1], y, ["car"], U)
    bank.update(1, [1], y, ["car"], U)
    # simulate a diverged state: the inverse depth behind the camera
    bank.x[0, bank.model.index["s3"]] = -0.05
    e = bank.update(2, [1], y, ["car"], U)
    assert e.reinit.tolist() == [True]
    assert bank.n_reinit == 1
    assert bank.k[0] == 1  # restarted (stepped once since the re-initialisation)
    assert e.z_long_m[0] == pytest.approx(20.0, rel=0.03)
    assert np.isfinite(bank.x).all() and np.isfinite(bank.P).all()
    # an overconfident filter far beyond max_depth_m (10 km) cannot pull itself back: re-initialised
    bank.x[0, bank.model.index["s3"]] = 1e-4
    bank.P[0] = 1e-14 * np.eye(bank.model.n_x)
    e = bank.update(3, [1], y, ["car"], U)
    assert e.reinit.tolist() == [True] and bank.n_reinit == 2


def test_geometry_keeps_no_state():
    bank = _bank("geometry")
    e = bank.update(0, [4, 5], np.stack([_obs(12.0, 0.5, 1.52), _obs(40.0, -2.0, 1.52)]),
                    ["car", "car"], U)
    assert len(bank) == 0
    assert e.reinit.all()
    np.testing.assert_allclose(e.z_long_m, [12.0, 40.0], rtol=1e-6)
    np.testing.assert_allclose(e.x_lat_m, [0.5, -2.0], rtol=1e-6)
    assert np.isnan(e.vz_mps).all()


@pytest.mark.parametrize("filt", ["switched_sdre", "sdre", "ekf"])
def test_batched_tracks_equal_tracks_stepped_alone(filt):
    rng = np.random.default_rng(11)
    ys = [np.stack([_obs(25.0 - 0.1 * k, 1.0, 1.5), _obs(40.0 + 0.2 * k, -2.5, 1.6)])
          + rng.normal(0, 1, (2, 3)) for k in range(15)]
    both = _bank(filt)
    alone = [_bank(filt), _bank(filt)]
    for k, y in enumerate(ys):
        eb = both.update(k, [1, 2], y, ["car", "car"], U)
        for i in range(2):
            ea = alone[i].update(k, [i + 1], y[i : i + 1], ["car"], U)
            assert eb.z_long_m[i] == pytest.approx(ea.z_long_m[0], rel=1e-12)
            assert eb.x_lat_m[i] == pytest.approx(ea.x_lat_m[0], rel=1e-12, abs=1e-12)


def test_single_cue_configurations_run():
    for cues, n_y in ((("contact",), 2), (("height",), 2)):
        bank = _bank("switched_sdre", cues=cues)
        assert bank.model.n_y == n_y
        obs = _obs(20.0, 1.0, CAR_PRIOR_M)[[0, 1] if cues == ("contact",) else [0, 2]]
        e = bank.update(0, [1], obs[None], ["car"], U)
        assert e.z_long_m[0] == pytest.approx(20.0, rel=0.03)


def test_bad_inputs_are_input_data_errors():
    bank = _bank("sdre")
    y = _obs(20.0, 1.0, 1.5)[None]
    with pytest.raises(InputDataError, match="one row per track"):
        bank.update(0, [1, 2], y, ["car"], U)
    with pytest.raises(InputDataError, match="unique"):
        bank.update(0, [1, 1], np.repeat(y, 2, axis=0), ["car", "car"], U)
    with pytest.raises(InputDataError, match="ego-motion input must be finite"):
        bank.update(0, [1], y, ["car"], np.r_[np.nan, U[1:]])
    with pytest.raises(InputDataError, match="filter"):
        EstimatorConfig(filter="kalman")
    with pytest.raises(InputDataError, match="switch_period_frames"):
        replace(EstimatorConfig(), switch_period_frames=0)


def test_observations_of_the_wrong_width_name_the_expected_shape():
    bank = _bank("sdre")
    with pytest.raises(InputDataError, match=r"y: expected shape \(N, 3\), one row \[u_px, v_px, h_px\]"):
        bank.update(0, [1], [[600.0, 200.0]], ["car"], U)
    with pytest.raises(InputDataError, match=r"u: expected shape \(7,\)"):
        bank.update(0, [1], _obs(20.0, 1.0, 1.5)[None], ["car"], U[:6])


# ------------------------------------------------------------------ intervals, time to collision
def _closing(filt: str, seed: int, *, x0: float = 0.3, q3: float = 12.0, n: int = 80, **cfg) -> np.ndarray:  # noqa: ANN003
    """A car 30 m ahead, host at 15 m/s, the car at ``q3``: per frame (z*, estimates...)."""
    rng = np.random.default_rng(seed)
    bank = _bank(filt, **cfg)
    v3, z0 = 15.0, 30.0
    u = np.array([0.0, 0.0, v3, 0.0, 0.0, 0.0, 1.0])
    rows = []
    for k in range(n):
        z = z0 - (v3 - q3) * k * DT
        e = bank.update(k, [7], (_obs(z, x0, 1.5) + rng.normal(0.0, 1.5, 3))[None], ["car"], u)
        rows.append((z, e.z_long_m[0], e.z_lo_m[0], e.z_hi_m[0], e.x_lo_m[0], e.x_hi_m[0],
                     e.ttc_s[0], e.ttc_lo_s[0], e.ttc_hi_s[0]))  # fmt: skip
    return np.array(rows)


@pytest.mark.parametrize("filt", ["switched_sdre", "sdre", "ekf"])
def test_time_to_collision_of_a_closing_lead_car(filt):
    # closing at 3 m/s from 30 m to 6 m: the true TTC z/3 runs from 10 s to 2 s
    errs, cover, n_ttc = [], [], 0
    for seed in range(5):
        a = _closing(filt, seed)[20:]  # after the 2 s transient
        z_true, ttc, lo, hi = a[:, 0], a[:, 6], a[:, 7], a[:, 8]
        assert ((a[:, 2] <= a[:, 1]) & (a[:, 1] <= a[:, 3])).all() and (a[:, 4] <= a[:, 5]).all()
        has = np.isfinite(ttc)
        assert np.isfinite(lo[has]).all() and (lo[has] <= ttc[has]).all() and (ttc[has] <= hi[has]).all()
        t_true = z_true[has] / 3.0
        errs += list(np.abs(ttc[has] - t_true) / t_true)
        cover += list((t_true >= lo[has]) & (t_true <= hi[has]))
        n_ttc += int(has.sum())
    # measured: 13-15 % mean abs-rel, coverage 0.97-1.0, a TTC in 48-74 % of the 300 rows
    assert n_ttc >= 0.4 * 300
    assert np.mean(errs) < 0.2 and np.mean(cover) >= 0.9


def test_no_time_to_collision_when_receding_out_of_the_lane_or_without_velocity():
    assert not np.isfinite(_closing("sdre", 0, q3=16.0)[:, 6]).any()  # receding at 1 m/s
    assert not np.isfinite(_closing("sdre", 0, x0=6.0)[:, 6]).any()  # closing, 6 m to the right
    assert np.isfinite(_closing("sdre", 0, x0=6.0, lane_half_width_m=8.0)[:, 6]).any()  # in a wider lane
    assert not np.isfinite(_closing("geometry", 0)[:, 6]).any()  # no velocity: no TTC


def test_lane_half_width_is_validated():
    for bad in (0.0, -1.0, float("nan"), float("inf")):
        with pytest.raises(InputDataError, match="lane_half_width_m"):
            EstimatorConfig(lane_half_width_m=bad)


def test_forward_velocity_prior_admits_oncoming_traffic():
    iq3 = _bank("sdre").model.index["q3"]
    for frac, want in ((1.0, 10.0), (0.5, 5.0), (0.0, 4.0)):  # U: host at 10 m/s; fixed prior 4 m/s
        bank = _bank("sdre", oncoming_prior_fraction=frac)
        bank.update(0, [1], _obs(20.0, 1.0, 1.5)[None], ["car"], U)
        assert bank.P0[0, iq3, iq3] == pytest.approx(want**2)
    # an oncoming car, host at 15 m/s, the car at 12.5 m/s towards it: closing at 27.5 m/s from 70 m
    u = np.array([0.0, 0.0, 15.0, 0.0, 0.0, 0.0, 1.0])
    err = {}
    for frac in (0.0, 1.0):
        rng = np.random.default_rng(0)
        bank, e = _bank("sdre", oncoming_prior_fraction=frac), []
        for k in range(20):
            z = 70.0 - 27.5 * k * DT
            est = bank.update(k, [4], (_obs(z, -3.5, 1.5) + rng.normal(0.0, 1.5, 3))[None], ["car"], u)
            if k >= 5:
                e.append(abs(est.z_long_m[0] - z) / z)
        err[frac] = float(np.mean(e))
    # measured: 20.4 % with the fixed 4 m/s prior, 6.7 % with the prior scaled by the host's speed
    assert err[1.0] < 0.5 * err[0.0]
    with pytest.raises(InputDataError, match="oncoming_prior_fraction"):
        EstimatorConfig(oncoming_prior_fraction=-1.0)


def test_scene_horizon_line_recovers_pitch_and_roll():
    """Four cars of the class's prior height seen through a camera pitched 8 px down and rolled
    0.02 px/px: the scene horizon line (its row at the principal column and its slope) converges to
    the true line, and every track's depth follows from it."""
    rng = np.random.default_rng(3)
    bank = _bank("sdre", scene_horizon=True)
    offset_px, slope = 8.0, 0.02
    u = np.array([0.0, 0.0, 10.0, 0.0, 0.0, 0.0, 1.0])
    cars = [(-6.0, 18.0), (-2.0, 30.0), (2.5, 24.0), (6.0, 14.0)]  # (x m, z m), moving with the camera
    rel = []
    for k in range(60):
        y = np.array([_obs(z, x, CAR_PRIOR_M) for x, z in cars])
        y[:, 1] += offset_px + slope * (y[:, 0] - CX)
        est = bank.update(k, [1, 2, 3, 4], y + rng.normal(0.0, 1.0, y.shape), ["car"] * 4, u)
        if k >= 30:
            rel.extend(np.abs(est.z_long_m - [z for _, z in cars]) / [z for _, z in cars])
    row, s = bank.scene_line
    assert abs(row - (CY + offset_px)) < 1.0
    assert abs(s - slope) < 0.005
    # the row's std shrinks well below the pitch prior's (the cars' heights are one draw each, so it
    # does not shrink to zero) and the error is within it
    assert np.sqrt(bank.scene_line_P[0, 0]) < 0.5 * bank.horizon_prior_std_px
    assert np.mean(rel) < 0.03


def test_scene_horizon_is_off_by_default_and_the_option_is_checked():
    from frontal3d.cli._options import horizon_settings

    assert EstimatorConfig().scene_horizon is False
    assert horizon_settings(None) == {"estimate_horizon": True, "scene_horizon": False}
    assert horizon_settings("scene") == {"estimate_horizon": True, "scene_horizon": True}
    assert horizon_settings(None, no_horizon_state=True)["estimate_horizon"] is False
    with pytest.raises(InputDataError, match="expected track, scene or fixed"):
        horizon_settings("sky")
    with pytest.raises(InputDataError, match="contradicts"):
        horizon_settings("scene", no_horizon_state=True)
