"""Detector input conditioning for low-contrast frames (haze, fog): OpenCV operations on a BGR frame.

Each function takes a ``(H, W, 3)`` uint8 BGR frame and returns a new one of the same shape (the
input is never modified):

* :func:`clahe_luminance`: contrast-limited adaptive histogram equalisation of the L channel of
  CIE L*a*b* (``cv2.createCLAHE``), colours kept;
* :func:`gamma_correct`: a power law through a lookup table (``cv2.LUT``), by default the exponent
  that maps the mean luminance to mid grey;
* :func:`stretch_contrast`: a linear stretch of the 1st..99th percentile of the luminance to 0..255;
* :func:`dehaze_dark_channel`: haze removal with the dark channel prior (He et al., CVPR 2009):
  airlight from the brightest dark-channel pixels, transmission ``1 - omega * dark(I / A)``
  smoothed by a guided filter, then ``J = (I - A) / t + A``.

:func:`dark_channel` and :func:`rms_contrast` are the frame statistics the automatic choice of
:class:`~frontal3d.perception.detectors.conditioned.ConditionedDetector` measures.
"""

from __future__ import annotations

import cv2
import numpy as np
from numpy.typing import NDArray

from frontal3d.errors import InputDataError
from frontal3d.perception.detectors.base import check_frame

__all__ = [
    "clahe_luminance",
    "dark_channel",
    "dehaze_dark_channel",
    "gamma_correct",
    "rms_contrast",
    "stretch_contrast",
]


def _luminance(img: NDArray[np.uint8]) -> NDArray[np.uint8]:
    return cv2.cvtColor(img, cv2.COLOR_BGR2GRAY)


def rms_contrast(frame_bgr: NDArray[np.uint8]) -> float:
    """RMS contrast: the standard deviation of the luminance (``cv2.COLOR_BGR2GRAY``) over 255.

    Parameters
    ----------
    frame_bgr : numpy.ndarray of uint8, shape (H, W, 3)

    Returns
    -------
    float
        In ``[0, 0.5]``; haze of uniform transmission ``t`` scales it by ``t``.
    """
    img = check_frame(frame_bgr)
    return float(np.std(_luminance(img), dtype=np.float64) / 255.0)


def dark_channel(frame_bgr: NDArray[np.uint8], *, patch_px: int = 7) -> NDArray[np.uint8]:
    """The dark channel: the minimum over the three channels and a square patch (``cv2.erode``).

    Parameters
    ----------
    frame_bgr : numpy.ndarray of uint8, shape (H, W, 3)
    patch_px : int, default 7, keyword-only
        Side of the square patch, px, odd, >= 1.

    Returns
    -------
    numpy.ndarray of uint8, shape (H, W)
        Low (near 0) in clear daylight outside the sky; at least ``A * (1 - t)`` under haze of
        airlight ``A`` and transmission ``t``.
    """
    img = check_frame(frame_bgr)
    if isinstance(patch_px, bool) or int(patch_px) != patch_px or patch_px < 1 or patch_px % 2 == 0:
        raise InputDataError(f"patch_px: expected an odd integer >= 1, got {patch_px!r}")
    kernel = cv2.getStructuringElement(cv2.MORPH_RECT, (int(patch_px), int(patch_px)))
    return cv2.erode(np.min(img, axis=2), kernel)


def clahe_luminance(
    frame_bgr: NDArray[np.uint8], *, clip_limit: float = 2.0, grid: tuple[int, int] = (8, 4)
) -> NDArray[np.uint8]:
    """CLAHE on the L channel of L*a*b*.

    Parameters
    ----------
    frame_bgr : numpy.ndarray of uint8, shape (H, W, 3)
    clip_limit : float, default 2.0, keyword-only
        ``cv2.createCLAHE`` clip limit (> 0; higher: stronger equalisation, more noise).
    grid : (int, int), default (8, 4), keyword-only
        Tiles across and down the frame (8 x 4 keeps a KITTI tile near square).

    Returns
    -------
    numpy.ndarray of uint8, shape (H, W, 3)
    """
    img = check_frame(frame_bgr)
    if not clip_limit > 0:
        raise InputDataError(f"clip_limit: expected a value > 0, got {clip_limit!r}")
    lab = cv2.cvtColor(img, cv2.COLOR_BGR2LAB)
    clahe = cv2.createCLAHE(clipLimit=float(clip_limit), tileGridSize=(int(grid[0]), int(grid[1])))
    lab[:, :, 0] = clahe.apply(np.ascontiguousarray(lab[:, :, 0]))
    return cv2.cvtColor(lab, cv2.COLOR_LAB2BGR)


