"""Synthetic haze on real frames: the atmospheric scattering model, with no random draw.

A hazy image is ``I = J * t + A * (1 - t)`` (Koschmieder's law as used by He et al., *Single image
haze removal using dark channel prior*, CVPR 2009): ``J`` the clear frame, ``A`` the airlight (the
grey level of the haze, 0..255) and ``t`` the transmission in ``(0, 1]`` (1: clear air). Two
transmission maps are provided, both closed-form functions of the image size, so the same frame
always gives the same hazy frame:

* :func:`uniform_transmission`: one ``t`` for every pixel (a thin, even fog);
* :func:`rising_transmission`: ``t`` at ``t_horizon`` on and above a horizon row, rising linearly
  to ``t_bottom`` at the image's last row (the road close to the car is seen through less fog).

:func:`add_haze` applies a map; :func:`remove_haze` inverts the model for a known ``t`` and ``A``
(its round trip is the generator's test). Used by ``bench/bench_adverse.py``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from frontal3d.errors import InputDataError, ShapeError

__all__ = ["DEFAULT_AIRLIGHT", "add_haze", "remove_haze", "rising_transmission", "uniform_transmission"]

#: Airlight of the issue's conditions (grey level, BGR channels alike).
DEFAULT_AIRLIGHT = 200.0


def _check_t(t: float, name: str) -> float:
    if isinstance(t, bool) or not np.isfinite(t) or not 0.0 < float(t) <= 1.0:
        raise InputDataError(f"{name}: expected a transmission in (0, 1], got {t!r}")
    return float(t)


def _check_shape(shape_hw: tuple[int, int]) -> tuple[int, int]:
    if len(shape_hw) < 2 or any(int(s) != s or s < 1 for s in shape_hw[:2]):
        raise ShapeError(f"shape_hw: expected (height, width) of positive integers, got {shape_hw!r}")
    return int(shape_hw[0]), int(shape_hw[1])


def uniform_transmission(shape_hw: tuple[int, int], t: float) -> NDArray[np.float64]:
    """A transmission map of one value.

    Parameters
    ----------
    shape_hw : (int, int)
        Image height and width, px (a frame's ``shape`` also works).
    t : float
        Transmission in ``(0, 1]``.

    Returns
    -------
    numpy.ndarray of float64, shape (H, W)
    """
    h, w = _check_shape(shape_hw)
    return np.full((h, w), _check_t(t, "t"))


def rising_transmission(
    shape_hw: tuple[int, int], *, horizon_row_px: float, t_horizon: float = 0.2, t_bottom: float = 0.6
) -> NDArray[np.float64]:
    """A transmission map that rises from the horizon row to the image bottom.

    ``t(v) = t_horizon + (t_bottom - t_horizon) * clip((v - v_h) / (H - 1 - v_h), 0, 1)`` for image
    row ``v`` (px, 0 at the top): ``t_horizon`` on and above the horizon row ``v_h``, ``t_bottom`` on
    the last row, linear in between; the same along a row.

    Parameters
    ----------
    shape_hw : (int, int)
        Image height and width, px.
    horizon_row_px : float, keyword-only
        The horizon's image row ``v_h``, px, in ``[0, H - 1)`` (for a level camera the principal
        point's row).
    t_horizon, t_bottom : float, keyword-only
        Transmissions in ``(0, 1]`` at the horizon and at the bottom row.

    Returns
    -------
    numpy.ndarray of float64, shape (H, W)
    """
    h, w = _check_shape(shape_hw)
    t_h, t_b = _check_t(t_horizon, "t_horizon"), _check_t(t_bottom, "t_bottom")
    v_h = float(horizon_row_px)
    if not np.isfinite(v_h) or not 0.0 <= v_h < h - 1:
        raise InputDataError(f"horizon_row_px: expected a row in [0, {h - 1}), got {horizon_row_px!r}")
    frac = np.clip((np.arange(h, dtype=np.float64) - v_h) / (h - 1 - v_h), 0.0, 1.0)
    return np.repeat((t_h + (t_b - t_h) * frac)[:, None], w, axis=1)


def _check_pair(image: ArrayLike, transmission: ArrayLike, airlight: float) -> tuple[NDArray, NDArray]:
    img = np.asarray(image)
    if img.ndim != 3 or img.shape[2] != 3 or img.dtype != np.uint8:
        raise ShapeError(
            f"image: expected a uint8 BGR image (H, W, 3), got shape {img.shape} dtype {img.dtype}"
        )
    t = np.asarray(transmission, dtype=np.float64)
    if t.ndim == 0:
        t = np.full(img.shape[:2], float(t))
    if t.shape != img.shape[:2]:
        raise ShapeError(f"transmission: expected a scalar or shape {img.shape[:2]}, got {t.shape}")
    if not (np.all(np.isfinite(t)) and t.min() > 0.0 and t.max() <= 1.0):
        raise InputDataError(f"transmission: expected values in (0, 1], got {t.min():.3g}..{t.max():.3g}")
    if isinstance(airlight, bool) or not np.isfinite(airlight) or not 0.0 <= float(airlight) <= 255.0:
        raise InputDataError(f"airlight: expected a grey level in [0, 255], got {airlight!r}")
    return img, t


def add_haze(
    image_bgr: NDArray[np.uint8], transmission: ArrayLike, *, airlight: float = DEFAULT_AIRLIGHT
) -> NDArray[np.uint8]:
    """Haze a clear frame: ``I = J * t + A * (1 - t)``, rounded to the nearest grey level.

    Parameters
    ----------
    image_bgr : numpy.ndarray of uint8, shape (H, W, 3)
        The clear frame ``J`` (not modified).
    transmission : float or numpy.ndarray, shape (H, W)
        ``t`` in ``(0, 1]`` per pixel (:func:`uniform_transmission`, :func:`rising_transmission`).
    airlight : float, default 200, keyword-only
        ``A``, grey level 0..255, the same in the three channels.

    Returns
    -------
    numpy.ndarray of uint8, shape (H, W, 3)
        The hazy frame ``I``; ``t = 1`` returns the frame unchanged.
    """
    img, t = _check_pair(image_bgr, transmission, airlight)
    t3 = t[:, :, None]
    out = img.astype(np.float64) * t3 + float(airlight) * (1.0 - t3)
    return np.clip(np.rint(out), 0, 255).astype(np.uint8)


def remove_haze(
    image_bgr: NDArray[np.uint8], transmission: ArrayLike, *, airlight: float = DEFAULT_AIRLIGHT
) -> NDArray[np.uint8]:
    """Invert :func:`add_haze` for a known ``t`` and ``A``: ``J = (I - A) / t + A``.

    Parameters
    ----------
    image_bgr : numpy.ndarray of uint8, shape (H, W, 3)
        The hazy frame ``I``.
    transmission : float or numpy.ndarray, shape (H, W)
        ``t`` in ``(0, 1]``.
    airlight : float, default 200, keyword-only
        ``A``, grey level 0..255.

    Returns
    -------
    numpy.ndarray of uint8, shape (H, W, 3)
        The restored frame, clipped to 0..255. The rounding of ``I`` (at most 0.5 grey levels) is
        magnified to at most ``0.5 / t`` grey levels, plus 0.5 for the final rounding.
    """
    img, t = _check_pair(image_bgr, transmission, airlight)
    t3 = t[:, :, None]
    out = (img.astype(np.float64) - float(airlight)) / t3 + float(airlight)
    return np.clip(np.rint(out), 0, 255).astype(np.uint8)
