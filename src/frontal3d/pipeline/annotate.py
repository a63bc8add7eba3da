"""Annotated video output: boxes, track ids, classes and contact points drawn on each frame.

:class:`AnnotatedVideoWriter` writes an MP4 (``mp4v``) as frames stream and always releases the
``cv2.VideoWriter`` when its ``with`` block ends, also on an exception or Ctrl-C, so the container is
finalised and the file plays.
"""

from __future__ import annotations

import colorsys
from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING

import cv2
import numpy as np
from numpy.typing import NDArray

from frontal3d.errors import DependencyError, InputDataError
from frontal3d.validation import opencv_path

if TYPE_CHECKING:
    from frontal3d.perception.tracking import TrackStates

__all__ = ["AnnotatedVideoWriter", "cue_suffix", "dashed_rectangle", "draw_tracks", "track_colour_bgr"]


def track_colour_bgr(track_id: int) -> tuple[int, int, int]:
    """A stable, well-spread colour for a track id (golden-ratio hues), BGR 0..255."""
    h = (int(track_id) * 0.618033988749895) % 1.0
    r, g, b = colorsys.hsv_to_rgb(h, 0.85, 1.0)
    return int(b * 255), int(g * 255), int(r * 255)


def dashed_rectangle(
    img: np.ndarray, pt1: tuple[int, int], pt2: tuple[int, int], colour: tuple[int, int, int],
    thickness: int = 1, *, dash_px: int = 8,
) -> None:
    """Draw a dashed rectangle in place (px of ``img``): dashes of ``dash_px`` with equal gaps."""
    (x1, y1), (x2, y2) = pt1, pt2
    for a, b in (((x1, y1), (x2, y1)), ((x2, y1), (x2, y2)), ((x2, y2), (x1, y2)), ((x1, y2), (x1, y1))):
        length = max(abs(b[0] - a[0]), abs(b[1] - a[1]), 1)

        def at(t: int, a: tuple[int, int] = a, b: tuple[int, int] = b, n: int = length) -> tuple[int, int]:
            return round(a[0] + (b[0] - a[0]) * t / n), round(a[1] + (b[1] - a[1]) * t / n)

        for t0 in range(0, length, 2 * dash_px):
            cv2.line(img, at(t0), at(min(t0 + dash_px, length)), colour, thickness, cv2.LINE_AA)


def cue_suffix(occluded: bool, truncated: str, cues: str) -> str:
    """The label suffix of a box that does not show every cue (empty for one that does).

    ``"  [occl: top+width]"`` for a bottom hidden by a nearer box, ``"  [cut bottom: top+width]"``
    for a box cut by the image border (the cut sides), both parts when both apply.
    """
    why = (["occl"] if occluded else []) + ([f"cut {truncated}"] if truncated else [])
    return f"  [{', '.join(why)}: {cues}]" if why else ""


def draw_tracks(
    image_bgr: NDArray[np.uint8], states: TrackStates, *, show_tentative: bool = False
) -> NDArray[np.uint8]:
    """Draw the tracks of one frame on a copy of the image.

    Each box is drawn in its track's colour (solid from a detection, thin from the box tracker),
    labelled ``id class``; the contact point (bottom centre) is a filled dot.

    Parameters
    ----------
    image_bgr : numpy.ndarray of uint8, shape (H, W, 3)
        The frame (not modified).
    states : TrackStates
        The tracks of that frame (boxes in px of ``image_bgr``).
    show_tentative : bool, default False
        Also draw tracks not yet confirmed (grey).

    Returns
    -------
    numpy.ndarray of uint8, shape (H, W, 3)
    """
    out = image_bgr.copy()
    font = max(0.3, min(out.shape[:2]) / 700.0)  # readable at 187 px and at 1080 px
    for st in states:
        if not st.confirmed and not show_tentative:
            continue
        colour = track_colour_bgr(st.track_id) if st.confirmed else (160, 160, 160)
        x1, y1, x2, y2 = (int(round(v)) for v in st.box_xyxy)
        thick = 2 if st.source == "detector" else 1
        cv2.rectangle(out, (x1, y1), (x2, y2), colour, thick, cv2.LINE_AA)
        u, v = (int(round(c)) for c in st.contact_uv_px)
        cv2.circle(out, (u, v), max(2, int(4 * font)), colour, -1, cv2.LINE_AA)
        name = states.class_names.get(st.class_id, str(st.class_id))
        label = f"{st.track_id} {name}"
        (tw, th), base = cv2.getTextSize(label, cv2.FONT_HERSHEY_SIMPLEX, font, 1)
        ty = y1 - 3 if y1 - th - 4 >= 0 else y1 + th + 3
        cv2.rectangle(out, (x1, ty - th - 2), (x1 + tw + 2, ty + base - 1), colour, -1)
        cv2.putText(out, label, (x1 + 1, ty - 1), cv2.FONT_HERSHEY_SIMPLEX, font, (0, 0, 0), 1,
                    cv2.LINE_AA)  # fmt: skip
    return out


