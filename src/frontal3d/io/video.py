"""Frame sources: a video file, a folder of images, a KITTI image sequence.

Each reader is an iterable of :class:`Frame` (index, time in s, BGR image) that can be iterated more
than once. A frame that cannot be decoded in the middle of a source is skipped with one logged
warning per reader (``n_skipped`` counts them); the indices and times of the other frames are those
they would have had anyway. A missing or empty source raises :class:`~frontal3d.errors.InputDataError`
when the reader is created.

FFmpeg's own log lines (``moov atom not found``, ``error while decoding MB ...``) are silenced when
this module is imported, by ``OPENCV_FFMPEG_LOGLEVEL=-8`` unless that variable is already set: the
readers report undecodable input themselves (one error, or one warning per reader), and a corrupt
frame must not print a line per frame. Set the variable (e.g. ``24``, warnings) to see them.
"""

from __future__ import annotations

import logging
import math
import os
import re
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

# before the first VideoCapture/VideoWriter: OpenCV reads it when it initialises FFmpeg
os.environ.setdefault("OPENCV_FFMPEG_LOGLEVEL", "-8")  # AV_LOG_QUIET

import cv2  # noqa: E402
import numpy as np
from numpy.typing import ArrayLike, NDArray

from frontal3d.errors import InputDataError
from frontal3d.io.frame_times import match_stamps, read_stamp_file, stamps_from_names
from frontal3d.validation import opencv_path

__all__ = [
    "IMAGE_SUFFIXES",
    "Frame",
    "FrameSource",
    "ImageFolderReader",
    "KittiSequenceReader",
    "VideoFileReader",
    "open_frames",
    "read_timestamps_file",
]

log = logging.getLogger(__name__)

#: File suffixes (lower case) an image folder may hold.
IMAGE_SUFFIXES: tuple[str, ...] = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".ppm", ".pgm")


@dataclass(frozen=True, eq=False)
class Frame:
    """One image of a sequence.

    Attributes
    ----------
    index : int
        Position of the frame in its source (0-based; skipped frames keep their number).
    t_s : float
        Time of the frame, s, from the start of the source.
    image_bgr : numpy.ndarray of uint8, shape (H, W, 3)
        The image, BGR.
    """

    index: int
    t_s: float
    image_bgr: NDArray[np.uint8]


class FrameSource(Protocol):
    """An iterable of frames that knows (when it can) how many it holds and at what rate."""

    @property
    def n_frames(self) -> int | None:
        """Number of frames, or None when unknown."""
        ...

    @property
    def fps(self) -> float | None:
        """Nominal frame rate, Hz, or None when unknown."""
        ...

    def __iter__(self) -> Iterator[Frame]:
        """Yield the frames in order."""
        ...


def _natural_key(path: Path) -> list[object]:
    return [int(t) if t.isdigit() else t.lower() for t in re.split(r"(\d+)", path.name)]


def _to_bgr(img: NDArray) -> NDArray[np.uint8]:
    if img.dtype != np.uint8:
        img = cv2.convertScaleAbs(img, alpha=255.0 / max(float(img.max()), 1.0))
    if img.ndim == 2:
        return cv2.cvtColor(img, cv2.COLOR_GRAY2BGR)
    if img.shape[2] == 4:
        return cv2.cvtColor(img, cv2.COLOR_BGRA2BGR)
    return img


def read_timestamps_file(path: str | Path) -> NDArray[np.float64]:
    """Read frame times in file order.

    One stamp per line (seconds, KITTI ``YYYY-MM-DD HH:MM:SS.f``, epoch ms/µs/ns integers) or the
    two-column forms of :mod:`frontal3d.io.frame_times`.

    Returns
    -------
    numpy.ndarray, shape (N,)
        Seconds since the first line.
    """
    table = read_stamp_file(path)
    t = np.asarray([(s - table.stamps_ns[0]) / 1e9 for s in table.stamps_ns], dtype=np.float64)
    if not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise InputDataError(f"{table.path}: timestamps must be finite and strictly increasing")
    return t


