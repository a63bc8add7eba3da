"""Shared by the format tests: a seeded run's results (boxes, scores, intervals, a frame without boxes).

Imported as ``from formats_helpers import ...`` (this folder is on ``sys.path`` under pytest's
default import mode).
"""

from __future__ import annotations

import numpy as np

from frontal3d.camera import CameraIntrinsics
from frontal3d.pipeline import FrameResult, ObservationBatch

CAMERA = CameraIntrinsics(fx=360.0, fy=360.0, cx=310.0, cy=94.0, width_px=621, height_px=187)
CLASSES = ("car", "van", "truck", "person", "bicycle", "dog")


def random_results(rng: np.random.Generator, n_frames: int = 6, *, image: bool = False) -> list[FrameResult]:
    """``n_frames`` frames of 0-4 tracks with random boxes, depths, intervals and scores.

    Frame 2 has no boxes (a ``--boxes`` file of contact points), some scores are unknown (NaN),
    some far ends of the depth interval unbounded (inf) and some intervals unknown (NaN).
    """
    out = []
    for k in range(n_frames):
        n = int(rng.integers(0, 5)) if k else 3
        ids = np.sort(rng.choice(40, size=n, replace=False)).astype(np.int64)
        x1 = rng.uniform(0, 500, n)
        y1 = rng.uniform(0, 120, n)
        box = np.stack([x1, y1, x1 + rng.uniform(5, 120, n), y1 + rng.uniform(5, 60, n)], axis=1)
        uv = np.stack([0.5 * (box[:, 0] + box[:, 2]), box[:, 3]], axis=1)
        scores = rng.uniform(0.3, 1.0, n)
        scores[rng.random(n) < 0.3] = np.nan
        names = tuple(str(c) for c in rng.choice(CLASSES, size=n))
        img = np.full((CAMERA.height_px, CAMERA.width_px, 3), 40 * k % 255, np.uint8) if image else None
        batch = ObservationBatch(k, 0.1 * k + 3.0, ids, names, uv, box[:, 3] - box[:, 1],
                                 box_xyxy=None if k == 2 else box, image_bgr=img, scores=scores)  # fmt: skip
        z = rng.uniform(3.0, 60.0, n)
        x = rng.uniform(-8.0, 8.0, n)
        std_z, std_x = 0.05 * z, rng.uniform(0.05, 0.5, n)
        z_hi = z + 2 * std_z
        z_hi[rng.random(n) < 0.3] = np.inf
        x_lo = x - 2 * std_x
        x_lo[rng.random(n) < 0.2] = np.nan
        out.append(FrameResult(
            batch=batch, filter="switched_sdre", track_ids=ids, class_names=names, rows=np.arange(n),
            u_px=uv[:, 0], v_px=uv[:, 1], z_long_m=z, x_lat_m=x, vz_mps=rng.normal(0, 2, n),
            vx_mps=rng.normal(0, 0.5, n), std_z_m=std_z, std_x_m=std_x, reinit=np.zeros(n, bool),
            z_lo_m=z - 2 * std_z, z_hi_m=z_hi, x_lo_m=x_lo, x_hi_m=x + 2 * std_x,
            ttc_s=np.where(rng.random(n) < 0.5, rng.uniform(1, 9, n), np.nan),
        ))  # fmt: skip
    return out


def table(results: list[FrameResult]) -> dict[str, np.ndarray]:
    """The results' columns (those of ``tracks.csv``), all frames stacked."""
    cols = [r.columns() for r in results]
    return {c: np.concatenate([d[c] for d in cols]) for c in cols[0]}


def write_all(writer, results: list[FrameResult]):  # noqa: ANN001, ANN201 - any ResultSink
    """Feed ``results`` to a results-file ``writer``, close it, return it (its ``n_rows``)."""
    for r in results:
        writer.write(r)
    writer.close()
    return writer
