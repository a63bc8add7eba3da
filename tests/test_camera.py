from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from frontal3d.camera import CameraIntrinsics
from frontal3d.errors import CalibrationError, InputDataError, ShapeError

CAM = CameraIntrinsics(fx=360.76885, fy=360.76885, cx=304.77965, cy=86.427, width_px=621,
                       height_px=187)


@pytest.mark.parametrize("batch", [(), (1,), (5,), (2, 3)])
def test_project_shapes(batch: tuple[int, ...]) -> None:
    rng = np.random.default_rng(1)
    pts = rng.uniform([-5, -2, 1], [5, 2, 50], size=batch + (3,))
    uv = CAM.project(pts)
    assert uv.shape == batch + (2,)
    np.testing.assert_allclose(CAM.normalise(uv), pts[..., :2] / pts[..., 2:], atol=1e-12)


def test_project_numbers() -> None:
    uv = CAM.project([1.0, 1.65, 10.0])
    np.testing.assert_allclose(uv, [304.77965 + 36.076885, 86.427 + 59.5268603])
    np.testing.assert_allclose(CAM.K @ [1.0, 1.65, 10.0] / 10.0, [*uv, 1.0])


@given(
    u=st.floats(-1000, 2000), v=st.floats(-1000, 2000), z=st.floats(0.1, 200),
    f=st.floats(0.1, 4.0),
)
def test_round_trips(u: float, v: float, z: float, f: float) -> None:
    cam = CAM.scaled(f)
    p = cam.back_project([u, v], z)
    np.testing.assert_allclose(cam.project(p), [u, v], rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(cam.denormalise(cam.normalise([u, v])), [u, v], atol=1e-9)


def test_scaled_halves_kitti() -> None:
    full = CameraIntrinsics.from_matrix(
        [[721.5377, 0, 609.5593, 44.85728], [0, 721.5377, 172.854, 0.2163791], [0, 0, 1, 0.0027]],
        width_px=1242, height_px=375,
    )
    half = full.scaled(0.5)
    assert half == CAM
    # the same 3-D point lands at half the pixel coordinates
    np.testing.assert_allclose(half.project([2.0, 1.0, 20.0]), full.project([2.0, 1.0, 20.0]) / 2)
    assert full.width_px == 1242  # unchanged


def test_contains() -> None:
    inside = CAM.contains([[0, 0], [620.4, 186.4], [620.6, 10], [np.nan, 3], [-0.6, 5]])
    assert inside.tolist() == [True, True, False, False, False]


def test_errors() -> None:
    with pytest.raises(CalibrationError, match=r"fx: expected a positive focal length in px, got -1"):
        CameraIntrinsics(fx=-1, fy=1, cx=0, cy=0, width_px=10, height_px=10)
    with pytest.raises(CalibrationError, match=r"width_px: expected a positive integer, got 10.5"):
        CameraIntrinsics(fx=1, fy=1, cx=0, cy=0, width_px=10.5, height_px=10)
    with pytest.raises(CalibrationError, match=r"cy: expected a finite number, got nan"):
        CameraIntrinsics(fx=1, fy=1, cx=0, cy=float("nan"), width_px=10, height_px=10)
    with pytest.raises(CalibrationError, match="without skew"):
        CameraIntrinsics.from_matrix([[1, 0.5, 0], [0, 1, 0], [0, 0, 1]], width_px=2, height_px=2)
    with pytest.raises(InputDataError, match=r"expected Z > 0 m .* got Z = -1.0 at index \(1,\)"):
        CAM.project([[0, 0, 1.0], [0, 0, -1.0]])
    uv = CAM.project([[0, 0, 1.0], [0, 0, -1.0]], behind="nan")
    assert np.isfinite(uv[0]).all() and np.isnan(uv[1]).all()
    with pytest.raises(ShapeError, match=r"points_cam: expected shape \(\.\.\., 3\)"):
        CAM.project([1.0, 2.0])
    with pytest.raises(InputDataError, match=r"factor: expected a positive finite number, got 0"):
        CAM.scaled(0)
