"""Per object-step cost of the frontal3d filters on the 3-D SFM model, against a FilterPy loop.

A program, not a test (STYLE.md §14)::

    python bench/bench_filters.py [--repeats 7] [--quick]

For each filter (``sdre``, ``switched_sdre``, ``ekf`` and ``uio`` when ``filters/uio.py`` exists)
and each batch size (``single`` = one unbatched object, then 1, 10, 100, 1000 objects stepped by one
batched call), the pure step function is run over a seeded, realistic input sequence (camera
translating across the line of sight, measurements with 1e-3 noise, filters started at half the true
inverse depth). The baseline, measured in the same run, is what most users would write: one
``filterpy.kalman.ExtendedKalmanFilter`` per object, stepped in a Python loop (``update`` with the
model's measurement Jacobian, then ``predict`` with the model's step and step Jacobian).

Prints one JSON line (every figure in µs per object-step: median, min, max and inter-quartile range
over the repeats; the FilterPy/frontal3d ratios; the target check) and a one-line summary.
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from collections.abc import Callable

import numpy as np

from frontal3d.filters.ekf import ekf_step
from frontal3d.filters.sdre import sdre_step
from frontal3d.filters.switched import switched_sdre_step
from frontal3d.models.sfm3d import SFM3DModel, sfm_input, state_from_point

try:  # the UIO baseline is optional here: it is written separately
    from frontal3d.filters.uio import uio_step
except ImportError:
    uio_step = None

DT_S = 1e-3
PERIOD = 500
SIZES: list[int | None] = [None, 1, 10, 100, 1000]  # None: one object, unbatched
TARGET_US = 5.0  # batched switched SDRE at 100 objects, µs per object-step
TARGET_SPEEDUP = 20.0  # ... and at least this much faster than the FilterPy loop
MODEL = SFM3DModel(dt_s=DT_S)
P0 = np.diag([1e-4, 1e-4, 1e-1])
Q = np.diag([1e-8, 1e-8, 1e-6])
R = np.diag([1e-6, 1e-6])


def make_data(n_obj: int | None, n_steps: int, seed: int) -> dict[str, np.ndarray]:
    """Seeded truth and measurements for ``n_obj`` points (``None``: unbatched)."""
    rng = np.random.default_rng(seed)
    m = 1 if n_obj is None else n_obj
    r0 = np.stack([rng.uniform(-1, 1, m), rng.uniform(-0.5, 0.5, m), rng.uniform(3, 30, m)], axis=-1)
    phase = rng.uniform(0, 2 * np.pi, (m, 3))
    t = DT_S * np.arange(n_steps)[:, None, None]
    v = np.array([0.5, 0.5, 0.2]) * np.sin(np.array([2.0, 1.5, 1.0]) * t + phase)
    w = 0.02 * np.sin(np.array([1.0, 0.5, 0.7]) * t + phase)
    u = sfm_input(v, w)  # (n_steps, m, 7)
    s = state_from_point(r0)
    y = np.empty((n_steps, m, 2))
    for k in range(n_steps):
        y[k] = s[:, :2] + 1e-3 * rng.normal(size=(m, 2))
        s = MODEL.step(s, u[k])
    x0 = state_from_point(r0) * np.array([1.0, 1.0, 0.5])
    if n_obj is None:
        return {"x0": x0[0], "y": y[:, 0], "u": u[:, 0]}
    return {"x0": x0, "y": y, "u": u}


def runner(name: str, data: dict[str, np.ndarray]) -> Callable[[], None]:
    """A closure that runs ``name`` over the whole sequence once."""
    x0, ys, us = data["x0"], data["y"], data["u"]
    P_init = np.broadcast_to(P0, x0.shape[:-1] + (3, 3)).copy()

    def run_sdre() -> None:
        x, P = x0, P_init
        for k in range(ys.shape[0]):
            x, P, _ = sdre_step(MODEL, x, P, ys[k], us[k], Q, R)

    def run_switched() -> None:
        x, P = x0, P_init
        for k in range(ys.shape[0]):
            (x, P, _), _ = switched_sdre_step(MODEL, x, P, ys[k], us[k], Q, R, P0=P0, k=k, period=PERIOD)

    def run_ekf() -> None:
        x, P = x0, P_init
        for k in range(ys.shape[0]):
            x, P, _ = ekf_step(MODEL, x, P, ys[k], us[k], Q, R)

    def run_uio() -> None:
        z = x0  # y0 = C x0: z(0) = x0 + E y0 differs only in the cancelled channel; cost is the same
        for k in range(ys.shape[0]):
            z = uio_step(MODEL, z, ys[k], us[k]).z

    return {"sdre": run_sdre, "switched_sdre": run_switched, "ekf": run_ekf, "uio": run_uio}[name]


def filterpy_runner(data: dict[str, np.ndarray]) -> Callable[[], None]:
    """One FilterPy EKF per object, stepped in a Python loop (update, then predict)."""
    try:
        from filterpy.kalman import ExtendedKalmanFilter as FilterPyEKF
    except ImportError:
        sys.exit("bench_filters.py needs FilterPy for its baseline: pip install 'frontal3d[bench]'")

    class _ModelEKF(FilterPyEKF):
        def predict_x(self, u: np.ndarray) -> None:
            self.x = MODEL.step(self.x, u)

    x0 = np.atleast_2d(data["x0"])
    ys = data["y"].reshape(data["y"].shape[0], -1, 2)
    us = data["u"].reshape(data["u"].shape[0], -1, 7)

    def H_jac(x: np.ndarray, u: np.ndarray) -> np.ndarray:
        return MODEL.measure_jacobian(x, u)

    def h(x: np.ndarray, u: np.ndarray) -> np.ndarray:
        return MODEL.measure(x, u)

    def run() -> None:
        filters = []
        for x in x0:
            f = _ModelEKF(dim_x=3, dim_z=2)
            f.x, f.P, f.Q, f.R = x.copy(), P0.copy(), Q.copy(), R.copy()
            filters.append(f)
        for k in range(ys.shape[0]):
            for i, f in enumerate(filters):
                u = us[k, i]
                f.update(ys[k, i], H_jac, h, args=(u,), hx_args=(u,))
                f.F = MODEL.step_jacobian(f.x, u)
                f.predict(u)

    return run


def time_it(fn: Callable[[], None], object_steps: int, repeats: int) -> dict[str, float]:
    """µs per object-step of ``fn`` over ``repeats`` runs (after one warm-up run)."""
    fn()
    per = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        per.append((time.perf_counter() - t0) / object_steps * 1e6)
    q25, med, q75 = np.percentile(per, [25, 50, 75])
    return {"median_us": round(float(med), 4), "min_us": round(float(min(per)), 4),
            "max_us": round(float(max(per)), 4), "iqr_us": round(float(q75 - q25), 4)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7, help="timed repeats per figure (default 7)")
    parser.add_argument("--quick", action="store_true", help="a tenth of the steps (smoke run)")
    args = parser.parse_args()
    budget = 2_000 if args.quick else 20_000  # object-steps per timed run of a frontal3d filter
    names = ["sdre", "switched_sdre", "ekf"] + ([] if uio_step is None else ["uio"])

    results: dict[str, dict[str, dict[str, float]]] = {name: {} for name in names + ["filterpy_ekf_loop"]}
    for idx, n_obj in enumerate(SIZES):
        label = "single" if n_obj is None else str(n_obj)
        m = 1 if n_obj is None else n_obj
        n_steps = max(20, min(2_000, budget // m))
        data = make_data(n_obj, n_steps, seed=1000 + idx)
        for name in names:
            results[name][label] = time_it(runner(name, data), n_steps * m, args.repeats)
            results[name][label]["steps"] = n_steps
        fp_steps = max(3, min(n_steps, budget // 10 // m))
        fp_data = {key: (val[:fp_steps] if key != "x0" else val) for key, val in data.items()}
        results["filterpy_ekf_loop"][label] = time_it(
            filterpy_runner(fp_data), fp_steps * m, max(3, args.repeats // 2)
        )
        results["filterpy_ekf_loop"][label]["steps"] = fp_steps

    speedup = {
        name: {label: round(results["filterpy_ekf_loop"][label]["median_us"] / fig["median_us"], 2)
               for label, fig in results[name].items()}
        for name in names
    }
    sw100 = results["switched_sdre"]["100"]["median_us"]
    met = {"switched_sdre_100_us_le_5": sw100 <= TARGET_US,
           "switched_sdre_100_speedup_ge_20": speedup["switched_sdre"]["100"] >= TARGET_SPEEDUP}
    report = {
        "bench": "bench_filters",
        "model": "SFM3DModel",
        "dt_s": DT_S,
        "unit": "us per object-step",
        "python": platform.python_version(),
        "numpy": np.__version__,
        "machine": platform.machine(),
        "repeats": args.repeats,
        "results": results,
        "speedup_vs_filterpy": speedup,
        "targets": {"switched_sdre_100_max_us": TARGET_US, "min_speedup_vs_filterpy": TARGET_SPEEDUP},
        "targets_met": met,
    }
    print(json.dumps(report))
    print(
        f"switched SDRE: {sw100:.2f} µs/object-step at 100 objects "
        f"({results['switched_sdre']['single']['median_us']:.1f} µs single), "
        f"{speedup['switched_sdre']['100']:.0f}x the FilterPy EKF loop "
        f"({results['filterpy_ekf_loop']['100']['median_us']:.1f} µs); "
        f"targets <= {TARGET_US} µs and >= {TARGET_SPEEDUP:.0f}x: {'met' if all(met.values()) else 'MISSED'}"
    )


if __name__ == "__main__":
    main()
