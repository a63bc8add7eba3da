"""2-D tracks made elsewhere: a user's tracker output, or ground-truth label boxes.

:class:`TrackedBoxes` holds one row per (frame, track): the box, the track id, the class and an
optional score. It is the detection source the framework uses instead of its own detector and
Median-flow tracker (:func:`frontal3d.pipeline.observations.tracked_box_observations`): the same
observation builder, border rule and estimator then run on it. A track ends after the last frame
it has a row in.

The CSV form (:meth:`TrackedBoxes.read_csv`, :meth:`TrackedBoxes.write_csv`), one row per
frame and track, header required, extra columns ignored::

    frame,track_id,class,x1_px,y1_px,x2_px,y2_px[,score]
    0,1,car,512.0,170.5,590.2,221.0,0.91

``frame`` is the frame index of the source (0 = its first frame); boxes in px of its frames.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike, NDArray

from frontal3d.errors import InputDataError
from frontal3d.io.files import read_csv_table
from frontal3d.validation import readonly_copy

__all__ = ["TrackedBoxes", "TRACKED_BOX_COLUMNS"]

#: Required columns of the CSV form (``score`` optional).
TRACKED_BOX_COLUMNS: tuple[str, ...] = ("frame", "track_id", "class", "x1_px", "y1_px", "x2_px", "y2_px")


@dataclass(frozen=True, eq=False)
class TrackedBoxes:
    """2-D tracks over a sequence: a checked struct of arrays over ``M`` (frame, track) rows.

    Parameters
    ----------
    frame : array_like of int, shape (M,)
        Frame index of each row (>= 0).
    track_id : array_like of int, shape (M,)
        Track id; unique within a frame.
    box_xyxy : array_like, shape (M, 4)
        Box ``[x1, y1, x2, y2]`` (px), finite, ``x2 > x1`` and ``y2 > y1``.
    class_name : sequence of str, length M
        Class of the row (``"car"``, ``"van"``, ``"truck"``...: selects the size prior).
    score : array_like, shape (M,), optional
        Confidence; NaN where unknown (the default).
    source : str
        What made them (``"external"``, ``"truth"``...), written into each observation.

    Raises
    ------
    InputDataError
        Inconsistent lengths, non-integer or negative frames, a track twice in one frame, a
        non-finite or empty box.
    """

    frame: NDArray[np.int64]
    track_id: NDArray[np.int64]
    box_xyxy: NDArray[np.float64]
    class_name: tuple[str, ...]
    score: NDArray[np.float64] | None = None
    source: str = "external"

    def __post_init__(self) -> None:
        frame = _integers(self.frame, "frame")
        tid = _integers(self.track_id, "track_id")
        box = np.asarray(self.box_xyxy, dtype=np.float64)
        if box.size == 0:
            box = box.reshape(0, 4)
        names = tuple(str(c) for c in self.class_name)
        m = frame.size
        score = (np.full(m, np.nan) if self.score is None
                 else np.asarray(self.score, dtype=np.float64).reshape(-1))  # fmt: skip
        if tid.size != m or box.shape != (m, 4) or len(names) != m or score.shape != (m,):
            raise InputDataError(
                f"TrackedBoxes: expected one row per (frame, track): {m} frames, {tid.size} track_ids, "
                f"box_xyxy of shape {box.shape} (expected ({m}, 4)), {len(names)} class names, "
                f"{score.size} scores"
            )
        if m and frame.min() < 0:
            raise InputDataError(f"TrackedBoxes: frame indices must be >= 0, got {int(frame.min())}")
        bad = ~np.isfinite(box).all(axis=1) | (box[:, 2] <= box[:, 0]) | (box[:, 3] <= box[:, 1])
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise InputDataError(
                f"TrackedBoxes: frame {int(frame[i])}, track {int(tid[i])}: box {box[i].tolist()} is not a "
                "finite [x1, y1, x2, y2] with x2 > x1 and y2 > y1 (px)"
            )
        _, idx, cnt = np.unique(np.stack([frame, tid], axis=1), axis=0, return_index=True, return_counts=True)
        if (cnt > 1).any():
            i = int(idx[cnt > 1][0])
            raise InputDataError(f"TrackedBoxes: track {int(tid[i])} appears twice in frame {int(frame[i])}")
        object.__setattr__(self, "frame", readonly_copy(frame, np.int64))
        object.__setattr__(self, "track_id", readonly_copy(tid, np.int64))
        object.__setattr__(self, "box_xyxy", readonly_copy(box, np.float64))
        object.__setattr__(self, "class_name", names)
        object.__setattr__(self, "score", readonly_copy(score, np.float64))

    def __len__(self) -> int:
        return int(self.frame.size)

    @property
    def last_frame(self) -> dict[int, int]:
        """Track id -> the last frame it has a row in (it ends after it)."""
        out: dict[int, int] = {}
        for t, f in zip(self.track_id.tolist(), self.frame.tolist(), strict=True):
            out[t] = max(out.get(t, f), f)
        return out

    def rows_by_frame(self) -> dict[int, NDArray[np.int64]]:
        """Frame index -> the row indices of that frame (in row order)."""
        order = np.argsort(self.frame, kind="stable")
        frames, starts = np.unique(self.frame[order], return_index=True)
        ends = [*starts[1:].tolist(), order.size]
        return {int(f): order[s:e] for f, s, e in zip(frames, starts, ends, strict=True)}

    def ends_by_frame(self) -> dict[int, NDArray[np.int64]]:
        """Frame index -> the ids of the tracks that ended before it (their last frame + 1)."""
        ends: dict[int, list[int]] = {}
        for t, f in self.last_frame.items():
            ends.setdefault(f + 1, []).append(t)
        return {f: np.array(sorted(v), dtype=np.int64) for f, v in ends.items()}

    def select(self, mask: ArrayLike) -> TrackedBoxes:
        """The rows where ``mask`` (boolean, shape (M,)) is True."""
        sel = np.asarray(mask, dtype=bool)
        if sel.shape != (len(self),):
            raise InputDataError(f"TrackedBoxes.select: expected a boolean mask of shape ({len(self)},)")
        return TrackedBoxes(self.frame[sel], self.track_id[sel], self.box_xyxy[sel],
                            tuple(c for c, k in zip(self.class_name, sel, strict=True) if k),
                            self.score[sel] if self.score is not None else None, self.source)  # fmt: skip

    # -- tables ---------------------------------------------------------------------------------
    @classmethod
    def from_dataframe(
        cls, df: pd.DataFrame, *, source: str = "external", where: str = "table"
    ) -> TrackedBoxes:
        """From a table with the :data:`TRACKED_BOX_COLUMNS` (and optionally ``score``)."""
        missing = [c for c in TRACKED_BOX_COLUMNS if c not in df.columns]
        if missing:
            raise InputDataError(
                f"{where}: missing column(s) {missing}; expected {','.join(TRACKED_BOX_COLUMNS)}[,score]"
            )
        try:
            box = df[["x1_px", "y1_px", "x2_px", "y2_px"]].to_numpy(np.float64)
            score = df["score"].to_numpy(np.float64) if "score" in df.columns else None
        except (TypeError, ValueError) as exc:
            raise InputDataError(f"{where}: box and score columns must be numbers ({exc})") from None
        return cls(df["frame"].to_numpy(), df["track_id"].to_numpy(), box,
                   tuple(str(c) for c in df["class"].to_numpy()), score, source)  # fmt: skip

    @classmethod
    def read_csv(cls, path: str | Path, *, source: str = "external") -> TrackedBoxes:
        """Read the CSV form (see the module docstring)."""
        df = read_csv_table(path, what="CSV of tracked boxes")
        return cls.from_dataframe(df, source=source, where=str(path))

    def to_dataframe(self) -> pd.DataFrame:
        """The CSV form as a table (columns :data:`TRACKED_BOX_COLUMNS` and ``score``)."""
        b = self.box_xyxy
        return pd.DataFrame({"frame": self.frame, "track_id": self.track_id, "class": list(self.class_name),
                             "x1_px": b[:, 0], "y1_px": b[:, 1], "x2_px": b[:, 2], "y2_px": b[:, 3],
                             "score": self.score})  # fmt: skip

    def write_csv(self, path: str | Path) -> Path:
        """Write the CSV form; returns the path."""
        p = Path(path)
        self.to_dataframe().to_csv(p, index=False)  # full precision: a round trip is exact
        return p


def _integers(values: ArrayLike, name: str) -> NDArray[np.int64]:
    a = np.asarray(values).reshape(-1)
    if a.size and not np.issubdtype(a.dtype, np.integer):
        msg = f"TrackedBoxes: {name} must be integers, got {a[:5].tolist()!r:.80}"
        try:
            f = a.astype(np.float64)
        except (TypeError, ValueError):
            raise InputDataError(msg) from None
        if not (np.isfinite(f).all() and np.all(f == np.round(f)) and np.all(np.abs(f) < 2**62)):
            raise InputDataError(msg)
        a = f
    return a.astype(np.int64)

