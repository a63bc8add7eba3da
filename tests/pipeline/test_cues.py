"""Per-observation cues on synthetic boxes from the equations (DESIGN.md §5, models/planar.py).

A KITTI-sized camera (621 x 187 px, fx = fy = 360.77 px, camera 1.65 m above a flat road, level),
boxes drawn from the true geometry of each vehicle (a rear view): centre column ``cx + fx X / Z``,
width ``fx W / Z``, bottom ``cy + fy H / Z``, roof ``cy + fy (H − h) / Z``, then cut by the image
border or by a nearer box, the visible part as a detector sees it, with seeded pixel noise. They go
through the one observation builder (visibility flags) into the bank, as in ``frontal3d run``.
"""

from __future__ import annotations

import numpy as np
import pytest

from frontal3d.models.observation import GroundPlane
from frontal3d.pipeline.estimation import EstimatorConfig, TrackEstimatorBank
from frontal3d.pipeline.observations import observation_batch
from frontal3d.pipeline.visibility import CUT_BOTTOM, HIDDEN_BOTTOM

FX = FY = 360.77
CX, CY = 304.78, 86.43
W_IMG, H_IMG = 621, 187
H_CAM = 1.65
DT = 0.1
GP = GroundPlane(fy_px=FY, cy_px=CY, camera_height_m=H_CAM)
U0 = np.array([0, 0, 0, 0, 0, 0, 1.0])  # host at rest: the vehicles' motion is the relative one


def _box(z: float, x: float, width: float, height: float) -> np.ndarray:
    """The full image box of a vehicle's rear face at depth ``z``, lateral ``x`` (m)."""
    uc = CX + FX * x / z
    half = 0.5 * FX * width / z
    return np.array([uc - half, CY + FY * (H_CAM - height) / z, uc + half, CY + FY * H_CAM / z])


def _clip(box: np.ndarray) -> np.ndarray:
    return np.array([max(box[0], 0.0), max(box[1], 0.0), min(box[2], W_IMG - 1.0), min(box[3], H_IMG - 1.0)])


def _bank(filt: str) -> TrackEstimatorBank:
    cfg = EstimatorConfig(filter=filt)
    return TrackEstimatorBank(fx_px=FX, fy_px=FY, cx_px=CX, vertical=GP, dt_s=DT, config=cfg)


def _run(filt: str, frames: list[tuple[list[int], list[np.ndarray], list[str]]]) -> list[dict[int, tuple]]:
    """Each frame's ``{track id: (z, x, cues)}`` from the bank fed by the observation builder."""
    bank = _bank(filt)
    out = []
    for k, (ids, boxes, names) in enumerate(frames):
        b = observation_batch(k, k * DT, track_ids=ids, box_xyxy=np.array(boxes), class_names=names,
                              image_size=(W_IMG, H_IMG))  # fmt: skip
        cues = bank.model.cues
        est = bank.update(k, b.track_ids, b.measurements(cues), list(b.class_names), U0, b.cue_validity(cues))
        rows = zip(est.track_ids, est.z_long_m, est.x_lat_m, est.cues, strict=True)
        out.append({int(t): (z, x, c) for t, z, x, c in rows})
    return out


def _closing_lead_car(seed: int) -> tuple[np.ndarray, list]:
    """A car 0.3 m right of the axis closing from 12 m to 3 m in 6 s, braking to a stop (3 m/s at
    first: ``z = 3 + 9 (1 - t / 6 s)²``); 1.85 m wide (prior 1.80 m)."""
    rng = np.random.default_rng(seed)
    z = 3.0 + 9.0 * (1.0 - np.linspace(0.0, 1.0, 61)) ** 2
    frames = []
    for zk in z:
        box = _clip(_box(zk, 0.3, 1.85, 1.50) + rng.normal(0.0, 0.5, 4))
        frames.append(([1], [box], ["car"]))
    return z, frames


@pytest.mark.parametrize("filt", ["switched_sdre", "sdre", "ekf", "geometry"])
def test_a_closing_lead_car_cut_by_the_image_bottom_keeps_an_estimate_every_frame(filt):
    # the box bottom reaches the image's lower border closer than fy H / (187 - 2 - cy) = 6.0 m
    worst = []
    for seed in range(3):
        z, frames = _closing_lead_car(seed)
        res = _run(filt, frames)
        assert all(1 in r for r in res), "a frame without an estimate"
        est = np.array([r[1][0] for r in res])
        cues = [r[1][2] for r in res]
        cut = np.array([f[1][0][3] >= H_IMG - 2.0 for f in frames])  # the box's bottom on the border
        # the last 3.5 s (closer than 6 m): bottom cut, observed through the roof row and the width
        assert cut.sum() >= 30 and cut[-30:].all()
        assert all(c == "contact+height" for c, k in zip(cues, cut, strict=True) if not k)
        assert all(c == "top+width" for c, k in zip(cues, cut, strict=True) if k)
        worst.append(np.max(np.abs(est[cut] / z[cut] - 1.0)))
        assert np.max(np.abs(est[~cut][5:] / z[~cut][5:] - 1.0)) < 0.05
    # measured: worst cut frame over the three seeds 1.7 % (SDRE, EKF), 3.4 % (switched SDRE: its
    # covariance reset), 3.6 % (geometry: the width prior, 2.7 % narrower than this car; the filters
    # learned the width while the contact was seen); worst clear frame after the first five 2.9-3.3 %
    assert max(worst) < 0.05, worst