class AnnotatedVideoWriter:
    """Write annotated frames to an MP4 file as they arrive; use as a context manager.

    Parameters
    ----------
    path : path
        Output file (``.mp4``); its folder is created if needed.
    fps : float
        Frame rate written in the container, Hz.
    fourcc : str, default "mp4v"
        Four-character codec code.
    show_tentative : bool, default False
        Also draw unconfirmed tracks.

    Notes
    -----
    The frame size is taken from the first frame; later frames of another size are resized.
    """

    def __init__(
        self, path: str | Path, *, fps: float, fourcc: str = "mp4v", show_tentative: bool = False
    ) -> None:
        if not (np.isfinite(fps) and fps > 0):
            raise InputDataError(f"fps: expected a positive frame rate, got {fps!r}")
        if len(fourcc) != 4:
            raise InputDataError(f"fourcc: expected 4 characters, got {fourcc!r}")
        self.path = Path(path)
        self.fps = float(fps)
        self.fourcc = fourcc
        self.show_tentative = show_tentative
        self.n_frames_written = 0
        self._writer: cv2.VideoWriter | None = None
        self._size_wh: tuple[int, int] | None = None
        self._closed = False

    def __enter__(self) -> AnnotatedVideoWriter:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()

    def _open(self, w: int, h: int) -> cv2.VideoWriter:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fourcc = cv2.VideoWriter_fourcc(*self.fourcc)
        writer = cv2.VideoWriter(opencv_path(self.path, what="output video"), fourcc, self.fps, (w, h))
        if not writer.isOpened():
            raise DependencyError(
                f"cannot open a {self.fourcc!r} video writer for {str(self.path)!r} "
                "(OpenCV built without that codec?)"
            )
        self._writer, self._size_wh = writer, (w, h)
        return writer

    def write(self, image_bgr: NDArray[np.uint8], states: TrackStates | None = None) -> None:
        """Append one frame, annotated with ``states`` when given."""
        if self._closed:
            raise InputDataError(f"{self.path}: writer already closed")
        if image_bgr.ndim != 3 or image_bgr.shape[2] != 3 or image_bgr.dtype != np.uint8:
            raise InputDataError(
                f"image_bgr: expected a uint8 (H, W, 3) image, got {image_bgr.shape} {image_bgr.dtype}"
            )
        frame = image_bgr if states is None else draw_tracks(image_bgr, states,
                                                             show_tentative=self.show_tentative)  # fmt: skip
        writer = self._writer or self._open(frame.shape[1], frame.shape[0])
        if self._size_wh is not None and (frame.shape[1], frame.shape[0]) != self._size_wh:
            frame = cv2.resize(frame, self._size_wh, interpolation=cv2.INTER_AREA)
        writer.write(np.ascontiguousarray(frame))
        self.n_frames_written += 1

    def close(self) -> None:
        """Release the writer (finalises the file); safe to call more than once."""
        if self._writer is not None:
            self._writer.release()
            self._writer = None
        self._closed = True
