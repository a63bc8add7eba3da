"""Lens distortion: the Distortion value, undistorting measured points, a distorted camera vs its twin."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from frontal3d.camera import CameraIntrinsics, Distortion
from frontal3d.errors import CalibrationError
from frontal3d.pipeline.distances import DistanceEstimator
from frontal3d.pipeline.observations import observation_batch, undistorted_cues
from frontal3d.pipeline.visibility import CUT_BOTTOM

RADTAN = Distortion("radtan", (-0.30, 0.10, 0.001, -0.0005, -0.02))  # a dash camera's barrel distortion
FISHEYE = Distortion("fisheye", (0.05, -0.01, 0.002, -0.001))
PIN = CameraIntrinsics(fx=700.0, fy=700.0, cx=640.0, cy=360.0, width_px=1280, height_px=720)


def _with(d: Distortion | None) -> CameraIntrinsics:
    return CameraIntrinsics(fx=PIN.fx, fy=PIN.fy, cx=PIN.cx, cy=PIN.cy, width_px=PIN.width_px,
                            height_px=PIN.height_px, distortion=d)  # fmt: skip


def test_distortion_value_checks_and_travels_with_the_camera():
    assert Distortion("radtan", [0.1, 0.0, 0.0, 0.0]).coefficients == (0.1, 0.0, 0.0, 0.0)
    for n in (4, 5, 8, 12, 14):
        assert len(Distortion("radtan", [0.01] * n).coefficients) == n
    with pytest.raises(CalibrationError, match="radtan model takes 4 or 5 or 8 or 12 or 14 numbers, got 6"):
        Distortion("radtan", [0.0] * 6)
    with pytest.raises(CalibrationError, match="the fisheye model takes 4 numbers, got 5"):
        Distortion("fisheye", [0.0] * 5)
    with pytest.raises(CalibrationError, match="expected 'radtan' or 'fisheye', got 'brown'"):
        Distortion("brown", [0.0] * 4)  # type: ignore[arg-type]
    with pytest.raises(CalibrationError, match="finite"):
        Distortion("radtan", [np.nan, 0, 0, 0])
    assert _with(Distortion("radtan", [0.0] * 5)).distortion is None  # all zero: no distortion
    cam = _with(RADTAN)
    assert cam.scaled(0.5).distortion == RADTAN and cam.scaled(0.5).fx == 350.0
    fish = CameraIntrinsics.from_matrix(PIN.K, width_px=1280, height_px=720, distortion=FISHEYE)
    assert fish.distortion == FISHEYE
    assert "k1=-0.3" in RADTAN.describe() and FISHEYE.describe().startswith("fisheye k1=0.05")


RATIONAL = Distortion("radtan", (-0.2, 0.05, 0.0, 0.0, 0.0, 0.01, 0.0, 0.0))


@pytest.mark.parametrize("d", [RADTAN, RATIONAL, FISHEYE], ids=["radtan5", "rational8", "fisheye"])
def test_undistort_inverts_opencv_projection(d):
    cam = _with(d)
    rays = np.random.default_rng(1).uniform([-0.8, -0.45, 1.0], [0.8, 0.45, 1.0], (200, 3))
    project = cv2.fisheye.projectPoints if d.model == "fisheye" else cv2.projectPoints
    recorded, _ = project(rays.reshape(-1, 1, 3), np.zeros(3), np.zeros(3), cam.K, d.array)
    pinhole = PIN.project(rays)
    np.testing.assert_allclose(cam.undistort_points(recorded.reshape(-1, 2)), pinhole, atol=1e-6)
    np.testing.assert_allclose(cam.distort_points(pinhole), recorded.reshape(-1, 2), atol=1e-9)
    assert np.abs(recorded.reshape(-1, 2) - pinhole).max() > 5.0  # the distortion is not negligible
    np.testing.assert_array_equal(PIN.undistort_points(pinhole), pinhole)  # no distortion: unchanged


def test_observation_batch_undistorts_contact_and_height_keeps_the_box():
    cam = _with(RADTAN)
    boxes = np.array([[100.0, 400.0, 300.0, 600.0], [600.0, 300.0, 700.0, 719.0]])  # the second on the border
    b = observation_batch(0, 0.0, track_ids=[1, 2], box_xyxy=boxes, class_names=["car", "car"],
                          image_size=(1280, 720), camera=cam)  # fmt: skip
    assert b.track_ids.tolist() == [1, 2]
    assert b.visibility.tolist() == [0, CUT_BOTTOM]  # the border flags on the recorded box
    np.testing.assert_array_equal(b.box_xyxy, boxes)
    # the side columns: the undistorted midpoints of the box's sides
    mid = cam.undistort_points([[100.0, 500.0], [300.0, 500.0], [200.0, 400.0], [200.0, 600.0]])
    np.testing.assert_allclose(b.edges_px[0], [mid[0, 0], mid[2, 1], mid[1, 0], mid[3, 1]])
    und = cam.undistort_points([[200.0, 600.0], [200.0, 400.0]])
    np.testing.assert_allclose(b.contact_uv_px[0], und[0])
    assert b.box_height_px[0] == pytest.approx(und[0, 1] - und[1, 1])
    assert abs(b.contact_uv_px[0, 1] - 600.0) > 5.0
    plain = observation_batch(0, 0.0, track_ids=[1], box_xyxy=boxes[:1], class_names=["car"],
                              image_size=(1280, 720))
    np.testing.assert_array_equal(plain.contact_uv_px, [[200.0, 600.0]])
    c, h = undistorted_cues(np.zeros((0, 4)), cam)
    assert c.shape == (0, 2) and h.shape == (0,)


def _drive(n: int = 80) -> list[tuple[float, np.ndarray]]:
    """Two cars (lateral x, depths over n frames at 10 Hz): one approaching on the left, one receding."""
    t = np.arange(n) * 0.1
    return [(-3.5, 40.0 - 3.5 * t), (3.0, 15.0 + 2.0 * t)]


def _boxes(cam: CameraIntrinsics, k: int, height_m: float = 1.5, width_m: float = 1.8, h_cam: float = 1.65):
    """Each car's box as measured in ``cam``'s recorded image: its ground contact and roof points
    projected through the (distorted) camera with OpenCV, the box centred on the contact point."""
    rows = []
    for x, z in _drive():
        pts = np.array([[x, h_cam, z[k]], [x, h_cam - height_m, z[k]]])
        if cam.distortion is None:
            uv = PIN.project(pts)
        else:
            zero = np.zeros(3)
            uv, _ = cv2.projectPoints(pts.reshape(-1, 1, 3), zero, zero, cam.K, cam.distortion.array)
            uv = uv.reshape(-1, 2)
        half = 0.5 * PIN.fx * width_m / z[k]
        rows.append([uv[0, 0] - half, uv[1, 1], uv[0, 0] + half, uv[0, 1]])
    return np.array(rows)


def _estimates(cam_boxes: CameraIntrinsics, cam_estimator: CameraIntrinsics) -> tuple[np.ndarray, np.ndarray]:
    est = DistanceEstimator(cam_estimator, dt_s=0.1, camera_height_m=1.65)
    z, x = [], []
    for k in range(80):
        r = est.update(_boxes(cam_boxes, k), [1, 2])
        assert r.track_ids.tolist() == [1, 2]
        z.append(r.z_long_m)
        x.append(r.x_lat_m)
    return np.array(z), np.array(x)


def test_a_distorted_camera_gives_the_estimates_of_its_undistorted_twin():
    z_twin, x_twin = _estimates(PIN, PIN)
    distorted = _with(RADTAN)
    z, x = _estimates(distorted, distorted)
    assert np.abs(z / z_twin - 1.0).max() < 0.005  # within 0.5 % (measured: 1.4e-5)
    assert np.abs(x - x_twin).max() < 0.005 * np.abs(x_twin).max()
    z_ignored, _ = _estimates(distorted, PIN)  # the same boxes, the distortion ignored
    assert np.abs(z_ignored / z_twin - 1.0).max() > 0.02  # what undistorting removes (2.9 % here)
