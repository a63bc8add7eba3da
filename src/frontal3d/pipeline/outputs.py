"""The outputs of a run: ``tracks.csv``, ``tracks.parquet``, an annotated MP4, per-track plots.

Every writer is a :class:`~frontal3d.pipeline.types.ResultSink`: the estimation stage calls
``write(result)`` once per frame and ``close()`` exactly once, also after an interruption.

``tracks.csv`` / ``tracks.parquet`` columns (:data:`TRACK_COLUMNS`), one row per track and frame:

=============  ======  ==============================================================
column         unit    meaning
=============  ======  ==============================================================
``frame``      --      frame index
``t_s``        s       frame time
``track_id``   --      track id (of the 2-D tracker, or of the external source)
``class``      --      object class (``car``, ``van``, ``truck``...)
``u_px``       px      observed ground-contact column (bottom centre of the box)
``v_px``       px      observed ground-contact row
``z_long_m``   m       longitudinal distance: ``z`` of the contact point, camera frame
``x_lat_m``    m       lateral distance: ``x`` of the contact point, positive right
``vz_mps``     m/s     object velocity relative to the camera along ``z`` (empty: none)
``vx_mps``     m/s     object velocity relative to the camera along ``x`` (empty: none)
``std_z_m``    m       one-sigma uncertainty of ``z_long_m`` (empty: unknown)
``std_x_m``    m       one-sigma uncertainty of ``x_lat_m`` (empty: unknown)
``z_lo_m``     m       95 % interval of ``z_long_m``, lower end (empty: unknown)
``z_hi_m``     m       its upper end; ``inf`` when the depth is not bounded above
``x_lo_m``     m       95 % interval of ``x_lat_m``, lower end (empty: unknown)
``x_hi_m``     m       its upper end
``ttc_s``      s       time to collision ``z / −vz`` of an object closing (95 % sure) in the
                       host's lane (empty for the others: not surely closing, not in the lane,
                       no velocity)
``ttc_lo_s``   s       95 % interval of ``ttc_s``, lower end
``ttc_hi_s``   s       its upper end
``filter``     --      estimator (``switched_sdre``, ``sdre``, ``ekf``, ``geometry``)
``confirmed``  --      ``true``; ``false`` for a tentative track reported before its
                       confirmation (``tentative_min_score``; a Parquet boolean)
``box_x1_px``  px      the track's box in this frame, left edge (as recorded: on the frames,
                       not undistorted; empty when the observations came without boxes)
``box_y1_px``  px      its top edge
``box_x2_px``  px      its right edge
``box_y2_px``  px      its bottom edge
``score``      --      confidence of the box, 0..1: the score of the detection that last
                       updated the track (on a frame where Median-flow moved the box, that of
                       its latest detection); a ``--boxes`` file's ``score``; empty: unknown
                       (truth boxes, a file without scores)

The box and score columns come after ``confirmed`` (they were added later): a reader by column
name keeps working, and :func:`read_tracks_csv` also reads a file written before them (the new
columns then empty).
=======
``cues``       --      the cues that entered the estimate, ``+``-joined: ``contact``
                       (bottom row on the road), ``height`` (box height), ``top`` (roof
                       row), ``width`` (box width), ``edge`` (one side column, the other
                       cut); e.g. ``contact+height`` (a clear box), ``top+width`` (its
                       bottom hidden or cut by the image border), ``contact+height+edge``
                       (a side cut)
``occluded``   --      ``true`` when the box's bottom lies on a nearer box (no contact)
``truncated``  --      the image borders cutting the box: ``left``, ``right``, ``top``,
                       ``bottom`` ``+``-joined; empty for none
=============  ======  ==============================================================

Columns were appended as they were added (``confirmed``; the box and ``score``; ``cues``,
``occluded``, ``truncated``): a reader by column name keeps working, and :func:`read_tracks_csv`
also reads a file of an earlier version (the later columns then empty, ``occluded`` false).

With a distorted camera (:attr:`frontal3d.camera.CameraIntrinsics.distortion`) ``u_px, v_px`` are
the contact point undistorted (the point the estimators observe, in the pinhole image of ``K``);
the annotated MP4 draws the boxes and their bottom centres on the recorded frames.

No file ever holds a NaN: a value that does not exist (the velocity of the ``geometry``
estimator, which has none) is an empty CSV field and a Parquet null (an unbounded interval end is
``inf``, a number); ``pandas.read_csv`` reads
both back as NaN. The CSV is written incrementally, one flushed write per frame, so after an
interruption it is complete up to the last frame estimated; the Parquet file is written at the end.
"""

