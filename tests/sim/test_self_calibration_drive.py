"""Self-calibration on the synthetic drive, whose mounting is exact: the estimate recovers it.

Two levels: the drive's projected 3-D boxes (the model's own bias: a box of a vehicle lower than
the camera spans its far top edge, so ``b`` is slightly more than ``fy h s3``), and the framework's
front end (the simulated detector with its faults through the Median-flow tracker, frames
rendered), through :func:`frontal3d.pipeline.cue_samples.cue_samples` as ``frontal3d calibrate``
uses it. The bounds are about twice what was measured (docs/evaluation.md, "Self-calibration").
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from frontal3d.models.self_calibration import CueSamples, SelfCalibrationOptions, self_calibrate
from frontal3d.sim.drive import Drive, default_scenario, simulate_drive


def _drive(seed: int, height_m: float, pitch_deg: float, n_frames: int | None = None) -> Drive:
    scn = default_scenario(seed=seed)
    cam = replace(scn.camera, height_m=height_m, pitch_rad=math.radians(pitch_deg))
    return simulate_drive(replace(scn, camera=cam), n_frames=n_frames)


def _projected_box_samples(drive: Drive) -> CueSamples:
    """Contact points and heights of the projected 3-D boxes wholly inside the image."""
    box, clipped = drive.clipped_box_xyxy_px()
    w, h = drive.intrinsics.image_size
    inside = (~clipped & np.isfinite(box).all(axis=-1) & (box[..., 1] > 2) & (box[..., 0] > 2)
              & (box[..., 2] < w - 3) & (box[..., 3] < h - 3))  # fmt: skip
    frame, j = np.nonzero(inside)
    b = box[frame, j]
    kinds = tuple(drive.vehicles[i].kind for i in j)
    u = (b[:, 0] + b[:, 2]) / 2
    return CueSamples(frame, j, kinds, u, b[:, 3], b[:, 3] - b[:, 1], "projected", len(j))


@pytest.mark.parametrize(("seed", "height_m", "pitch_deg"), [(0, 1.2, 2.0), (1, 1.65, -0.4), (2, 1.5, 1.146)])
def test_projected_boxes_give_the_mounting(seed, height_m, pitch_deg):
    drive = _drive(seed, height_m, pitch_deg)
    intr = drive.intrinsics
    res = self_calibrate(_projected_box_samples(drive), fy_px=intr.fy, cy_px=intr.cy, cx_px=intr.cx,
                         options=SelfCalibrationOptions(n_bootstrap=0))  # fmt: skip
    true_vh = intr.cy - intr.fy * math.tan(math.radians(pitch_deg))
    assert abs(res.horizon_row_px - true_vh) < 1.0  # measured <= 0.45 px
    assert abs(math.degrees(res.pitch_rad) - pitch_deg) < 0.07  # measured <= 0.034°
    assert abs(res.camera_height_m / height_m - 1.0) < 0.06  # measured <= 3.1 %
    # the drive's vehicles have their classes' mean heights within a few %: inside the interval
    assert res.camera_height_ci95_m[0] < height_m < res.camera_height_ci95_m[1]


@pytest.mark.slow  # about 50 s: 120 frames rendered for the Median-flow tracker
def test_framework_front_end_gives_the_mounting():
    from frontal3d.pipeline.cue_samples import cue_samples
    from frontal3d.sim.observe import simulate_detections, simulated_observations
    from frontal3d.sim.render import SceneRenderer, visibility

    drive = _drive(0, 1.2, 2.0, n_frames=120)
    ren = SceneRenderer(drive)
    det = simulate_detections(drive, visibility(drive, renderer=ren), seed=0)
    intr = drive.intrinsics
    samples = cue_samples(simulated_observations(drive, ren, det, keep_images=False),
                          image_size=(intr.width_px, intr.height_px))  # fmt: skip
    res = self_calibrate(samples, fy_px=intr.fy, cy_px=intr.cy, cx_px=intr.cx,
                         options=SelfCalibrationOptions(n_bootstrap=50))  # fmt: skip
    true_vh = intr.cy - intr.fy * math.tan(math.radians(2.0))
    assert abs(res.horizon_row_px - true_vh) < 2.0  # measured 0.75 px (0.25-1.25 px on 300-frame drives)
    assert abs(math.degrees(res.pitch_rad) - 2.0) < 0.15  # measured 0.056°
    assert abs(res.camera_height_m / 1.2 - 1.0) < 0.06  # measured 0.8 %
