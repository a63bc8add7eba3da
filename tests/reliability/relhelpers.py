"""Small builders shared by the reliability tests: synthetic KITTI folders, image folders, videos,
camera files and an observation source for run_pipeline."""

from __future__ import annotations

import json
from collections.abc import Iterator, Sequence
from pathlib import Path

import cv2
import numpy as np

from frontal3d.camera import CameraIntrinsics
from frontal3d.pipeline import ObservationBatch
from frontal3d.pipeline.annotate import AnnotatedVideoWriter

#: Half-resolution KITTI frames (px) and their intrinsics.
W, H = 621, 187
INTR = CameraIntrinsics(fx=360.77, fy=360.77, cx=304.78, cy=86.43, width_px=W, height_px=H)
CAMERA_JSON = {"fx": INTR.fx, "fy": INTR.fy, "cx": INTR.cx, "cy": INTR.cy, "fps": 10.0}

_P = "7.215377e+02 0 6.095593e+02 {tx} 0 7.215377e+02 1.72854e+02 0 0 0 1 0"
_CALIB = "\n".join([
    "P0: " + _P.format(tx=0), "P1: " + _P.format(tx=-387.57), "P2: " + _P.format(tx=44.857),
    "P3: " + _P.format(tx=-339.52), "R0_rect: 1 0 0 0 1 0 0 0 1",
    "Tr_velo_to_cam: 0 -1 0 0 0 0 -1 -0.08 1 0 0 -0.27", "Tr_imu_to_velo: 1 0 0 -0.81 0 1 0 0.32 0 0 1 -0.80",
]) + "\n"  # fmt: skip


def frame_image(k: int, *, w: int = W, h: int = H) -> np.ndarray:
    """A textured BGR frame whose content moves with ``k``."""
    img = np.full((h, w, 3), 60, np.uint8)
    cv2.rectangle(img, (10 + 3 * k, h // 3), (60 + 3 * k, h // 2), (200, 200, 255), -1)
    return img


def corrupt(path: Path, how: str) -> None:
    """Spoil an image file: ``"garbage"`` (not an image at all), ``"truncated"`` (header kept, the
    data cut), ``"empty"`` (zero bytes)."""
    data = path.read_bytes()
    if how == "garbage":
        path.write_bytes(b"this is not an image" * 10)
    elif how == "truncated":
        path.write_bytes(data[:40])
    elif how == "empty":
        path.write_bytes(b"")
    else:
        raise ValueError(how)


def kitti_sequence(root: Path, n: int, *, spoiled: dict[int, str] | None = None) -> Path:
    """A KITTI tracking folder (camera 3, calibration, raw timestamps at about 10 Hz)."""
    img_dir = root / "image_03"
    img_dir.mkdir(parents=True)
    for k in range(n):
        cv2.imwrite(str(img_dir / f"{k:010d}.png"), frame_image(k))
    for k, how in (spoiled or {}).items():
        corrupt(img_dir / f"{k:010d}.png", how)
    (root / "calib").mkdir()
    (root / "calib" / "0000.txt").write_text(_CALIB)
    ts = root / "raw_2011_09_26_drive_0005_meta" / "sync" / "image_03" / "timestamps.txt"
    ts.parent.mkdir(parents=True)
    ts.write_text("".join(f"2011-09-26 13:04:{32 + 0.1 * k + 0.003 * (k % 3):012.9f}\n" for k in range(n)))
    return root


def image_folder(root: Path, n: int, *, spoiled: dict[int, str] | None = None, suffix: str = ".png") -> Path:
    root.mkdir(parents=True)
    for k in range(n):
        cv2.imwrite(str(root / f"{k:04d}{suffix}"), frame_image(k))
    for k, how in (spoiled or {}).items():
        corrupt(root / f"{k:04d}{suffix}", how)
    return root


def video(path: Path, n: int, *, fps: float = 10.0) -> Path:
    with AnnotatedVideoWriter(path, fps=fps) as w:
        for k in range(n):
            w.write(frame_image(k))
    return path


def camera_json(path: Path, **changes: object) -> Path:
    doc = {**CAMERA_JSON, **changes}
    path.write_text(json.dumps(doc))
    return path


def batches(
    n_frames: int,
    *,
    tracks: Sequence[tuple[int, int, int, float, float, float]],
    t_s: Sequence[float] | None = None,
    frame_index: Sequence[int] | None = None,
    dt_s: float = 0.1,
) -> Iterator[ObservationBatch]:
    """Exact observations of cars ``(id, first, last, x_m, z0_m, dz_m per frame)`` on flat ground
    (camera 1.65 m high, level); a track is reported ended the frame after its last one."""
    for k in range(n_frames):
        live = [t for t in tracks if t[1] <= k <= t[2]]
        ids = np.array([t[0] for t in live], dtype=np.int64)
        x = np.array([t[3] for t in live], dtype=float)
        z = np.array([t[4] + t[5] * (k - t[1]) for t in live], dtype=float)
        u = INTR.fx * x / z + INTR.cx
        v = INTR.fy * 1.65 / z + INTR.cy
        h = INTR.fy * 1.52 / z
        yield ObservationBatch(
            frame_index=k if frame_index is None else frame_index[k],
            t_s=k * dt_s if t_s is None else t_s[k],
            track_ids=ids, class_names=("car",) * ids.size,
            contact_uv_px=np.stack([u, v], axis=1).reshape(-1, 2), box_height_px=h,
            ended_track_ids=np.array([t[0] for t in tracks if t[2] == k - 1], dtype=np.int64),
        )  # fmt: skip
