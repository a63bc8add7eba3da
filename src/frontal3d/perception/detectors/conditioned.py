"""A detector that sees a conditioned frame: ``--enhance {none,auto,clahe,gamma,stretch,dehaze}``.

:class:`ConditionedDetector` wraps any :class:`~frontal3d.perception.detectors.base.Detector`: the
frame given to the inner detector is first passed through one operation of
:mod:`frontal3d.perception.detectors.conditioning`; the boxes come back in the frame's px (the
operations keep the frame's size). The tracker and every output still use the original frame.

``"auto"`` measures the frame's haze statistic, the median of its dark channel over 255
(:func:`haze_statistic`), and applies ``"dehaze"`` above :data:`AUTO_HAZE_THRESHOLD`, nothing
below. On KITTI 0000 (``bench/bench_adverse.py``, docs/adverse.md) the statistic is 0.10-0.20 on
the 154 clear frames and 0.37-0.65 under the synthetic haze of transmission 0.2-0.6 with
airlight 200; the threshold is the midpoint of that gap.
"""

from __future__ import annotations

from collections.abc import Callable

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

__all__ = ["AUTO_HAZE_THRESHOLD", "ENHANCE_MODES", "ConditionedDetector", "choose_operation",
           "condition_frame", "haze_statistic", "parse_enhance"]  # fmt: skip

#: The names ``--enhance`` takes.
ENHANCE_MODES: tuple[str, ...] = ("none", "auto", "clahe", "gamma", "stretch", "dehaze")
#: ``"auto"`` dehazes a frame whose :func:`haze_statistic` exceeds this (measured gap on KITTI
#: 0000: clear <= 0.204, hazy >= 0.373).
AUTO_HAZE_THRESHOLD = 0.29

_OPERATIONS: dict[str, Callable[[NDArray[np.uint8]], NDArray[np.uint8]]] = {
    "clahe": clahe_luminance,
    "gamma": gamma_correct,
    "stretch": stretch_contrast,
    "dehaze": dehaze_dark_channel,
}


def parse_enhance(mode: str | None) -> str:
    """Check an ``--enhance`` name (None: ``"none"``) and return it lower-cased."""
    name = "none" if mode is None else str(mode).strip().lower()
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
    """The operation ``mode`` applies to this frame (``"auto"`` resolved: ``"dehaze"`` or ``"none"``)."""
    if mode != "auto":
        return mode
    return "dehaze" if haze_statistic(frame_bgr) > AUTO_HAZE_THRESHOLD else "none"


def condition_frame(frame_bgr: NDArray[np.uint8], mode: str) -> NDArray[np.uint8]:
    """The frame as the detector sees it under ``mode`` (one of :data:`ENHANCE_MODES`).

    Parameters
    ----------
    frame_bgr : numpy.ndarray of uint8, shape (H, W, 3)
        The frame (not modified).
    mode : str
        ``"none"`` returns the frame itself; ``"auto"`` dehazes hazy frames only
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
