"""Tests of PlanarCarModel: SDC form equals the Euler step and the measurement, Jacobians, observability."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from frontal3d.errors import CalibrationError
from frontal3d.models.observation import DoubleExponential, GroundPlane
from frontal3d.models.planar import PlanarCarModel
from frontal3d.models.protocol import SDCModel

FX, FY, CX, CY, H = 360.0, 362.0, 305.0, 86.0, 1.65
DT = 0.1
GP = GroundPlane(fy_px=FY, cy_px=CY, camera_height_m=H, pitch_rad=0.01)
DE = DoubleExponential(a1=120.0, b1=0.12, a2=60.0, b2=0.01, c0=90.0)

VARIANTS = {
    "contact+height, horizon state": dict(vertical=GP, cues=("contact", "height"), estimate_horizon=True),
    "contact, horizon state": dict(vertical=GP, cues=("contact",), estimate_horizon=True),
    "contact, fixed horizon": dict(vertical=GP, cues=("contact",), estimate_horizon=False),
    "height only": dict(vertical=GP, cues=("height",), estimate_horizon=True),
    "fitted, both cues": dict(vertical=DE, cues=("height", "contact"), estimate_horizon=True),
    "all cues, horizon state": dict(vertical=GP, cues=("contact", "height", "width"), estimate_horizon=True),
    "fitted, all cues": dict(vertical=DE, cues=("width", "contact", "height"), estimate_horizon=True),
    "width only": dict(vertical=GP, cues=("width",), estimate_horizon=True),
}


def _model(name: str, dt: float = DT) -> PlanarCarModel:
    return PlanarCarModel(dt_s=dt, fx_px=FX, cx_px=CX, fy_px=FY, **VARIANTS[name])


def _state(m: PlanarCarModel, s1: float, z: float, q1: float, q3: float, h: float = 1.5,
           vh: float = 88.0) -> np.ndarray:
    x = np.zeros(m.n_x)
    x[m.index["s1"]], x[m.index["s3"]], x[m.index["q1"]], x[m.index["q3"]] = s1, 1.0 / z, q1, q3
    if "h_obj" in m.index:
        x[m.index["h_obj"]] = h
    if "w_obj" in m.index:
        x[m.index["w_obj"]] = 0.6 + 0.8 * h  # 1.2-3.8 m over the drawn heights
    if "v_h" in m.index:
        x[m.index["v_h"]] = vh
    return x


def _input(v1: float, v3: float, w2: float, v2: float = 0.0, w1: float = 0.0, w3: float = 0.0) -> np.ndarray:
    return np.array([v1, v2, v3, w1, w2, w3, 1.0])


states = st.tuples(
    st.floats(-1.5, 1.5),  # s1
    st.floats(1.0, 120.0),  # Z (m)
    st.floats(-5.0, 5.0),  # q1
    st.floats(-30.0, 30.0),  # q3
    st.floats(0.8, 4.0),  # h_obj
    st.floats(60.0, 120.0),  # v_h
)
inputs = st.tuples(st.floats(-3, 3), st.floats(-5, 40), st.floats(-0.6, 0.6), st.floats(-1, 1),
                   st.floats(-0.2, 0.2), st.floats(-0.2, 0.2))


def test_layout_and_protocol():
    m = _model("contact+height, horizon state")
    assert isinstance(m, SDCModel)
    assert m.index == {"s1": 0, "s3": 1, "q1": 2, "q3": 3, "h_obj": 4, "v_h": 5}
    assert (m.n_x, m.n_u, m.n_y) == (6, 7, 3)
    assert _model("contact, fixed horizon").n_x == 4
    assert _model("height only").index == {"s1": 0, "s3": 1, "q1": 2, "q3": 3, "h_obj": 4}
    assert _model("fitted, both cues").cues == ("contact", "height")  # canonical order
    assert not _model("fitted, both cues").has_horizon_state


@pytest.mark.parametrize("name", list(VARIANTS))
@settings(max_examples=40, deadline=None)
@given(x=states, u=inputs)
def test_sdc_form_equals_the_euler_step(name, x, u):
    m = _model(name)
    xs = _state(m, *x)
    uu = _input(u[0], u[1], u[2], v2=u[3], w1=u[4], w3=u[5])
    lhs = m.A(xs, uu) @ xs + m.B(xs, uu) @ uu
    np.testing.assert_allclose(lhs, m.step(xs, uu), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("name", list(VARIANTS))
@settings(max_examples=40, deadline=None)
@given(x=states, u=inputs)
def test_sdc_measurement_equals_measure(name, x, u):
    m = _model(name)
    xs = _state(m, *x)
    uu = _input(u[0], u[1], u[2])
    lhs = m.C(xs, uu) @ xs + m.D(xs, uu) @ uu
    np.testing.assert_allclose(lhs, m.measure(xs, uu), rtol=1e-12, atol=1e-9)


def test_step_is_the_euler_step_of_the_planar_equations():
    m = _model("contact+height, horizon state")
    s1, z, q1, q3 = 0.2, 25.0, 0.5, 8.0
    v1, v3, w2 = 0.3, 10.0, 0.05
    x = _state(m, s1, z, q1, q3)
    s3 = 1 / z
    ds1 = -w2 - w2 * s1**2 + (v3 * s1 - v1) * s3 + q1 * s3 - s1 * q3 * s3
    ds3 = v3 * s3**2 - w2 * s1 * s3 - q3 * s3**2
    nxt = m.step(x, _input(v1, v3, w2))
    assert nxt[0] == pytest.approx(s1 + DT * ds1, rel=1e-14)
    assert nxt[1] == pytest.approx(s3 + DT * ds3, rel=1e-14)
    np.testing.assert_array_equal(nxt[2:], x[2:])


def test_measure_values():
    m = _model("contact+height, horizon state")
    x = _state(m, 0.1, 20.0, 0.0, 0.0, h=1.5, vh=91.0)
    y = m.measure(x, _input(0, 0, 0))
    assert y[0] == pytest.approx(FX * 0.1 + CX)
    assert y[1] == pytest.approx(GP.gain_px_m / 20.0 + 91.0)  # the horizon state replaces GP's
    assert y[2] == pytest.approx(FY * 1.5 / 20.0)
    m2 = _model("fitted, both cues")
    y2 = m2.measure(_state(m2, 0.1, 20.0, 0, 0, h=1.5), _input(0, 0, 0))
    assert y2[1] == pytest.approx(DE.row_at_depth(20.0))


def _fd(f, x: np.ndarray, eps: np.ndarray) -> np.ndarray:  # noqa: ANN001
    cols = []
    for i in range(x.size):
        d = np.zeros_like(x)
        d[i] = eps[i]
        cols.append((f(x + d) - f(x - d)) / (2 * eps[i]))
    return np.stack(cols, axis=-1)


@pytest.mark.parametrize("name", list(VARIANTS))
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_jacobians_match_finite_differences(name, seed):
    rng = np.random.default_rng(seed)
    m = _model(name)
    x = _state(m, rng.uniform(-0.8, 0.8), rng.uniform(5, 60), rng.uniform(-2, 2), rng.uniform(-10, 10),
               h=rng.uniform(1, 3), vh=rng.uniform(70, 100))
    u = _input(rng.uniform(-1, 1), rng.uniform(0, 20), rng.uniform(-0.3, 0.3))
    eps = 1e-6 * np.maximum(np.abs(x), 1e-3)
    np.testing.assert_allclose(m.step_jacobian(x, u), _fd(lambda xx: m.step(xx, u), x, eps),
                               rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(m.measure_jacobian(x, u), _fd(lambda xx: m.measure(xx, u), x, eps),
                               rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize("batch", [(), (1,), (5,), (2, 3)])
def test_batched_shapes_and_no_mutation(batch):
    m = _model("contact+height, horizon state")
    rng = np.random.default_rng(3)
    x = np.broadcast_to(_state(m, 0.1, 20.0, 0.0, 1.0), batch + (m.n_x,)).copy()
    x[..., 1] *= rng.uniform(0.5, 2.0, batch)
    x.setflags(write=False)
    u = _input(0.1, 10.0, 0.02)
    assert m.A(x, u).shape == batch + (6, 6)
    assert m.B(x, u).shape == batch + (6, 7)
    assert m.C(x, u).shape == batch + (3, 6)
    assert m.D(x, u).shape == batch + (3, 7)
    assert m.step(x, u).shape == batch + (6,)
    assert m.measure(x, u).shape == batch + (3,)
    np.testing.assert_allclose(np.einsum("...ij,...j->...i", m.A(x, u), x) + m.B(x, u) @ u,
                               m.step(x, u), rtol=1e-12)


def test_bad_parameters_are_calibration_errors():
    with pytest.raises(CalibrationError, match="dt_s"):
        PlanarCarModel(dt_s=0.0, fx_px=FX, cx_px=CX, fy_px=FY, vertical=GP)
    with pytest.raises(CalibrationError, match="fx_px"):
        PlanarCarModel(dt_s=DT, fx_px=-1.0, cx_px=CX, fy_px=FY, vertical=GP)
    with pytest.raises(CalibrationError, match="cues"):
        PlanarCarModel(dt_s=DT, fx_px=FX, cx_px=CX, fy_px=FY, vertical=GP, cues=("depth",))
    with pytest.raises(CalibrationError, match="cues"):
        PlanarCarModel(dt_s=DT, fx_px=FX, cx_px=CX, fy_px=FY, vertical=GP, cues=())


# ---------------------------------------------------------------------------------- observability
def _observability(m: PlanarCarModel, x0: np.ndarray, u: np.ndarray, n_steps: int) -> np.ndarray:
    """Stacked H_k F_{k-1} ... F_0 along the trajectory from x0 (local observability matrix)."""
    rows, x, Phi = [], x0.copy(), np.eye(m.n_x)
    for _ in range(n_steps):
        rows.append(m.measure_jacobian(x, u) @ Phi)
        Phi = m.step_jacobian(x, u) @ Phi
        x = m.step(x, u)
    return np.concatenate(rows)


def _scaled_singular_values(m: PlanarCarModel, O: np.ndarray, x0: np.ndarray) -> np.ndarray:
    # states in their natural units differ by 4 orders of magnitude: scale each by a typical size
    scale = np.array([0.1, 0.05, 1.0, 1.0, 1.0, 5.0])[: m.n_x]
    sv = np.linalg.svd(O * scale, compute_uv=False)
    return sv / sv[0]


def _outputs(m: PlanarCarModel, x0: np.ndarray, u: np.ndarray, n: int) -> np.ndarray:
    ys, x = [], x0.copy()
    for _ in range(n):
        ys.append(m.measure(x, u))
        x = m.step(x, u)
    return np.array(ys)


def test_depth_height_and_horizon_are_observable_with_both_cues_when_the_range_changes():
    m = _model("contact+height, horizon state")
    # camera at 10 m/s behind a car at 30 m driving 6 m/s: the range shrinks 4 m/s
    x0 = _state(m, 0.05, 30.0, 0.0, 6.0, h=1.5, vh=88.0)
    u = _input(0.0, 10.0, 0.0)
    sv = _scaled_singular_values(m, _observability(m, x0, u, 40), x0)
    assert sv[-1] > 1e-4, sv  # full rank: every state, s3, h_obj and v_h included, is observable
    # constant range (both at 10 m/s): s3, h_obj and v_h trade off against each other
    x_const = _state(m, 0.05, 30.0, 0.0, 10.0, h=1.5, vh=88.0)
    sv_c = _scaled_singular_values(m, _observability(m, x_const, u, 40), x_const)
    assert sv_c[-1] < 1e-9, sv_c


def test_two_states_with_the_same_image_are_told_apart_only_when_the_range_changes():
    """The monocular scale ambiguity: (Z, relative speed, height) scaled together give the same
    column and box height for ever; only the contact row, through the known camera height, tells
    them apart, and only once the range has changed."""
    m = _model("contact+height, horizon state")
    g = GP.gain_px_m
    v3 = 10.0
    za, zb = 30.0, 24.0
    ha, vha = 1.5, 88.0
    hb = ha * zb / za  # same box height in pixels
    vhb = vha + g / za - g / zb  # same contact row
    u = _input(0.0, v3, 0.0)
    for q3a, changes in ((v3, False), (5.0, True)):
        q3b = v3 - (v3 - q3a) * zb / za  # the relative speed scaled with the range
        xa = _state(m, 0.05, za, 0.0, q3a, h=ha, vh=vha)
        xb = _state(m, 0.05, zb, 0.0, q3b, h=hb, vh=vhb)
        ya, yb = _outputs(m, xa, u, 30), _outputs(m, xb, u, 30)
        np.testing.assert_allclose(ya[:, [0, 2]], yb[:, [0, 2]], rtol=1e-9)  # column, height
        gap = np.abs(ya[:, 1] - yb[:, 1]).max()
        if changes:
            assert gap > 2.0, gap  # a few pixels within 3 s: the filter can tell them apart
        else:
            assert gap < 1e-9, gap


def test_contact_alone_cannot_separate_depth_from_the_horizon_at_constant_range():
    m = _model("contact, horizon state")
    x0 = _state(m, 0.05, 30.0, 0.0, 10.0)
    sv = _scaled_singular_values(m, _observability(m, x0, _input(0.0, 10.0, 0.0), 40), x0)
    assert sv[-1] < 1e-9


def test_rows_of_each_cue_set_and_the_values_they_predict():
    m = _model("all cues, horizon state")
    assert m.rows == ("u", "v", "h", "vt", "w", "ul", "ur")
    assert m.index == {"s1": 0, "s3": 1, "q1": 2, "q3": 3, "h_obj": 4, "w_obj": 5, "v_h": 6}
    assert _model("contact+height, horizon state").rows == ("u", "v", "h")  # no width: today's rows
    assert _model("width only").rows == ("u", "w", "ul", "ur")
    z, x_lat, h, w, vh = 12.5, -1.25, 1.5, 1.8, 88.0
    x = _state(m, x_lat / z, z, 0.0, 0.0, h=h, vh=vh)
    x[m.index["w_obj"]] = w
    y = dict(zip(m.rows, m.measure(x, _input(0, 0, 0)), strict=True))
    uc = FX * x_lat / z + CX
    bottom = GP.gain_px_m / z + vh  # the ground plane row with the horizon state
    hp, wp = FY * h / z, FX * w / z
    np.testing.assert_allclose([y["u"], y["v"], y["h"], y["vt"]], [uc, bottom, hp, bottom - hp])
    np.testing.assert_allclose([y["w"], y["ul"], y["ur"]], [wp, uc - wp / 2, uc + wp / 2])
