"""Options several commands share: ``--overwrite``, and the camera and its mounting (run, evaluate)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

__all__ = ["Overwrite", "Fx", "Fy", "Cx", "Cy", "HfovDeg", "CameraHeightM", "PitchDeg", "Timestamps",
           "camera_argument", "pitch_rad"]

#: ``--overwrite``: replace an earlier run's outputs in ``--out`` (only those files).
Overwrite = Annotated[bool, typer.Option(
    "--overwrite", help="Replace the outputs of an earlier run in --out (only those files; others stay). "
    "Without it a folder holding them is refused.")]  # fmt: skip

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
