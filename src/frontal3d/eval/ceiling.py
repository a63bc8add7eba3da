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

:func:`fit_static_cuboid` goes beyond one frame: a parked vehicle is one rigid box in the world,
seen from many known camera poses, so its position, yaw and size can be fitted to all its boxes at
once (structure from motion of a cuboid). :func:`multiview_inversions` does that per track, over
the whole track (``causal=False``: the best one could do offline) or, at each frame, over the
frames seen so far (``causal=True``: what an online estimator could reach).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np
import pandas as pd
from numpy.typing import NDArray
from scipy.optimize import least_squares

from frontal3d.camera import DEFAULT_CAMERA_HEIGHT_M, CameraIntrinsics
from frontal3d.eval.metrics import BinnedMetrics, DepthMetrics, binned_metrics
from frontal3d.io.kitti import BOX2D_XYXY_COLUMNS
from frontal3d.models.cuboid import box_corners, near_edge_midpoint, project_box_xyxy

__all__ = [
    "HYPOTHESES", "SIZE_PRIORS_HWL_M", "DEFAULT_CAMERA_HEIGHT_M", "box_inversions", "summarise",
    "StaticCuboid", "fit_static_cuboid", "multiview_inversions",
]  # fmt: skip

HYPOTHESES = ("flat", "cuboid_prior_aligned", "cuboid_prior_true_yaw", "cuboid_true")

#: Generic class sizes (height, width, length; m) of European passenger cars and vans. They are not
#: fitted to any KITTI sequence; the heights are the estimators' class priors.
SIZE_PRIORS_HWL_M: Mapping[str, tuple[float, float, float]] = MappingProxyType(
    {"car": (1.52, 1.75, 4.3), "van": (2.1, 1.95, 5.0)}
)
_ALIGNED_YAW = -np.pi / 2  # KITTI rotation_y of a vehicle whose length runs along the optical axis


def _box_and_near(
    center_xz: NDArray, ry: float, hwl: NDArray, ground_y: float, intr: CameraIntrinsics
) -> tuple[NDArray, NDArray]:
    """Projected box (x1, y1, x2, y2 px) and near-edge midpoint (m) of a cuboid, from one corner set."""
    c = box_corners(hwl, [center_xz[0], ground_y, center_xz[1]], ry)
    return project_box_xyxy(c, intr.fx, intr.fy, intr.cx, intr.cy), near_edge_midpoint(c[:4])


def _named_bins(bm: BinnedMetrics) -> list[tuple[str, DepthMetrics]]:
    """``(name, metrics)`` of the non-empty bins (``"lo-hi"``) and ``"overall"``."""
    named = [(f"{lo:g}-{hi:g}", m) for (lo, hi), m in bm.bins if m.n > 0]
    return [*named, ("overall", bm.overall)]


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
        b, _ = _box_and_near(p, ry, hwl, ground_y, intr)
        if not np.all(np.isfinite(b)):
            return np.array([1e6, 1e6])
        return np.array([0.5 * (b[0] + b[2]) - u_obs, (b[3] - b[1]) - h_obs])

    def r_depth(p: NDArray) -> NDArray:
        b, near = _box_and_near(p, ry, hwl, ground_y, intr)
        if not np.all(np.isfinite(b)):
            return np.array([1e6, 1e6])
        return np.array([0.5 * (b[0] + b[2]) - u_obs, (near[2] - z_true) * intr.fx / z_true])

    out = []
    for fun in (r_height, r_depth):
        sol = least_squares(fun, start, bounds=bounds, xtol=1e-10, ftol=1e-10)
        _, n = _box_and_near(sol.x, ry, hwl, ground_y, intr)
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
        ok = (np.isfinite(d["z_from_height_m"]) & np.isfinite(d["x_given_depth_m"])).to_numpy()
        zt = d["z_near_m"].to_numpy(float)
        s = d[ok]
        height = binned_metrics(s["z_from_height_m"], s["z_near_m"], s["x_from_height_m"], s["x_near_m"])
        given = binned_metrics(s["z_from_height_m"], s["z_near_m"], s["x_given_depth_m"], s["x_near_m"])
        rows = [((lo, hi), m, g) for ((lo, hi), m), (_, g) in zip(height.bins, given.bins, strict=True)]
        for (lo, hi), m, g in [*rows, ((-np.inf, np.inf), height.overall, given.overall)]:
            n_failed = int((~ok & (zt >= lo) & (zt < hi)).sum())
            if m.n + n_failed == 0:
                continue
            out.append({
                "hypothesis": hyp, "range_m": "overall" if lo == -np.inf else f"{lo:g}-{hi:g}",
                "n": m.n + n_failed, "n_failed": n_failed, "long_abs_rel": m.long_abs_rel,
                "lat_mae_m": m.lat_mae_m, "lat_mae_given_depth_m": g.lat_mae_m,
            })  # fmt: skip
    return pd.DataFrame(out)