def _check_times(times_s: ArrayLike, n: int, where: str) -> NDArray[np.float64]:
    t = np.asarray(times_s, dtype=np.float64).reshape(-1)
    if t.shape[0] != n:
        raise InputDataError(f"{where}: {t.shape[0]} timestamps for {n} images")
    if not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise InputDataError(f"{where}: timestamps must be finite and strictly increasing")
    return t


class _ImageListReader:
    """Frames from a list of image files with known times (shared by folder and KITTI readers)."""

    def __init__(
        self, paths: Sequence[Path], times_s: NDArray[np.float64], fps: float | None, max_frames: int | None
    ) -> None:
        if max_frames is not None:
            if max_frames < 1:
                raise InputDataError(f"max_frames: expected >= 1, got {max_frames!r}")
            paths, times_s = paths[:max_frames], times_s[:max_frames]
        self.paths = tuple(paths)
        self.times_s = times_s
        self._fps = fps
        self.n_skipped = 0

    @property
    def n_frames(self) -> int:
        """Number of image files (including any that turn out unreadable)."""
        return len(self.paths)

    @property
    def fps(self) -> float | None:
        """Nominal frame rate, Hz."""
        return self._fps

    def __iter__(self) -> Iterator[Frame]:
        self.n_skipped = 0
        size: tuple[int, int] | None = None
        for i, (p, t) in enumerate(zip(self.paths, self.times_s, strict=True)):
            img = cv2.imread(opencv_path(p, what="image"), cv2.IMREAD_UNCHANGED)
            if img is None or img.size == 0:
                self.n_skipped += 1
                if self.n_skipped == 1:
                    log.warning("frame %d (%s) cannot be decoded: skipped (further ones silently)", i, p)
                continue
            hw = (int(img.shape[1]), int(img.shape[0]))
            if size is None:
                size = hw
            elif hw != size:  # the optical flow and the camera model need one image size
                raise InputDataError(
                    f"{p}: frame {i} is {hw[0]}x{hw[1]} px but the frames before it are {size[0]}x{size[1]} "
                    "px; every image of a source must have one size (resize them, or split the folder)"
                )
            yield Frame(index=i, t_s=float(t), image_bgr=_to_bgr(img))


