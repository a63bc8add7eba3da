"""The filter registry is the one composition: the study and the estimator bank equal it by hand."""

from __future__ import annotations

import numpy as np
import pytest

from frontal3d.errors import InputDataError, ShapeError
from frontal3d.filters.registry import FILTERS, get_filter, observer_estimate, observer_state
from frontal3d.filters.step import ObserverOptions
from frontal3d.filters.switched import reset_due, switched_sdre_step
from frontal3d.models.observation import GroundPlane
from frontal3d.models.sfm3d import SFM3DModel
from frontal3d.pipeline.estimation import EstimatorConfig, TrackEstimatorBank
from frontal3d.sim.scenario import load_study
from frontal3d.sim.study import simulate_batch
from frontal3d.sim.truth import truth_inputs

N_STEPS = 400


@pytest.fixture(scope="module")
def nominal_run():
    """A short nominal run of the study (no noise: the measurement is the true s1, s2)."""
    sc = load_study().scenario("nominal")
    res = simulate_batch(sc, 3, 11, sweep_periods=(70,), n_steps=N_STEPS, record_trajectories=True)
    inputs = truth_inputs(sc.motion, dt_s=sc.dt_s, n_steps=N_STEPS, substeps=sc.truth_substeps)
    return sc, res.trajectories, inputs


def test_registry_names_the_four_filters():
    assert set(FILTERS) == {"sdre", "switched_sdre", "ekf", "uio"}
    for name, entry in FILTERS.items():
        assert entry.name == name and get_filter(name) is entry
        assert (entry.predict is None) == (entry.family == "observer")
    with pytest.raises(InputDataError, match="expected one of sdre, switched_sdre, ekf, uio, got 'kalman'"):
        get_filter("kalman")


@pytest.mark.parametrize("name", ["sdre", "switched_sdre", "switched_sdre@70", "ekf", "uio"])
def test_study_column_equals_the_registered_step_applied_by_hand(nominal_run, name):
    sc, traj, inputs = nominal_run
    d = sc.design
    model = SFM3DModel(dt_s=sc.dt_s)
    truth = traj.truth  # (T + 1, B, 3)
    scale = np.concatenate([np.broadcast_to(sc.vc_scale, (3,)), np.ones(4)])
    y = truth[..., :2]
    x = np.column_stack([y[0], sc.initial_inverse_depth_factor * truth[0, :, 2]])
    P = np.broadcast_to(d.P0, (x.shape[0], 3, 3)).copy()
    base, _, period = name.partition("@")
    period = int(period) if period else d.switching_period_steps
    step = FILTERS[base].step
    obs = ObserverOptions(D_dir=d.uio_unknown_input_direction, poles_ct=d.uio_poles_ct)
    est = np.empty_like(truth)
    if base == "uio":
        z = observer_state(x, y[0], obs)
        for k in range(N_STEPS):
            r = step(model, z, None, y[k], inputs.at_sample(k) * scale, observer=obs)
            est[k], z = r.x_now, r.x
        est[N_STEPS] = observer_estimate(z, y[N_STEPS], obs)
    else:
        est[0] = x
        for k in range(N_STEPS):
            u = inputs.at_sample(k) * scale
            r = step(model, x, P, y[k], u, Q=d.Q, R=d.R, k=k, P0=d.P0, period=period)
            x, P = r.x, r.P
            est[k + 1] = x
    col = traj.columns.index(name)
    np.testing.assert_allclose(traj.estimates[:, col], est, rtol=1e-12, atol=1e-15)


