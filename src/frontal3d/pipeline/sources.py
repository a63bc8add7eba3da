"""The frame sources of a run: a KITTI sequence folder, a video file or an image folder.

:func:`open_source` resolves a path into an :class:`OpenedSource`: its frames (the readers of
:mod:`frontal3d.io.video`), their times, the camera intrinsics (with their lens distortion) and
the mounting -- camera height and pitch, from the options, else the camera file, else the
defaults -- and contact-row model (:meth:`OpenedSource.vertical_model`). It says where each came
from (``*_source`` attributes, ``timing``): the run summary and ``run.json`` print them
(:mod:`frontal3d.pipeline.runinfo`).
"""

from __future__ import annotations

import logging
import math
import re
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

log = logging.getLogger(__name__)

SourceKind = Literal["kitti", "video", "images"]
#: Largest |pitch| (rad) a run takes: the range of GroundPlane (and of the calibration files).
_MAX_PITCH_RAD = 0.5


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
        The mounting the run uses: the options' (``open_source(camera_height_m=, pitch_rad=)``),
        else the camera file's, else None (then :data:`~frontal3d.camera.DEFAULT_CAMERA_HEIGHT_M`
        and level).
    kitti : KittiSequence or None
        The sequence, for a KITTI source.
    camera : int or None
        KITTI camera.
    fps : float or None
        Frame rate imposed on the frames (``--fps``): a video's frame ``k`` is then at ``k / fps``
        instead of the container's time; an image folder's rate.
    camera_file : frontal3d.io.camera_file.CameraFile or None
        The ``--calib`` file (any format of :func:`~frontal3d.io.camera_file.load_camera_file`) or
        the command-line values.
    intrinsics_source, camera_height_source, pitch_source : str
        Where the intrinsics, the camera height and the pitch come from (``"default"`` for the
        defaults), for run summaries.
    timing : str
        Which frame times were used (a stamp file, ``--fps``, the container's...).
    timestamps : pathlib.Path or None
        The stamp file of an image folder (``--timestamps``), when given.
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
    intrinsics_source: str = ""
    camera_height_source: str = "default"
    pitch_source: str = "default"
    timing: str = ""
    timestamps: Path | None = None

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
            The pinhole ground plane -- with :attr:`pitch_rad` (the option's or the camera file's),
            level without one -- or the double exponential fitted by ``frontal3d calibrate``
            (needs such a file).
        camera_height_m : float, optional, keyword-only
            Overrides :attr:`camera_height_m` (default: it, else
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
        if kind == "fitted":
            if cam is None:
                raise CalibrationError(
                    "--vertical fitted needs --calib FILE written by `frontal3d calibrate`"
                )
            return cam.vertical_model(kind, intrinsics=self.intrinsics, camera_height_m=height)
        return GroundPlane(fy_px=self.intrinsics.fy, cy_px=self.intrinsics.cy, camera_height_m=height,
                           pitch_rad=self.pitch_rad or 0.0)  # fmt: skip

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
            return iter(ImageFolderReader(self.path, fps=self.fps, timestamps=self.timestamps,
                                          max_frames=max_frames))  # fmt: skip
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


def _camera_from_folder(p: Path) -> int | None:
    """The KITTI camera an image folder's name says (``image_03`` or ``image_03/data``), or None."""
    for name in (p.name, p.parent.name if p.name == "data" else ""):
        m = re.fullmatch(r"image_0([0-3])", name)
        if m:
            return int(m.group(1))
    return None


def _mounting(
    cam: CameraFile | None, camera_height_m: float | None, pitch_rad: float | None
) -> tuple[float | None, str, float | None, str]:
    """The camera height and pitch of a run and where they come from: the options, the file, the defaults."""
    if camera_height_m is not None and not (math.isfinite(camera_height_m) and camera_height_m > 0):
        raise InputDataError(f"--camera-height-m: expected a positive height in m, got {camera_height_m!r}")
    if pitch_rad is not None and not (math.isfinite(pitch_rad) and abs(pitch_rad) < _MAX_PITCH_RAD):
        raise InputDataError(
            f"--pitch-deg: expected |pitch| < {math.degrees(_MAX_PITCH_RAD):.1f} deg (positive looking "
            f"down), got {math.degrees(pitch_rad) if math.isfinite(pitch_rad) else pitch_rad!r} deg"
        )
    name = "" if cam is None or cam.path is None else cam.path.name
    calibrated = cam is not None and cam.kind == "calibration"
    h_file = None if cam is None else cam.camera_height_m
    p_file = None if cam is None else cam.pitch_rad
    checks = (("--camera-height-m", camera_height_m, h_file, "m", 1.0),
              ("--pitch-deg", pitch_rad, p_file, "deg", 180 / math.pi))  # fmt: skip
    for flag, given, theirs, unit, k in checks:
        if calibrated and given is not None and theirs is not None and abs(given - theirs) > 1e-9:
            raise CalibrationError(
                f"{flag} {given * k:g} {unit} disagrees with the calibration's {theirs * k:g} {unit} "
                f"({name}): its pitch was fitted for its height; leave {flag} out, or calibrate again"
            )
    height, h_src = ((camera_height_m, "--camera-height-m") if camera_height_m is not None else
                     (h_file, name) if h_file is not None else (None, "default"))  # fmt: skip
    pitch, p_src = ((pitch_rad, "--pitch-deg") if pitch_rad is not None else
                    (p_file, name) if p_file is not None else (None, "default"))  # fmt: skip
    return height, h_src, pitch, p_src


def open_source(
    path: str | Path,
    *,
    calib: str | Path | CameraFile | None = None,
    fps: float | None = None,
    camera: int | None = None,
    camera_height_m: float | None = None,
    pitch_rad: float | None = None,
    timestamps: str | Path | None = None,
) -> OpenedSource:
    """Resolve a ``frontal3d run`` source: a KITTI sequence folder, a video file or an image folder.

    Parameters
    ----------
    path : path
        KITTI sequence folder (intrinsics from its ``calib/``, times from its ``raw_*_meta``
        timestamps), a video file, or a folder of images (natural sort order).
    calib : path or CameraFile, optional, keyword-only
        Camera file (:func:`frontal3d.io.camera_file.load_camera_file`: the ``frontal3d calibrate``
        JSON, a plain intrinsics JSON, a KITTI calib, an OpenCV/ROS YAML...) or a
        :class:`~frontal3d.io.camera_file.CameraFile` (e.g.
        :func:`~frontal3d.io.camera_file.camera_from_values`); required for a video or an image
        folder, whose frames it is fitted to (:meth:`~frontal3d.io.camera_file.CameraFile.resolve`,
        warnings logged). For a KITTI folder the intrinsics come from the sequence, and the file --
        which must be for the same intrinsics -- gives the camera height, pitch and fitted
        contact-row model.
    fps : float, optional, keyword-only
        Frame rate of a video (default the container's times) or an image folder (default the
        JSON's ``fps``, else the stamps of :class:`~frontal3d.io.video.ImageFolderReader`).
    camera : int, optional, keyword-only
        KITTI camera 0..3: of a KITTI folder (default the first of 3, 2, 0, 1 with images), or of a
        KITTI calib file for images or a video (default the camera an ``image_0N`` folder's name
        says). Refused with a camera file of one camera.
    camera_height_m : float, optional, keyword-only
        Height of the camera above the road (m), overriding the camera file's.
    pitch_rad : float, optional, keyword-only
        Camera pitch (rad, positive looking down), overriding the camera file's.
    timestamps : path, optional, keyword-only
        Stamp file of an image folder (:mod:`frontal3d.io.frame_times`).

    Returns
    -------
    OpenedSource

    Raises
    ------
    InputDataError
        A missing source, an unreadable video, no frame timing for an image folder, options that
        do not apply to the source.
    CalibrationError
        No ``calib`` for a video or an image folder, a malformed one, an image size that does
        not match it, implausible intrinsics, (KITTI) a file for other intrinsics, a height or
        pitch that contradicts a calibration.
    """
    from frontal3d.io.camera_file import CameraFile as _CameraFile
    from frontal3d.io.camera_file import load_camera_file, sniff_camera_file
    from frontal3d.io.video import ImageFolderReader, VideoFileReader

    p = Path(path)
    if not p.exists():
        raise InputDataError(f"source not found: {str(p)!r}")
    if fps is not None and not (math.isfinite(fps) and fps > 0):
        raise InputDataError(f"fps: expected a positive frame rate, got {fps!r}")
    ts = None if timestamps is None else Path(timestamps)
    kitti_calib = (calib is not None and not isinstance(calib, _CameraFile)
                   and sniff_camera_file(calib) == "kitti")  # fmt: skip
    if is_kitti_sequence_dir(p):
        from frontal3d.io.kitti import KittiSequence

        if ts is not None:
            raise InputDataError("--timestamps is for an image folder; a KITTI folder has its own")
        if camera is None:
            camera = next(c for c in (3, 2, 0, 1) if (p / f"image_0{c}").is_dir())
        seq = KittiSequence.open(p, camera=camera)
        t = np.asarray(seq.timestamps_s, dtype=np.float64)
        dt = float(np.median(np.diff(t))) if t.size > 1 else 0.1
        cam = None
        if isinstance(calib, _CameraFile) and calib.kind == "values":
            raise InputDataError(f"{calib.description}: a KITTI folder's intrinsics come from its calib/; "
                                 "give them for a video or an image folder")
        if calib is not None:
            cam = calib if isinstance(calib, _CameraFile) else load_camera_file(
                calib, camera=camera if kitti_calib else None)  # fmt: skip
            cam.check_intrinsics(seq.intrinsics)
        height, h_src, pitch, p_src = _mounting(cam, camera_height_m, pitch_rad)
        scale = "" if seq.scale == 1.0 else f", scaled {seq.scale:.4g}"
        timing = (f"KITTI {seq.timestamps_path}" if seq.timestamps_path is not None else
                  f"KITTI, {seq.timestamps_source}")  # fmt: skip
        return OpenedSource("kitti", p, seq.intrinsics, t, dt, kitti=seq, camera=camera,
                            camera_height_m=height, pitch_rad=pitch, camera_file=cam,
                            intrinsics_source=f"KITTI sequence {seq.calib_path.name}, P{camera}{scale}",
                            camera_height_source=h_src, pitch_source=p_src, timing=timing)  # fmt: skip
    kind: SourceKind = "images" if p.is_dir() else "video"
    if calib is None:
        raise CalibrationError(
            f"{str(p)!r} is a {'folder of images' if kind == 'images' else 'video'}, not a KITTI "
            "sequence: give its camera: --calib FILE (a JSON with the intrinsics of these frames, e.g. "
            '{"fx": 721.5, "fy": 721.5, "cx": 609.6, "cy": 172.9, "width_px": 1242, "height_px": 375} '
            "for full-size KITTI frames; a KITTI calib with --camera N; an OpenCV or ROS YAML), "
            "--fx/--fy/--cx/--cy, or --hfov-deg for a phone video (docs/camera_files.md)"
        )
    if kitti_calib and camera is None:
        camera = _camera_from_folder(p)
        if camera is not None:
            log.info("%s: KITTI camera %d, from the folder name", p, camera)
    elif kitti_calib and _camera_from_folder(p) not in (None, camera):
        log.warning("%s: --camera %d, but the folder name says camera %d", p, camera, _camera_from_folder(p))
    if isinstance(calib, _CameraFile):
        if camera is not None:
            raise InputDataError(f"--camera {camera} selects a camera of a KITTI calib or folder, not of "
                                 f"{calib.description or calib.where}")
        cam = calib
    else:
        cam = load_camera_file(calib, camera=camera)
    rate: float | None
    if kind == "images":
        if fps is not None and ts is not None:
            raise InputDataError("give --fps or --timestamps, not both")
        rate = fps if fps is not None else (cam.fps if ts is None else None)
        images = ImageFolderReader(p, fps=rate, timestamps=ts)
        t = np.asarray(images.times_s, dtype=np.float64)
        timing = images.timing + (f", from {cam.where}" if rate is not None and fps is None else "")
        first = next(iter(images), None)
    else:
        if ts is not None:
            raise InputDataError("--timestamps is for an image folder; a video has its own times (or --fps)")
        video = VideoFileReader(p)
        rate = fps
        nominal = fps if fps is not None else video.fps
        if nominal is None:
            raise InputDataError(f"{str(p)!r}: the video gives no frame rate; pass --fps")
        t = np.arange(video.n_frames or 0, dtype=np.float64) / nominal
        timing = (f"--fps {fps:g} (frame k at k / fps)" if fps is not None else
                  f"the container's frame times ({nominal:g} fps nominal)")  # fmt: skip
        first = next(iter(video), None)
    if first is None:
        raise InputDataError(f"{str(p)!r}: no decodable frame")
    resolved = cam.resolve(first.image_bgr.shape[1], first.image_bgr.shape[0])
    for note in resolved.notes:
        log.warning("%s", note)
    dt = float(np.median(np.diff(t))) if t.size > 1 else (1.0 / rate if rate else 0.1)
    height, h_src, pitch, p_src = _mounting(cam, camera_height_m, pitch_rad)
    return OpenedSource(kind, p, resolved.intrinsics, t, dt, camera_height_m=height, pitch_rad=pitch,
                        camera=camera, fps=rate, camera_file=cam, intrinsics_source=resolved.description,
                        camera_height_source=h_src, pitch_source=p_src, timing=timing,
                        timestamps=ts)  # fmt: skip
