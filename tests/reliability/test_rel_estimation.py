"""Reliability of the estimation stage: filter failures reset or end one track with a logged reason
while the others go on, objects leaving the image, long gaps, hundreds of tracks at once."""

from __future__ import annotations

import logging
import math
import re

import numpy as np
import pytest

from frontal3d.models.observation import GroundPlane
from frontal3d.perception.detections import Detections
from frontal3d.perception.tracking import MultiObjectTracker
from frontal3d.pipeline.estimation import EstimatorConfig, TrackEstimatorBank

FX = FY = 360.0
CX, CY, H, DT = 305.0, 86.0, 1.65, 0.1
W_IMG, H_IMG = 621, 187
GP = GroundPlane(fy_px=FY, cy_px=CY, camera_height_m=H)
U = np.array([0.0, 0.0, 10.0, 0.0, 0.0, 0.0, 1.0])  # camera at 10 m/s forward
LOGGER = "frontal3d.pipeline.estimation"
FILTERS = ("switched_sdre", "sdre", "ekf")


def bank(filt: str, **cfg) -> TrackEstimatorBank:  # noqa: ANN003
    cfg.setdefault("cues", ("contact", "height"))  # the rows [u, v, h] these tests build
    return TrackEstimatorBank(fx_px=FX, fy_px=FY, cx_px=CX, vertical=GP, dt_s=DT,
                              config=EstimatorConfig(filter=filt, **cfg))  # fmt: skip


def obs(z_m, x_m, h_obj_m=1.52) -> np.ndarray:  # noqa: ANN001
    """Exact observations ``[u, v, h]`` (px) of cars at depth ``z_m`` and lateral ``x_m``."""
    s3 = 1.0 / np.asarray(z_m, dtype=float)
    return np.stack([FX * np.asarray(x_m) * s3 + CX, GP.row(s3), FY * h_obj_m * s3], axis=-1)


IDS = np.array([10, 11, 12, 13, 14])
Z0 = np.array([12.0, 20.0, 28.0, 36.0, 44.0])
X0 = np.array([-3.0, -1.0, 0.5, 2.0, 3.5])
VICTIM = 2  # the row (and track 12) a fault is injected into


def observations(k: int) -> np.ndarray:
    """Frame ``k``: every car closes in at 1 m/s (it drives at 9 m/s ahead of the camera's 10)."""
    return obs(Z0 - 0.1 * k, X0)


def warm(filt: str) -> TrackEstimatorBank:
    b = bank(filt)
    for k in range(4):
        b.update(k, IDS, observations(k), ["car"] * IDS.size, U)
    return b


def _fault(b: TrackEstimatorBank, kind: str) -> str:
    """Corrupt row VICTIM of the bank; return the reason the log must give."""
    i, s3 = VICTIM, b.model.index["s3"]
    if kind == "nan_covariance":
        b.P[i] = np.nan
        return "singular or non-finite innovation covariance"
    if kind == "overflowing_covariance":  # S = C P C' + R overflows
        b.P[i] = np.finfo(float).max * np.eye(b.model.n_x)
        return "singular or non-finite innovation covariance"
    if kind == "zero_covariance":  # S = R is fine, but P is no longer positive definite
        b.P[i] = 0.0
        return "covariance lost positive definiteness"
    if kind == "indefinite_covariance":  # a negative variance the innovation does not see
        q1 = b.model.index["q1"]
        b.P[i, q1, :] = b.P[i, :, q1] = 0.0
        b.P[i, q1, q1] = -4.0
        return "covariance lost positive definiteness"
    if kind == "nan_state":
        b.x[i, b.model.index["q3"]] = np.nan
        return "singular or non-finite innovation covariance|non-finite estimate"
    if kind == "behind_camera":
        b.x[i, s3] = -0.05
        return r"inverse depth <= 0"
    if kind == "beyond_range":  # 10 km, overconfident: it cannot pull itself back
        b.x[i, s3] = 1e-4
        b.P[i] = 1e-14 * np.eye(b.model.n_x)
        return r"beyond max_depth_m = 200 m"
    if kind == "too_near":
        b.x[i, s3] = 5.0
        b.P[i] = 1e-14 * np.eye(b.model.n_x)
        return r"nearer than min_depth_m = 0.5 m"
    raise AssertionError(kind)


FAULTS = ("nan_covariance", "overflowing_covariance", "zero_covariance", "indefinite_covariance", "nan_state",
          "behind_camera", "beyond_range", "too_near")  # fmt: skip