def test_before_this_rule_the_lead_car_was_lost_where_its_bottom_is_cut():
    z, frames = _closing_lead_car(0)
    b = observation_batch(60, 6.0, track_ids=[1], box_xyxy=np.array(frames[-1][1]), class_names=["car"],
                          image_size=(W_IMG, H_IMG))  # fmt: skip
    assert b.visibility[0] & CUT_BOTTOM
    valid = b.cue_validity(("contact", "height"))  # without the width cue: no depth cue at all
    assert not valid[0, 1:].any()


def _hidden_van(seed: int) -> tuple[np.ndarray, list]:
    """A van (2.1 m high, 2.05 m wide; priors 2.1 and 2.0) 20 -> 17 m ahead, its lower part hidden
    by a car 10 -> 8.5 m ahead in the same lane: the van's box is its visible part, from its roof
    down to the car's roof."""
    rng = np.random.default_rng(seed)
    zc = np.linspace(10.0, 8.5, 31)
    zv = 2.0 * zc
    frames = []
    for a, b in zip(zc, zv, strict=True):
        car = _box(a, 0.0, 1.8, 1.5)
        van = _box(b, 0.2, 2.05, 2.1)
        van[3] = car[1]  # the visible part ends on the car's roof
        noisy = [car + rng.normal(0.0, 0.5, 4), van + rng.normal(0.0, 0.5, 4)]
        frames.append(([1, 2], noisy, ["car", "van"]))
    return zv, frames


@pytest.mark.parametrize("filt", ["switched_sdre", "sdre", "ekf", "geometry"])
def test_a_van_whose_bottom_is_hidden_by_a_nearer_car_is_estimated_from_its_roof_and_width(filt):
    errs = []
    for seed in range(3):
        zv, frames = _hidden_van(seed)
        res = _run(filt, frames)
        assert all(2 in r and r[2][2] == "top+width" for r in res)
        assert all(r[1][2] == "contact+height" for r in res)
        est = np.array([r[2][0] for r in res])
        errs.append(np.abs(est / zv - 1.0))
    # measured over three seeds: mean 1.9 % (filters) and 2.4 % (geometry), worst frame 4.7 % and
    # 5.9 % (the van is 2.5 % wider than the prior; the roof row, 0.45 m above the camera, helps)
    assert np.mean(errs) < 0.04 and np.max(errs) < 0.07, (np.mean(errs), np.max(errs))


def test_the_hidden_van_read_from_its_visible_bottom_would_be_placed_far_beyond_it():
    zv, frames = _hidden_van(0)
    b = observation_batch(0, 0.0, track_ids=[1, 2], box_xyxy=np.array(frames[0][1]),
                          class_names=["car", "van"], image_size=(W_IMG, H_IMG))  # fmt: skip
    assert b.visibility.tolist() == [0, HIDDEN_BOTTOM]
    # the rule before: the contact row of the visible part, i.e. of the car's roof
    z_contact = 1.0 / GP.inverse_depth(b.contact_uv_px[1, 1])
    assert z_contact > 4.0 * zv[0]


@pytest.mark.parametrize("filt", ["switched_sdre", "sdre", "ekf", "geometry"])
def test_a_contact_farther_than_the_box_width_allows_is_taken_as_a_hidden_bottom(filt):
    """A van 12 m ahead seen over a nearer car's roof, the car not detected: nothing flags the box,
    whose bottom (the roof line) reads the van far beyond what its width allows."""
    van = _box(12.0, 0.2, 2.0, 2.1)
    van[3] = CY + FY * H_CAM / 60.0  # the visible part ends on the roof line: a contact row of 60 m
    frames = [([1], [van], ["van"])] * 5
    got = _run(filt, frames)
    for est in got:
        z, x, cues = est[1]
        assert cues == "top+width"  # no contact, no height (the visible part's)
        assert z == pytest.approx(12.0, rel=0.01)  # the van has the priors' mean width and height
    w_px = van[2] - van[0]
    clear = _box(12.0, 0.2, 2.0, 2.1)  # the whole van: its contact agrees with its width
    z, _, cues = _run(filt, [([1], [clear], ["van"])])[0][1]
    assert cues == "contact+height" and z == pytest.approx(12.0, rel=0.02)
    # the bound: the class's footprint diagonal at +3 sigma (2.3 x 6.5 m): 6.9 m of width at most
    assert FX * np.hypot(2.3, 6.5) / w_px == pytest.approx(41.4, abs=0.5)