def gamma_correct(frame_bgr: NDArray[np.uint8], *, gamma: float | None = None) -> NDArray[np.uint8]:
    """A power law ``out = 255 * (in / 255) ** gamma`` on every channel.

    Parameters
    ----------
    frame_bgr : numpy.ndarray of uint8, shape (H, W, 3)
    gamma : float, optional, keyword-only
        Exponent > 0 (> 1 darkens, spreading the bright grey levels of haze); default
        ``log(0.5) / log(mean luminance / 255)``, clipped to ``[0.5, 3]``.

    Returns
    -------
    numpy.ndarray of uint8, shape (H, W, 3)
    """
    img = check_frame(frame_bgr)
    if gamma is None:
        mean = float(np.clip(np.mean(_luminance(img)) / 255.0, 0.02, 0.98))
        g = float(np.clip(np.log(0.5) / np.log(mean), 0.5, 3.0))
    elif isinstance(gamma, bool) or not np.isfinite(gamma) or gamma <= 0:
        raise InputDataError(f"gamma: expected an exponent > 0, got {gamma!r}")
    else:
        g = float(gamma)
    lut = np.clip(np.rint(255.0 * (np.arange(256) / 255.0) ** g), 0, 255).astype(np.uint8)
    return cv2.LUT(img, lut)


def stretch_contrast(
    frame_bgr: NDArray[np.uint8], *, low_pct: float = 1.0, high_pct: float = 99.0
) -> NDArray[np.uint8]:
    """Stretch the ``low_pct``..``high_pct`` percentiles of the luminance linearly to 0..255.

    The same gain and offset on the three channels (colours keep their ratios to grey); a frame
    whose percentiles are less than 8 grey levels apart is returned as a copy.

    Parameters
    ----------
    frame_bgr : numpy.ndarray of uint8, shape (H, W, 3)
    low_pct, high_pct : float, keyword-only
        Percentiles, ``0 <= low_pct < high_pct <= 100``.

    Returns
    -------
    numpy.ndarray of uint8, shape (H, W, 3)
    """
    img = check_frame(frame_bgr)
    if not 0.0 <= low_pct < high_pct <= 100.0:
        raise InputDataError(f"percentiles: expected 0 <= low < high <= 100, got {low_pct!r}, {high_pct!r}")
    lo, hi = np.percentile(_luminance(img), [low_pct, high_pct])
    if hi - lo < 8.0:
        return img.copy()
    lut = np.clip(np.rint((np.arange(256) - lo) * (255.0 / (hi - lo))), 0, 255).astype(np.uint8)
    return cv2.LUT(img, lut)


def dehaze_dark_channel(
    frame_bgr: NDArray[np.uint8],
    *,
    patch_px: int = 7,
    omega: float = 0.95,
    t_min: float = 0.2,
    guide_radius_px: int = 20,
    guide_eps: float = 1e-3,
) -> NDArray[np.uint8]:
    """Remove haze with the dark channel prior (He, Sun & Tang, CVPR 2009).

    The airlight ``A`` (per channel) is the mean colour of the brightest 0.1 % of the dark channel
    (:func:`dark_channel`); the transmission is ``t = 1 - omega * dark(I / A)``, smoothed by a guided
    filter on the luminance (``cv2.ximgproc.guidedFilter``) and kept above ``t_min``; the result is
    ``J = (I - A) / t + A``.

    Parameters
    ----------
    frame_bgr : numpy.ndarray of uint8, shape (H, W, 3)
    patch_px : int, default 7, keyword-only
        Dark channel patch, px (odd; 7 suits a 621x187 frame, He et al. use 15 on ~600x400).
    omega : float, default 0.95, keyword-only
        Fraction of the haze removed, in ``(0, 1]`` (below 1 keeps some depth cue).
    t_min : float, default 0.2, keyword-only
        Lower bound of the transmission, in ``(0, 1)``: limits the noise gain ``1 / t``.
    guide_radius_px : int, default 20, keyword-only
        Guided-filter radius, px.
    guide_eps : float, default 1e-3, keyword-only
        Guided-filter regularisation (luminance scaled to 0..1).

    Returns
    -------
    numpy.ndarray of uint8, shape (H, W, 3)
    """
    img = check_frame(frame_bgr)
    if not 0.0 < omega <= 1.0:
        raise InputDataError(f"omega: expected a fraction in (0, 1], got {omega!r}")
    if not 0.0 < t_min < 1.0:
        raise InputDataError(f"t_min: expected a value in (0, 1), got {t_min!r}")
    dark = dark_channel(img, patch_px=patch_px)
    n_top = max(1, dark.size // 1000)
    top = np.argpartition(dark.ravel(), dark.size - n_top)[-n_top:]
    airlight = np.maximum(img.reshape(-1, 3)[top].astype(np.float64).mean(axis=0), 1.0)
    norm = img.astype(np.float32) / airlight.astype(np.float32)
    kernel = cv2.getStructuringElement(cv2.MORPH_RECT, (int(patch_px), int(patch_px)))
    t = 1.0 - float(omega) * cv2.erode(np.min(norm, axis=2), kernel)
    guide = _luminance(img).astype(np.float32) / 255.0
    t = cv2.ximgproc.guidedFilter(guide, t.astype(np.float32), int(guide_radius_px), float(guide_eps))
    t = np.maximum(t, float(t_min))[:, :, None]
    out = (img.astype(np.float32) - airlight) / t + airlight
    return np.clip(np.rint(out), 0, 255).astype(np.uint8)