from __future__ import annotations

import contextlib
import csv
import io
import logging
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import cv2
import numpy as np
import pandas as pd
from numpy.typing import ArrayLike, NDArray

from frontal3d.camera import CameraIntrinsics
from frontal3d.errors import InputDataError
from frontal3d.io.files import RowFile, output_error
from frontal3d.pipeline.annotate import AnnotatedVideoWriter, cue_suffix, dashed_rectangle, track_colour_bgr
from frontal3d.pipeline.birdseye import BirdseyeView, TrailBuffer
from frontal3d.pipeline.formats import format_sinks
from frontal3d.pipeline.types import FrameResult, ObservationBatch, ResultSink

__all__ = [
    "TRACK_COLUMNS",
    "TTC_COLUMNS",
    "TracksCsvWriter",
    "TracksParquetWriter",
    "TrackPlotWriter",
    "DistanceVideoWriter",
    "OutputPaths",
    "ResultRecorder",
    "RECORD_COLUMNS",
    "make_output_sinks",
    "read_tracks_csv",
    "result_columns",
    "plot_track",
]

log = logging.getLogger(__name__)

#: Columns of ``tracks.csv`` and ``tracks.parquet``, in this order (units in the module docstring).
TRACK_COLUMNS: tuple[str, ...] = (
    "frame", "t_s", "track_id", "class", "u_px", "v_px", "z_long_m", "x_lat_m", "vz_mps",
    "vx_mps", "std_z_m", "std_x_m", "z_lo_m", "z_hi_m", "x_lo_m", "x_hi_m", "ttc_s", "ttc_lo_s",
    "ttc_hi_s", "filter", "confirmed", "box_x1_px", "box_y1_px", "box_x2_px", "box_y2_px", "score",
    "cues", "occluded", "truncated",
)  # fmt: skip
#: The columns of earlier versions of ``tracks.csv`` (still read): up to ``confirmed``, and up to
#: ``score`` (before the cue columns).
_OLDER_TRACK_COLUMNS: tuple[str, ...] = TRACK_COLUMNS[: TRACK_COLUMNS.index("confirmed") + 1]
_TRACK_COLUMNS_V1: tuple[str, ...] = TRACK_COLUMNS[: TRACK_COLUMNS.index("score") + 1]

_FLOAT_DECIMALS = {
    "t_s": 6, "u_px": 2, "v_px": 2, "z_long_m": 4, "x_lat_m": 4, "vz_mps": 4, "vx_mps": 4,
    "std_z_m": 4, "std_x_m": 4, "z_lo_m": 4, "z_hi_m": 4, "x_lo_m": 4, "x_hi_m": 4, "ttc_s": 3,
    "ttc_lo_s": 3, "ttc_hi_s": 3, "box_x1_px": 2, "box_y1_px": 2, "box_x2_px": 2, "box_y2_px": 2,
    "score": 4,
}  # fmt: skip
_INT_COLUMNS = ("frame", "track_id")
_STR_COLUMNS = ("class", "filter", "cues", "truncated")
_BOOL_COLUMNS = ("confirmed", "occluded")


def result_columns(result: FrameResult) -> dict[str, np.ndarray]:
    """The rows of one frame as columns :data:`TRACK_COLUMNS` (NaN marks a missing value)."""
    return result.columns()


#: The time-to-collision columns: empty (NaN) for an object that is not closing in the host's lane.
TTC_COLUMNS: tuple[str, ...] = ("ttc_s", "ttc_lo_s", "ttc_hi_s")

#: Columns of :meth:`ResultRecorder.table`: :data:`TRACK_COLUMNS` (with the box, px), ``reinit`` and
#: the covariance of ``z`` and ``x`` (m²).
RECORD_COLUMNS: tuple[str, ...] = (*TRACK_COLUMNS, "reinit", "cov_zx_m2")


