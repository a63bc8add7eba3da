"""One KITTI tracking sequence folder seen through one camera: :class:`KittiSequence`.

:class:`KittiSequence` reports everything in the pixels of the images it found (e.g. 621x187 =
full resolution halved). The on-disk layout :meth:`KittiSequence.open` understands (the one of
``../shared/data``)::

    SEQ/image_0C/*.png                       rectified images of camera C (or image_0C/data/*.png)
    SEQ/calib/SSSS.txt                       tracking-format calibration
    SEQ/label_02/SSSS.txt                    tracking labels (optional)
    SEQ/raw_*_meta/**/image_0C/timestamps.txt   KITTI raw timestamps (image_02 as a fallback)
    SEQ/raw_*_meta/**/image_0C/data/*.png       a full-resolution frame (optional: gives the scale)
    SEQ/ego_poses_orbslam3/CameraTrajectory.txt camera-0 poses (optional)
"""

from __future__ import annotations

import logging
import math
import re
import struct
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from frontal3d.camera import CameraIntrinsics
from frontal3d.errors import InputDataError
from frontal3d.io.kitti._checks import _check_camera, _check_file
from frontal3d.io.kitti.calib import FULL_RES_SIZE_PX, TrackingCalib, read_tracking_calib
from frontal3d.io.kitti.labels import VEHICLE_CLASSES, read_labels
from frontal3d.io.kitti.timestamps import read_timestamps
from frontal3d.io.kitti.truth import ground_truth
from frontal3d.validation import opencv_path

__all__ = ["KittiSequence"]

#: The package's logger (the name it had before ``io.kitti`` became a package).
log = logging.getLogger("frontal3d.io.kitti")


def _png_size(path: Path) -> tuple[int, int]:
    """``(width, height)`` from a PNG header, without decoding the image."""
    try:
        with path.open("rb") as fh:
            head = fh.read(24)
    except OSError as exc:
        raise InputDataError(f"{str(path)!r}: cannot read ({exc.strerror or exc})") from exc
    if len(head) < 24 or head[:8] != b"\x89PNG\r\n\x1a\n" or head[12:16] != b"IHDR":
        raise InputDataError(f"{str(path)!r}: not a PNG file")
    w, h = struct.unpack(">II", head[16:24])
    return int(w), int(h)


def _list_images(img_dir: Path) -> list[Path]:
    paths = sorted(img_dir.glob("*.png"))
    if not paths:
        paths = sorted((img_dir / "data").glob("*.png"))
    return paths


def _pick_one(candidates: Sequence[Path], what: str, where: Path) -> Path:
    if len(candidates) != 1:
        names = [str(c.relative_to(where)) for c in candidates]
        raise InputDataError(
            f"{where}: expected exactly one {what}, found {len(candidates)}: {names}; "
            f"pass sequence='SSSS' to choose"
        )
    return candidates[0]


