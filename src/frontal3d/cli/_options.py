"""Options several commands share: ``--overwrite``, and the camera and its mounting (run, evaluate)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

__all__ = ["ClassesOption", "DetectorOption", "ExtendScoreOption", "FormatOption", "RerunOption",
           "Overwrite", "ScheduleOption", "ScoreOption", "TentativeOption", "TilesOption", "EnhanceOption",
           "check_schedule", "cli_detector", "TENTATIVE_SCORE", "tentative_min_score",
           "Fx", "Fy", "Cx", "Cy", "HfovDeg", "CameraHeightM", "PitchDeg", "Timestamps",
           "camera_argument", "checked_formats", "pitch_rad", "HorizonOption", "horizon_settings",
           "LateralOption", "lateral_settings",
           "DrivesOption", "BackendOption", "WorkersOption", "RayAddressOption",
           "check_one_drive"]  # fmt: skip

#: ``--overwrite``: replace an earlier run's outputs in ``--out`` (only those files).
Overwrite = Annotated[bool, typer.Option(
    "--overwrite", help="Replace the outputs of an earlier run in --out (only those files; others stay). "
    "Without it a folder holding them is refused.")]  # fmt: skip

#: ``--format``: result formats beside tracks.csv (repeatable).
FormatOption = Annotated[list[str] | None, typer.Option(
    "--format", help="Also write the results as: kitti (KITTI tracking results with the 3-D location, "
    "OUT/tracks_kitti.txt) or mot (MOTChallenge CSV, OUT/tracks_mot.txt); repeatable. What each field "
    "holds: docs/framework.md.")]  # fmt: skip
#: ``--rerun``: a Rerun recording of the run.
RerunOption = Annotated[Path | None, typer.Option(
    "--rerun", help="Also write a Rerun recording FILE.rrd (the frames with their boxes, the bird's-eye 3-D "
    "positions with their 95 % intervals, each track's distances over time); extra frontal3d\\[viz]; open "
    "it with `rerun FILE.rrd`.")]  # fmt: skip
#: ``--drives``: many drives instead of SOURCE (frontal3d.pipeline.drives).
DrivesOption = Annotated[Path | None, typer.Option(
    "--drives", help="Many drives instead of SOURCE: a .txt list file (one SOURCE per line, # comments) or "
    "a folder whose sub-folders and videos are the drives; each writes OUT/NAME/, plus OUT/drives.csv "
    "and drives.md. Exit code 1 if a drive failed (the others complete).")]  # fmt: skip
#: ``--backend``: where the drives run.
BackendOption = Annotated[str, typer.Option(
    "--backend", help="With --drives: local (worker processes) or ray (Ray tasks; extra frontal3d\\[ray]).")]
#: ``--workers``: drives run at once.
WorkersOption = Annotated[int, typer.Option(
    "--workers", min=1, help="With --drives: drives run at once (processes, or the CPUs of a local Ray).")]
#: ``--ray-address``: a Ray cluster to run the drives on.
RayAddressOption = Annotated[str | None, typer.Option(
    "--ray-address", help="With --drives --backend ray: connect to this Ray cluster (its nodes must see "
    "the same paths).")]  # fmt: skip

#: ``--detector``: which detector, with its model file(s).
DetectorOption = Annotated[str | None, typer.Option(
    "--detector", help="Detector: ssd (default: the shipped SSD-MobileNet-v2), onnx:PATH (a YOLOv5/v8/v11 "
    "ONNX export; extra frontal3d\\[onnx]), darknet:CFG,WEIGHTS (YOLOv3 through OpenCV) or ultralytics:PATH "
    "(extra frontal3d\\[ultralytics], then ultralytics itself with --no-deps: README). Model files are "
    "local; nothing is downloaded.")]  # fmt: skip
#: ``--classes``: the COCO classes detected.
ClassesOption = Annotated[str | None, typer.Option(
    "--classes", help="COCO class names detected, comma-separated (default car,bus,truck); person, bicycle "
    "(a cyclist) and motorcycle have their own size priors, e.g. --classes car,bus,truck,person,bicycle.")]
#: ``--score``: the minimum confidence of a detection that starts a track.
ScoreOption = Annotated[float | None, typer.Option(
    "--score", min=0.0, max=1.0, help="Minimum confidence of a detection that starts a track, 0..1 (default "
    "0.4 for ssd, 0.25 for the YOLO detectors); lower finds more in fog or at night, with more false "
    "boxes.")]  # fmt: skip
#: ``--extend-score``: the floor of the two-threshold association.
ExtendScoreOption = Annotated[float | None, typer.Option(
    "--extend-score", min=0.0, max=1.0, help="Detections scoring from this up to --score only extend a "
    "confirmed track, never start one (ByteTrack's low threshold, e.g. 0.2; default --score: off, as on "
    "KITTI 0000 it cost precision and ids without raising the recall).")]  # fmt: skip
#: ``--schedule``: when the detector runs.
ScheduleOption = Annotated[str, typer.Option(
    "--schedule", help="adaptive: the detector runs on every frame while no track is confirmed, while a "
    "track is tentative and for 2 frames after a track is lost, else every --detect-every frames; fixed: "
    "every --detect-every frames only.")]  # fmt: skip
#: ``--tentative-score``'s default: a track seen once is reported when its detection scored this.
TENTATIVE_SCORE = 0.7
#: ``--tentative-score``: report tentative tracks of a high score before their confirmation.
TentativeOption = Annotated[float, typer.Option(
    "--tentative-score", min=0.0, max=1.0, help="Also report a track seen once (tentative) when its "
    "detection scored at least this, from its first frame, with confirmed=false in tracks.csv; 1: "
    "confirmed tracks only.")]  # fmt: skip


def tentative_min_score(tentative_score: float) -> float | None:
    """``--tentative-score`` as ``run_source(tentative_min_score=)``: None (confirmed only) for 1."""
    return None if tentative_score >= 1.0 else float(tentative_score)
#: ``--tiles``: the SSD's windows across the frame.
TilesOption = Annotated[int | None, typer.Option(
    "--tiles", min=1, help="ssd only: windows side by side across the frame, each run at 300x300 (1: the "
    "whole frame; default round(aspect / 1.6): 2 for KITTI, 1 for 16:9). More find smaller objects, "
    "at one inference each.")]  # fmt: skip
#: ``--enhance``: the detector's input conditioning (haze, low contrast).
EnhanceOption = Annotated[str | None, typer.Option(
    "--enhance", help="Detector input conditioning: auto (default: dehaze a frame the dark-channel "
    "statistic finds hazy, brighten a dark one, else the frame as it is), none, clahe, gamma, stretch "
    "or dehaze (dark channel prior). The tracker and outputs keep the original frames; "
    "docs/adverse.md.")]  # fmt: skip


def checked_formats(formats: list[str] | tuple[str, ...] | None, rerun: Path | None) -> tuple[str, ...]:
    """``--format`` names checked, and ``--rerun`` (a .rrd name, rerun-sdk there), before any file is made."""
    from frontal3d.pipeline.formats import check_formats

    if rerun is not None:
        from frontal3d.pipeline.formats.rerun_recording import check_rerun_path

        check_rerun_path(rerun)
    return check_formats(formats or ())


def cli_detector(
    detector: str | None, classes: str | None, score: float | None, tiles: int | None,
    enhance: str | None = None, extend_score: float | None = None,
) -> tuple[object, str, float]:  # fmt: skip
    """The detector of the detector options (``--detector`` ... ``--enhance``, ``--extend-score``).

    Returns
    -------
    (Detector, str, float)
        The detector (its threshold the ``--extend-score`` floor), a short text for the summary,
        e.g. ``"ssd (car,bus,truck; score >= 0.4, extends >= 0.2)"``, and the score a detection
        needs to start a track (the tracker's ``start_score``).
    """
    from frontal3d.perception.detectors import (
        build_detector,
        parse_classes,
        parse_detector_spec,
        score_thresholds,  # fmt: skip
    )
    from frontal3d.perception.detectors.base import VEHICLE_CLASSES

    spec = parse_detector_spec(detector or "ssd")
    wanted = VEHICLE_CLASSES if classes is None else parse_classes(classes)
    start, floor = score_thresholds(spec.kind, score=score, extend_score=extend_score)
    det = build_detector(spec, classes=wanted, score_threshold=floor, tiles=tiles, enhance=enhance)
    names = ",".join(dict.fromkeys(getattr(det, "class_names", {}).values())) or ",".join(wanted)
    extends = f", extends >= {floor:g}" if floor < start else ""
    mode = getattr(det, "mode", None)
    text = (f"{detector or 'ssd'} ({names}; score >= {start:g}{extends}"
            + ("" if mode is None else f"; enhance {mode}") + ")")  # fmt: skip
    return det, text, start


def check_schedule(schedule: str) -> str:
    """``--schedule``'s value, checked (``adaptive`` or ``fixed``)."""
    from frontal3d.errors import InputDataError

    if schedule not in ("adaptive", "fixed"):
        raise InputDataError(f"--schedule: expected adaptive or fixed, got {schedule!r}")
    return schedule


Fx = Annotated[float | None, typer.Option(
    "--fx", help="Focal length, px, instead of --calib (a video or images); --fy defaults to it, --cx/--cy "
    "to the image centre.")]  # fmt: skip
Fy = Annotated[float | None, typer.Option("--fy", help="Vertical focal length, px (default --fx).")]
Cx = Annotated[float | None, typer.Option("--cx", help="Principal point column, px (default the centre).")]
Cy = Annotated[float | None, typer.Option("--cy", help="Principal point row, px (default the centre).")]
HfovDeg = Annotated[float | None, typer.Option(
    "--hfov-deg", help="Horizontal field of view, degrees, instead of --calib or --fx (a phone video): fx = "
    "fy = (width / 2) / tan(hfov / 2), principal point at the centre. Every distance scales with "
    "it.")]  # fmt: skip
CameraHeightM = Annotated[float | None, typer.Option(
    "--camera-height-m", "--camera-height",
    help="Camera height above the road, m (default: the camera file's, else 1.65 m, KITTI's).")]  # fmt: skip
PitchDeg = Annotated[float | None, typer.Option(
    "--pitch-deg", help="Camera pitch, degrees, positive looking down (default: the camera file's, else "
    "level); the ground plane's horizon starts there.")]  # fmt: skip
Timestamps = Annotated[Path | None, typer.Option(
    "--timestamps", help="Frame times of an image folder: one stamp per line (s, KITTI date-time, epoch "
    "ms/us/ns), 'index time' or 'time name' lines (default: timestamps.txt or times.txt beside the images, "
    "else stamps in the image names).")]  # fmt: skip


def camera_argument(
    calib: Path | None, *, fx: float | None, fy: float | None, cx: float | None, cy: float | None,
    hfov_deg: float | None,
) -> object:
    """What ``open_source(calib=)`` takes: the ``--calib`` path, or a camera of ``--fx..``/``--hfov-deg``."""
    from frontal3d.errors import InputDataError
    from frontal3d.io.camera_file import camera_from_values

    given = [n for n, v in (("--fx", fx), ("--fy", fy), ("--cx", cx), ("--cy", cy), ("--hfov-deg", hfov_deg))
             if v is not None]  # fmt: skip
    if not given:
        return calib
    if calib is not None:
        raise InputDataError(f"give --calib or {'/'.join(given)}, not both (the file states the intrinsics)")
    return camera_from_values(fx=fx, fy=fy, cx=cx, cy=cy, hfov_deg=hfov_deg)


def pitch_rad(pitch_deg: float | None) -> float | None:
    """``--pitch-deg`` in rad."""
    import math

    return None if pitch_deg is None else math.radians(pitch_deg)


#: ``--horizon``: how the ground plane's horizon row is estimated.
HorizonOption = Annotated[str | None, typer.Option(
    "--horizon", help="The ground plane's horizon row: track (a state in each track, the default), scene "
    "(one horizon line, pitch and roll, shared by all tracks and fed by their box heights through the "
    "class height priors; docs/evaluation.md) or fixed (the camera file's / level).")]  # fmt: skip


#: ``--lateral``: which point of the vehicle ``x_lat_m`` reports.
LateralOption = Annotated[str, typer.Option(
    "--lateral", help="The point x_m reports: bottom-centre (the box's bottom-centre column, the default) "
    "or nearest (the footprint point nearest the camera, placed from the box's sides with the heading "
    "from the track's motion or a parked vehicle's parallax; the bottom centre until the heading is "
    "observable; docs/evaluation.md §5).")]  # fmt: skip


def lateral_settings(lateral: str) -> dict[str, str]:
    """``EstimatorConfig`` fields of ``--lateral``."""
    from frontal3d.errors import InputDataError

    names = {"bottom-centre": "bottom_centre", "nearest": "nearest"}
    if lateral not in names:
        raise InputDataError(f"--lateral: expected bottom-centre or nearest, got {lateral!r}")
    return {"lateral_point": names[lateral]}


def horizon_settings(horizon: str | None, no_horizon_state: bool = False) -> dict[str, bool]:
    """``EstimatorConfig`` fields of ``--horizon`` (``--no-horizon-state`` is ``--horizon fixed``)."""
    from frontal3d.errors import InputDataError

    if horizon is not None and no_horizon_state and horizon != "fixed":
        raise InputDataError(f"--no-horizon-state contradicts --horizon {horizon}")
    mode = "fixed" if no_horizon_state else (horizon or "track")
    if mode not in ("track", "scene", "fixed"):
        raise InputDataError(f"--horizon: expected track, scene or fixed, got {horizon!r}")
    return {"estimate_horizon": mode != "fixed", "scene_horizon": mode == "scene"}


def check_one_drive(*, backend: str, workers: int, ray_address: str | None) -> None:
    """Refuse the options of ``--drives`` (``--backend``, ``--workers``, ``--ray-address``) for one SOURCE."""
    from frontal3d.errors import InputDataError

    given = [o for o, v in (("--backend", backend != "local"), ("--workers", workers != 1),
                            ("--ray-address", ray_address is not None)) if v]  # fmt: skip
    if given:
        raise InputDataError(f"{', '.join(given)}: options of --drives (many drives), not of one SOURCE")
