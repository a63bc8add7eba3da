"""A Rerun recording of a run (``--rerun FILE.rrd``; the ``frontal3d[viz]`` extra: ``rerun-sdk``).

Open it with the Rerun viewer (``rerun FILE.rrd``). Timelines: ``frame`` (the frame index) and
``time`` (``t_s`` since the first frame of the run, a duration). Entities, per frame:

``camera/image``
    the frame (JPEG), when the run keeps its images (it does with ``--rerun``);
``camera/image/boxes``
    the estimated tracks' boxes (px, as recorded), labelled ``id 3  z 23.4 m  x -1.2 m``, one
    colour per track (the annotated MP4's), class id = track id;
``world/tracks``
    the bird's-eye view: each track's estimated ground-contact point in the camera frame (m; x
    right, y down, z forward; ``world`` is logged as right-down-forward), labelled with its id;
``world/intervals``
    its 95 % intervals as two segments through that point, along ``z`` from ``z_lo_m`` to
    ``z_hi_m`` (an unbounded far end drawn to :data:`Z_FAR_DRAWN_M`) and along ``x`` from
    ``x_lo_m`` to ``x_hi_m``; none when unknown;
``tracks/<id>/<column>``
    per track, scalars over time: ``z_long_m``, ``z_lo_m``, ``z_hi_m`` (finite ends only),
    ``x_lat_m``, ``x_lo_m``, ``x_hi_m``, and ``ttc_s`` when it has one.

Nothing is sent anywhere: the recording is written to the file only.
"""

from __future__ import annotations

import math
import uuid
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from frontal3d.camera import CameraIntrinsics
from frontal3d.errors import InputDataError
from frontal3d.io.files import output_error
from frontal3d.pipeline.annotate import track_colour_bgr
from frontal3d.pipeline.formats.points import contact_points_m
from frontal3d.pipeline.types import FrameResult

__all__ = ["RerunRecordingWriter", "TRACK_SCALARS", "Z_FAR_DRAWN_M", "check_rerun_path"]

#: The columns logged per track as scalars over time (``tracks/<id>/<column>``).
TRACK_SCALARS: tuple[str, ...] = ("z_long_m", "z_lo_m", "z_hi_m", "x_lat_m", "x_lo_m", "x_hi_m", "ttc_s")
#: Where an unbounded depth interval is drawn to in ``world/intervals`` (m).
Z_FAR_DRAWN_M = 150.0
#: JPEG quality of ``camera/image``.
_JPEG_QUALITY = 85


def _rerun() -> Any:
    try:
        import rerun
    except ImportError:
        raise InputDataError("--rerun needs the rerun-sdk package: pip install 'frontal3d[viz]'") from None
    return rerun


def check_rerun_path(path: str | Path) -> Path:
    """``path`` checked as a Rerun recording to write: a ``.rrd`` name, not a folder, ``rerun-sdk`` there.

    Raises
    ------
    InputDataError
        Otherwise, saying what to do.
    """
    p = Path(path)
    if p.suffix.lower() != ".rrd":
        raise InputDataError(f"--rerun {str(p)!r}: expected a file name ending in .rrd")
    if p.is_dir():
        raise InputDataError(f"--rerun {str(p)!r} is a folder: give a file FILE.rrd")
    _rerun()
    return p