@pytest.mark.parametrize("kind", FAULTS)
@pytest.mark.parametrize("filt", FILTERS)
def test_filter_fault_resets_that_track_only_with_a_logged_reason(filt, kind, caplog):
    b, reference = warm(filt), warm(filt)  # the same deterministic history
    reason = _fault(b, kind)
    y = observations(4)
    with caplog.at_level(logging.INFO, logger=LOGGER):
        est = b.update(4, IDS, y, ["car"] * IDS.size, U)
    ref = reference.update(4, IDS, y, ["car"] * IDS.size, U)
    # the victim: re-initialised from its observation, a finite estimate near the truth
    assert est.track_ids.tolist() == IDS.tolist()
    assert est.reinit.tolist() == [i == VICTIM for i in range(IDS.size)]
    assert est.z_long_m[VICTIM] == pytest.approx(Z0[VICTIM] - 0.4, rel=0.03)
    msgs = [r.getMessage() for r in caplog.records if r.name == LOGGER]
    assert len(msgs) == 1 and "track 12 re-initialised" in msgs[0], msgs
    assert re.search(reason, msgs[0]), msgs[0]
    # the others: exactly as if nothing had happened
    others = np.arange(IDS.size) != VICTIM
    for name in ("z_long_m", "x_lat_m", "vz_mps", "vx_mps", "std_z_m", "std_x_m"):
        np.testing.assert_array_equal(getattr(est, name)[others], getattr(ref, name)[others], err_msg=name)
    # no NaN anywhere, every covariance positive definite, and the next frame is ordinary
    for name in ("z_long_m", "x_lat_m", "vz_mps", "vx_mps", "std_z_m", "std_x_m"):
        assert np.isfinite(getattr(est, name)).all(), name
    assert np.isfinite(b.x).all() and np.isfinite(b.P).all()
    assert (np.linalg.eigvalsh(b.P)[:, 0] > 0).all()
    nxt = b.update(5, IDS, observations(5), ["car"] * IDS.size, U)
    assert not nxt.reinit.any() and np.isfinite(nxt.z_long_m).all()


@pytest.mark.parametrize("filt", FILTERS)
def test_track_whose_observation_cannot_reinitialise_it_is_ended_with_a_logged_reason(filt, caplog):
    """A diverged track whose own observation inverts beyond the range is ended, not kept as NaN."""
    b = warm(filt)
    b.x[VICTIM, b.model.index["s3"]] = -0.05
    y = observations(4)
    y[VICTIM] = [1e300, 1e300, 1e300]  # finite, absurd
    with caplog.at_level(logging.INFO, logger=LOGGER):
        est = b.update(4, IDS, y, ["car"] * IDS.size, U)
    assert 12 not in est.track_ids and 12 not in b.ids and len(b) == 4
    assert np.isfinite(est.z_long_m).all() and np.isfinite(b.x).all()
    assert ((est.z_long_m >= 0.5) & (est.z_long_m <= 200.0)).all()
    msgs = [r.getMessage() for r in caplog.records if r.name == LOGGER]
    assert len(msgs) == 1 and re.match(r"track 12 ended: .+; its observation cannot re-initialise it "
                                       r"\(non-finite estimate\)", msgs[0]), msgs
    assert b.n_ended == 1


@pytest.mark.parametrize("filt", FILTERS)
def test_new_track_whose_observation_inverts_out_of_range_is_not_born(filt):
    b = bank(filt)
    y = obs(np.array([20.0, 400.0]), np.array([1.0, 1.0]))  # 400 m: row 1.5 px below the horizon
    est = b.update(0, [1, 2], y, ["car", "car"], U)
    assert est.track_ids.tolist() == [1] and b.ids.tolist() == [1]
    absurd = b.update(1, [3], np.array([[1e300, 1e300, 1e300]]), ["car"], U)
    assert absurd.track_ids.size == 0 and 3 not in b.ids


# ---------------------------------------------------------------------- gaps and leaving objects
@pytest.mark.parametrize("filt", FILTERS)
def test_zero_detections_for_many_frames(filt, caplog):
    """3000 empty frames with no coasting limit: the unobserved track is predicted open loop until its
    prediction leaves the range, then ended with a logged reason; the bank never holds NaN; the
    object comes back new."""
    b = bank(filt, max_coast_s=math.inf)
    for k in range(5):
        b.update(k, [1], obs(20.0 - 0.1 * k, 1.0)[None], ["car"], U)
    ended_at = None
    with caplog.at_level(logging.INFO, logger=LOGGER):
        for k in range(5, 3005):
            est = b.update(k, [], np.zeros((0, 3)), [], U)
            assert est.track_ids.size == 0
            assert np.isfinite(b.x).all() and np.isfinite(b.P).all()
            if ended_at is None and len(b) == 0:
                ended_at = k
    assert ended_at is not None, "the open-loop prediction never left the range in 3000 frames"
    msgs = [r.getMessage() for r in caplog.records if r.name == LOGGER]
    assert any("track 1 ended" in m and "open-loop" in m for m in msgs), msgs
    back = b.update(3005, [1], obs(18.0, 1.0)[None], ["car"], U)
    assert back.reinit.tolist() == [True] and back.z_long_m[0] == pytest.approx(18.0, rel=0.03)


