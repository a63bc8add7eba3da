"""Which ground-truth object each observed track is, frame by frame (IoU of their boxes)."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import NDArray

__all__ = ["match_by_iou", "match_by_id", "match_by_contact"]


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

    tb, gb = list(track_box_columns), list(truth_box_columns)
    finite = np.isfinite(truth[gb].to_numpy(float)).all(axis=1)

    def pairs(o: pd.DataFrame, g: pd.DataFrame) -> list[tuple[int, int]]:
        a = associate_iou(o[tb].to_numpy(float), g[gb].to_numpy(float), iou_gate=iou_gate)
        return [(int(oi), int(gi)) for oi, gi in a.matches]

    return _match_frames(tracks, truth[finite], np.asarray(scored, dtype=bool)[finite], scored, pairs,
                         list(truth_columns))  # fmt: skip


def match_by_id(
    tracks: pd.DataFrame, truth: pd.DataFrame, scored: NDArray[np.bool_], *, truth_columns: Sequence[str]
) -> tuple[pd.DataFrame, dict[str, int]]:
    """Match tracks that carry the truth's own object ids (the truth boxes fed as detections).

    Parameters
    ----------
    tracks : pandas.DataFrame
        Columns ``frame, track_id``.
    truth : pandas.DataFrame
        Columns ``frame, track_id`` and ``truth_columns``.
    scored : numpy.ndarray of bool, shape (len(truth),)

    Returns
    -------
    (pandas.DataFrame, dict)
        As :func:`match_by_iou`.
    """
    scored = np.asarray(scored, dtype=bool)
    cols = list(truth_columns)
    keys = tracks[["frame", "track_id"]]
    on = ["frame", "track_id"]
    both = keys.merge(truth[on].assign(_scored=scored), on=on, how="inner")
    m = keys.merge(truth[scored][[*on, *cols]], on=on, how="inner")
    m.insert(2, "gt_track_id", m["track_id"].to_numpy())
    n_unscored = int((~both["_scored"].to_numpy(bool)).sum())
    out = m[["frame", "track_id", "gt_track_id", *cols]].reset_index(drop=True)
    return out, _counts(len(tracks), len(m), n_unscored, len(tracks) - len(both), scored)


def match_by_contact(
    tracks: pd.DataFrame,
    truth: pd.DataFrame,
    scored: NDArray[np.bool_],
    *,
    track_box_columns: Sequence[str],
    truth_uv_px: NDArray[np.float64],
    truth_columns: Sequence[str],
) -> tuple[pd.DataFrame, dict[str, int]]:
    """Match tracks to truth objects that have no boxes, by the truth's projected contact point.

    A truth object can be a track's when its projected point ``(u, v)`` lies in the track box's
    columns (``x1 <= u <= x2``) and within half a box height of its bottom edge; among those,
    the Hungarian assignment minimises ``((u − u_b) / w)² + ((v − y2) / h)²`` (``u_b`` the box's
    centre column, ``w``, ``h`` its size). The projection uses the camera and the ground plane only,
    never an estimate, so every filter is scored on the same matches.

    Parameters
    ----------
    tracks : pandas.DataFrame
        Columns ``frame, track_id`` and ``track_box_columns`` (px).
    truth : pandas.DataFrame
        Columns ``frame, track_id`` and ``truth_columns``.
    scored : numpy.ndarray of bool, shape (len(truth),)
    truth_uv_px : numpy.ndarray, shape (len(truth), 2)
        The truth's reference point projected into the image (px; NaN when not in front).

    Returns
    -------
    (pandas.DataFrame, dict)
        As :func:`match_by_iou`.
    """
    from scipy.optimize import linear_sum_assignment

    tb = list(track_box_columns)
    uv = np.asarray(truth_uv_px, dtype=float).reshape(-1, 2)
    ok = np.isfinite(uv).all(axis=1)

    def pairs(o: pd.DataFrame, g: pd.DataFrame) -> list[tuple[int, int]]:
        b = o[tb].to_numpy(float)
        w, h = b[:, 2] - b[:, 0], b[:, 3] - b[:, 1]
        u, v = g["_u"].to_numpy()[None, :], g["_v"].to_numpy()[None, :]
        inside = (u >= b[:, 0, None]) & (u <= b[:, 2, None]) & (np.abs(v - b[:, 3, None]) <= 0.5 * h[:, None])
        du = (u - 0.5 * (b[:, 0, None] + b[:, 2, None])) / w[:, None]
        cost = np.where(inside, du**2 + ((v - b[:, 3, None]) / h[:, None]) ** 2, 1e6)
        ri, ci = linear_sum_assignment(cost)
        good = inside[ri, ci]
        return [(int(oi), int(gi)) for oi, gi in zip(ri[good], ci[good], strict=True)]

    t_in = truth[ok].assign(_u=uv[ok, 0], _v=uv[ok, 1])
    return _match_frames(tracks, t_in, np.asarray(scored, dtype=bool)[ok], scored, pairs, list(truth_columns))


def _match_frames(
    tracks: pd.DataFrame,
    truth: pd.DataFrame,
    truth_scored: NDArray[np.bool_],
    scored: NDArray[np.bool_],
    pairs: Callable[[pd.DataFrame, pd.DataFrame], list[tuple[int, int]]],
    cols: list[str],
) -> tuple[pd.DataFrame, dict[str, int]]:
    """The matching loop of every rule: per frame, ``pairs(tracks, truth)`` gives the row pairs.

    A match to a scored object becomes a row; one to an unscored object is counted and dropped.
    """
    by_frame = {int(f): g for f, g in truth.assign(_scored=truth_scored).groupby("frame")}
    rows: list[dict[str, Any]] = []
    n_unscored = n_unmatched = 0
    for f, o in tracks.groupby("frame"):
        g = by_frame.get(int(f))
        matched = pairs(o, g) if g is not None else []
        n_unmatched += len(o) - len(matched)
        for oi, gi in matched:
            gr = g.iloc[gi]  # type: ignore[union-attr]
            if not gr["_scored"]:
                n_unscored += 1
                continue
            rows.append({"frame": int(f), "track_id": int(o["track_id"].iloc[oi]),
                         "gt_track_id": int(gr["track_id"]), **{c: float(gr[c]) for c in cols}})  # fmt: skip
    m = pd.DataFrame(rows, columns=["frame", "track_id", "gt_track_id", *cols])
    return m, _counts(len(tracks), len(m), n_unscored, n_unmatched, scored)


def _counts(n_obs: int, n_matched: int, n_unscored: int, n_unmatched: int, scored: NDArray) -> dict[str, int]:
    n_scored = int(np.asarray(scored, dtype=bool).sum())
    return {"n_observations": n_obs, "n_matched_scored": n_matched, "n_matched_unscored": n_unscored,
            "n_unmatched": n_unmatched, "n_scored_labels": n_scored,
            "n_scored_labels_missed": n_scored - n_matched}  # fmt: skip