class ImageFolderReader(_ImageListReader):
    """Frames from the images of one folder, in natural sort order (``img2`` before ``img10``).

    Parameters
    ----------
    folder : path
        Folder holding the images (suffixes :data:`IMAGE_SUFFIXES`).
    fps : float, optional
        Frame rate, Hz: frame ``i`` is at ``i / fps``.
    timestamps : path or array_like, optional
        Per-image times instead of ``fps``: a stamp file (any form of :mod:`frontal3d.io.frame_times`:
        one stamp per line, ``index time`` lines -- more stamps than images are matched by the
        index the image names end with --, ``time name`` lines) or an array (s).
        Without ``fps`` and ``timestamps``: ``timestamps.txt`` or ``times.txt`` in the folder or
        its parent (KITTI raw and odometry layouts) when present, else stamps in the image names
        (``1513274400.123456.png``).
    max_frames : int, optional
        Read only the first ``max_frames`` images.

    Attributes
    ----------
    timing : str
        Which timing was used (for run summaries), e.g. ``"timestamps.txt (KITTI date-time lines,
        154 stamps, in order)"``.

    Raises
    ------
    InputDataError
        When the folder is missing or has no images, or no timing is available.
    """

    def __init__(
        self,
        folder: str | Path,
        *,
        fps: float | None = None,
        timestamps: str | Path | ArrayLike | None = None,
        max_frames: int | None = None,
    ) -> None:
        root = Path(folder)
        if not root.is_dir():
            raise InputDataError(f"image folder not found: {str(root)!r}")
        files = (p for p in root.iterdir() if p.is_file() and p.suffix.lower() in IMAGE_SUFFIXES)
        paths = sorted(files, key=_natural_key)
        if not paths:
            raise InputDataError(f"no images ({', '.join(IMAGE_SUFFIXES)}) in {str(root)!r}")
        if fps is not None and not (math.isfinite(fps) and fps > 0):
            raise InputDataError(f"fps: expected a positive frame rate, got {fps!r}")
        names = ("timestamps.txt", "times.txt")
        if timestamps is None and fps is None:
            timestamps = next((d / n for n in names for d in (root, root.parent) if (d / n).is_file()), None)
        if timestamps is not None:
            if isinstance(timestamps, str | Path):
                times, timing = match_stamps(paths, read_stamp_file(timestamps))
            else:
                times, timing = _check_times(timestamps, len(paths), str(root)), "times given"
            nominal = fps or (1.0 / float(np.median(np.diff(times))) if len(times) > 1 else None)
        elif fps is not None:
            times, nominal = np.arange(len(paths), dtype=np.float64) / fps, float(fps)
            timing = f"{fps:g} fps (frame k at k / fps)"
        elif (named := stamps_from_names(paths)) is not None:
            times, timing = named
            nominal = 1.0 / float(np.median(np.diff(times))) if len(times) > 1 else None
        else:
            raise InputDataError(
                f"{root}: frame times unknown: give fps= (--fps), a stamp file (--timestamps FILE: one time "
                "per line, KITTI timestamps.txt, 'index time' or 'time name' lines), a timestamps.txt or "
                "times.txt beside the images, or images named by their stamps (1513274400.123456.png)"
            )
        self.timing = timing
        super().__init__(paths, times, nominal, max_frames)


class KittiSequenceReader(_ImageListReader):
    """Frames of a KITTI tracking sequence folder with their recorded timestamps.

    Parameters
    ----------
    seq_dir : path
        The sequence folder (:meth:`frontal3d.io.kitti.KittiSequence.open`).
    camera : int, default 3
        Camera index (``image_0{camera}``).
    fps : float, optional
        Frame rate to assume when the sequence has no timestamps file.
    max_frames : int, optional
        Read only the first ``max_frames`` frames.
    """

    def __init__(
        self, seq_dir: str | Path, *, camera: int = 3, fps: float | None = None, max_frames: int | None = None
    ) -> None:
        from frontal3d.io.kitti import KittiSequence

        self.sequence = KittiSequence.open(seq_dir, camera, nominal_fps=fps)
        t = np.asarray(self.sequence.timestamps_s, dtype=np.float64)
        nominal = 1.0 / float(np.median(np.diff(t))) if t.shape[0] > 1 else fps
        super().__init__(list(self.sequence.image_paths), t, nominal, max_frames)
        ts = self.sequence.timestamps_path
        self.timing = f"KITTI {ts.name}" if ts is not None else f"KITTI, {fps:g} fps assumed"