class ResultRecorder:
    """A result sink that keeps the estimates in memory as a table, and optionally the batches.

    Parameters
    ----------
    keep_batches : bool, keyword-only
        Also keep every frame's :class:`~frontal3d.pipeline.types.ObservationBatch` without its
        image (:attr:`batches`), to run other estimators on the very same observations.
    """

    def __init__(self, *, keep_batches: bool = False) -> None:
        self.keep_batches = keep_batches
        self.batches: list[ObservationBatch] = []
        self._parts: list[dict[str, np.ndarray]] = []

    def write(self, result: FrameResult) -> None:
        """Record one frame."""
        b = result.batch
        if self.keep_batches:
            self.batches.append(replace(b, image_bgr=None) if b.image_bgr is not None else b)
        if len(result) == 0:
            return
        cols = result_columns(result)
        cols.update({"reinit": result.reinit, "cov_zx_m2": result.cov_zx_m2})
        self._parts.append(cols)

    def close(self) -> None:
        """Nothing to finish."""

    def table(self) -> pd.DataFrame:
        """Every recorded estimate, columns :data:`RECORD_COLUMNS` (NaN marks a missing value)."""
        if not self._parts:
            return pd.DataFrame({c: pd.Series([], dtype=object if c in _STR_COLUMNS else
                                              bool if c in _BOOL_COLUMNS or c == "reinit" else
                                              np.int64 if c in _INT_COLUMNS else float)
                                 for c in RECORD_COLUMNS})  # fmt: skip
        return pd.DataFrame({c: np.concatenate([p[c] for p in self._parts]) for c in RECORD_COLUMNS})


def _fmt(value: float, decimals: int) -> str:
    if math.isfinite(value):
        return f"{value:.{decimals}f}"
    return "inf" if value == math.inf else ""  # an unbounded interval end; NaN: no value


class TracksCsvWriter(RowFile):
    """``tracks.csv``, written incrementally: one write of whole rows per frame, straight to disk.

    A :class:`~frontal3d.io.files.RowFile`: the rows go to ``tracks.csv.partial`` while the run
    lasts (after a crash that file holds every whole row written); :meth:`close` renames it to
    ``tracks.csv``. When the disk fills up (or any write fails) the file is cut back to its last
    whole row, renamed into place, and :class:`~frontal3d.errors.OutputError` says where and how many
    rows it holds.

    Parameters
    ----------
    path : path
        The file (its folder must exist); overwritten.
    """

    def __init__(self, path: str | Path) -> None:
        super().__init__(path, ",".join(TRACK_COLUMNS) + "\n")

    def write(self, result: FrameResult) -> None:
        """Append the rows of one frame (all of them in one write)."""
        if len(result) == 0:
            return
        cols = result_columns(result)
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        for i in range(len(result)):
            row = []
            for c in TRACK_COLUMNS:
                v = cols[c][i]
                if c in _INT_COLUMNS:
                    row.append(str(int(v)))
                elif c in _STR_COLUMNS:
                    row.append(str(v))
                elif c in _BOOL_COLUMNS:
                    row.append("true" if v else "false")
                else:
                    row.append(_fmt(float(v), _FLOAT_DECIMALS[c]))
            w.writerow(row)
        self.append_rows(buf.getvalue(), len(result))


@dataclass
class _Columns:
    parts: dict[str, list[np.ndarray]] = field(default_factory=lambda: {c: [] for c in TRACK_COLUMNS})

    def add(self, result: FrameResult) -> None:
        if len(result):
            for c, v in result_columns(result).items():
                self.parts[c].append(v)

    def frame(self) -> pd.DataFrame:
        data = {}
        for c in TRACK_COLUMNS:
            if self.parts[c]:
                data[c] = np.concatenate(self.parts[c])
            elif c in _INT_COLUMNS:
                data[c] = np.zeros(0, np.int64)
            elif c in _STR_COLUMNS:
                data[c] = np.zeros(0, object)
            elif c in _BOOL_COLUMNS:
                data[c] = np.zeros(0, bool)
            else:
                data[c] = np.zeros(0, np.float64)
        return pd.DataFrame(data, columns=list(TRACK_COLUMNS))


