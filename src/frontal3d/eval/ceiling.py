"""How well can one box tell a vehicle's position? Per-frame inversions under stated assumptions.

A 2-D box gives four numbers; a vehicle's position, yaw and size are more than that. This module
inverts each label box of a KITTI sequence frame by frame under four sets of assumptions and
scores the result against the near-edge midpoint (DESIGN.md §7), so that the error of the
estimators can be set beside what the box itself allows:

``flat``
    What the estimators' observation model assumes: the bottom-centre column is the contact
    point's column and the box height is ``fy · H / Z`` with the class height prior ``H``.
``cuboid_prior_aligned``
    The box is the projected cuboid (:mod:`frontal3d.models.cuboid`) of a vehicle of its class's
    prior size, parallel to the optical axis, on a ground :data:`DEFAULT_CAMERA_HEIGHT_M` below
    the camera.
``cuboid_prior_true_yaw``
    The same with the label's yaw (as if an orientation estimate were perfect).
``cuboid_true``
    The label's own yaw, size and ground height: what is left is the label box's own error.

Two inversions per row: the lateral offset when the true depth is given (the floor of any lateral
estimate that uses the box's columns), and depth plus lateral offset from the box's centre column
and height alone (no contact row, so no road model enters).
"""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType

import numpy as np
import pandas as pd
from numpy.typing import NDArray
from scipy.optimize import least_squares

from frontal3d.camera import CameraIntrinsics
from frontal3d.eval.metrics import RANGE_BINS_M
from frontal3d.models.cuboid import box_corners, near_edge_midpoint, project_box_xyxy

__all__ = ["HYPOTHESES", "SIZE_PRIORS_HWL_M", "DEFAULT_CAMERA_HEIGHT_M", "box_inversions", "summarise"]

HYPOTHESES = ("flat", "cuboid_prior_aligned", "cuboid_prior_true_yaw", "cuboid_true")

#: Generic class sizes (height, width, length; m) of European passenger cars and vans. They are not
#: fitted to any KITTI sequence; the heights are the estimators' class priors.
SIZE_PRIORS_HWL_M: Mapping[str, tuple[float, float, float]] = MappingProxyType(
    {"car": (1.52, 1.75, 4.3), "van": (2.1, 1.95, 5.0)}
)
DEFAULT_CAMERA_HEIGHT_M = 1.65
_ALIGNED_YAW = -np.pi / 2  # KITTI rotation_y of a vehicle whose length runs along the optical axis


def _box(center_xz: NDArray, ry: float, hwl: NDArray, ground_y: float, intr: CameraIntrinsics) -> NDArray:
    c = box_corners(hwl, [center_xz[0], ground_y, center_xz[1]], ry)
    return project_box_xyxy(c, intr.fx, intr.fy, intr.cx, intr.cy)


def _near(center_xz: NDArray, ry: float, hwl: NDArray, ground_y: float) -> NDArray:
    return near_edge_midpoint(box_corners(hwl, [center_xz[0], ground_y, center_xz[1]], ry)[:4])


def _invert(
    u_obs: float, h_obs: float, z_true: float, ry: float, hwl: NDArray, ground_y: float,
    intr: CameraIntrinsics,
) -> tuple[NDArray, NDArray]:
    """Near-edge midpoints (x, z) from (column, height) and from (column, true depth)."""
    z0 = intr.fy * hwl[0] / h_obs
    x0 = (u_obs - intr.cx) * z0 / intr.fx
    start = np.array([x0, z0 + 0.5 * hwl[2]])
    bounds = ([-np.inf, 0.5], [np.inf, np.inf])

    def r_height(p: NDArray) -> NDArray:
        b = _box(p, ry, hwl, ground_y, intr)
        if not np.all(np.isfinite(b)):
            return np.array([1e6, 1e6])
        return np.array([0.5 * (b[0] + b[2]) - u_obs, (b[3] - b[1]) - h_obs])

    def r_depth(p: NDArray) -> NDArray:
        b = _box(p, ry, hwl, ground_y, intr)
        if not np.all(np.isfinite(b)):
            return np.array([1e6, 1e6])
        return np.array([0.5 * (b[0] + b[2]) - u_obs,
                         (_near(p, ry, hwl, ground_y)[2] - z_true) * intr.fx / z_true])

    out = []
    for fun in (r_height, r_depth):
        sol = least_squares(fun, start, bounds=bounds, xtol=1e-10, ftol=1e-10)
        n = _near(sol.x, ry, hwl, ground_y)
        out.append(np.array([n[0], n[2]]) if np.all(np.abs(sol.fun) < 0.5) else np.full(2, np.nan))
    return out[0], out[1]