@pytest.mark.parametrize("filt", FILTERS)
def test_short_gap_keeps_the_track_without_reinitialising(filt):
    b = bank(filt)
    for k in range(5):
        b.update(k, [1], obs(20.0 - 0.1 * k, 1.0)[None], ["car"], U)
    for k in range(5, 9):  # 4 frames (0.4 s) unseen: within max_coast_s = 0.5 s
        b.update(k, [], np.zeros((0, 3)), [], U)
    est = b.update(9, [1], obs(19.1, 1.0)[None], ["car"], U)
    assert est.reinit.tolist() == [False]
    assert est.z_long_m[0] == pytest.approx(19.1, rel=0.05)
    assert b.k[0] == 10  # 5 + 4 open-loop + 1 steps since its birth


@pytest.mark.parametrize("filt", FILTERS)
def test_long_gap_drops_the_track_and_it_comes_back_new(filt, caplog):
    b = bank(filt)
    for k in range(5):
        b.update(k, [1], obs(20.0 - 0.1 * k, 1.0)[None], ["car"], U)
    with caplog.at_level(logging.INFO, logger=LOGGER):
        for k in range(5, 11):  # 0.6 s unseen > max_coast_s
            b.update(k, [], np.zeros((0, 3)), [], U)
    assert len(b) == 0 and b.n_dropped == 1
    assert any("track 1 dropped: unobserved for 0.60 s" in r.getMessage() for r in caplog.records)
    est = b.update(25, [1], obs(17.5, 1.0)[None], ["car"], U)  # comes back 2 s later
    assert est.reinit.tolist() == [True]
    assert est.z_long_m[0] == pytest.approx(17.5, rel=0.05)


@pytest.mark.parametrize("filt", FILTERS + ("geometry",))
def test_object_leaving_the_image_sideways(filt):
    """The contact column runs out of the image and beyond; estimates stay finite and in range; the
    track ends when the source reports it ended."""
    b = bank(filt)
    for k in range(40):
        x = 1.0 + 0.6 * k  # 24 m to the side at 20 m depth: u about 730 px, outside the 621 px image
        est = b.update(k, [5], obs(20.0, x)[None], ["car"], U)
        assert np.isfinite(est.z_long_m).all() and np.isfinite(est.x_lat_m).all()
        assert ((est.z_long_m > 0.5) & (est.z_long_m < 200)).all()
    assert obs(20.0, x)[0] > W_IMG
    b.remove([5])
    assert len(b) == 0


# ------------------------------------------------------------------------- hundreds at once
@pytest.mark.parametrize("filt", FILTERS + ("geometry",))
def test_bank_with_500_tracks(filt):
    rng = np.random.default_rng(7)
    n = 500
    ids = rng.permutation(10_000)[:n]
    z = rng.uniform(5.0, 80.0, n)  # farther, 1 px of noise may invert beyond 200 m: not born
    x = rng.uniform(-15.0, 15.0, n)
    b = bank(filt)
    for k in range(10):
        y = obs(z - 0.1 * k, x) + rng.normal(0.0, 1.0, (n, 3))
        est = b.update(k, ids, y, ["car"] * n, U)
        assert est.track_ids.size == n
        assert np.isfinite(est.z_long_m).all() and np.isfinite(est.std_z_m).all()
    assert len(b) == (0 if filt == "geometry" else n)
    assert np.median(np.abs(est.z_long_m - (z - 0.9)) / (z - 0.9)) < 0.1
    b.remove(ids[: n // 2])
    assert len(b) == (0 if filt == "geometry" else n // 2)


class _Still:
    """A box tracker that holds its box (the perception layer is not under test here)."""

    def init(self, frame_bgr, box_xyxy):  # noqa: ANN001
        self.box = np.asarray(box_xyxy, float).copy()

    def update(self, frame_bgr):  # noqa: ANN001
        return True, self.box.copy()


def test_multi_object_tracker_with_300_detections():
    rng = np.random.default_rng(3)
    n = 300
    cols, rows = np.meshgrid(np.arange(30), np.arange(10))
    x1 = 4.0 + 20.0 * cols.ravel()
    y1 = 10.0 + 17.0 * rows.ravel()
    boxes = np.stack([x1, y1, x1 + 16.0, y1 + 14.0], axis=1)  # 300 disjoint boxes on a grid
    img = np.zeros((H_IMG, W_IMG, 3), np.uint8)
    mot = MultiObjectTracker(detect_every=1, confirm_hits=2, box_tracker_factory=_Still, reid_max_age=0)
    for k in range(4):
        jitter = rng.normal(0.0, 0.3, boxes.shape)
        d = Detections(boxes + jitter, np.full(n, 0.9), np.full(n, 3), {3: "car"})
        st = mot.update(img, k, 0.1 * k, detections=d)
        assert len(st) == n and np.unique(st.track_id).size == n
    assert st.confirmed.all() and sorted(st.track_id.tolist()) == list(range(n))
    st = mot.update(img, 4, 0.4, detections=Detections.empty({3: "car"}))
    st = mot.update(img, 5, 0.5, detections=Detections.empty({3: "car"}))
    st = mot.update(img, 6, 0.6, detections=Detections.empty({3: "car"}))
    assert len(st) == 0 and mot.n_tracks == 0  # all ended after max_misses detector frames
