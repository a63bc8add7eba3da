"""``frontal3d calibrate``: the camera's mounting from a drive (no truth), or fitted to KITTI labels.

Two routes, one output (the camera file ``frontal3d run --calib`` reads):

* ``frontal3d calibrate SOURCE --out FILE``: self-calibration without truth. SOURCE is anything
  ``run`` takes; its boxes come from ``run``'s own detector and Median-flow tracker (or ``--boxes``);
  the horizon row, pitch (with ``--roll`` the roll) and camera height are fitted to the tracks'
  contact rows against their box heights (:mod:`frontal3d.models.self_calibration`), with a
  bootstrap over tracks.
* ``frontal3d calibrate --kitti SEQDIR --out FILE``: the contact-row models fitted to a KITTI
  sequence's ground truth (:mod:`frontal3d.eval.calibration`).
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.table import Table

from frontal3d.camera import DEFAULT_CAMERA_HEIGHT_M
from frontal3d.cli._options import (
    CameraHeightM,
    ClassesOption,
    Cx,
    Cy,
    DetectorOption,
    Fx,
    Fy,
    HfovDeg,
    ScoreOption,
    TilesOption,
    Timestamps,
    camera_argument,
    cli_detector,
)
from frontal3d.cli._progress import frame_progress
from frontal3d.cli._text import lit

# DEFAULT_CAMERA_HEIGHT_M stays importable from here; its home is frontal3d.camera.
__all__ = ["register", "DEFAULT_CAMERA_HEIGHT_M"]


def calibrate(
    out: Annotated[Path, typer.Option("--out", help="Camera file (calibration JSON) to write.")],
    source: Annotated[Path | None, typer.Argument(
        help="Drive to self-calibrate on, without truth: a KITTI sequence folder, a video or an image "
             "folder (what `frontal3d run` takes).")] = None,
    kitti: Annotated[Path | None, typer.Option(
        "--kitti", help="Instead of SOURCE: fit to the ground truth of this KITTI tracking sequence folder.",
        exists=True, file_okay=False)] = None,
    calib: Annotated[Path | None, typer.Option(
        "--calib", help="SOURCE's intrinsics: a camera file of any format of docs/camera_files.md (a video "
        "or images need it, or --fx.. / --hfov-deg).")] = None,
    fx: Fx = None,
    fy: Fy = None,
    cx: Cx = None,
    cy: Cy = None,
    hfov_deg: HfovDeg = None,
    camera: Annotated[int | None, typer.Option(
        "--camera", min=0, max=3, help="KITTI camera: of a KITTI folder (default 3), or of a KITTI calib "
        "--calib.")] = None,
    fps: Annotated[float | None, typer.Option("--fps", help="Frame rate of a video or image folder.")] = None,
    timestamps: Timestamps = None,
    boxes: Annotated[Path | None, typer.Option(
        "--boxes", help="2-D tracks made elsewhere instead of the detector and tracker (CSV of `run "
        "--boxes`).")] = None,
    detector: DetectorOption = None,
    classes: ClassesOption = None,
    score: ScoreOption = None,
    tiles: TilesOption = None,
    detect_every: Annotated[int, typer.Option("--detect-every", min=1, help="Detector every N frames.")] = 5,
    max_frames: Annotated[
        int | None, typer.Option("--max-frames", min=1, help="Stop after N frames.")] = None,
    camera_height: CameraHeightM = None,
    roll: Annotated[bool, typer.Option(
        "--roll/--no-roll", help="SOURCE: also fit the horizon's tilt (the camera's roll over the road; "
        "reported, not written: the ground plane has no roll; weakly held by vehicles that keep their "
        "lane).")] = False,
    bootstrap: Annotated[int, typer.Option(
        "--bootstrap", min=0,
        help="SOURCE: bootstrap replicates over tracks for the confidence (0: none).")] = 300,
    seed: Annotated[int, typer.Option("--seed", help="SOURCE: seed of the bootstrap.")] = 0,
    plot: Annotated[Path | None, typer.Option(
        "--plot", help="PNG of the fit (default: OUT with the suffix .png).")] = None,
) -> None:
    """Estimate the camera's pitch and height from a drive (SOURCE), or fit them to KITTI truth (--kitti).

    SOURCE, without truth: the horizon row (pitch) and the camera height are fitted to the
    contact rows of the drive's tracks against their box heights, the height scaled by the class
    height priors (--roll: also the horizon's tilt); the confidence is a bootstrap over tracks.
    --camera-height-m: the height is known; the file takes it (the estimate is still reported).

    --kitti: the double-exponential contact-row model and the pitch, fitted to the labels
    (--camera-height-m is the height assumed, default 1.65 m).

    OUT is the camera file `frontal3d run --calib` and `frontal3d evaluate --calib` read.
    """
    from frontal3d.errors import InputDataError

    if (source is None) == (kitti is None):
        raise InputDataError("give a SOURCE to self-calibrate on, or --kitti SEQDIR to fit to its ground "
                             "truth (one of them)")  # fmt: skip
    if camera_height is not None and not (math.isfinite(camera_height) and camera_height > 0):
        raise InputDataError(f"--camera-height-m: expected a positive height in m, got {camera_height}")
    if kitti is not None:
        given = [o for o, v in (("--calib", calib), ("--fx", fx), ("--fy", fy), ("--cx", cx), ("--cy", cy),
                                ("--hfov-deg", hfov_deg), ("--fps", fps), ("--timestamps", timestamps),
                                ("--boxes", boxes), ("--detector", detector), ("--classes", classes),
                                ("--score", score), ("--tiles", tiles), ("--max-frames", max_frames))
                 if v is not None]  # fmt: skip
        if given:
            raise InputDataError(f"{', '.join(given)}: options of the self-calibration of a SOURCE, not of "
                                 "--kitti (the truth fit)")  # fmt: skip
        _calibrate_kitti(kitti, out=out, camera=3 if camera is None else camera,
                         camera_height_m=DEFAULT_CAMERA_HEIGHT_M if camera_height is None else camera_height,
                         plot=plot)  # fmt: skip
        return
    _self_calibrate(source, out=out, calib=camera_argument(calib, fx=fx, fy=fy, cx=cx, cy=cy,  # type: ignore[arg-type]
                    hfov_deg=hfov_deg), camera=camera, fps=fps, timestamps=timestamps, boxes=boxes,
                    detector=detector, classes=classes, score=score, tiles=tiles, detect_every=detect_every,
                    max_frames=max_frames, camera_height_m=camera_height, roll=roll, bootstrap=bootstrap,
                    seed=seed, plot=plot)  # fmt: skip


def _self_calibrate(
    source: Path, *, out: Path, calib: object, camera: int | None, fps: float | None, timestamps: Path | None,
    boxes: Path | None, detector: str | None, classes: str | None, score: float | None, tiles: int | None,
    detect_every: int, max_frames: int | None, camera_height_m: float | None, roll: bool, bootstrap: int,
    seed: int, plot: Path | None,
) -> None:
    """The body of :func:`calibrate` for a SOURCE (no truth)."""
    from frontal3d.errors import InputDataError
    from frontal3d.eval.plots import plot_self_calibration
    from frontal3d.io.camera_file import Calibration, save_calibration
    from frontal3d.models.self_calibration import SelfCalibrationOptions, self_calibrate
    from frontal3d.perception.tracked_boxes import TrackedBoxes
    from frontal3d.pipeline import open_source
    from frontal3d.pipeline.cue_samples import drive_cue_samples

    console, err = Console(), Console(stderr=True)
    given = [o for o, v in (("--detector", detector), ("--classes", classes), ("--score", score),
                            ("--tiles", tiles)) if v is not None]  # fmt: skip
    if boxes is not None and given:
        raise InputDataError(f"{', '.join(given)}: detector options, not used with --boxes (the 2-D tracks "
                             "replace the detector)")  # fmt: skip
    opt = SelfCalibrationOptions(fit_roll=roll, n_bootstrap=bootstrap, seed=seed)
    tracks = TrackedBoxes.read_csv(boxes) if boxes is not None else None
    src = open_source(source, calib=calib, fps=fps, camera=camera, timestamps=timestamps)  # type: ignore[arg-type]
    det = None
    if tracks is None:
        det, det_text = cli_detector(detector, classes, score, tiles)
    total = src.n_frames if max_frames is None else min(src.n_frames or max_frames, max_frames)
    with frame_progress("calibrate", total, err) as progress:
        samples = drive_cue_samples(src, tracks=tracks, detector=det, detect_every=detect_every,
                                    max_frames=max_frames, progress=progress)  # fmt: skip
    if tracks is None:
        samples = replace(samples, source=f"{det_text}, every {detect_every} frames, Median-flow in between")
    intr = src.intrinsics
    res = self_calibrate(samples, fy_px=intr.fy, cy_px=intr.cy, cx_px=intr.cx, options=opt)
    height = res.camera_height_m if camera_height_m is None else camera_height_m
    how = (f"self-calibrated on {source} ({res.n_tracks} tracks)" if camera_height_m is None else
           f"pitch self-calibrated on {source} ({res.n_tracks} tracks), camera height given")  # fmt: skip
    cal = Calibration(intrinsics=intr, camera_height_m=height, pitch_rad=res.pitch_rad, source=how)
    report = res.report()
    report["camera_height_written_m"] = height
    report["camera_height_given"] = camera_height_m is not None
    save_calibration(cal, out, report=report)
    png = plot_self_calibration(res, plot or out.with_suffix(".png"), title=f"{source.name}: contact row vs "
                                "box height (self-calibration)")  # fmt: skip

    deg = math.degrees
    t = Table(title=f"self-calibration ({res.n_tracks} tracks of {res.n_tracks_seen}, {res.n_boxes} boxes, "
                    f"{res.n_bootstrap} bootstrap replicates)")  # fmt: skip
    t.add_column("quantity")
    t.add_column("estimate", justify="right")
    t.add_column("std error", justify="right")
    t.add_column("95 % interval", justify="right")
    lo, hi = res.horizon_ci95_px
    t.add_row("horizon row (px)", f"{res.horizon_row_px:.2f}", f"{res.horizon_se_px:.2f}",
              f"{lo:.2f} .. {hi:.2f}")
    lo, hi = res.pitch_ci95_rad
    t.add_row("pitch (°, + down)", f"{deg(res.pitch_rad):+.3f}", f"{deg(res.pitch_se_rad):.3f}",
              f"{deg(lo):+.3f} .. {deg(hi):+.3f}")
    if roll:
        t.add_row("roll of the horizon (°)", f"{deg(res.roll_rad):+.2f}", f"{deg(res.roll_se_rad):.2f}", "")
    lo, hi = res.camera_height_ci95_m
    t.add_row("camera height (m)", f"{res.camera_height_m:.3f}", f"{res.camera_height_se_m:.3f}",
              f"{lo:.3f} .. {hi:.3f}")
    t.add_row("contact-row residual (px)", f"{res.residual_mad_px:.2f} (MAD)",
              f"{res.residual_rms_px:.2f} (RMS)", "")
    console.print(t)
    for note in res.notes:
        console.print(f"note: {lit(note)}")
    if camera_height_m is not None:
        console.print(f"the file takes the given camera height {camera_height_m:g} m")
    console.print(f"wrote {lit(out)} and {lit(png)}")


def _calibrate_kitti(
    kitti: Path, *, out: Path, camera: int, camera_height_m: float, plot: Path | None
) -> None:
    """The body of :func:`calibrate` for ``--kitti`` (the truth fit)."""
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
