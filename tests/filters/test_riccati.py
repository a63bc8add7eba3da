"""Tests of filters/riccati.py: the shared predictor-form Riccati update."""

from __future__ import annotations

import numpy as np
import pytest

from frontal3d.filters.riccati import (
    SINGULAR_RTOL,
    FilterStep,
    mv,
    riccati_predictor_update,
    riccati_update_filtered,
    symmetrize,
)


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)


def spd(rng, batch, n, floor=0.1):
    G = rng.normal(size=batch + (n, n))
    return G @ np.swapaxes(G, -1, -2) / n + floor * np.eye(n)


def problem(rng, batch=(), n=3, p=2):
    return dict(
        x=rng.normal(size=batch + (n,)),
        P=spd(rng, batch, n),
        x_pred=rng.normal(size=batch + (n,)),
        innovation=rng.normal(size=batch + (p,)),
        A=rng.normal(size=batch + (n, n)),
        C=rng.normal(size=batch + (p, n)),
        Q=spd(rng, batch, n),
        R=spd(rng, batch, p),
    )


def reference(x, P, x_pred, innovation, A, C, Q, R):
    S_inv = np.linalg.inv(C @ P @ C.T + R)
    L = A @ P @ C.T @ S_inv
    return x_pred + L @ innovation, A @ P @ A.T + Q - A @ P @ C.T @ S_inv @ C @ P @ A.T