class RerunRecordingWriter:
    """A :class:`~frontal3d.pipeline.types.ResultSink` logging every frame into a Rerun ``.rrd`` file.

    Parameters
    ----------
    path : path
        The ``.rrd`` file; overwritten. Written as the run goes; complete after :meth:`close`.
    camera : CameraIntrinsics, keyword-only
        The run's camera (the 3-D point's ``y``).
    t0_s : float, optional, keyword-only
        Time origin of the ``time`` timeline (s); default the first frame's time.
    application_id : str, keyword-only
        Rerun's application id.

    Raises
    ------
    InputDataError
        When ``rerun-sdk`` is not installed, or ``path`` is no ``.rrd`` file name
        (:func:`check_rerun_path`).
    OutputError
        When the file cannot be written.
    """

    def __init__(
        self, path: str | Path, *, camera: CameraIntrinsics, t0_s: float | None = None,
        application_id: str = "frontal3d",
    ) -> None:  # fmt: skip
        self.path = check_rerun_path(path)
        rr = _rerun()
        self._rr = rr
        self.camera = camera
        self._t0 = t0_s
        self.n_frames = 0
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            with open(self.path, "wb"):  # fail here, with our message, not inside the SDK
                pass
        except OSError as exc:
            raise output_error(exc, self.path) from None
        self._rec = rr.RecordingStream(application_id, recording_id=uuid.uuid4())
        self._rec.save(str(self.path))
        self._rec.log("world", rr.ViewCoordinates.RDF, static=True)
        self._closed = False

    def write(self, result: FrameResult) -> None:
        """Log one frame."""
        rr, rec = self._rr, self._rec
        if self._t0 is None:
            self._t0 = result.t_s
        rec.set_time("frame", sequence=int(result.frame_index))
        rec.set_time("time", duration=float(result.t_s - self._t0))
        img = result.batch.image_bgr
        if img is not None:
            ok, jpg = cv2.imencode(".jpg", img, [cv2.IMWRITE_JPEG_QUALITY, _JPEG_QUALITY])
            if ok:
                rec.log("camera/image", rr.EncodedImage(contents=jpg.tobytes(), media_type="image/jpeg"))
        cols = result.columns()
        ids = [int(t) for t in result.track_ids]
        rgb = np.array([track_colour_bgr(t)[::-1] for t in ids], dtype=np.uint8).reshape(-1, 3)
        labels = [f"id {t}  z {z:.1f} m  x {x:+.1f} m" for t, z, x in
                  zip(ids, result.z_long_m, result.x_lat_m, strict=True)]  # fmt: skip
        box = np.stack([cols[c] for c in ("box_x1_px", "box_y1_px", "box_x2_px", "box_y2_px")], axis=1)
        has_box = np.isfinite(box).all(axis=1)
        shown = [lb for lb, k in zip(labels, has_box, strict=True) if k]
        rec.log("camera/image/boxes", rr.Boxes2D(array=box[has_box].reshape(-1, 4),
                array_format=rr.Box2DFormat.XYXY, labels=shown, colors=rgb[has_box],
                class_ids=np.asarray(ids, dtype=np.int64)[has_box]))  # fmt: skip
        xyz = contact_points_m(result, self.camera)
        rec.log("world/tracks", rr.Points3D(xyz, colors=rgb, labels=[str(t) for t in ids], radii=0.3))
        strips, colours = [], []
        for i in range(len(ids)):
            x, y, z = xyz[i]
            zlo, zhi, xlo, xhi = (float(cols[c][i]) for c in ("z_lo_m", "z_hi_m", "x_lo_m", "x_hi_m"))
            if math.isfinite(zlo) and not math.isnan(zhi):
                strips.append([[x, y, zlo], [x, y, min(zhi, Z_FAR_DRAWN_M)]])
                colours.append(rgb[i])
            if math.isfinite(xlo) and math.isfinite(xhi):
                strips.append([[xlo, y, z], [xhi, y, z]])
                colours.append(rgb[i])
        rec.log("world/intervals", rr.LineStrips3D(strips, colors=np.array(colours, np.uint8).reshape(-1, 3)))
        for i, t in enumerate(ids):
            for c in TRACK_SCALARS:
                v = float(cols[c][i])
                if math.isfinite(v):
                    rec.log(f"tracks/{t}/{c}", rr.Scalars(v))
        self.n_frames += 1

    def close(self) -> None:
        """Flush the recording and close the file."""
        if self._closed:
            return
        self._closed = True
        self._rec.flush()
        self._rec.disconnect()