@dataclass(frozen=True, eq=False)
class KittiSequence:
    """One KITTI tracking sequence seen through one camera, at the resolution found on disk.

    Build with :meth:`open`. All pixel quantities (``intrinsics``, :meth:`projection`,
    :func:`ground_truth`) refer to the images in ``image_paths`` (``scale`` times full resolution).

    Attributes
    ----------
    root : pathlib.Path
        The sequence folder.
    camera : int
        Camera index 0..3.
    image_paths : tuple of pathlib.Path
        One image per frame, sorted.
    timestamps_s : numpy.ndarray, shape (n_frames,)
        Frame times (s) since the first frame.
    calib : TrackingCalib
        Full-resolution calibration.
    labels : pandas.DataFrame or None
        Tracking labels (:func:`read_labels`), None when the sequence has none.
    intrinsics : CameraIntrinsics
        Intrinsics of ``camera`` at ``scale``, sized like the images.
    scale : float
        Image width / full-resolution width (0.5 for the 621x187 images).
    image_size : tuple of int
        ``(width, height)`` of the images (px).
    calib_path, label_path, timestamps_path, pose_path : pathlib.Path or None
        The files used; ``pose_path`` is the ORB-SLAM3 camera-0 trajectory if present.
    timestamps_source : str
        ``"file"`` or ``"nominal"`` (evenly spaced at ``nominal_fps``).
    """

    root: Path
    camera: int
    image_paths: tuple[Path, ...]
    timestamps_s: NDArray[np.float64]
    calib: TrackingCalib
    labels: pd.DataFrame | None
    intrinsics: CameraIntrinsics
    scale: float
    image_size: tuple[int, int]
    calib_path: Path
    label_path: Path | None = None
    timestamps_path: Path | None = None
    pose_path: Path | None = None
    timestamps_source: str = field(default="file")

    @classmethod
    def open(
        cls,
        seq_dir: str | Path,
        camera: int = 3,
        *,
        sequence: str | None = None,
        nominal_fps: float | None = None,
    ) -> KittiSequence:
        """Find images, calibration, labels, timestamps and poses of a sequence folder.

        Parameters
        ----------
        seq_dir : str or pathlib.Path
            E.g. ``../shared/data/kitti_tracking_0000``.
        camera : int, default 3
            Camera index 0..3 (images ``image_0{camera}``).
        sequence : str, optional, keyword-only
            Sequence id ``SSSS`` selecting ``calib/SSSS.txt`` and ``label_02/SSSS.txt`` when the
            folders hold several.
        nominal_fps : float, optional, keyword-only
            Frame rate to assume when no ``timestamps.txt`` is found; without it a missing file
            is an error.

        Returns
        -------
        KittiSequence

        Raises
        ------
        InputDataError
            Missing folder, images, calibration or timestamps; a frame count that differs between
            images and timestamps; images of different sizes or of an aspect ratio that does not
            match full resolution; no image with a PNG header (files without one are kept in
            ``image_paths``, with one warning, and skipped by the readers).
        CalibrationError
            A malformed calibration file.
        """
        root = Path(seq_dir)
        if not root.is_dir():
            raise InputDataError(f"KITTI sequence folder not found: {str(root)!r}")
        c = _check_camera(camera)

        img_dir = root / f"image_0{c}"
        image_paths = _list_images(img_dir)
        if not image_paths:
            raise InputDataError(f"no images: {str(img_dir)!r} has no *.png (nor data/*.png)")
        sizes: set[tuple[int, int]] = set()
        unreadable: list[Path] = []
        for pth in image_paths:
            try:
                sizes.add(_png_size(pth))
            except InputDataError:
                unreadable.append(pth)
        if not sizes:
            raise InputDataError(
                f"{img_dir}: no readable image: none of the {len(image_paths)} *.png files has a PNG "
                f"header (e.g. {unreadable[0].name!r})"
            )
        if unreadable:  # kept, so indices and timestamps stay aligned; the readers skip them
            log.warning("%s: %d image(s) are not PNG files (first %s); they are skipped when read",
                        img_dir, len(unreadable), unreadable[0].name)  # fmt: skip
        if len(sizes) != 1:
            raise InputDataError(f"{img_dir}: images of different sizes {sorted(sizes)}")
        (w, h) = sizes.pop()

        calib_dir = root / "calib"
        if sequence is not None:
            calib_path = _check_file(calib_dir / f"{sequence}.txt", "calibration")
        else:
            cands = sorted(q for q in calib_dir.glob("*.txt") if re.fullmatch(r"\d+", q.stem))
            if not cands:
                raise InputDataError(
                    f"no tracking calibration: {str(calib_dir)!r} has no SSSS.txt file"
                )
            calib_path = _pick_one(cands, "calibration calib/SSSS.txt", root)

        full_frames = sorted(root.glob(f"raw_*_meta/**/image_0{c}/data/*.png"))
        full_size = _png_size(full_frames[0]) if full_frames else FULL_RES_SIZE_PX
        calib = read_tracking_calib(calib_path, image_size_px=full_size)
        scale = w / full_size[0]
        if abs(h - full_size[1] * scale) > 1.0:
            raise InputDataError(
                f"{img_dir}: image size {w}x{h} is not full resolution {full_size[0]}x"
                f"{full_size[1]} scaled by {scale:.4f} (expected height "
                f"{full_size[1] * scale:.1f} px)"
            )
        intr = calib.intrinsics(c).scaled(scale, image_size_px=(w, h))

        label_path: Path | None = calib_dir.parent / "label_02" / f"{calib_path.stem}.txt"
        if sequence is None and not label_path.is_file():
            cands = sorted((root / "label_02").glob("*.txt"))
            label_path = cands[0] if len(cands) == 1 else None
        labels = read_labels(label_path) if label_path is not None and label_path.is_file() \
            else None
        if labels is None:
            label_path = None

        ts_path: Path | None = None
        for cam_dir in dict.fromkeys((f"image_0{c}", "image_02")):
            found = sorted(root.glob(f"raw_*_meta/**/{cam_dir}/timestamps.txt"))
            if found:
                ts_path = found[0]
                break
        n = len(image_paths)
        if ts_path is not None:
            t_s = read_timestamps(ts_path)
            source = "file"
            if t_s.shape[0] != n:
                raise InputDataError(
                    f"{ts_path}: {t_s.shape[0]} timestamps for {n} images in {img_dir}"
                )
        elif nominal_fps is not None:
            if not (math.isfinite(nominal_fps) and nominal_fps > 0):
                raise InputDataError(f"nominal_fps: expected > 0, got {nominal_fps!r}")
            t_s = np.arange(n, dtype=np.float64) / float(nominal_fps)
            source = "nominal"
        else:
            raise InputDataError(
                f"no timestamps: nothing matches {root}/raw_*_meta/**/image_0{c}/timestamps.txt "
                "(nor image_02); pass nominal_fps= to assume even spacing"
            )
        t_s.setflags(write=False)

        pose_path = root / "ego_poses_orbslam3" / "CameraTrajectory.txt"
        return cls(
            root=root,
            camera=c,
            image_paths=tuple(image_paths),
            timestamps_s=t_s,
            calib=calib,
            labels=labels,
            intrinsics=intr,
            scale=scale,
            image_size=(w, h),
            calib_path=calib_path,
            label_path=label_path,
            timestamps_path=ts_path,
            pose_path=pose_path if pose_path.is_file() else None,
            timestamps_source=source,
        )

    @property
    def n_frames(self) -> int:
        """Number of frames (images)."""
        return len(self.image_paths)

    def projection(self) -> NDArray[np.float64]:
        """``P_camera`` at this sequence's image scale, shape (3, 4): ``rect0`` (m) -> px."""
        return self.calib.projection(self.camera, self.scale)

    def image(self, frame: int) -> NDArray[np.uint8]:
        """Load frame ``frame`` as an ``(H, W, 3)`` BGR uint8 array (OpenCV order)."""
        if not 0 <= frame < self.n_frames:
            raise InputDataError(f"frame: expected 0..{self.n_frames - 1}, got {frame!r}")
        import cv2

        img = cv2.imread(opencv_path(self.image_paths[frame], what="image"), cv2.IMREAD_COLOR)
        if img is None:
            raise InputDataError(f"cannot decode image {str(self.image_paths[frame])!r}")
        return img

    def gt_objects(
        self, frame: int, *, classes: Iterable[str] | None = VEHICLE_CLASSES
    ) -> pd.DataFrame:
        """Ground truth of one frame; see :func:`ground_truth`."""
        if not 0 <= frame < self.n_frames:
            raise InputDataError(f"frame: expected 0..{self.n_frames - 1}, got {frame!r}")
        return ground_truth(self, classes=classes, frames=(frame,))
