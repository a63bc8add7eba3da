"""The frame sources of a run: a KITTI sequence folder, a video file or an image folder.

:func:`open_source` resolves a path into an :class:`OpenedSource`: its frames (the readers of
:mod:`frontal3d.io.video`), their times, the camera intrinsics and the camera file's mounting and
contact-row model (:meth:`OpenedSource.vertical_model`).
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Literal

import numpy as np
from numpy.typing import NDArray

from frontal3d.camera import DEFAULT_CAMERA_HEIGHT_M, CameraIntrinsics
from frontal3d.errors import CalibrationError, InputDataError
from frontal3d.io.video import Frame
from frontal3d.models.observation import GroundPlane, VerticalModel

if TYPE_CHECKING:
    from frontal3d.io.camera_file import CameraFile
    from frontal3d.io.kitti import KittiSequence

__all__ = ["SourceKind", "OpenedSource", "open_source", "is_kitti_sequence_dir", "describe_vertical"]

SourceKind = Literal["kitti", "video", "images"]


@dataclass(frozen=True, eq=False)
class OpenedSource:
    """A frame source resolved for a run: frames, their times, the camera.

    Frames are read by the readers of :mod:`frontal3d.io.video` (undecodable frames are skipped
    with a warning and keep their index and time).

    Attributes
    ----------
    kind : {"kitti", "video", "images"}
    path : pathlib.Path
    intrinsics : CameraIntrinsics
        Of the frames as decoded (px).
    t_s : numpy.ndarray, shape (n_frames,)
        Nominal frame times (s): KITTI or folder timestamps, else ``k / fps``.
    dt_s : float
        Nominal frame interval (s): the median of the time steps.
    camera_height_m, pitch_rad : float or None
        From the camera file (``--calib``), when it gives them.
    kitti : KittiSequence or None
        The sequence, for a KITTI source.
    camera : int or None
        KITTI camera.
    fps : float or None
        Frame rate imposed on the frames (``--fps``): a video's frame ``k`` is then at ``k / fps``
        instead of the container's time; an image folder's rate.
    camera_file : frontal3d.io.camera_file.CameraFile or None
        The ``--calib`` file (a ``frontal3d calibrate`` calibration or plain intrinsics).
    """

    kind: SourceKind
    path: Path
    intrinsics: CameraIntrinsics
    t_s: NDArray[np.float64]
    dt_s: float
    camera_height_m: float | None = None
    pitch_rad: float | None = None
    kitti: KittiSequence | None = None
    camera: int | None = None
    fps: float | None = None
    camera_file: CameraFile | None = None

    def vertical_model(
        self,
        kind: Literal["ground_plane", "fitted"] = "ground_plane",
        *,
        camera_height_m: float | None = None,
    ) -> VerticalModel:
        """The contact-row model of a run on this source.

        Parameters
        ----------
        kind : {"ground_plane", "fitted"}, default "ground_plane"
            The pinhole ground plane -- with the camera file's pitch when it gives one, level
            otherwise -- or the double exponential fitted by ``frontal3d calibrate`` (needs such a
            file).
        camera_height_m : float, optional, keyword-only
            Overrides the file's camera height (default: the file's, else
            :data:`~frontal3d.camera.DEFAULT_CAMERA_HEIGHT_M`). With a
            ``frontal3d calibrate`` file it must agree with the height the pitch was fitted for.

        Raises
        ------
        CalibrationError
            ``"fitted"`` without a fitted model; a camera height that disagrees with a calibration.
        """
        cam = self.camera_file
        if camera_height_m is not None and not (math.isfinite(camera_height_m) and camera_height_m > 0):
            raise InputDataError(f"camera_height_m: expected a positive height in m, got {camera_height_m!r}")
        if (cam is not None and cam.kind == "calibration" and camera_height_m is not None
                and abs(camera_height_m - float(cam.camera_height_m or 0.0)) > 1e-9):  # fmt: skip
            raise CalibrationError(
                f"--camera-height {camera_height_m} m disagrees with the calibration's "
                f"{cam.camera_height_m} m ({cam.path}): its pitch was fitted for that height; leave "
                "--camera-height out, or calibrate again with it"
            )
        height = camera_height_m if camera_height_m is not None else (
            self.camera_height_m or DEFAULT_CAMERA_HEIGHT_M)
        if kind not in ("ground_plane", "fitted"):
            raise InputDataError(f"vertical: expected 'ground_plane' or 'fitted', got {kind!r}")
        if cam is None:
            if kind == "fitted":
                raise CalibrationError(
                    "--vertical fitted needs --calib FILE written by `frontal3d calibrate`"
                )
            return GroundPlane(fy_px=self.intrinsics.fy, cy_px=self.intrinsics.cy, camera_height_m=height,
                               pitch_rad=self.pitch_rad or 0.0)  # fmt: skip
        return cam.vertical_model(kind, intrinsics=self.intrinsics, camera_height_m=height)

    @property
    def n_frames(self) -> int:
        """Frames the source announces (a video may end earlier than its container says)."""
        return int(self.t_s.size)

    def frames(self, *, max_frames: int | None = None) -> Iterator[Frame]:
        """A fresh iterator over the decoded frames (:class:`frontal3d.io.video.Frame`, BGR)."""
        from frontal3d.io.video import ImageFolderReader, KittiSequenceReader, VideoFileReader

        if self.kind == "kitti":
            return iter(KittiSequenceReader(self.path, camera=self.camera or 3, max_frames=max_frames))
        if self.kind == "images":
            return iter(ImageFolderReader(self.path, fps=self.fps, max_frames=max_frames))
        reader = VideoFileReader(self.path, max_frames=max_frames)
        if self.fps is None:
            return iter(reader)
        rate = self.fps
        return (Frame(index=f.index, t_s=f.index / rate, image_bgr=f.image_bgr) for f in reader)


def describe_vertical(model: VerticalModel) -> str:
    """One line naming a contact-row model and its parameters (for run summaries)."""
    from frontal3d.models.observation import DoubleExponential

    if isinstance(model, GroundPlane):
        return (f"ground plane, H {model.camera_height_m:g} m, pitch {math.degrees(model.pitch_rad):+.3f}° "
                f"(horizon row {float(model.horizon_row_px):.2f} px)")  # fmt: skip
    if isinstance(model, DoubleExponential):
        return (f"double exponential a1={model.a1:.4g} b1={model.b1:.4g} a2={model.a2:.4g} "
                f"b2={model.b2:.4g} c0={model.c0:.4g}")  # fmt: skip
    return type(model).__name__


def is_kitti_sequence_dir(path: str | Path) -> bool:
    """Whether ``path`` looks like a KITTI tracking sequence folder (``calib/`` and ``image_0C/``)."""
    p = Path(path)
    return p.is_dir() and (p / "calib").is_dir() and any((p / f"image_0{c}").is_dir() for c in range(4))


def open_source(
    path: str | Path,
    *,
    calib: str | Path | None = None,
    fps: float | None = None,
    camera: int | None = None,
) -> OpenedSource:
    """Resolve a ``frontal3d run`` source: a KITTI sequence folder, a video file or an image folder.

    Parameters
    ----------
    path : path
        KITTI sequence folder (intrinsics from its ``calib/``, times from its ``raw_*_meta``
        timestamps), a video file, or a folder of images (natural sort order).
    calib : path, optional, keyword-only
        Camera file (:func:`frontal3d.io.camera_file.load_camera_file`: a ``frontal3d calibrate``
        JSON or a plain intrinsics JSON); required for a video or an image folder. For a KITTI
        folder the intrinsics come from the sequence, and the file -- which must be for the same
        intrinsics -- gives the camera height, pitch and fitted contact-row model.
    fps : float, optional, keyword-only
        Frame rate of a video (default the container's times) or an image folder (default the
        JSON's ``fps``, else a ``timestamps.txt`` beside the images).
    camera : int, optional, keyword-only
        KITTI camera 0..3; default the first of 3, 2, 0, 1 with images.

    Returns
    -------
    OpenedSource

    Raises
    ------
    InputDataError
        A missing source, an unreadable video, no frame timing for an image folder.
    CalibrationError
        No ``calib`` for a video or an image folder, a malformed one, an image size that does
        not match it, or (KITTI) a file for other intrinsics.
    """
    from frontal3d.io.camera_file import load_camera_file
    from frontal3d.io.video import ImageFolderReader, VideoFileReader

    p = Path(path)
    if not p.exists():
        raise InputDataError(f"source not found: {str(p)!r}")
    if fps is not None and not (math.isfinite(fps) and fps > 0):
        raise InputDataError(f"fps: expected a positive frame rate, got {fps!r}")
    if is_kitti_sequence_dir(p):
        from frontal3d.io.kitti import KittiSequence

        if camera is None:
            camera = next(c for c in (3, 2, 0, 1) if (p / f"image_0{c}").is_dir())
        seq = KittiSequence.open(p, camera=camera)
        t = np.asarray(seq.timestamps_s, dtype=np.float64)
        dt = float(np.median(np.diff(t))) if t.size > 1 else 0.1
        cam = None
        if calib is not None:
            cam = load_camera_file(calib)
            cam.check_intrinsics(seq.intrinsics)
        return OpenedSource("kitti", p, seq.intrinsics, t, dt, kitti=seq, camera=camera,
                            camera_height_m=None if cam is None else cam.camera_height_m,
                            pitch_rad=None if cam is None else cam.pitch_rad, camera_file=cam)  # fmt: skip
    kind: SourceKind = "images" if p.is_dir() else "video"
    if calib is None:
        raise CalibrationError(
            f"{str(p)!r} is a {'folder of images' if kind == 'images' else 'video'}, not a KITTI "
            "sequence: pass --calib FILE, a JSON with the intrinsics, e.g. "
            '{"fx": 721.5, "fy": 721.5, "cx": 609.6, "cy": 172.9}'
        )
    cam = load_camera_file(calib)
    rate: float | None
    if kind == "images":
        rate = fps if fps is not None else cam.fps
        images = ImageFolderReader(p, fps=rate)
        t = np.asarray(images.times_s, dtype=np.float64)
        first = next(iter(images), None)
    else:
        video = VideoFileReader(p)
        rate = fps
        nominal = fps if fps is not None else video.fps
        if nominal is None:
            raise InputDataError(f"{str(p)!r}: the video gives no frame rate; pass --fps")
        t = np.arange(video.n_frames or 0, dtype=np.float64) / nominal
        first = next(iter(video), None)
    if first is None:
        raise InputDataError(f"{str(p)!r}: no decodable frame")
    intr = cam.intrinsics(first.image_bgr.shape[1], first.image_bgr.shape[0])
    dt = float(np.median(np.diff(t))) if t.size > 1 else (1.0 / rate if rate else 0.1)
    return OpenedSource(kind, p, intr, t, dt, cam.camera_height_m, cam.pitch_rad, None, None, rate,
                        camera_file=cam)  # fmt: skip


