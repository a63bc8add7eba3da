"""``frontal3d calibrate``: fit the contact-row models to a KITTI sequence's ground truth."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.table import Table

from frontal3d.camera import DEFAULT_CAMERA_HEIGHT_M
from frontal3d.cli._text import lit

# DEFAULT_CAMERA_HEIGHT_M stays importable from here; its home is frontal3d.camera.
__all__ = ["register", "DEFAULT_CAMERA_HEIGHT_M"]


def calibrate(
    kitti: Annotated[Path, typer.Option("--kitti", help="KITTI tracking sequence folder.",
                                        exists=True, file_okay=False)],
    out: Annotated[Path, typer.Option("--out", help="Calibration JSON to write.")],
    camera: Annotated[int, typer.Option("--camera", min=0, max=3,
                                        help="Camera index (images image_0C).")] = 3,
    camera_height_m: Annotated[float, typer.Option(
        "--camera-height",
        help="Height of the camera above the road, m (default: KITTI's documented "
             f"{DEFAULT_CAMERA_HEIGHT_M} m).",
    )] = DEFAULT_CAMERA_HEIGHT_M,
    plot: Annotated[Path | None, typer.Option(
        "--plot", help="PNG of the fit (default: OUT with the suffix .png).")] = None,
) -> None:
    """Fit the double-exponential contact-row model and the camera pitch to ground truth.

    OUT is the calibration `frontal3d run --calib` and `frontal3d evaluate --calib` read.
    """
    from frontal3d.errors import CalibrationError
    from frontal3d.eval.calibration import calibrate_kitti
    from frontal3d.eval.metrics import metrics_table
    from frontal3d.eval.plots import plot_calibration_fit
    from frontal3d.io.camera_file import save_calibration
    from frontal3d.io.kitti import KittiSequence
    from frontal3d.models.observation import GroundPlane

    console = Console()
    seq = KittiSequence.open(kitti, camera=camera)
    res = calibrate_kitti(seq, camera_height_m=camera_height_m)
    cal = res.calibration
    report = res.report()
    save_calibration(cal, out, report=report)
    png = plot or out.with_suffix(".png")
    intr = cal.intrinsics
    level = GroundPlane(fy_px=intr.fy, cy_px=intr.cy, camera_height_m=cal.camera_height_m)
    de = cal.double_exponential
    if de is None:  # calibrate_kitti always fits it
        raise CalibrationError("internal: the calibration has no fitted model")
    plot_calibration_fit(
        res.pairs.z_m, res.pairs.v_px,
        {"double exponential": de, f"ground plane, pitch {math.degrees(cal.pitch_rad):+.2f}°":
         cal.ground_plane, "ground plane, level": level},
        png, title=f"{seq.root.name} camera {camera}: contact row vs depth",
        horizon_row_px=float(cal.ground_plane.horizon_row_px),
    )  # fmt: skip

    t = Table(title=f"contact-row fits ({len(res.pairs)} pairs, {report['n_tracks']} tracks, "
                    f"z {cal.depth_range_m[0]:.1f}-{cal.depth_range_m[1]:.1f} m)")  # type: ignore[index]
    t.add_column("model")
    t.add_column("parameters")
    t.add_column("RMSE px", justify="right")
    t.add_row("double exponential",
              f"a1={de.a1:.4g} b1={de.b1:.4g} a2={de.a2:.4g} b2={de.b2:.4g} c0={de.c0:.4g}",
              f"{res.fitted.rmse_px:.2f}")
    gp = res.ground_plane
    t.add_row("ground plane (pitch fitted)",
              f"H={cal.camera_height_m:g} m, pitch={math.degrees(cal.pitch_rad):+.3f}°, "
              f"horizon={gp.model.horizon_row_px:.2f} px", f"{gp.rmse_px:.2f}")
    t.add_row("ground plane (level)", f"H={cal.camera_height_m:g} m, horizon=cy={intr.cy:.2f} px",
              f"{report['level_rmse_px']:.2f}")
    t.add_row("free line v = g/Z + v_h",
              f"g={gp.free_gain_px_m:.1f} px·m, v_h={gp.free_horizon_row_px:.2f} px "
              f"(implies H={gp.implied_camera_height_m:.3f} m)", "")
    console.print(t)
    for name, key in (("double exponential", "fitted"), ("ground plane, fitted pitch", "ground_plane"),
                      ("ground plane, level", "level")):  # fmt: skip
        console.print(metrics_table([(name, res.depth_metrics[key])],
                                    title=f"depth error implied by the {name} (frame by frame)"))
    console.print(f"wrote {lit(out)} and {lit(png)}")


def register(app: typer.Typer) -> None:
    """Add the ``calibrate`` command to ``app``."""
    app.command("calibrate")(calibrate)