class TracksParquetWriter:
    """``tracks.parquet`` (pyarrow), written at :meth:`close`; missing values are nulls.

    Parameters
    ----------
    path : path
        The file; overwritten.
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self._cols = _Columns()

    def write(self, result: FrameResult) -> None:
        """Collect the rows of one frame."""
        self._cols.add(result)

    def close(self) -> None:
        """Write the file (also with zero rows: the schema is fixed)."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        df = self._cols.frame()
        arrays, fields = [], []
        for c in TRACK_COLUMNS:
            v = df[c].to_numpy()
            if c in _INT_COLUMNS:
                arrays.append(pa.array(v.astype(np.int64), type=pa.int64()))
            elif c in _STR_COLUMNS:
                arrays.append(pa.array([str(s) for s in v], type=pa.string()))
            elif c in _BOOL_COLUMNS:
                arrays.append(pa.array(v.astype(bool), type=pa.bool_()))
            else:
                f = v.astype(np.float64)
                arrays.append(pa.array(f, type=pa.float64(), mask=np.isnan(f)))
            never_null = _INT_COLUMNS + _STR_COLUMNS + _BOOL_COLUMNS
            fields.append(pa.field(c, arrays[-1].type, nullable=c not in never_null))
        meta = {b"frontal3d.units": b"t_s s; u_px,v_px px; z_long_m,x_lat_m,std_z_m,std_x_m,z_lo_m..x_hi_m "
                                    b"m; vz_mps,vx_mps m/s; ttc_s..ttc_hi_s s; box_x1_px..box_y2_px px; "
                                    b"score 0..1; camera frame x right, z forward"}  # fmt: skip
        table = pa.Table.from_arrays(arrays, schema=pa.schema(fields, metadata=meta))
        tmp = self.path.with_name(self.path.name + ".partial")
        try:
            pq.write_table(table, tmp)
            os.replace(tmp, self.path)
        except OSError as exc:
            with contextlib.suppress(OSError):
                tmp.unlink()
            raise output_error(exc, self.path) from None