@pytest.mark.parametrize("p", [1, 2, 3])  # the closed-form paths (p <= 2) and the general solve
@pytest.mark.parametrize("batch", [(), (1,), (5,), (2, 3)])
def test_update_matches_explicit_formula(rng, batch, p):
    args = problem(rng, batch, p=p)
    copies = {k: v.copy() for k, v in args.items()}
    res = riccati_predictor_update(**args)
    assert isinstance(res, FilterStep)
    assert res.x.shape == batch + (3,) and res.P.shape == batch + (3, 3) and res.ok.shape == batch
    assert res.ok.all()
    for idx in np.ndindex(*batch):
        x_ref, P_ref = reference(**{k: v[idx] for k, v in args.items()})
        np.testing.assert_allclose(res.x[idx], x_ref, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(res.P[idx], P_ref, rtol=1e-12, atol=1e-12)
    for k, v in args.items():
        np.testing.assert_array_equal(v, copies[k])


def test_covariance_is_exactly_symmetric(rng):
    args = problem(rng, (50,))
    args["P"] = args["P"] + 1e-9 * rng.normal(size=args["P"].shape)  # slightly asymmetric input
    res = riccati_predictor_update(**args)
    np.testing.assert_array_equal(res.P, np.swapaxes(res.P, -1, -2))


def test_symmetrize(rng):
    M = rng.normal(size=(4, 3, 3))
    S = symmetrize(M)
    np.testing.assert_array_equal(S, np.swapaxes(S, -1, -2))
    np.testing.assert_allclose(S - np.swapaxes(M, -1, -2), (M - np.swapaxes(M, -1, -2)) / 2, atol=1e-15)


def test_shared_matrices_broadcast_over_batch(rng):
    args = problem(rng, (4,))
    for name in ("A", "C", "Q", "R"):
        args[name] = args[name][0]
    res = riccati_predictor_update(**args)
    for i in range(4):
        one = riccati_predictor_update(**{k: (v[i] if v.ndim > (2 if k in "ACQR" else 1) else v)
                                          for k, v in args.items()} | {"P": args["P"][i]})
        np.testing.assert_allclose(res.x[i], one.x, rtol=1e-15, atol=1e-17)
        np.testing.assert_allclose(res.P[i], one.P, rtol=1e-15, atol=1e-17)


@pytest.mark.parametrize(
    "fault",
    ["nan_x_pred", "inf_innovation", "nan_R", "zero_S", "indefinite_S", "near_singular_S", "inf_Q"],
)
@pytest.mark.filterwarnings("error")  # a reported failure is not also a RuntimeWarning
def test_faulty_element_is_flagged_and_returned_unchanged(rng, fault):
    args = problem(rng, (4,))
    bad = 1
    if fault == "nan_x_pred":
        args["x_pred"][bad, 0] = np.nan
    elif fault == "inf_innovation":
        args["innovation"][bad, 1] = np.inf
        args["A"][bad, 0] = 0.0  # a zero gain row: 0 * inf would be an invalid operation
    elif fault == "nan_R":
        args["R"][bad, 0, 0] = np.nan
    elif fault == "zero_S":
        args["P"][bad] = 0.0
        args["R"][bad] = 0.0
    elif fault == "indefinite_S":
        args["P"][bad] = 0.0
        args["R"][bad] = np.diag([1.0, -1.0])
    elif fault == "near_singular_S":
        args["P"][bad] = 0.0
        args["R"][bad] = np.diag([1.0, 0.1 * SINGULAR_RTOL])
    elif fault == "inf_Q":
        args["Q"][bad, 2, 2] = np.inf
    res = riccati_predictor_update(**args)
    np.testing.assert_array_equal(res.ok, [True, False, True, True])
    np.testing.assert_array_equal(res.x[bad], args["x"][bad])
    np.testing.assert_array_equal(res.P[bad], args["P"][bad])
    for i in (0, 2, 3):
        one = riccati_predictor_update(**{k: v[i] for k, v in args.items()})
        np.testing.assert_allclose(res.x[i], one.x, rtol=1e-15, atol=1e-17)
        np.testing.assert_allclose(res.P[i], one.P, rtol=1e-15, atol=1e-17)


def test_well_conditioned_but_small_S_is_accepted(rng):
    args = problem(rng)
    args["P"] = np.zeros((3, 3))
    args["R"] = np.diag([1.0, 1e3 * SINGULAR_RTOL])  # condition 1e9: accepted
    assert riccati_predictor_update(**args).ok


def test_failed_unbatched_step_returns_inputs(rng):
    args = problem(rng)
    args["R"] = np.zeros((2, 2))
    args["P"] = np.zeros((3, 3))
    res = riccati_predictor_update(**args)
    assert res.ok.shape == () and not res.ok
    np.testing.assert_array_equal(res.x, args["x"])
    np.testing.assert_array_equal(res.P, args["P"])


@pytest.mark.parametrize("p", [1, 3])
@pytest.mark.parametrize("fault", ["nan_x_pred", "inf_innovation", "zero_S", "indefinite_S", "inf_Q"])
@pytest.mark.filterwarnings("error")
def test_faulty_element_is_flagged_for_one_and_three_outputs(rng, fault, p):
    args = problem(rng, (4,), p=p)
    bad = 2
    if fault == "nan_x_pred":
        args["x_pred"][bad, 1] = np.nan
    elif fault == "inf_innovation":
        args["innovation"][bad, 0] = -np.inf
    elif fault == "zero_S":
        args["P"][bad] = 0.0
        args["R"][bad] = 0.0
    elif fault == "indefinite_S":
        args["P"][bad] = 0.0
        args["R"][bad] = -np.eye(p)
    elif fault == "inf_Q":
        args["Q"][bad, 0, 0] = np.inf
    res = riccati_predictor_update(**args)
    np.testing.assert_array_equal(res.ok, [True, True, False, True])
    np.testing.assert_array_equal(res.x[bad], args["x"][bad])
    np.testing.assert_array_equal(res.P[bad], args["P"][bad])


def test_empty_batch(rng):
    args = {k: v[:0] for k, v in problem(rng, (3,)).items()}
    res = riccati_predictor_update(**args)
    assert res.x.shape == (0, 3) and res.P.shape == (0, 3, 3) and res.ok.shape == (0,)


def test_broadcast_output_matrix_equals_a_materialised_one(rng):
    # models return a constant C as a zero-stride view over the batch; it takes a 2-D fast path
    args = problem(rng, (2, 4))
    C = rng.normal(size=(2, 3))
    view = riccati_predictor_update(**args | {"C": np.broadcast_to(C, (2, 4, 2, 3))})
    full = riccati_predictor_update(**args | {"C": np.tile(C, (2, 4, 1, 1))})
    np.testing.assert_array_equal(view.x, full.x)
    np.testing.assert_array_equal(view.P, full.P)
    np.testing.assert_array_equal(view.ok, full.ok)


def test_prediction_batch_larger_than_the_covariance_batch(rng):
    # a shared P with a batch of predictions: every output carries the full batch
    args = problem(rng, (4,))
    one = problem(rng)
    args.update(P=one["P"], A=one["A"], C=one["C"], Q=one["Q"], R=one["R"])
    res = riccati_predictor_update(**args)
    assert res.x.shape == (4, 3) and res.P.shape == (4, 3, 3) and res.ok.shape == (4,)
    for i in range(4):
        single = riccati_predictor_update(**{k: (v[i] if k in ("x", "x_pred", "innovation") else v)
                                             for k, v in args.items()})
        np.testing.assert_allclose(res.x[i], single.x, rtol=1e-15, atol=1e-17)
        np.testing.assert_allclose(res.P[i], single.P, rtol=1e-15, atol=1e-17)


@pytest.mark.parametrize("p", [1, 2, 3])
@pytest.mark.parametrize("batch", [(), (4,), (2, 3)])
def test_filtered_estimate_is_the_kalman_measurement_update(rng, batch, p):
    args = problem(rng, batch, p=p)
    step, x_f, P_f = riccati_update_filtered(**args)
    ref = riccati_predictor_update(**args)
    np.testing.assert_array_equal(step.x, ref.x)
    np.testing.assert_array_equal(step.P, ref.P)
    for idx in np.ndindex(*batch):
        a = {k: v[idx] for k, v in args.items()}
        P, C = a["P"], a["C"]
        K = P @ C.T @ np.linalg.inv(C @ P @ C.T + a["R"])
        np.testing.assert_allclose(x_f[idx], a["x"] + K @ a["innovation"], rtol=1e-11, atol=1e-12)
        np.testing.assert_allclose(P_f[idx], P - K @ C @ P, rtol=1e-11, atol=1e-12)
        # Predictor = time update of the filtered estimate (with x_pred = A x + B u).
        np.testing.assert_allclose(step.x[idx], a["x_pred"] + a["A"] @ (x_f[idx] - a["x"]), atol=1e-11)
        np.testing.assert_allclose(step.P[idx], a["A"] @ P_f[idx] @ a["A"].T + a["Q"], atol=1e-11)


def test_filtered_estimate_of_a_failed_step_is_the_input(rng):
    args = problem(rng, (3,), p=2)
    args["R"] = args["R"].copy()
    args["R"][1] = 0.0
    args["C"] = args["C"].copy()
    args["C"][1] = 0.0  # S = 0 for element 1
    step, x_f, P_f = riccati_update_filtered(**args)
    assert step.ok.tolist() == [True, False, True]
    np.testing.assert_array_equal(x_f[1], args["x"][1])
    np.testing.assert_array_equal(P_f[1], args["P"][1])


def test_mv_is_the_batched_matrix_vector_product(rng):
    M, v = rng.normal(size=(2, 3, 4, 5)), rng.normal(size=(2, 3, 5))
    np.testing.assert_allclose(mv(M, v), np.stack([[M[i, j] @ v[i, j] for j in range(3)] for i in range(2)]))