# ====================================================================== multi-view, static vehicles
@dataclass(frozen=True)
class StaticCuboid:
    """A vehicle's box fitted in the world frame (camera-0 frame of the pose sequence's origin).

    Attributes
    ----------
    x_m, z_m : float
        Bottom centre of the box in the world's x-z plane (m).
    yaw_rad : float
        KITTI-style ``rotation_y`` in the world frame (rad).
    hwl_m : tuple of 3 float
        Height, width, length (m).
    ground_y_m : float
        World ``y`` (down) of the box's bottom (m).
    rms_px : float
        RMS of the box-edge residuals over the frames used (px): a few px for a parked vehicle,
        tens for a moving one.
    n_frames : int
    """

    x_m: float
    z_m: float
    yaw_rad: float
    hwl_m: tuple[float, float, float]
    ground_y_m: float
    rms_px: float
    n_frames: int

    def corners_world(self) -> NDArray[np.float64]:
        """The 8 corners (m), world frame."""
        return box_corners(self.hwl_m, [self.x_m, self.ground_y_m, self.z_m], self.yaw_rad)


def _to_cameras(pts_w: NDArray, T_world_cam: NDArray) -> NDArray:
    """World points (K, 3) into each camera (F, K, 3); ``T_world_cam`` (F, 4, 4) camera -> world."""
    R = T_world_cam[:, :3, :3]
    t = T_world_cam[:, :3, 3]
    return np.einsum("fji,fkj->fki", R, pts_w[None] - t[:, None, :])


def fit_static_cuboid(
    boxes_xyxy_px: NDArray,
    T_world_cam: NDArray,
    intrinsics: CameraIntrinsics,
    prior_hwl_m: tuple[float, float, float],
    *,
    camera_height_m: float = DEFAULT_CAMERA_HEIGHT_M,
    pixel_std_px: float = 1.5,
    size_prior_rel_std: float = 0.1,
    ground_prior_std_m: float = 0.1,
    start: StaticCuboid | None = None,
    n_yaw_starts: int = 8,
) -> StaticCuboid:
    """Fit one rigid box in the world to the 2-D boxes of a vehicle seen from known camera poses.

    Least squares over ``(x, z, yaw, W, L, H, ground_y)``: the box edges ``x1, y1, x2, y2`` of the
    projected cuboid (:func:`~frontal3d.models.cuboid.project_box_xyxy`) against the observed ones
    (``pixel_std_px``), plus priors on the size (``size_prior_rel_std`` of the class size) and on
    the ground (``camera_height_m`` below the first camera, ``ground_prior_std_m``). Yaw is
    searched from ``n_yaw_starts`` starts (and from ``start`` when given), the best fit kept.

    Parameters
    ----------
    boxes_xyxy_px : numpy.ndarray, shape (F, 4)
        Observed boxes (px).
    T_world_cam : numpy.ndarray, shape (F, 4, 4)
        Pose of the camera that saw each box (camera -> world; camera frame x right, y down).
    intrinsics : CameraIntrinsics
    prior_hwl_m : tuple of 3 float
        Class size (m).

    Returns
    -------
    StaticCuboid
    """
    boxes = np.asarray(boxes_xyxy_px, dtype=float).reshape(-1, 4)
    T = np.asarray(T_world_cam, dtype=float).reshape(-1, 4, 4)
    intr = intrinsics
    H0, W0, L0 = (float(v) for v in prior_hwl_m)
    y_ground0 = float((T[0, :3, :3] @ np.array([0.0, camera_height_m, 0.0]) + T[0, :3, 3])[1])

    def resid(p: NDArray) -> NDArray:
        c = box_corners([p[5], p[3], p[4]], [p[0], p[6], p[1]], p[2])
        b = project_box_xyxy(_to_cameras(c, T), intr.fx, intr.fy, intr.cx, intr.cy)
        r = np.where(np.isfinite(b), b - boxes, 50.0).ravel() / pixel_std_px
        pri = [(p[3] - W0) / (size_prior_rel_std * W0), (p[4] - L0) / (size_prior_rel_std * L0),
               (p[5] - H0) / (size_prior_rel_std * H0), (p[6] - y_ground0) / ground_prior_std_m]
        return np.concatenate([r, pri])

    # Start from the flat inversion of the last box, placed in the world.
    bl = boxes[-1]
    z = intr.fy * H0 / max(bl[3] - bl[1], 1.0)
    x = (0.5 * (bl[0] + bl[2]) - intr.cx) * z / intr.fx
    pw = T[-1, :3, :3] @ np.array([x, camera_height_m, z + 0.5 * L0]) + T[-1, :3, 3]
    starts = [np.array([pw[0], pw[2], yaw, W0, L0, H0, y_ground0])
              for yaw in np.linspace(-np.pi, np.pi, n_yaw_starts, endpoint=False)]
    if start is not None:
        starts.insert(0, np.array([start.x_m, start.z_m, start.yaw_rad, start.hwl_m[1], start.hwl_m[2],
                                   start.hwl_m[0], start.ground_y_m]))
    lo = [-np.inf, -np.inf, -np.inf, 0.3 * W0, 0.3 * L0, 0.3 * H0, -np.inf]
    hi = [np.inf, np.inf, np.inf, 3 * W0, 3 * L0, 3 * H0, np.inf]
    best = None
    for s0 in starts:
        s0 = np.clip(s0, np.array(lo) + 1e-9, np.array(hi) - 1e-9)
        sol = least_squares(resid, s0, bounds=(lo, hi), max_nfev=300)
        if best is None or sol.cost < best.cost:
            best = sol
    assert best is not None
    p = best.x
    rms = float(np.sqrt(np.mean((best.fun[: boxes.size] * pixel_std_px) ** 2)))
    return StaticCuboid(float(p[0]), float(p[1]), float(p[2]), (float(p[5]), float(p[3]), float(p[4])),
                        float(p[6]), rms, int(boxes.shape[0]))


