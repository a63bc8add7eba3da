"""The camera twist type (:class:`EgoMotion`) and its simple sources: none, a twist CSV file.

Frames and units: the camera frame is x right, y down, z forward (m); the twist is the camera's
linear velocity ``v_cam_mps`` (m/s) and angular velocity ``omega_cam_radps`` (rad/s), both in the
camera frame. Sample ``k`` of an :class:`EgoMotion` holds over ``[t_s[k], t_s[k+1])``.
"""

from __future__ import annotations

from dataclasses import InitVar, dataclass
from pathlib import Path
from typing import Literal

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike, NDArray

from frontal3d.errors import InputDataError, ShapeError
from frontal3d.validation import as_array, readonly_copy

__all__ = ["TWIST_CSV_COLUMNS", "EgoMotion", "none_egomotion", "read_twist_csv", "write_twist_csv"]

#: Columns of a twist CSV file, in this order (camera frame, SI units).
TWIST_CSV_COLUMNS: tuple[str, ...] = (
    "t_s",
    "vx_mps",
    "vy_mps",
    "vz_mps",
    "wx_radps",
    "wy_radps",
    "wz_radps",
)

OnBad = Literal["raise", "interpolate"]


def _check_on_bad(on_bad: str) -> None:
    if on_bad not in ("raise", "interpolate"):
        raise InputDataError(f"on_bad: expected 'raise' or 'interpolate', got {on_bad!r}")


def _check_times(t: NDArray, name: str) -> None:
    d = np.diff(t)
    if np.any(~(d > 0)):
        k = int(np.argmax(~(d > 0)))
        raise InputDataError(
            f"{name}: times must strictly increase; {name}[{k + 1}] = {float(t[k + 1])!r} s is not after "
            f"{name}[{k}] = {float(t[k])!r} s"
        )