def plot_track(df: pd.DataFrame, path: str | Path, *, title: str) -> None:
    """Plot ``z_long_m`` and ``x_lat_m`` of one track over time with ±1σ bands (matplotlib, PNG).

    Parameters
    ----------
    df : pandas.DataFrame
        Rows of one track with columns ``t_s, z_long_m, x_lat_m, std_z_m, std_x_m``.
    path : path
        The PNG.
    title : str, keyword-only
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.4, 4.8), dpi=100)
    FigureCanvasAgg(fig)
    ax_z, ax_x = fig.subplots(2, 1, sharex=True)
    t = df["t_s"].to_numpy(float)
    for ax, col, sd, label in ((ax_z, "z_long_m", "std_z_m", "longitudinal z (m)"),
                               (ax_x, "x_lat_m", "std_x_m", "lateral x (m)")):  # fmt: skip
        y = df[col].to_numpy(float)
        s = df[sd].to_numpy(float)
        ok = np.isfinite(s)
        ax.plot(t, y, "-o", ms=2, lw=1.2, color="C0", label="estimate")
        if ok.any():
            ax.fill_between(t, np.where(ok, y - s, np.nan), np.where(ok, y + s, np.nan), color="C0",
                            alpha=0.25, lw=0, label="±1σ")  # fmt: skip
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    ax_z.legend(loc="best", fontsize=8)
    ax_x.set_xlabel("time (s)")
    ax_z.set_title(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(str(path))


class TrackPlotWriter:
    """Per-track PNG plots of ``z`` and ``x`` over time with ±1σ bands, written at :meth:`close`.

    Parameters
    ----------
    out_dir : path
        Folder for ``track_NNNN.png`` (created).
    min_rows : int, default 2
        Tracks with fewer estimates get no plot.
    max_tracks : int, default 200
        Plot at most this many tracks (the longest ones).
    """

    def __init__(self, out_dir: str | Path, *, min_rows: int = 2, max_tracks: int = 200) -> None:
        self.out_dir = Path(out_dir)
        self.min_rows = int(min_rows)
        self.max_tracks = int(max_tracks)
        self._cols = _Columns()
        self.paths: list[Path] = []

    def write(self, result: FrameResult) -> None:
        """Collect the rows of one frame."""
        self._cols.add(result)

    def close(self) -> None:
        """Render the plots."""
        df = self._cols.frame()
        if df.empty:
            return
        self.out_dir.mkdir(parents=True, exist_ok=True)
        counts = df.groupby("track_id").size()
        counts = counts[counts >= self.min_rows].sort_values(ascending=False, kind="stable")
        if counts.size > self.max_tracks:
            log.info("plotting the %d longest of %d tracks", self.max_tracks, counts.size)
        for tid in sorted(int(t) for t in counts.index[: self.max_tracks]):
            g = df[df["track_id"] == tid]
            path = self.out_dir / f"track_{tid:04d}.png"
            cls = g["class"].iloc[-1]
            plot_track(g, path, title=f"track {tid} ({cls}), {g['filter'].iloc[0]}")
            self.paths.append(path)


class DistanceVideoWriter:
    """An MP4 of the frames with per-box distance labels and a bird's-eye inset (OpenCV).

    Drawing is done here; the frames go to :class:`frontal3d.pipeline.annotate.AnnotatedVideoWriter`
    (``mp4v``), which finalises the container on :meth:`close`.

    Each estimated track gets its box, a label ``"id 3  z 23.4 m  x -1.2 m"`` (``"  TTC 3.1 s"``
    appended when it has a time to collision) and a dot at its contact point; observed tracks
    without an estimate are drawn in grey. A box that does not show every cue is drawn dashed, its
    label ending in what hid or cut it and the cues used instead
    (:func:`~frontal3d.pipeline.annotate.cue_suffix`: ``"  [occl: top+width]"``,
    ``"  [cut bottom: top+width]"``). The inset (top right) shows the road from above, ego
    at the bottom, the host's lane dashed, tracks as dots with their 95 % depth interval as a bar,
    their time to collision beside the id, and their last ``trail_s`` seconds of trail over a
    metric grid.

    Parameters
    ----------
    path : path
        The ``.mp4`` file; overwritten. Opened at the first frame (its size fixes the video's).
    fps : float
        Frame rate written into the container.
    scale : float, optional, keyword-only
        Resize factor of the frames; default the smallest integer making them at least 360 px tall
        (2 for 187-px KITTI halves).
    birdseye : bool, default True, keyword-only
    trail_s : float, default 3.0, keyword-only
    z_max_m : float, default 60, keyword-only
        Range of the inset (m).
    codec : str, default "mp4v", keyword-only
        FourCC.
    lane_half_width_m : float, default 1.75, keyword-only
        The host's lane drawn in the inset (m; :attr:`EstimatorConfig.lane_half_width_m
        <frontal3d.pipeline.estimation.EstimatorConfig>`, which decides what gets a TTC).
    """

    def __init__(
        self,
        path: str | Path,
        fps: float,
        *,
        scale: float | None = None,
        birdseye: bool = True,
        trail_s: float = 3.0,
        z_max_m: float = 60.0,
        codec: str = "mp4v",
        lane_half_width_m: float = 1.75,
    ) -> None:
        if not (math.isfinite(fps) and fps > 0):
            raise InputDataError(f"fps: expected a positive frame rate, got {fps!r}")
        if not (math.isfinite(lane_half_width_m) and lane_half_width_m > 0):
            raise InputDataError(f"lane_half_width_m: expected a positive width, got {lane_half_width_m!r}")
        self.lane_half_width_m = float(lane_half_width_m)
        self.path = Path(path)
        self.fps = float(fps)
        self.scale = scale
        self.birdseye = birdseye
        self.z_max_m = float(z_max_m)
        self.codec = codec
        self._trails = TrailBuffer(window_s=trail_s)
        self._writer: AnnotatedVideoWriter | None = None
        self._size: tuple[int, int] | None = None
        self._view: BirdseyeView | None = None
        self._bg: NDArray[np.uint8] | None = None
        self._scale = 1.0
        self.n_frames = 0

    def _open(self, h: int, w: int) -> None:
        s = self.scale if self.scale is not None else float(max(1, math.ceil(360 / h)))
        if not (math.isfinite(s) and s > 0):
            raise InputDataError(f"scale: expected a positive factor, got {s!r}")
        self._scale = s
        W, H = round(w * s), round(h * s)
        W, H = W + W % 2, H + H % 2  # even sizes for the encoder
        self._size = (W, H)
        self._writer = AnnotatedVideoWriter(self.path, fps=self.fps, fourcc=self.codec)
        if self.birdseye:
            ph = max(60, round(0.55 * H))
            pw = min(max(60, round(0.8 * ph)), W // 2)
            self._view = BirdseyeView(width_px=pw, height_px=ph, z_max_m=self.z_max_m,
                                      x_range_m=(-0.4 * self.z_max_m, 0.4 * self.z_max_m))  # fmt: skip
            self._bg = self._view.draw_lane(self._view.background(), self.lane_half_width_m)

    def write(self, result: FrameResult) -> None:
        """Draw and encode one frame."""
        img = result.batch.image_bgr
        if img is None:
            raise InputDataError(
                f"DistanceVideoWriter: frame {result.frame_index} has no image; produce the batches "
                "with keep_images=True"
            )
        frame = self.draw(result)  # opens the writer at the first frame
        if self._writer is not None:
            self._writer.write(frame)
        self.n_frames += 1

    def draw(self, result: FrameResult) -> NDArray[np.uint8]:
        """The annotated frame of ``result`` (BGR, the video's size)."""
        img = result.batch.image_bgr
        if img is None:
            raise InputDataError(f"frame {result.frame_index} has no image to draw on")
        if self._size is None:
            self._open(*img.shape[:2])
        W, H = self._size  # type: ignore[misc]
        s = self._scale
        out = np.zeros((H, W, 3), np.uint8)
        size = (round(img.shape[1] * s), round(img.shape[0] * s))
        rs = cv2.resize(img, size, interpolation=cv2.INTER_LINEAR)
        out[: rs.shape[0], : rs.shape[1]] = rs[:H, :W]
        batch = result.batch
        font = cv2.FONT_HERSHEY_SIMPLEX
        fs = 0.45 if H < 500 else 0.6
        estimated = set(int(t) for t in result.track_ids)
        if batch.box_xyxy is not None:
            for i, tid in enumerate(batch.track_ids):
                if int(tid) not in estimated:
                    b = np.round(batch.box_xyxy[i] * s).astype(int)
                    cv2.rectangle(out, (b[0], b[1]), (b[2], b[3]), (150, 150, 150), 1, cv2.LINE_AA)
        for k in range(len(result)):
            tid = int(result.track_ids[k])
            col = track_colour_bgr(tid)
            u, v = result.u_px[k] * s, result.v_px[k] * s
            if batch.box_xyxy is not None:
                box = batch.box_xyxy[result.rows[k]]
                u, v = 0.5 * (box[0] + box[2]) * s, box[3] * s  # on the recorded frame (distortion)
                b = np.round(box * s).astype(int)
                if result.occluded[k] or result.truncated[k]:  # not every cue: a dashed box
                    dashed_rectangle(out, (b[0], b[1]), (b[2], b[3]), col, 2)
                else:
                    cv2.rectangle(out, (b[0], b[1]), (b[2], b[3]), col, 2, cv2.LINE_AA)
                anchor = (b[0], b[1])
            else:
                anchor = (round(u) - 30, round(v) - 20)
            cv2.circle(out, (round(u), round(v)), 3, col, -1, cv2.LINE_AA)
            label = f"id {tid}  z {result.z_long_m[k]:.1f} m  x {result.x_lat_m[k]:+.1f} m"
            ttc = float(result.ttc_s[k])
            if math.isfinite(ttc):
                label += f"  TTC {ttc:.1f} s"
            label += cue_suffix(bool(result.occluded[k]), str(result.truncated[k]), str(result.cues[k]))
            (tw, th), base = cv2.getTextSize(label, font, fs, 1)
            x0 = int(np.clip(anchor[0], 0, max(0, W - tw - 4)))
            y0 = int(anchor[1] - 4) if anchor[1] - th - 8 >= 0 else int(anchor[1] + th + 6)
            cv2.rectangle(out, (x0, y0 - th - 3), (x0 + tw + 4, y0 + base - 1), col, -1)
            cv2.putText(out, label, (x0 + 2, y0 - 1), font, fs, (0, 0, 0), 1, cv2.LINE_AA)
        head = f"frame {result.frame_index}  t {result.t_s:.2f} s  {result.filter}  tracks {len(result)}"
        cv2.putText(out, head, (6, 16), font, fs, (0, 0, 0), 3, cv2.LINE_AA)
        cv2.putText(out, head, (6, 16), font, fs, (255, 255, 255), 1, cv2.LINE_AA)
        self._trails.push(result.t_s, result.track_ids, result.x_lat_m, result.z_long_m)
        if batch.ended_track_ids.size:
            self._trails.drop(batch.ended_track_ids.tolist())
        if self._view is not None:
            current = {int(t): (float(x), float(z))
                       for t, x, z in zip(result.track_ids, result.x_lat_m, result.z_long_m, strict=True)}
            ids = [int(t) for t in result.track_ids]
            zi = dict(zip(ids, zip(result.z_lo_m.tolist(), result.z_hi_m.tolist(), strict=True), strict=True))
            ttcs = zip(ids, result.ttc_s.tolist(), strict=True)
            notes = {t: f"{v:.1f} s" for t, v in ttcs if math.isfinite(v)}
            panel = self._view.render(self._trails.trails(), current=current, background=self._bg,
                                      z_intervals=zi, notes=notes)  # fmt: skip
            ph, pw = panel.shape[:2]
            x1, y1 = W - pw - 4, 4
            roi = out[y1 : y1 + ph, x1 : x1 + pw]
            cv2.addWeighted(panel, 0.85, roi, 0.15, 0.0, dst=roi)
            cv2.rectangle(out, (x1 - 1, y1 - 1), (x1 + pw, y1 + ph), (200, 200, 200), 1)
        return out

    def close(self) -> None:
        """Finish the MP4 (writes the index: the file is playable afterwards)."""
        if self._writer is not None:
            self._writer.close()
            self._writer = None
        elif self.n_frames == 0:
            log.info("no frame written: %s not created", self.path)


@dataclass(frozen=True)
class OutputPaths:
    """The files of a run's output folder (None: not written).

    ``formats`` maps each ``--format`` written to its file
    (:data:`~frontal3d.pipeline.formats.FORMAT_FILES`); ``rerun`` is the Rerun recording.
    """

    out_dir: Path
    csv: Path
    parquet: Path | None
    video: Path | None
    plots_dir: Path | None
    formats: Mapping[str, Path] = field(default_factory=dict)
    rerun: Path | None = None


def make_output_sinks(
    out_dir: str | Path,
    *,
    video_fps: float | None,
    parquet: bool = True,
    plots: bool = True,
    video_scale: float | None = None,
    lane_half_width_m: float = 1.75,
    formats: Sequence[str] = (),
    camera: CameraIntrinsics | None = None,
    kitti_t_cam_m: ArrayLike | None = None,
    rerun: str | Path | None = None,
) -> tuple[list[ResultSink], OutputPaths]:
    """The standard writers of a run's output folder.

    ``tracks.csv``, ``tracks.parquet``, ``annotated.mp4`` and ``plots/track_NNNN.png``, and the
    ``formats`` asked for (:mod:`frontal3d.pipeline.formats`: ``tracks_kitti.txt``,
    ``tracks_mot.txt``) and the Rerun recording ``rerun``.

    Parameters
    ----------
    out_dir : path
        Created if missing.
    video_fps : float or None, keyword-only
        Frame rate of the annotated MP4; None writes no video (then the batches need no images).
    parquet, plots : bool, keyword-only
    video_scale, lane_half_width_m : float, optional, keyword-only
        See :class:`DistanceVideoWriter`.
    formats : sequence of str, keyword-only
        Names of :data:`frontal3d.pipeline.formats.FORMATS` (``"kitti"``, ``"mot"``).
    camera : CameraIntrinsics, optional, keyword-only
        The run's camera; needed with ``formats`` (their 3-D point).
    kitti_t_cam_m : array_like, shape (3,), optional, keyword-only
        For a KITTI sequence, the camera relative to KITTI's reference camera (the KITTI format
        then writes its locations in that frame:
        :func:`~frontal3d.pipeline.formats.kitti_tracking.kitti_tracking_writer`).
    rerun : path, optional, keyword-only
        A Rerun recording ``FILE.rrd`` (anywhere; needs ``rerun-sdk`` and ``camera``:
        :class:`~frontal3d.pipeline.formats.rerun_recording.RerunRecordingWriter`); its frames are
        logged when the batches carry their images.

    Returns
    -------
    (list of ResultSink, OutputPaths)
    """
    d = Path(out_dir)
    d.mkdir(parents=True, exist_ok=True)
    sinks: list[ResultSink] = [TracksCsvWriter(d / "tracks.csv")]
    pq_path = d / "tracks.parquet" if parquet else None
    if pq_path is not None:
        sinks.append(TracksParquetWriter(pq_path))
    vid = d / "annotated.mp4" if video_fps is not None else None
    if vid is not None:
        sinks.append(DistanceVideoWriter(vid, float(video_fps), scale=video_scale,  # type: ignore[arg-type]
                                         lane_half_width_m=lane_half_width_m))  # fmt: skip
    plots_dir = d / "plots" if plots else None
    if plots_dir is not None:
        sinks.append(TrackPlotWriter(plots_dir))
    fmt_paths: dict[str, Path] = {}
    if (formats or rerun is not None) and camera is None:
        raise InputDataError("formats and rerun: need the run's camera (camera=), for the 3-D point")
    if formats:
        more, fmt_paths = format_sinks(d, formats, camera=camera, t_cam_m=kitti_t_cam_m)  # type: ignore[arg-type]
        sinks.extend(more)
    if rerun is not None:
        from frontal3d.pipeline.formats.rerun_recording import RerunRecordingWriter

        sinks.append(RerunRecordingWriter(rerun, camera=camera))  # type: ignore[arg-type]
    return sinks, OutputPaths(d, d / "tracks.csv", pq_path, vid, plots_dir, formats=fmt_paths,
                              rerun=None if rerun is None else Path(rerun))  # fmt: skip


def read_tracks_csv(path: str | Path) -> pd.DataFrame:
    """Read a ``tracks.csv`` back: empty fields NaN, strings and booleans typed.

    ``class``, ``filter``, ``cues``, ``truncated`` are str; ``confirmed``, ``occluded`` bool.
    A file of an earlier version, without ``cues``, ``occluded``, ``truncated``, is read with those
    columns filled (``""``, ``False``, ``""``).

    A file written before the box and score columns (its header ending at ``confirmed``) is read
    too: those columns are then NaN.

    Returns
    -------
    pandas.DataFrame
        Columns :data:`TRACK_COLUMNS`.

    Raises
    ------
    InputDataError
        When the file is missing, its header is neither :data:`TRACK_COLUMNS` nor the earlier
        columns, or a ``confirmed``/``occluded`` field is neither ``true`` nor ``false``.
    """
    p = Path(path)
    if not p.is_file():
        raise InputDataError(f"tracks CSV not found: {str(p)!r}")
    df = pd.read_csv(p, dtype={c: str for c in _STR_COLUMNS + _BOOL_COLUMNS}, keep_default_na=False,
                     na_values={c: [""] for c in _FLOAT_DECIMALS})  # fmt: skip
    if tuple(df.columns) == _OLDER_TRACK_COLUMNS:
        df = df.reindex(columns=list(_TRACK_COLUMNS_V1))  # the box and score columns NaN (float64)
    if tuple(df.columns) == _TRACK_COLUMNS_V1:
        df = df.assign(cues="", occluded="false", truncated="")
    if tuple(df.columns) != TRACK_COLUMNS:
        raise InputDataError(f"{p}: expected columns {list(TRACK_COLUMNS)}, found {list(df.columns)}")
    for c in _BOOL_COLUMNS:
        flags = df[c].str.strip().str.lower()
        bad = ~flags.isin(["true", "false"])
        if bad.any():
            i = int(np.flatnonzero(bad.to_numpy())[0])
            raise InputDataError(f"{p}, data row {i + 1}: {c}: expected true or false, got {df[c].iloc[i]!r}")
        df[c] = (flags == "true").to_numpy()
    return df