def multiview_inversions(
    gt: pd.DataFrame,
    intrinsics: CameraIntrinsics,
    T_world_cam: NDArray,
    *,
    causal: bool = False,
    size_priors_hwl_m: Mapping[str, tuple[float, float, float]] = SIZE_PRIORS_HWL_M,
    min_frames: int = 8,
) -> pd.DataFrame:
    """Near-edge midpoints of each track from :func:`fit_static_cuboid` over its boxes.

    Parameters
    ----------
    gt : pandas.DataFrame
        Rows of :func:`frontal3d.io.kitti.ground_truth` (e.g. the scored ones).
    intrinsics : CameraIntrinsics
    T_world_cam : numpy.ndarray, shape (n_frames, 4, 4)
        Pose of the sequence's camera at every frame (camera -> world).
    causal : bool, keyword-only
        False: one fit per track over all its frames. True: at each frame a fit over the frames
        seen so far (warm-started from the previous fit, a full yaw search every 5 frames); slow.
    min_frames : int, keyword-only
        Tracks with fewer scored frames are left out.

    Returns
    -------
    pandas.DataFrame
        ``frame, track_id, type, z_near_m, x_near_m, z_fit_m, x_fit_m, rms_px, yaw_fit_rad, hwl_fit_m``
        (camera frame of each row's frame, m).
    """
    T_all = np.asarray(T_world_cam, dtype=float)
    out = []
    for tid, tr in gt.groupby("track_id"):
        if len(tr) < min_frames:
            continue
        tr = tr.sort_values("frame")
        fr = tr["frame"].to_numpy(np.int64)
        boxes = tr[list(BOX2D_XYXY_COLUMNS)].to_numpy(float)
        prior = size_priors_hwl_m[str(tr["type"].iloc[0]).lower()]
        fits: list[StaticCuboid] = []
        if causal:
            prev = None
            for k in range(len(fr)):
                prev = fit_static_cuboid(boxes[: k + 1], T_all[fr[: k + 1]], intrinsics, prior, start=prev,
                                         n_yaw_starts=8 if (prev is None or k % 5 == 0) else 0)
                fits.append(prev)
        else:
            fits = [fit_static_cuboid(boxes, T_all[fr], intrinsics, prior)] * len(fr)
        for k, (f, fit) in enumerate(zip(fr, fits, strict=True)):
            c = _to_cameras(fit.corners_world(), T_all[f][None])[0]
            near = near_edge_midpoint(c[:4])
            row = tr.iloc[k]
            out.append({"frame": int(f), "track_id": int(tid), "type": row["type"],
                        "z_near_m": row["z_near_m"], "x_near_m": row["x_near_m"], "z_fit_m": near[2],
                        "x_fit_m": near[0], "rms_px": fit.rms_px, "yaw_fit_rad": fit.yaw_rad,
                        "hwl_fit_m": fit.hwl_m})  # fmt: skip
    return pd.DataFrame(out)


