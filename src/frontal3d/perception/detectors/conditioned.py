"""A detector that sees a conditioned frame: ``--enhance {none,auto,clahe,gamma,stretch,dehaze}``.

:class:`ConditionedDetector` wraps any :class:`~frontal3d.perception.detectors.base.Detector`: the
frame given to the inner detector is first passed through one operation of
:mod:`frontal3d.perception.detectors.conditioning`; the boxes come back in the frame's px (the
operations keep the frame's size). The tracker and every output still use the original frame.

``"auto"`` measures two statistics of the frame (:func:`choose_operation`): above
:data:`AUTO_HAZE_THRESHOLD` of the haze statistic (the median of the dark channel over 255,
:func:`haze_statistic`) it applies ``"dehaze"``; otherwise, when the mean luminance is below
:data:`AUTO_DARK_THRESHOLD` (an under-exposed frame), ``"gamma"`` (which then brightens it to a mean
of mid grey); otherwise nothing. On KITTI 0000 (``bench/bench_adverse.py``, docs/adverse.md) the
haze statistic is 0.10-0.20 on the 154 clear frames and 0.37-0.65 under the synthetic haze of
transmission 0.2-0.6 with airlight 200; the threshold is the midpoint of that gap. There dehazing
raised the track recall under haze (t = 0.4: 0.68 -> 0.81; t rising 0.2 -> 0.6: 0.59 -> 0.82) but
lowered it on the clear frames (0.80 -> 0.78), where the gamma step raised it (0.80 -> 0.92; the
clear frames' mean luminance is 0.3-0.4).
"""

from __future__ import annotations

from collections.abc import Callable

import cv2
import numpy as np
from numpy.typing import NDArray

from frontal3d.errors import InputDataError
from frontal3d.perception.detections import Detections
from frontal3d.perception.detectors.base import Detector, check_frame
from frontal3d.perception.detectors.conditioning import (
    clahe_luminance,
    dark_channel,
    dehaze_dark_channel,
    gamma_correct,
    stretch_contrast,
)

__all__ = ["AUTO_DARK_THRESHOLD", "AUTO_HAZE_THRESHOLD", "DEFAULT_ENHANCE", "ENHANCE_MODES",
           "ConditionedDetector", "choose_operation", "condition_frame", "haze_statistic",
           "parse_enhance"]  # fmt: skip

#: The names ``--enhance`` takes.
ENHANCE_MODES: tuple[str, ...] = ("none", "auto", "clahe", "gamma", "stretch", "dehaze")
#: The mode when none is given (``--enhance``, ``build_detector(enhance=None)``, ``run_source``): on
#: the clear frames of KITTI 0000 it raised the detector-box label recall from 0.863 to 0.905 and
#: lowered every filter's depth error on the labels both runs matched (docs/adverse.md, "The default").
DEFAULT_ENHANCE = "auto"
#: ``"auto"`` dehazes a frame whose :func:`haze_statistic` exceeds this (measured gap on KITTI
#: 0000: clear <= 0.204, hazy >= 0.373).
AUTO_HAZE_THRESHOLD = 0.29
#: ``"auto"`` applies the gamma step to a frame that is not hazy and whose mean luminance (over
#: 255) is below this: the step then brightens it (it would darken a brighter frame).
AUTO_DARK_THRESHOLD = 0.5

_OPERATIONS: dict[str, Callable[[NDArray[np.uint8]], NDArray[np.uint8]]] = {
    "clahe": clahe_luminance,
    "gamma": gamma_correct,
    "stretch": stretch_contrast,
    "dehaze": dehaze_dark_channel,
}


def parse_enhance(mode: str | None) -> str:
    """Check an ``--enhance`` name (None: :data:`DEFAULT_ENHANCE`) and return it lower-cased."""
    name = DEFAULT_ENHANCE if mode is None else str(mode).strip().lower()
    if name not in ENHANCE_MODES:
        raise InputDataError(f"enhance: expected one of {', '.join(ENHANCE_MODES)}, got {mode!r}")
    return name


def haze_statistic(frame_bgr: NDArray[np.uint8]) -> float:
    """The median of the dark channel (7 px patch) over 255: near 0 in clear air, ``>= 1 - t`` haze.

    Parameters
    ----------
    frame_bgr : numpy.ndarray of uint8, shape (H, W, 3)

    Returns
    -------
    float
        In ``[0, 1]``.
    """
    return float(np.median(dark_channel(frame_bgr)) / 255.0)


def choose_operation(frame_bgr: NDArray[np.uint8], mode: str) -> str:
    """The operation ``mode`` applies to this frame.

    ``"auto"`` is resolved to ``"dehaze"`` (haze statistic above :data:`AUTO_HAZE_THRESHOLD`),
    ``"gamma"`` (mean luminance below :data:`AUTO_DARK_THRESHOLD`) or ``"none"``; any other mode is
    returned as it is.
    """
    if mode != "auto":
        return mode
    if haze_statistic(frame_bgr) > AUTO_HAZE_THRESHOLD:
        return "dehaze"
    mean = float(np.mean(cv2.cvtColor(frame_bgr, cv2.COLOR_BGR2GRAY))) / 255.0
    return "gamma" if mean < AUTO_DARK_THRESHOLD else "none"


def condition_frame(frame_bgr: NDArray[np.uint8], mode: str) -> NDArray[np.uint8]:
    """The frame as the detector sees it under ``mode`` (one of :data:`ENHANCE_MODES`).

    Parameters
    ----------
    frame_bgr : numpy.ndarray of uint8, shape (H, W, 3)
        The frame (not modified).
    mode : str
        ``"none"`` returns the frame itself; ``"auto"`` dehazes a hazy frame, brightens a dark one
        (:func:`choose_operation`).

    Returns
    -------
    numpy.ndarray of uint8, shape (H, W, 3)
    """
    img = check_frame(frame_bgr)
    op = choose_operation(img, parse_enhance(mode))
    return img if op == "none" else _OPERATIONS[op](img)


class ConditionedDetector:
    """Run ``inner`` on the conditioned frame (:func:`condition_frame`).

    Parameters
    ----------
    inner : Detector
        The detector.
    mode : str
        One of :data:`ENHANCE_MODES` other than ``"none"`` (use ``inner`` itself then).

    Attributes
    ----------
    inner : Detector
    mode : str
    class_names : dict of int to str
        The inner detector's.
    """

    def __init__(self, inner: Detector, mode: str) -> None:
        if not isinstance(inner, Detector):
            raise InputDataError(
                f"inner: expected a detector (an object with detect()), got {type(inner).__name__}"
            )
        self.inner = inner
        self.mode = parse_enhance(mode)

    @property
    def class_names(self) -> dict[int, str]:
        """The inner detector's class names (``{id: name}``)."""
        return getattr(self.inner, "class_names", {})

    @property
    def score_threshold(self) -> float | None:
        """The inner detector's minimum confidence, if it has one."""
        return getattr(self.inner, "score_threshold", None)

    def detect(self, frame_bgr: NDArray[np.uint8]) -> Detections:
        """Detect in the conditioned frame; boxes in px of ``frame_bgr``."""
        return self.inner.detect(condition_frame(frame_bgr, self.mode))
