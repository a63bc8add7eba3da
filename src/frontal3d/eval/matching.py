"""Which ground-truth object each observed track is, frame by frame (IoU of their boxes)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import NDArray

__all__ = ["match_by_iou"]


def match_by_iou(
    tracks: pd.DataFrame,
    truth: pd.DataFrame,
    scored: NDArray[np.bool_],
    *,
    track_box_columns: Sequence[str],
    truth_box_columns: Sequence[str],
    truth_columns: Sequence[str],
    iou_gate: float,
) -> tuple[pd.DataFrame, dict[str, int]]:
    """Match each frame's track boxes to the truth boxes (Hungarian on IoU >= ``iou_gate``).

    Every truth object with a finite box takes part, so that a track on an object that is not
    scored is ignored (counted in ``n_matched_unscored``) rather than counted as unmatched.

    Parameters
    ----------
    tracks : pandas.DataFrame
        Columns ``frame, track_id`` and ``track_box_columns`` (x1, y1, x2, y2 in px).
    truth : pandas.DataFrame
        Columns ``frame, track_id``, ``truth_box_columns`` and ``truth_columns``.
    scored : numpy.ndarray of bool, shape (len(truth),)
        Which truth rows are scored.

    Returns
    -------
    (pandas.DataFrame, dict)
        Rows ``frame, track_id, gt_track_id, *truth_columns`` for the tracks matched to a scored
        object, and counts ``n_observations, n_matched_scored, n_matched_unscored, n_unmatched,
        n_scored_labels, n_scored_labels_missed``.
    """
    from frontal3d.perception.association import associate_iou

    scored = np.asarray(scored, dtype=bool)
    tb, gb, cols = list(track_box_columns), list(truth_box_columns), list(truth_columns)
    finite = np.isfinite(truth[gb].to_numpy(float)).all(axis=1)
    t_in = truth[finite].assign(_scored=scored[finite])
    by_frame = {int(f): g for f, g in t_in.groupby("frame")}
    rows: list[dict[str, Any]] = []
    n_unscored = n_unmatched = 0
    for f, o in tracks.groupby("frame"):
        g = by_frame.get(int(f))
        if g is None:
            n_unmatched += len(o)
            continue
        a = associate_iou(o[tb].to_numpy(float), g[gb].to_numpy(float), iou_gate=iou_gate)
        n_unmatched += a.unmatched_tracks.size
        for oi, gi in a.matches:
            gr = g.iloc[gi]
            if not gr["_scored"]:
                n_unscored += 1
                continue
            rows.append({"frame": int(f), "track_id": int(o["track_id"].iloc[oi]),
                         "gt_track_id": int(gr["track_id"]), **{c: float(gr[c]) for c in cols}})
    m = pd.DataFrame(rows, columns=["frame", "track_id", "gt_track_id", *cols])
    n_scored = int(scored.sum())
    counts = {"n_observations": len(tracks), "n_matched_scored": len(m), "n_matched_unscored": n_unscored,
              "n_unmatched": n_unmatched, "n_scored_labels": n_scored,
              "n_scored_labels_missed": n_scored - len(m)}  # fmt: skip
    return m, counts