def _multiview_summary(mv: pd.DataFrame, max_rms_px: float) -> pd.DataFrame:
    keep = mv[mv["rms_px"] < max_rms_px]
    bm = binned_metrics(keep["z_fit_m"], keep["z_near_m"], keep["x_fit_m"], keep["x_near_m"])
    return pd.DataFrame([{"range_m": name, "n": m.n, "long_abs_rel": m.long_abs_rel, "lat_mae_m": m.lat_mae_m}
                         for name, m in _named_bins(bm)])


#: Tracks whose static fit leaves more than this RMS box residual (px) are moving, not parked.
STATIC_MAX_RMS_PX = 3.0


def main(argv: list[str] | None = None) -> int:
    """``python -m frontal3d.eval.ceiling SEQDIR [CAMERA] [--multiview [--causal]]``.

    Prints the table of :func:`summarise`; with ``--multiview`` also the per-track static fits of
    :func:`multiview_inversions` (needs the sequence's pose file) and their scores per bin over the
    tracks that fit as static (RMS residual < :data:`STATIC_MAX_RMS_PX`).
    """
    import sys

    from rich.console import Console
    from rich.table import Table

    from frontal3d.errors import Frontal3dError
    from frontal3d.eval.truth import kitti_scored_mask as scored_mask
    from frontal3d.io.kitti import KittiSequence, ground_truth

    args = list(sys.argv[1:] if argv is None else argv)
    flags = {a for a in args if a.startswith("--")}
    args = [a for a in args if not a.startswith("--")]
    console = Console()
    if not args or "--help" in flags or "-h" in args or not flags <= {"--multiview", "--causal", "--help"}:
        console.print("usage: python -m frontal3d.eval.ceiling SEQDIR [CAMERA (default 3)] "
                      "[--multiview [--causal]]")
        return 0 if "--help" in flags else 2
    if len(args) > 1 and not args[1].isdigit():
        console.print(f"[red]error:[/] CAMERA: expected an integer 0..3, got {args[1]!r}", soft_wrap=True)
        return 2
    try:
        seq = KittiSequence.open(args[0], camera=int(args[1]) if len(args) > 1 else 3)
        gt = ground_truth(seq)
        T = None
        if "--multiview" in flags:
            from frontal3d.egomotion import kitti_camera_poses

            T = kitti_camera_poses(seq)
    except (Frontal3dError, ValueError) as exc:
        console.print(f"[red]error:[/] {exc}", soft_wrap=True)
        return 2
    g = gt[scored_mask(gt)]
    summary = summarise(box_inversions(g, seq.intrinsics))
    table = Table(title=f"{seq.root.name}: per-frame inversion of the label box, vs the near-edge midpoint")
    for col in ("hypothesis", "range m", "n", "failed", "depth abs-rel % (col+height)",
                "lat MAE m (col+height)", "lat MAE m (true depth)"):
        table.add_column(col, justify="right")
    for r in summary.itertuples(index=False):
        table.add_row(r.hypothesis, r.range_m, str(r.n), str(r.n_failed), f"{100 * r.long_abs_rel:.2f}",
                      f"{r.lat_mae_m:.3f}", f"{r.lat_mae_given_depth_m:.3f}")
    console.print(table)
    if T is not None:
        causal = "--causal" in flags
        mv = multiview_inversions(g, seq.intrinsics, T, causal=causal)
        per = mv.groupby("track_id").agg(n=("frame", "size"), rms_px=("rms_px", "last"))
        t2 = Table(title=f"static cuboid fit per track ({'causal' if causal else 'whole track'})")
        for col in ("track", "n", "RMS px (last fit)", "static?"):
            t2.add_column(col, justify="right")
        for tid, r in per.iterrows():
            static = "yes" if r["rms_px"] < STATIC_MAX_RMS_PX else "no"
            t2.add_row(str(tid), str(int(r["n"])), f"{r['rms_px']:.2f}", static)
        console.print(t2)
        t3 = Table(title="static tracks, fitted near-edge midpoint vs truth")
        for col in ("range m", "n", "depth abs-rel %", "lat MAE m"):
            t3.add_column(col, justify="right")
        for r in _multiview_summary(mv, STATIC_MAX_RMS_PX).itertuples(index=False):
            t3.add_row(r.range_m, str(r.n), f"{100 * r.long_abs_rel:.2f}", f"{r.lat_mae_m:.3f}")
        console.print(t3)
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