def box_inversions(
    gt: pd.DataFrame,
    intrinsics: CameraIntrinsics,
    *,
    size_priors_hwl_m: Mapping[str, tuple[float, float, float]] = SIZE_PRIORS_HWL_M,
    camera_height_m: float = DEFAULT_CAMERA_HEIGHT_M,
) -> pd.DataFrame:
    """Invert every label box under each of :data:`HYPOTHESES`.

    Parameters
    ----------
    gt : pandas.DataFrame
        Rows of :func:`frontal3d.io.kitti.ground_truth` (e.g. the scored ones).
    intrinsics : CameraIntrinsics
        Of the sequence's images.
    size_priors_hwl_m : mapping, keyword-only
        Class name (lower case) -> (height, width, length) in m.
    camera_height_m : float, keyword-only
        Height of the camera above the ground for the prior hypotheses (m).

    Returns
    -------
    pandas.DataFrame
        One row per label and hypothesis: ``frame, track_id, type, z_near_m, x_near_m,
        hypothesis, z_from_height_m, x_from_height_m`` (from the column and box height) and
        ``x_given_depth_m`` (from the column with the true depth), camera frame (m). NaN where the
        inversion found no exact solution.
    """
    intr = intrinsics
    rows = []
    for r in gt.itertuples(index=False):
        u_obs = 0.5 * (r.box2d_x1_px + r.box2d_x2_px)
        h_obs = r.box2d_y2_px - r.box2d_y1_px
        prior = np.asarray(size_priors_hwl_m[str(r.type).lower()], dtype=float)
        base = {"frame": r.frame, "track_id": r.track_id, "type": r.type, "z_near_m": r.z_near_m,
                "x_near_m": r.x_near_m}
        z_flat = intr.fy * prior[0] / h_obs
        rows.append({**base, "hypothesis": "flat", "z_from_height_m": z_flat,
                     "x_from_height_m": (u_obs - intr.cx) * z_flat / intr.fx,
                     "x_given_depth_m": (u_obs - intr.cx) * r.z_near_m / intr.fx})
        true_hwl = np.array([r.height_m, r.width_m, r.length_m])
        for hyp, ry, hwl, gy in (
            ("cuboid_prior_aligned", _ALIGNED_YAW, prior, camera_height_m),
            ("cuboid_prior_true_yaw", r.rotation_y, prior, camera_height_m),
            ("cuboid_true", r.rotation_y, true_hwl, r.y_center_m),
        ):
            a, b = _invert(u_obs, h_obs, r.z_near_m, float(ry), hwl, float(gy), intr)
            rows.append({**base, "hypothesis": hyp, "z_from_height_m": a[1], "x_from_height_m": a[0],
                         "x_given_depth_m": b[0]})
    return pd.DataFrame(rows)


def summarise(inv: pd.DataFrame) -> pd.DataFrame:
    """Per hypothesis and range bin of true depth: n, depth abs-rel and lateral MAE.

    Returns
    -------
    pandas.DataFrame
        Columns ``hypothesis, range_m, n, long_abs_rel, lat_mae_m`` (from column and height) and
        ``lat_mae_given_depth_m``; a row with ``range_m == "overall"`` per hypothesis. Rows whose
        inversion failed count in ``n_failed``.
    """
    out = []
    for hyp in HYPOTHESES:
        d = inv[inv["hypothesis"] == hyp]
        z = d["z_near_m"].to_numpy(float)
        groups = [(f"{lo:g}-{hi:g}", (z >= lo) & (z < hi)) for lo, hi in RANGE_BINS_M]
        for rng, sel in [*groups, ("overall", np.ones(len(d), dtype=bool))]:
            s = d[sel]
            if len(s) == 0:
                continue
            ok = np.isfinite(s["z_from_height_m"]) & np.isfinite(s["x_given_depth_m"])
            s2 = s[ok]
            out.append({
                "hypothesis": hyp, "range_m": rng, "n": int(len(s)), "n_failed": int((~ok).sum()),
                "long_abs_rel": float(np.mean(np.abs(s2["z_from_height_m"] / s2["z_near_m"] - 1.0))),
                "lat_mae_m": float(np.mean(np.abs(s2["x_from_height_m"] - s2["x_near_m"]))),
                "lat_mae_given_depth_m": float(np.mean(np.abs(s2["x_given_depth_m"] - s2["x_near_m"]))),
            })  # fmt: skip
    return pd.DataFrame(out)


def main(argv: list[str] | None = None) -> int:
    """``python -m frontal3d.eval.ceiling SEQDIR [CAMERA]``: print the table of :func:`summarise`."""
    import sys

    from rich.console import Console
    from rich.table import Table

    from frontal3d.errors import Frontal3dError
    from frontal3d.eval.kitti_eval import scored_mask
    from frontal3d.io.kitti import KittiSequence, ground_truth

    args = sys.argv[1:] if argv is None else argv
    console = Console()
    if not args or args[0] in ("-h", "--help"):
        console.print("usage: python -m frontal3d.eval.ceiling SEQDIR [CAMERA (default 3)]")
        return 0 if args else 2
    try:
        seq = KittiSequence.open(args[0], camera=int(args[1]) if len(args) > 1 else 3)
        gt = ground_truth(seq)
    except (Frontal3dError, ValueError) as exc:
        console.print(f"[red]error:[/] {exc}", soft_wrap=True)
        return 2
    summary = summarise(box_inversions(gt[scored_mask(gt)], seq.intrinsics))
    table = Table(title=f"{seq.root.name}: per-frame inversion of the label box, vs the near-edge midpoint")
    for col in ("hypothesis", "range m", "n", "failed", "depth abs-rel % (col+height)",
                "lat MAE m (col+height)", "lat MAE m (true depth)"):
        table.add_column(col, justify="right")
    for r in summary.itertuples(index=False):
        table.add_row(r.hypothesis, r.range_m, str(r.n), str(r.n_failed), f"{100 * r.long_abs_rel:.2f}",
                      f"{r.lat_mae_m:.3f}", f"{r.lat_mae_given_depth_m:.3f}")
    console.print(table)
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
