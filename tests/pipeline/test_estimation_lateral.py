"""The bank's lateral output at the nearest footprint point (``EstimatorConfig.lateral_point``).

A parked car at 30° to the road, 4.5 m to the left, seen by a camera driving past at 8 m/s: its
boxes are the bounding boxes of its projected cuboid (:mod:`frontal3d.models.cuboid`), so the
bottom-centre column is not the column of any point of its footprint.
"""

from __future__ import annotations

import numpy as np
import pytest

from frontal3d.models.cuboid import box_corners, nearest_footprint_point, project_box_xyxy
from frontal3d.models.observation import GroundPlane
from frontal3d.pipeline.estimation import EstimatorConfig, TrackEstimatorBank

FX = FY = 360.0
CX, CY, H, DT = 305.0, 86.0, 1.65, 0.1
GP = GroundPlane(fy_px=FY, cy_px=CY, camera_height_m=H)
HWL = (1.52, 1.80, 4.40)  # the car priors' height and width, the length prior


def _drive(filt: str, lateral: str, *, speed_mps: float = 8.0, ego: bool = True, n: int = 30,
           seed: int = 0, scene_horizon: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Per frame: the bank's x_lat_m and the true nearest point's x (m)."""
    rng = np.random.default_rng(seed)
    bank = TrackEstimatorBank(fx_px=FX, fy_px=FY, cx_px=CX, vertical=GP, dt_s=DT,
                              config=EstimatorConfig(filter=filt, lateral_point=lateral,
                                                     scene_horizon=scene_horizon))
    u = np.array([0.0, 0.0, speed_mps if ego else 0.0, 0.0, 0.0, 0.0, 1.0])
    got, truth = [], []
    for k in range(n):
        c = box_corners(HWL[::1], [-4.5, H, 34.0 - speed_mps * DT * k], np.deg2rad(30.0) - np.pi / 2)
        x1, y1, x2, y2 = project_box_xyxy(c, FX, FY, CX, CY) + rng.normal(0.0, 0.3, 4)
        y = np.array([[0.5 * (x1 + x2), y2, y2 - y1, y1, x2 - x1, x1, x2]])
        est = bank.update(k, [3], y, ["car"], u)
        got.append(est.x_lat_m[0])
        truth.append(nearest_footprint_point(c[:4])[0])
    return np.array(got), np.array(truth)


@pytest.mark.parametrize("filt", ["switched_sdre", "geometry"])
def test_the_nearest_point_is_placed_once_the_parallax_shows_the_heading(filt: str) -> None:
    base, truth = _drive(filt, "bottom_centre")
    near, _ = _drive(filt, "nearest")
    late = slice(15, None)
    err_base = np.abs(base - truth)[late].mean()
    err_near = np.abs(near - truth)[late].mean()
    assert err_near < 0.5 * err_base
    assert err_near < 0.25
    # before the views span enough angle the heading is not observable: the bottom centre
    np.testing.assert_array_equal(near[:3], base[:3])


def test_the_placement_runs_with_the_scene_horizon() -> None:
    base, truth = _drive("sdre", "bottom_centre", scene_horizon=True)
    near, _ = _drive("sdre", "nearest", scene_horizon=True)
    assert np.abs(near - truth)[15:].mean() < 0.5 * np.abs(base - truth)[15:].mean()


def test_without_ego_motion_the_bottom_centre_is_kept() -> None:
    base, _ = _drive("sdre", "bottom_centre", ego=False)
    near, _ = _drive("sdre", "nearest", ego=False)
    np.testing.assert_array_equal(near, base)


def test_the_default_is_the_bottom_centre_and_the_option_is_checked() -> None:
    from frontal3d.cli._options import lateral_settings
    from frontal3d.errors import InputDataError

    assert EstimatorConfig().lateral_point == "bottom_centre"
    with pytest.raises(InputDataError, match="lateral_point"):
        EstimatorConfig(lateral_point="corner")
    assert lateral_settings("bottom-centre") == {"lateral_point": "bottom_centre"}
    assert lateral_settings("nearest") == {"lateral_point": "nearest"}
    with pytest.raises(InputDataError, match="--lateral: expected bottom-centre or nearest"):
        lateral_settings("corner")