# ====================================================================== value type
@dataclass(frozen=True, eq=False)
class EgoMotion:
    """A sampled camera twist in the camera frame.

    Parameters
    ----------
    t_s : array_like, shape (N,)
        Sample times (s), strictly increasing; sample ``k`` holds over ``[t_s[k], t_s[k+1])``.
    v_cam_mps : array_like, shape (N, 3)
        Camera linear velocity (m/s), camera frame (x right, y down, z forward).
    omega_cam_radps : array_like, shape (N, 3)
        Camera angular velocity (rad/s), camera frame.
    source : str
        Where it came from (``"poses"``, ``"oxts"``, ``"csv:..."``, ``"none"``...).
    on_bad : {"raise", "interpolate"}, default "raise", keyword-only (init only)
        Rows with NaN or infinite values raise an :class:`~frontal3d.errors.InputDataError`
        naming the row, or are replaced by linear interpolation in time between the nearest
        finite rows (the end rows by the nearest finite row).

    Notes
    -----
    Arrays are stored as read-only copies; the caller's arrays are never modified.
    """

    t_s: NDArray[np.float64]
    v_cam_mps: NDArray[np.float64]
    omega_cam_radps: NDArray[np.float64]
    source: str
    on_bad: InitVar[OnBad] = "raise"

    def __post_init__(self, on_bad: OnBad) -> None:
        _check_on_bad(on_bad)
        t = as_array(self.t_s, name="t_s", shape=("N",))
        v = as_array(self.v_cam_mps, name="v_cam_mps", shape=("N", 3), finite=False)
        w = as_array(self.omega_cam_radps, name="omega_cam_radps", shape=("N", 3), finite=False)
        if not (t.shape[0] == v.shape[0] == w.shape[0]):
            raise ShapeError(
                f"EgoMotion: t_s, v_cam_mps and omega_cam_radps must have the same length, got "
                f"{t.shape[0]}, {v.shape[0]}, {w.shape[0]}"
            )
        if t.shape[0] == 0:
            raise InputDataError("EgoMotion: expected at least one sample, got 0")
        _check_times(t, "t_s")
        bad = ~(np.isfinite(v).all(axis=1) & np.isfinite(w).all(axis=1))
        if bad.any():
            if on_bad == "raise":
                k = int(np.argmax(bad))
                raise InputDataError(
                    f"EgoMotion ({self.source}): non-finite twist in row {k} (t = {float(t[k])!r} s): "
                    f"v = {v[k].tolist()}, omega = {w[k].tolist()}; {int(bad.sum())} bad row(s) "
                    "in all; pass on_bad='interpolate' to fill them"
                )
            good = ~bad
            if not good.any():
                raise InputDataError(
                    f"EgoMotion ({self.source}): all {t.shape[0]} rows are non-finite; nothing "
                    "to interpolate from"
                )
            v = v.copy()
            w = w.copy()
            for arr in (v, w):
                for j in range(3):
                    arr[bad, j] = np.interp(t[bad], t[good], arr[good, j])
        object.__setattr__(self, "t_s", readonly_copy(t, np.float64))
        object.__setattr__(self, "v_cam_mps", readonly_copy(v, np.float64))
        object.__setattr__(self, "omega_cam_radps", readonly_copy(w, np.float64))

    def __len__(self) -> int:
        return int(self.t_s.shape[0])

    def at(
        self, t_s: ArrayLike, *, mode: Literal["hold", "linear"] = "hold"
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The twist at time(s) ``t_s``.

        Parameters
        ----------
        t_s : array_like, shape (...)
            Query times (s), not before ``self.t_s[0]``.
        mode : {"hold", "linear"}, keyword-only
            ``"hold"`` (default): zero-order hold, the sample whose interval
            ``[t_s[k], t_s[k+1])`` contains the time (the last sample after the last time) --
            right for pose-derived samples, which are averages over their interval.
            ``"linear"``: linear interpolation between the samples at their times, constant after
            the last one.

        Returns
        -------
        v_cam_mps, omega_cam_radps : numpy.ndarray, shape (..., 3)
            Linear (m/s) and angular (rad/s) velocity, camera frame.

        Raises
        ------
        InputDataError
            For a time before the first sample or an unknown mode.
        """
        if mode not in ("hold", "linear"):
            raise InputDataError(f"mode: expected 'hold' or 'linear', got {mode!r}")
        tq = as_array(t_s, name="t_s")
        early = tq < self.t_s[0]
        if np.any(early):
            first = float(tq[early].ravel()[0])
            raise InputDataError(
                f"t_s: {first!r} s is before the first ego-motion sample at {float(self.t_s[0])!r} s"
            )
        if mode == "hold":
            idx = np.searchsorted(self.t_s, tq, side="right") - 1
            return self.v_cam_mps[idx], self.omega_cam_radps[idx]
        flat = tq.ravel()
        v = np.stack([np.interp(flat, self.t_s, self.v_cam_mps[:, j]) for j in range(3)], -1)
        w = np.stack([np.interp(flat, self.t_s, self.omega_cam_radps[:, j]) for j in range(3)], -1)
        return v.reshape(tq.shape + (3,)), w.reshape(tq.shape + (3,))

    def to_camera(self, offset_m: ArrayLike) -> EgoMotion:
        """The twist of another camera rigidly mounted with the same orientation.

        Parameters
        ----------
        offset_m : array_like, shape (3,)
            Centre of the other camera relative to this one, in this camera's frame (m). For KITTI
            camera 3 from camera-0 poses: ``-calib.translation_m(3)``, about (0.473, -0.002,
            -0.003) m.

        Returns
        -------
        EgoMotion
            ``omega`` unchanged, ``v' = v + omega x offset``; same times and source.
        """
        r = as_array(offset_m, name="offset_m", shape=(3,))
        v = self.v_cam_mps + np.cross(self.omega_cam_radps, r)
        return EgoMotion(
            t_s=self.t_s, v_cam_mps=v, omega_cam_radps=self.omega_cam_radps, source=self.source
        )

    def to_dataframe(self) -> pd.DataFrame:
        """The samples as a table with columns :data:`TWIST_CSV_COLUMNS`."""
        data = np.column_stack([self.t_s, self.v_cam_mps, self.omega_cam_radps])
        return pd.DataFrame(data, columns=list(TWIST_CSV_COLUMNS))


def none_egomotion(t_s: ArrayLike) -> EgoMotion:
    """Zero twist at times ``t_s`` (s), ``source="none"``.

    Without ego-motion the object-velocity states of a filter carry the relative motion (object
    minus camera); callers should say so in their output.
    """
    t = as_array(t_s, name="t_s", shape=("N",))
    z = np.zeros((t.shape[0], 3))
    return EgoMotion(t_s=t, v_cam_mps=z, omega_cam_radps=z, source="none")


# ====================================================================== CSV
def read_twist_csv(path: str | Path, *, on_bad: OnBad = "raise") -> EgoMotion:
    """Read a twist CSV with the header :data:`TWIST_CSV_COLUMNS` (camera frame, SI units).

    Columns: ``t_s`` (s, strictly increasing), ``vx_mps, vy_mps, vz_mps`` (m/s) and
    ``wx_radps, wy_radps, wz_radps`` (rad/s) in the camera frame (x right, y down, z forward);
    any order, no other columns.

    Parameters
    ----------
    path : str or pathlib.Path
        The file.
    on_bad : {"raise", "interpolate"}, keyword-only
        Passed to :class:`EgoMotion` (empty cells are NaN).

    Returns
    -------
    EgoMotion
        ``source="csv:<file name>"``.

    Raises
    ------
    InputDataError
        Missing file, wrong columns (expected and found are listed), non-numeric cells, bad rows.
    """
    p = Path(path)
    if not p.is_file():
        raise InputDataError(f"twist CSV: file not found: {str(p)!r}")
    try:
        df = pd.read_csv(p)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise InputDataError(f"{p}: cannot parse as CSV: {exc}") from exc
    except OSError as exc:
        raise InputDataError(f"twist CSV: cannot read {str(p)!r} ({exc.strerror or exc})") from exc
    found = [str(c) for c in df.columns]
    if sorted(found) != sorted(TWIST_CSV_COLUMNS):
        raise InputDataError(
            f"{p}: expected columns {list(TWIST_CSV_COLUMNS)}, found {found} (missing "
            f"{[c for c in TWIST_CSV_COLUMNS if c not in found]}, unexpected "
            f"{[c for c in found if c not in TWIST_CSV_COLUMNS]})"
        )
    try:
        a = df[list(TWIST_CSV_COLUMNS)].apply(pd.to_numeric, errors="raise").to_numpy(float)
    except (ValueError, TypeError) as exc:
        raise InputDataError(f"{p}: non-numeric value: {exc}") from exc
    if a.shape[0] == 0:
        raise InputDataError(f"{p}: no rows")
    if not np.isfinite(a[:, 0]).all():
        k = int(np.argmax(~np.isfinite(a[:, 0])))
        raise InputDataError(f"{p}: data row {k}: t_s must be a finite number, got {a[k, 0]}")
    try:
        return EgoMotion(
            t_s=a[:, 0], v_cam_mps=a[:, 1:4], omega_cam_radps=a[:, 4:7],
            source=f"csv:{p.name}", on_bad=on_bad,
        )
    except InputDataError as exc:
        raise InputDataError(f"{p}: {exc}") from exc


def write_twist_csv(ego: EgoMotion, path: str | Path) -> None:
    """Write ``ego`` as a twist CSV (:data:`TWIST_CSV_COLUMNS`, full float precision)."""
    ego.to_dataframe().to_csv(Path(path), index=False, float_format="%.17g")
