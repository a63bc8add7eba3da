"""Tests of sim/scenario.py: the packaged study file loads, bad files raise InputDataError."""

from __future__ import annotations

import tomllib
from importlib import resources

import numpy as np
import pytest
from scipy.integrate import quad

from frontal3d.errors import InputDataError
from frontal3d.sim.scenario import Sinusoids, load_study, parse_study


def _doc() -> dict:
    text = resources.files("frontal3d.sim").joinpath("scenarios/study.toml").read_text()
    return tomllib.loads(text)


def test_packaged_study_has_the_three_scenarios(study):
    assert set(study.scenarios) == {"nominal", "uncertain", "montecarlo"}
    nom, unc, mc = (study.scenario(n) for n in ("nominal", "uncertain", "montecarlo"))
    assert nom.dt_s == 1e-3 and nom.duration_s == 10.0 and nom.n_steps == 10_000
    np.testing.assert_array_equal(nom.vc_scale, [1, 1, 1])
    assert not nom.has_noise
    np.testing.assert_array_equal(unc.vc_scale, [0.8, 0.8, 0.8])
    assert unc.has_noise
    assert mc.runs == 1000 and mc.vc_scale_range == (0.5, 1.5) and mc.vc_scale is None
    # one design shared by every scenario (paper: "the same design parameters")
    assert nom.design is unc.design is mc.design
    assert nom.design.switching_period_steps >= 1
    np.testing.assert_array_equal(nom.initial_point_m, [0.5, 0.3, 3.0])
    assert nom.initial_inverse_depth_factor == 0.5


def test_motion_matches_the_design_page(study):
    m = study.scenario("nominal").motion
    t = np.array([0.0, 0.3, 1.7])
    v = m.camera_velocity_mps(t)
    np.testing.assert_allclose(v[:, 0], 0.5 * np.sin(2 * t), atol=1e-15)
    np.testing.assert_allclose(v[:, 1], 0.5 * np.cos(1.5 * t), atol=1e-15)
    np.testing.assert_allclose(v[:, 2], 0.2 * np.sin(t), atol=1e-15)
    q = m.object_velocity_mps(t)
    np.testing.assert_allclose(q[:, 0], 0.1 * np.sin(0.5 * t), atol=1e-15)
    np.testing.assert_array_equal(q[:, 1:], 0.0)
    assert m.camera_angular_velocity_radps.is_zero


def test_sinusoid_integral_matches_quadrature():
    s = Sinusoids(
        ("sin", "cos", "sin"),
        np.array([0.5, 0.4, 0.0]),
        np.array([2.0, 1.5, 0.0]),
        np.array([0.1, 0.0, -0.2]),
    )
    for t in (0.0, 0.7, 3.2):
        want = [quad(lambda tau, i=i: s(tau)[i], 0.0, t)[0] for i in range(3)]
        np.testing.assert_allclose(s.integral(t), want, atol=1e-12)


def test_missing_file_and_bad_toml(tmp_path):
    with pytest.raises(InputDataError, match="cannot read"):
        load_study(tmp_path / "nope.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[common\ndt_s = 1")
    with pytest.raises(InputDataError, match="not valid TOML"):
        load_study(bad)


def test_file_path_appears_in_the_message(tmp_path):
    doc_text = resources.files("frontal3d.sim").joinpath("scenarios/study.toml").read_text()
    p = tmp_path / "study.toml"
    p.write_text(doc_text.replace("dt_s = 1e-3", 'dt_s = "fast"'))
    with pytest.raises(InputDataError, match=r"study\.toml.*dt_s: expected a finite number, got 'fast'"):
        load_study(p)


@pytest.mark.parametrize(
    ("edit", "match"),
    [
        (lambda d: d["common"].pop("duration_s"), r"missing key\(s\) \['duration_s'\]"),
        (lambda d: d["common"].update(speed=3), r"unknown key\(s\) \['speed'\]"),
        (lambda d: d["design"].update(Q_diag=[1e-7, 1e-7]), "Q_diag: expected a list of 3 numbers"),
        (lambda d: d["design"].update(R_diag=[0.0, 1e-6]), r"R_diag\[0\]: expected a positive number"),
        (lambda d: d["design"].update(uio_poles_ct=[-1.0, 2.0, -3.0]), "expected negative"),
        (
            lambda d: d["design"].update(switching_period_steps=0),
            "switching_period_steps: expected an integer >= 1",
        ),
        (lambda d: d["design"].update(uio_unknown_input_direction=[0, 0, 0]), "non-zero"),
        (lambda d: d["motion"]["camera_velocity_mps"].update(waveform=["sin", "tan", "sin"]), "waveform"),
        (lambda d: d["scenarios"]["nominal"].update(vc_scale_range=[0.5, 1.5]), "exactly one of vc_scale"),
        (lambda d: d["scenarios"]["montecarlo"].update(vc_scale_range=[1.5, 0.5]), "0 <= lo <= hi"),
        (lambda d: d["scenarios"]["nominal"].update(runs=0), "runs: expected an integer >= 1"),
        (lambda d: d["scenarios"]["nominal"].update(runs=True), "runs: expected an integer"),
        (
            lambda d: d["scenarios"]["nominal"].update(transient_s=20.0),
            "transient_s: expected 0 <= transient_s",
        ),
        (lambda d: d["scenarios"]["nominal"].update(initial_point_m=[0, 0, -1.0]), "Z > 0"),
        (lambda d: d["scenarios"]["nominal"].update(measurement_noise_std=[-1e-3, 0]), "non-negative"),
        (lambda d: d.pop("divergence"), r"missing key\(s\) \['divergence'\]"),
        (lambda d: d.update(scenarios={}), "expected a table|defines no scenario"),
    ],
)
def test_bad_documents_raise_input_data_error(edit, match):
    doc = _doc()
    edit(doc)
    with pytest.raises(InputDataError, match=match):
        parse_study(doc, source="t.toml")


def test_unknown_scenario_lists_the_names(study):
    with pytest.raises(InputDataError, match=r"no scenario 'foggy'.*montecarlo.*nominal.*uncertain"):
        study.scenario("foggy")


def test_scenario_override_keeps_and_rechecks(study):
    sc = study.scenario("montecarlo").replace(runs=16, duration_s=2.0, transient_s=0.5)
    assert sc.runs == 16 and sc.n_steps == 2000 and sc.t_s[-1] == pytest.approx(2.0)
    with pytest.raises(InputDataError, match="transient_s"):
        study.scenario("montecarlo").replace(duration_s=1.0)  # transient 2 s > duration


def test_scenario_may_override_common_keys():
    doc = _doc()
    doc["scenarios"]["nominal"]["duration_s"] = 3.0
    st = parse_study(doc)
    assert st.scenario("nominal").duration_s == 3.0
    assert st.scenario("uncertain").duration_s == 10.0
