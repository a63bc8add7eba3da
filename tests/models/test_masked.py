"""MaskedRows: a masked update is exactly the update on the valid rows alone, batched."""

from __future__ import annotations

import numpy as np
import pytest

from frontal3d.errors import ShapeError
from frontal3d.filters.registry import FILTERS
from frontal3d.models.masked import MaskedRows, masked_measurement
from frontal3d.models.observation import GroundPlane
from frontal3d.models.planar import PlanarCarModel
from frontal3d.models.protocol import SDCModel

GP = GroundPlane(fy_px=360.0, cy_px=86.0, camera_height_m=1.65)
M = PlanarCarModel(dt_s=0.1, fx_px=360.0, cx_px=305.0, fy_px=360.0, vertical=GP,
                   cues=("contact", "height", "width"))  # fmt: skip
U = np.array([0.2, 0.0, 8.0, 0.0, 0.01, 0.0, 1.0])


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(13)


class _Rows:
    """The same model restricted to a fixed subset of its rows (the reference: rows removed)."""

    def __init__(self, model: PlanarCarModel, keep: np.ndarray) -> None:
        self.m, self.keep = model, keep
        self.n_x, self.n_u, self.n_y, self.dt_s = model.n_x, model.n_u, int(keep.size), model.dt_s

    def __getattr__(self, name: str):  # noqa: ANN204 - A, B, step, step_jacobian
        return getattr(self.m, name)

    def C(self, x, u):  # noqa: ANN001, ANN201, D102
        return self.m.C(x, u)[..., self.keep, :]

    def D(self, x, u):  # noqa: ANN001, ANN201, D102
        return self.m.D(x, u)[..., self.keep, :]

    def measure(self, x, u):  # noqa: ANN001, ANN201, D102
        return self.m.measure(x, u)[..., self.keep]

    def measure_jacobian(self, x, u):  # noqa: ANN001, ANN201, D102
        return self.m.measure_jacobian(x, u)[..., self.keep, :]


def _batch(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    x = np.zeros((n, M.n_x))
    z = rng.uniform(4.0, 40.0, n)
    x[:, 0], x[:, 1] = rng.uniform(-0.3, 0.3, n), 1.0 / z
    x[:, 2], x[:, 3] = rng.normal(0, 1, n), rng.normal(0, 3, n)
    x[:, M.index["h_obj"]], x[:, M.index["w_obj"]], x[:, M.index["v_h"]] = 1.5, 1.8, 86.0
    A = rng.normal(size=(n, M.n_x, M.n_x)) * 0.1
    P = A @ np.swapaxes(A, -1, -2) + np.diag([1e-4, 1e-5, 1, 4, 0.01, 0.01, 9.0])
    y = M.measure(x, U) + rng.normal(0, 2.0, (n, M.n_y))
    return x, P, y


@pytest.mark.parametrize("name", ["sdre", "switched_sdre", "ekf"])
def test_masked_batch_equals_each_element_with_its_invalid_rows_removed(name, rng):
    x, P, y = _batch(rng, 6)
    valid = np.array([[1, 1, 1, 0, 0, 0, 0],  # clear: contact + height
                      [1, 0, 0, 1, 1, 0, 0],  # bottom cut: top + width
                      [0, 1, 1, 0, 0, 0, 1],  # left side cut: the right edge
                      [1, 0, 1, 0, 1, 0, 0],
                      [0, 0, 0, 0, 0, 1, 0],
                      [1, 1, 1, 1, 1, 1, 1]], dtype=bool)  # fmt: skip
    Q = np.diag([1e-6, 1e-7, 0.1, 0.4, 1e-5, 1e-4, 0.5])
    R = np.diag([2.25, 2.25, 2.25, 2.25, 9.0, 4.5, 4.5])
    step = FILTERS[name].step
    assert isinstance(MaskedRows(M, valid), SDCModel)
    got = step(MaskedRows(M, valid), x, P, masked_measurement(np.where(valid, y, np.nan), valid), U[None],
               Q=Q, R=R, k=np.arange(6), P0=P, period=3, filtered=True)  # fmt: skip
    for i in range(6):
        keep = np.flatnonzero(valid[i])
        ref = step(_Rows(M, keep), x[i], P[i], y[i, keep], U, Q=Q, R=R[np.ix_(keep, keep)], k=i, P0=P[i],
                   period=3, filtered=True)  # fmt: skip
        pairs = ((got.x[i], ref.x), (got.P[i], ref.P), (got.x_now[i], ref.x_now), (got.P_now[i], ref.P_now))
        for a, b in pairs:
            np.testing.assert_allclose(a, b, rtol=1e-10, atol=1e-12)


def test_no_valid_row_is_the_open_loop_step(rng):
    x, P, y = _batch(rng, 2)
    valid = np.zeros((2, M.n_y), dtype=bool)
    Q = np.eye(M.n_x) * 1e-3
    got = FILTERS["ekf"].step(MaskedRows(M, valid), x, P, masked_measurement(y, valid), U[None], Q=Q,
                              R=np.eye(M.n_y), filtered=True)  # fmt: skip
    ref = FILTERS["ekf"].predict(M, x, P, U[None], Q=Q)
    np.testing.assert_allclose(got.x, ref.x, rtol=1e-12)
    np.testing.assert_allclose(got.P, ref.P, rtol=1e-12)
    np.testing.assert_array_equal(got.x_now, x)


def test_mask_of_the_wrong_width_is_a_shape_error():
    with pytest.raises(ShapeError, match=r"valid: expected shape \(\.\.\., 7\)"):
        MaskedRows(M, np.ones((2, 3), dtype=bool))
