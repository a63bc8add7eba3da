"""What every detector shares: the protocol, COCO names, letterboxing and tiling.

The :class:`Detector` protocol, the COCO class names in both numberings, frame checks,
letterboxing and the tiling of a frame into detector windows.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import cv2
import numpy as np
from numpy.typing import NDArray

from frontal3d.errors import InputDataError, ShapeError
from frontal3d.perception.detections import Detections

__all__ = [
    "COCO_NAMES",
    "COCO_TF_IDS",
    "VEHICLE_CLASSES",
    "Detector",
    "Letterbox",
    "check_frame",
    "class_ids_for",
    "letterbox",
    "parse_classes",
    "set_opencv_threads",
    "tile_windows",
]

#: The 80 COCO classes in the contiguous order of YOLO / Darknet (index 0 = person).
COCO_NAMES: tuple[str, ...] = (
    "person", "bicycle", "car", "motorcycle", "airplane", "bus", "train", "truck", "boat",
    "traffic light", "fire hydrant", "stop sign", "parking meter", "bench", "bird", "cat", "dog",
    "horse", "sheep", "cow", "elephant", "bear", "zebra", "giraffe", "backpack", "umbrella",
    "handbag", "tie", "suitcase", "frisbee", "skis", "snowboard", "sports ball", "kite",
    "baseball bat", "baseball glove", "skateboard", "surfboard", "tennis racket", "bottle",
    "wine glass", "cup", "fork", "knife", "spoon", "bowl", "banana", "apple", "sandwich", "orange",
    "broccoli", "carrot", "hot dog", "pizza", "donut", "cake", "chair", "couch", "potted plant",
    "bed", "dining table", "toilet", "tv", "laptop", "mouse", "remote", "keyboard", "cell phone",
    "microwave", "oven", "toaster", "sink", "refrigerator", "book", "clock", "vase", "scissors",
    "teddy bear", "hair drier", "toothbrush",
)  # fmt: skip

_TF_GAPS = {12, 26, 29, 30, 45, 66, 68, 69, 71, 83}
#: The TensorFlow Object Detection API ids of :data:`COCO_NAMES` (1-based with gaps: car = 3).
COCO_TF_IDS: tuple[int, ...] = tuple(i for i in range(1, 91) if i not in _TF_GAPS)

#: Default classes kept by the detectors: the road vehicles with four or more wheels.
VEHICLE_CLASSES: tuple[str, ...] = ("car", "bus", "truck")


def parse_classes(text: str | Sequence[str]) -> tuple[str, ...]:
    """Class names from a comma-separated list (``"car,bus,truck,person"``), lower-cased, in order.

    Parameters
    ----------
    text : str or sequence of str
        Names separated by commas (spaces around them ignored), or the names themselves.

    Returns
    -------
    tuple of str
        The names, each once, in the order given. Whether a detector knows them is checked when it
        is built (:func:`class_ids_for`).

    Raises
    ------
    InputDataError
        No name, or an empty one (``"car,,bus"``).
    """
    parts = text.split(",") if isinstance(text, str) else list(text)
    names = [str(p).strip().lower() for p in parts]
    if not names or any(not n for n in names):
        raise InputDataError(
            f"classes: expected comma-separated class names such as 'car,bus,truck,person', got {text!r}"
        )
    return tuple(dict.fromkeys(names))


@runtime_checkable
class Detector(Protocol):
    """Anything that finds objects in a BGR image."""

    def detect(self, frame_bgr: NDArray[np.uint8]) -> Detections:
        """Detect objects in one frame.

        Parameters
        ----------
        frame_bgr : numpy.ndarray of uint8, shape (H, W, 3)
            The image, BGR channel order (as OpenCV reads it).

        Returns
        -------
        Detections
            Boxes in px of ``frame_bgr``.
        """
        ...


def check_frame(frame_bgr: object, *, name: str = "frame_bgr") -> NDArray[np.uint8]:
    """Check that ``frame_bgr`` is an ``(H, W, 3)`` uint8 image and return it (not copied)."""
    if not isinstance(frame_bgr, np.ndarray):
        raise ShapeError(f"{name}: expected a numpy uint8 array (H, W, 3), got {type(frame_bgr).__name__}")
    if frame_bgr.ndim != 3 or frame_bgr.shape[2] != 3 or frame_bgr.dtype != np.uint8:
        raise ShapeError(
            f"{name}: expected a uint8 BGR image of shape (H, W, 3), got shape {frame_bgr.shape} "
            f"dtype {frame_bgr.dtype}"
        )
    if frame_bgr.shape[0] < 2 or frame_bgr.shape[1] < 2:
        raise ShapeError(f"{name}: image of shape {frame_bgr.shape} is too small")
    return frame_bgr


def class_ids_for(
    classes: Sequence[str], names: Sequence[str], ids: Sequence[int]
) -> dict[int, str]:
    """Map wanted class names to a detector's ids.

    Parameters
    ----------
    classes : sequence of str
        Wanted names, e.g. :data:`VEHICLE_CLASSES`.
    names, ids : sequence of str, sequence of int
        The detector's class names and their ids, in parallel.

    Returns
    -------
    dict of int to str
        ``{id: name}`` of the wanted classes.

    Raises
    ------
    InputDataError
        When a wanted class is unknown to the detector.
    """
    table = dict(zip(names, ids, strict=True))
    unknown = [c for c in classes if c not in table]
    if unknown:
        coco = tuple(names) == COCO_NAMES
        hint = " (COCO calls a pedestrian 'person' and a cyclist 'bicycle')" if coco else ""
        raise InputDataError(
            f"classes: {unknown} are not classes of this detector{hint}; its classes: {', '.join(names)}"
        )
    if not classes:
        raise InputDataError("classes: expected at least one class name, got none")
    return {int(table[c]): c for c in classes}


@dataclass(frozen=True)
class Letterbox:
    """How an image was letterboxed: ``x_net = scale * x_img + pad_x`` (same for y), px."""

    scale: float
    pad_x: float
    pad_y: float

    def to_image(self, boxes_xyxy_net: NDArray[np.float64]) -> NDArray[np.float64]:
        """Map boxes ``(N, 4)`` from network-input px back to original-image px."""
        b = np.asarray(boxes_xyxy_net, dtype=np.float64)
        off = np.array([self.pad_x, self.pad_y, self.pad_x, self.pad_y])
        return (b - off) / self.scale


def letterbox(
    image_bgr: NDArray[np.uint8], size_wh: tuple[int, int], *, pad_value: int = 114
) -> tuple[NDArray[np.uint8], Letterbox]:
    """Resize keeping the aspect ratio and pad to ``size_wh`` (centred, Ultralytics style).

    Parameters
    ----------
    image_bgr : numpy.ndarray, shape (H, W, 3)
        Input image.
    size_wh : (int, int)
        Network input width and height, px.
    pad_value : int, default 114
        Grey level of the padding.

    Returns
    -------
    image : numpy.ndarray, shape (size_wh[1], size_wh[0], 3)
        The letterboxed image.
    geometry : Letterbox
        Scale and padding, to undo the transform on boxes.
    """
    h, w = image_bgr.shape[:2]
    net_w, net_h = int(size_wh[0]), int(size_wh[1])
    scale = min(net_w / w, net_h / h)
    new_w, new_h = round(w * scale), round(h * scale)
    pad_x, pad_y = (net_w - new_w) / 2.0, (net_h - new_h) / 2.0
    left, top = round(pad_x - 0.1), round(pad_y - 0.1)
    resized = cv2.resize(image_bgr, (new_w, new_h), interpolation=cv2.INTER_LINEAR)
    out = cv2.copyMakeBorder(
        resized, top, net_h - new_h - top, left, net_w - new_w - left,
        cv2.BORDER_CONSTANT, value=(pad_value, pad_value, pad_value),
    )  # fmt: skip
    return out, Letterbox(scale=scale, pad_x=float(left), pad_y=float(top))


def tile_windows(
    width_px: int,
    height_px: int,
    *,
    roi_xyxy: tuple[float, float, float, float],
    n_tiles: int,
    overlap: float = 0.2,
) -> NDArray[np.int64]:
    """Split a region of interest into ``n_tiles`` equal, horizontally overlapping windows.

    Parameters
    ----------
    width_px, height_px : int
        Image size, px.
    roi_xyxy : (float, float, float, float)
        Region ``[x1, y1, x2, y2]`` as fractions of the image width and height (0..1).
    n_tiles : int
        Number of windows side by side, >= 1 (1: the ROI itself).
    overlap : float, default 0.2
        Fraction of a window's width shared with its neighbour, in ``[0, 0.9]``.

    Returns
    -------
    numpy.ndarray of int, shape (n_tiles, 4)
        Windows ``[x1, y1, x2, y2]`` in px (``x2``, ``y2`` exclusive), inside the image.
    """
    fx1, fy1, fx2, fy2 = (float(v) for v in roi_xyxy)
    if not (0.0 <= fx1 < fx2 <= 1.0 and 0.0 <= fy1 < fy2 <= 1.0):
        raise InputDataError(
            f"roi_xyxy: expected fractions 0 <= x1 < x2 <= 1 and 0 <= y1 < y2 <= 1, got {roi_xyxy}"
        )
    if int(n_tiles) != n_tiles or n_tiles < 1:
        raise InputDataError(f"n_tiles: expected an integer >= 1, got {n_tiles!r}")
    if not 0.0 <= overlap <= 0.9:
        raise InputDataError(f"overlap: expected a fraction in [0, 0.9], got {overlap!r}")
    x1, x2 = round(fx1 * width_px), round(fx2 * width_px)
    y1, y2 = round(fy1 * height_px), round(fy2 * height_px)
    roi_w = x2 - x1
    # n windows of width tw with overlap o: roi_w = tw * (n - (n - 1) * o)
    tw = roi_w / (n_tiles - (n_tiles - 1) * overlap)
    step = tw * (1.0 - overlap)
    out = np.empty((int(n_tiles), 4), np.int64)
    for i in range(int(n_tiles)):
        a = x1 + round(i * step)
        b = min(x2, round(x1 + i * step + tw))
        out[i] = (a, y1, b, y2)
    out[-1, 2] = x2
    return out


def set_opencv_threads(n_threads: int | None = None) -> int:
    """Set OpenCV's thread pool (``cv2.setNumThreads``; process-wide) and return its size.

    ``cv2.dnn`` parallelises one inference over the pool; the rest of a run (Median-flow, decoding,
    the estimator, the video encoder) runs on the threads of its own stages. With the detector
    in its own thread the inference should still use every core, as the cores are idle for most
    of a detector call otherwise: on the 2 cores of the development machine 2 threads run one
    2-tile SSD call in 90-100 ms against 170 ms on 1 thread.

    Parameters
    ----------
    n_threads : int, optional
        Threads, >= 1 (default ``os.cpu_count()``); more than the CPU count is cut to it with a
        warning (more threads than cores only add switching; tens of thousands exhaust the process).

    Returns
    -------
    int
        ``cv2.getNumThreads()`` afterwards.
    """
    import logging
    import os

    cpus = os.cpu_count() or 1
    n = cpus if n_threads is None else n_threads
    if isinstance(n, bool) or int(n) != n or n < 1:
        raise InputDataError(f"n_threads: expected an integer >= 1, got {n_threads!r}")
    if n > cpus:
        logging.getLogger(__name__).warning("--threads %d is more than the %d CPUs of this machine: using %d",
                                            n, cpus, cpus)  # fmt: skip
        n = cpus
    cv2.setNumThreads(int(n))
    return int(cv2.getNumThreads())