class VideoFileReader:
    """Frames of a video file (``cv2.VideoCapture``).

    Times come from ``CAP_PROP_POS_MSEC`` when the container provides increasing values and from
    ``index / fps`` otherwise.

    Parameters
    ----------
    path : path
        The video.
    max_frames : int, optional
        Stop after this many frames (counting skipped ones).
    max_consecutive_failures : int, default 30
        Consecutive undecodable frames after which the stream is taken to have ended.

    Raises
    ------
    InputDataError
        When the file is missing, cannot be opened or has no decodable frame.
    """

    def __init__(
        self, path: str | Path, *, max_frames: int | None = None, max_consecutive_failures: int = 30
    ) -> None:
        self.path = Path(path)
        if not self.path.is_file():
            raise InputDataError(f"video file not found: {str(self.path)!r}")
        if max_frames is not None and max_frames < 1:
            raise InputDataError(f"max_frames: expected >= 1, got {max_frames!r}")
        self.max_frames = max_frames
        self.max_consecutive_failures = int(max_consecutive_failures)
        cap = cv2.VideoCapture(opencv_path(self.path, what="video"))
        try:
            if not cap.isOpened():
                raise InputDataError(f"cannot open video {str(self.path)!r} (unknown format or codec)")
            ok, _ = cap.read()
            if not ok:
                raise InputDataError(f"video {str(self.path)!r} has no decodable frame")
            fps = float(cap.get(cv2.CAP_PROP_FPS))
            count = int(cap.get(cv2.CAP_PROP_FRAME_COUNT))
        finally:
            cap.release()
        self._fps = fps if math.isfinite(fps) and fps > 0 else None
        self._count = count if count > 0 else None
        self.n_skipped = 0
        self.timing = "the container's frame times"

    @property
    def n_frames(self) -> int | None:
        """Frame count reported by the container (None if unknown), capped by ``max_frames``."""
        if self._count is None:
            return self.max_frames
        return min(self._count, self.max_frames) if self.max_frames else self._count

    @property
    def fps(self) -> float | None:
        """Frame rate reported by the container, Hz."""
        return self._fps

    def _open(self) -> cv2.VideoCapture:
        return cv2.VideoCapture(opencv_path(self.path, what="video"))

    def __iter__(self) -> Iterator[Frame]:
        self.n_skipped = 0
        cap = self._open()
        period = 1.0 / self._fps if self._fps else 0.1
        index, pending, last_t = 0, 0, -math.inf
        try:
            while self.max_frames is None or index < self.max_frames:
                ok, img = cap.read()
                if not ok or img is None:
                    # the end of the stream, or an undecodable frame if more follow
                    pending += 1
                    if pending > self.max_consecutive_failures or (
                        self._count is not None and index >= self._count
                    ):
                        break
                    index += 1
                    continue
                if pending:
                    if self.n_skipped == 0:
                        log.warning("%s: frame %d cannot be decoded: skipped (further ones silently)",
                                    self.path, index - pending)  # fmt: skip
                    self.n_skipped += pending
                    pending = 0
                t_ms = float(cap.get(cv2.CAP_PROP_POS_MSEC))
                t = t_ms / 1000.0 if math.isfinite(t_ms) else -1.0
                if t <= last_t or (index > 0 and t <= 0.0):
                    t = index * period  # no usable container time
                last_t = t
                yield Frame(index=index, t_s=t, image_bgr=_to_bgr(img))
                index += 1
        finally:
            cap.release()


def open_frames(
    source: str | Path, *, fps: float | None = None, camera: int = 3, max_frames: int | None = None,
    timestamps: str | Path | None = None,
) -> FrameSource:
    """Open a video file, a KITTI sequence folder or an image folder.

    Parameters
    ----------
    source : path
        A video file; a folder with ``image_0{camera}/`` and ``calib/`` (KITTI); or a folder of images.
    fps : float, optional
        Frame rate for an image folder without timestamps (or a KITTI folder without them).
    camera : int, default 3
        KITTI camera.
    max_frames : int, optional
        Read at most this many frames.
    timestamps : path, optional
        Stamp file of an image folder (:class:`ImageFolderReader`).

    Returns
    -------
    FrameSource
        With a ``timing`` attribute saying which frame times it uses.
    """
    p = Path(source)
    if not p.exists():
        raise InputDataError(f"source not found: {str(p)!r}")
    kitti = (p / f"image_0{camera}").is_dir() and (p / "calib").is_dir()
    if timestamps is not None and (p.is_file() or kitti):
        raise InputDataError("--timestamps is for an image folder; a video or a KITTI folder has its own")
    if p.is_file():
        return VideoFileReader(p, max_frames=max_frames)
    if kitti:
        return KittiSequenceReader(p, camera=camera, fps=fps, max_frames=max_frames)
    return ImageFolderReader(p, fps=fps, timestamps=timestamps, max_frames=max_frames)