def test_switched_step_resets_exactly_on_its_schedule(nominal_run):
    sc, traj, inputs = nominal_run
    d = sc.design
    model = SFM3DModel(dt_s=sc.dt_s)
    y0 = traj.truth[0, :, :2]
    x = np.column_stack([y0, 0.5 * traj.truth[0, :, 2]])
    P = np.broadcast_to(d.P0, (3, 3, 3)).copy()
    u = inputs.at_sample(0)
    sw = FILTERS["switched_sdre"].step
    for k in (0, 3, 4, 8):
        r = sw(model, x, P, y0, u, Q=d.Q, R=d.R, k=k, P0=d.P0, period=5)
        plain = FILTERS["sdre"].step(model, x, P, y0, u, Q=d.Q, R=d.R)
        np.testing.assert_array_equal(r.x, plain.x)
        assert r.reset.all() == ((k + 1) % 5 == 0)
        np.testing.assert_array_equal(r.P, np.broadcast_to(d.P0, P.shape) if (k + 1) % 5 == 0 else plain.P)
    # per-row periods (a sweep in one batch) and the public wrapper agree with the registry
    per = np.array([2, 5, 7])
    r = sw(model, x, P, y0, u, Q=d.Q, R=d.R, k=9, P0=d.P0, period=per)
    assert r.reset.tolist() == [True, True, False]
    res, due = switched_sdre_step(model, x, P, y0, u, d.Q, d.R, P0=d.P0, k=9, period=5)
    np.testing.assert_array_equal(res.P, sw(model, x, P, y0, u, Q=d.Q, R=d.R, k=9, P0=d.P0, period=5).P)
    assert due.all()
    assert reset_due(np.arange(1, 8), period=np.array([[3], [7]])).tolist() == [
        [False, False, True, False, False, True, False],
        [False] * 6 + [True],
    ]
    with pytest.raises(ShapeError, match="positive integer"):
        reset_due(3, period=np.array([2, 0]))
    with pytest.raises(InputDataError, match="give P0"):
        sw(model, x, P, y0, u, Q=d.Q, R=d.R, period=5)


# ------------------------------------------------------------------------------------- the bank
FX = FY = 700.0
CX, CY = 620.0, 180.0
DT = 0.1
GP = GroundPlane(fy_px=FY, cy_px=CY, camera_height_m=1.65)
U = np.array([0.3, 0.0, 9.0, 0.0, 0.01, 0.0, 1.0])


def _obs(z: float, x: float, h: float = 1.5) -> np.ndarray:
    s3 = 1.0 / z
    return np.array([FX * x * s3 + CX, GP.row(s3), FY * h * s3])


@pytest.mark.parametrize("name", ["switched_sdre", "sdre", "ekf"])
def test_bank_track_equals_the_registered_step_applied_by_hand(name):
    """One track through the bank (with two missed frames and a switching reset on a missed frame)
    equals the registered step and open-loop step applied by hand to the same inputs."""
    cfg = EstimatorConfig(filter=name, switch_period_frames=4, cues=("contact", "height"))
    bank = TrackEstimatorBank(fx_px=FX, fy_px=FY, cx_px=CX, vertical=GP, dt_s=DT, config=cfg)
    rng = np.random.default_rng(3)
    frames = [k for k in range(14) if k not in (6, 7)]  # frame 7 ends step 8: a reset (period 4)
    ys = {k: _obs(30.0 - 0.8 * k, 1.0 + 0.05 * k) + rng.normal(0, 0.5, 3) for k in frames}
    entry = FILTERS[name]
    m = bank.model
    x = P = P0 = None
    k_steps = 0
    for f in range(14):
        if f in ys:
            est = bank.update(f, [7], ys[f][None], ["car"], U)
        else:
            est = bank.update(f, [], np.zeros((0, 3)), [], U)
        if f == 0:
            x, P = bank._init_states(ys[0][None], U, ["car"])
            P0 = P.copy()
        uu = U[None]
        if f in ys:
            r = entry.step(
                m,
                x,
                P,
                ys[f][None],
                uu,
                Q=bank.Q,
                R=bank.R,
                k=np.array([k_steps]),
                P0=P0,
                period=4,
                filtered=True,
            )
            z_hand = 1.0 / r.x_now[0, 1]
            assert est.z_long_m[0] == pytest.approx(z_hand, rel=1e-12)
            assert est.x_lat_m[0] == pytest.approx(r.x_now[0, 0] * z_hand, rel=1e-12)
            x, P = r.x, r.P
        else:
            assert est.track_ids.size == 0
            r = entry.predict(m, x, P, uu, Q=bank.Q, k=np.array([k_steps]), P0=P0, period=4)
            x, P = r.x, r.P
        k_steps += 1
        np.testing.assert_allclose(bank.x, x, rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(bank.P, P, rtol=1e-12, atol=1e-18)
        assert bank.k[0] == k_steps
    if name == "switched_sdre":  # the reset after step 8 fell on missed frame 7: it happened
        assert k_steps == 14


def test_bank_refuses_the_uio_with_a_reason():
    with pytest.raises(InputDataError, match="3-D SFM model of the simulation study"):
        EstimatorConfig(filter="uio")
