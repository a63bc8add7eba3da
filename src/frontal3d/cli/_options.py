"""Options several commands share."""

from __future__ import annotations

from typing import Annotated

import typer

__all__ = ["ClassesOption", "DetectorOption", "Overwrite", "ScoreOption", "TentativeOption", "TilesOption",
           "cli_detector"]  # fmt: skip

#: ``--overwrite``: replace an earlier run's outputs in ``--out`` (only those files).
Overwrite = Annotated[bool, typer.Option(
    "--overwrite", help="Replace the outputs of an earlier run in --out (only those files; others stay). "
    "Without it a folder holding them is refused.")]  # fmt: skip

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
#: ``--score``: the detector's minimum confidence.
ScoreOption = Annotated[float | None, typer.Option(
    "--score", min=0.0, max=1.0, help="Detector's minimum confidence, 0..1 (default 0.4 for ssd, 0.25 for "
    "the YOLO detectors); lower finds more in fog or at night, with more false boxes.")]  # fmt: skip
#: ``--tentative-score``: report tentative tracks of a high score before their confirmation.
TentativeOption = Annotated[float | None, typer.Option(
    "--tentative-score", min=0.0, max=1.0, help="Also report a track seen once (tentative) when its "
    "detection scored at least this, from its first frame, with confirmed=false in tracks.csv (e.g. "
    "0.7); default confirmed tracks only.")]  # fmt: skip
#: ``--tiles``: the SSD's windows across the frame.
TilesOption = Annotated[int | None, typer.Option(
    "--tiles", min=1, help="ssd only: windows side by side across the frame, each run at 300x300 (1: the "
    "whole frame; default round(aspect / 1.6): 2 for KITTI, 1 for 16:9). More find smaller objects, "
    "at one inference each.")]  # fmt: skip


def cli_detector(
    detector: str | None, classes: str | None, score: float | None, tiles: int | None
) -> tuple[object, str]:
    """The detector of ``--detector``, ``--classes``, ``--score``, ``--tiles``, and its description.

    Returns
    -------
    (Detector, str)
        The detector and a short text for the summary, e.g. ``"ssd (car,bus,truck; score >= 0.4)"``.
    """
    from frontal3d.perception.detectors import build_detector, parse_classes, parse_detector_spec
    from frontal3d.perception.detectors.base import VEHICLE_CLASSES

    spec = parse_detector_spec(detector or "ssd")
    wanted = VEHICLE_CLASSES if classes is None else parse_classes(classes)
    det = build_detector(spec, classes=wanted, score_threshold=score, tiles=tiles)
    names = ",".join(dict.fromkeys(getattr(det, "class_names", {}).values())) or ",".join(wanted)
    thr = getattr(det, "score_threshold", None)
    text = f"{detector or 'ssd'} ({names}" + ("" if thr is None else f"; score >= {thr:g}") + ")"
    return det, text
