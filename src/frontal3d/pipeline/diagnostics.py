"""No silent empty run: the warning a run gives when its detector found (almost) nothing.

A run that writes no track, or whose detector found objects in under :data:`MIN_DETECTION_SHARE`
of the frames it ran on, still completes (exit code 0), but :func:`perception_warnings` says so,
with the likely causes and the options to try. :func:`~frontal3d.pipeline.run.run_source` logs the
warning (logger ``frontal3d.pipeline.diagnostics``; the command line prints it as
``warning: ...``) and puts it into :attr:`RunSummary.warnings
<frontal3d.pipeline.types.RunSummary>`, beside the numbers it is based on
(``n_detector_frames``, ``n_frames_with_detections``, ``n_tracks``).
"""

from __future__ import annotations

import logging
from collections.abc import Sequence

__all__ = ["MIN_DETECTION_SHARE", "perception_warnings", "log_warnings"]

log = logging.getLogger(__name__)

#: A run warns when fewer than this fraction of its detector frames have a detection.
MIN_DETECTION_SHARE = 0.05


def perception_warnings(
    *,
    n_frames: int,
    n_tracks: int,
    n_detector_frames: int | None,
    n_frames_with_detections: int | None,
    detect_every: int | None = None,
    confirm_hits: int = 2,
    classes: Sequence[str] | None = None,
    score_threshold: float | None = None,
) -> tuple[str, ...]:
    """The warning of a run with no track or with detections in too few frames (or none).

    Parameters
    ----------
    n_frames : int, keyword-only
        Frames the run estimated.
    n_tracks : int, keyword-only
        Distinct tracks in its output.
    n_detector_frames, n_frames_with_detections : int or None, keyword-only
        Frames the detector ran on, and those where it found at least one object; None when the
        boxes came from elsewhere (``--boxes``: then only a run without tracks warns).
    detect_every : int, optional, keyword-only
        The detector's period (frames), for the message.
    confirm_hits : int, default 2, keyword-only
        Detector hits a track needs before it is output.
    classes : sequence of str, optional, keyword-only
        The classes detected, for the message.
    score_threshold : float, optional, keyword-only
        The detector's minimum confidence, for the message.

    Returns
    -------
    tuple of str
        One message, or none when the run found tracks in enough frames (or estimated no frame).
    """
    if n_frames <= 0:
        return ()
    if n_detector_frames is None or n_frames_with_detections is None:
        if n_tracks > 0:
            return ()
        return (f"no tracks in {n_frames} frames from the given 2-D boxes: check that their frame numbers "
                "are the source's (0-based) and that their bottom edges lie inside the image (a box "
                "touching the image bottom shows no ground contact and is not observed)",)  # fmt: skip
    share = n_frames_with_detections / n_detector_frames if n_detector_frames else 0.0
    if n_tracks > 0 and share >= MIN_DETECTION_SHARE:
        return ()
    found = (f"the detector found objects in {n_frames_with_detections} of the {n_detector_frames} frames it "
             f"ran on ({100 * share:.0f} %)")  # fmt: skip
    if n_tracks == 0:
        head = f"no tracks in {n_frames} frames: {found}"
    else:
        head = f"{found}, under {100 * MIN_DETECTION_SHARE:.0f} %: {n_tracks} track(s) in {n_frames} frames"
    what = []
    if classes:
        what.append(f"classes {','.join(classes)}")
    if score_threshold is not None:
        what.append(f"score >= {score_threshold:g}")
    if what:
        head += f" ({'; '.join(what)})"
    every = "" if detect_every is None else f" (the detector runs every {detect_every} frames)"
    causes = [
        "the objects are not of the classes detected",
        "their scores are under the threshold (fog, rain, night, glare or low contrast; small, distant "
        "objects)",
    ]
    if n_frames_with_detections > 0:
        causes += [
            f"a detection is not repeated on {confirm_hits} detector frames in a row, which a track needs "
            f"before it is output{every}",
            "the boxes touch the image bottom (no ground contact seen)",
        ]
        if n_tracks == 0 and n_detector_frames < confirm_hits:
            causes.insert(0, f"the run is too short: {n_detector_frames} detector frame(s), a track needs "
                             f"{confirm_hits}")  # fmt: skip
    return (f"{head}. Likely causes: {'; '.join(causes)}. Try --detect-every 1, a lower --score (e.g. "
            "0.25), --classes with the objects of the scene (COCO names, e.g. "
            "car,bus,truck,person,bicycle,motorcycle), or frames of higher contrast (exposure, defogging); "
            "through the API: run_source(detect_every=..., score_threshold=..., classes=...)",)  # fmt: skip


def log_warnings(messages: Sequence[str]) -> None:
    """Log each message as a warning (the command line shows ``warning: ...`` on stderr)."""
    for m in messages:
        log.warning("%s", m)
