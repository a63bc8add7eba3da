"""The checks every camera file shares, and fitting a camera file to the frames.

A camera matrix to a pinhole (:func:`pinhole_from_matrix`, the skew rule), lens-model names
(:func:`distortion_from`), misspelt keys (:func:`check_keys`), the plausibility of intrinsics for
an image (:func:`plausibility_notes`) and :func:`fit_to_frames`: a file's intrinsics for the size
of the frames (a KITTI file scaled by ``1/n``, a crop of a pixel or two accepted with a warning),
which :meth:`frontal3d.io.camera_file.CameraFile.resolve` calls. The formats themselves are
:mod:`frontal3d.io.camera_formats`.
"""

from __future__ import annotations

import difflib
import logging
import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from frontal3d.camera import CameraIntrinsics, Distortion
from frontal3d.errors import CalibrationError

__all__ = [
    "SIZE_TOLERANCE_PX",
    "KITTI_FULL_SIZES_PX",
    "MAX_SKEW_FRACTION",
    "HFOV_WARN_DEG",
    "HFOV_ERROR_DEG",
    "ResolvedCamera",
    "pinhole_from_matrix",
    "distortion_from",
    "check_keys",
    "plausibility_notes",
    "kitti_reduction",
    "fit_to_frames",
]

log = logging.getLogger(__name__)

#: A frame size that differs from the file's by at most this many px a side is accepted with a
#: warning (OpenCV's even-size crop of an odd-sized video: 621x187 -> 620x186).
SIZE_TOLERANCE_PX = 2
#: Full-resolution image sizes ``(width, height)`` of the KITTI recordings (px): 2011-09-26,
#: 2011-10-03, 2011-09-28, 2011-09-30, 2011-09-29.
KITTI_FULL_SIZES_PX: tuple[tuple[int, int], ...] = (
    (1242, 375), (1241, 376), (1224, 370), (1226, 370), (1238, 374),
)  # fmt: skip
#: Largest integer reduction ``n`` of a KITTI image the KITTI readers accept.
_MAX_REDUCTION = 16
#: Skew ``K[0][1]`` up to this fraction of ``fx`` is dropped with a warning (image axes within
#: 0.6 degrees of perpendicular); more is refused: the pinhole model has no skew.
MAX_SKEW_FRACTION = 0.01
#: Horizontal fields of view (degrees) outside which a warning is given: narrower than a long lens
#: on a car, wider than a rectilinear lens images without extreme stretching.
HFOV_WARN_DEG = (20.0, 150.0)
#: Outside these (degrees) the intrinsics are refused: below 2 degrees the focal length is more than
#: 57 image widths (a value in other units, or for a much larger image), above 175 degrees less than
#: 0.044 widths (a focal length in mm or m instead of px; a pinhole camera sees less than 180).
HFOV_ERROR_DEG = (2.0, 175.0)
#: Lens-model names of the tools, to the models of :class:`~frontal3d.camera.Distortion`.
_MODEL_NAMES = {
    "radtan": "radtan", "plumb_bob": "radtan", "rational_polynomial": "radtan", "radial_tangential": "radtan",
    "radial-tangential": "radtan", "brown": "radtan", "brown_conrady": "radtan", "opencv": "radtan",
    "pinhole": "radtan", "fisheye": "fisheye", "equidistant": "fisheye", "kannala_brandt": "fisheye",
    "kannala-brandt": "fisheye", "kb4": "fisheye",
}  # fmt: skip


@dataclass(frozen=True)
class ResolvedCamera:
    """The intrinsics a camera file gives for frames of one size (:func:`fit_to_frames`).

    Attributes
    ----------
    intrinsics : CameraIntrinsics
        For the frames (px), with the file's distortion.
    notes : tuple of str
        Warnings about them (a crop accepted, a principal point far off centre...).
    description : str
        Where they came from, for run summaries (``"KITTI tracking calib 0000.txt, P3, scaled 1/2"``).
    """

    intrinsics: CameraIntrinsics
    notes: tuple[str, ...] = ()
    description: str = ""


# ====================================================================== shared checks
def pinhole_from_matrix(K: Any, where: str) -> tuple[float, float, float, float]:
    """``fx, fy, cx, cy`` (px) of a ``(3, 3)`` camera matrix or the left block of a ``(3, 4)`` P.

    A skew ``K[0][1]`` of at most :data:`MAX_SKEW_FRACTION` of ``fx`` is dropped with a warning (it
    moves a pixel by ``|s| |v - cy| / fy``, said in the warning for the image's top row); a larger
    one is refused, like any entry below the diagonal or ``K[2][2] != 1``.

    Raises
    ------
    CalibrationError
        Not a finite ``(3, 3)``/``(3, 4)`` matrix of the pinhole form, or one with a large skew.
    """
    try:
        M = np.asarray(K, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise CalibrationError(f"{where}: expected a 3x3 camera matrix of numbers, got {K!r:.80}") from exc
    if M.shape not in ((3, 3), (3, 4)) or not np.all(np.isfinite(M)):
        raise CalibrationError(f"{where}: expected a finite 3x3 matrix, got {np.array2string(M):.100}")
    A = M[:, :3]
    tol = 1e-9 * max(1.0, float(np.abs(A).max()))
    if abs(A[1, 0]) > tol or abs(A[2, 0]) > tol or abs(A[2, 1]) > tol or abs(A[2, 2] - 1.0) > 1e-9:
        raise CalibrationError(
            f"{where}: expected a camera matrix [[fx, s, cx], [0, fy, cy], [0, 0, 1]], got "
            f"{np.array2string(A, precision=4)}"
        )
    fx, fy, s = float(A[0, 0]), float(A[1, 1]), float(A[0, 1])
    if not (fx > 0 and fy > 0):
        raise CalibrationError(f"{where}: expected positive focal lengths in px, got fx {fx!r}, fy {fy!r}")
    if abs(s) > tol:
        if abs(s) > MAX_SKEW_FRACTION * fx:
            raise CalibrationError(
                f"{where}: skew K[0][1] = {s:g} px is {abs(s) / fx:.1%} of fx; the pinhole model has no "
                f"skew and at most {MAX_SKEW_FRACTION:.0%} of fx is dropped: recalibrate without skew"
            )
        log.warning("%s: skew K[0][1] = %g px dropped (the pinhole model has none): it moves a pixel by "
                    "|s| |v - cy| / fy, %.2f px at the top row", where, s, abs(s) * abs(float(A[1, 2])) / fy)
    return fx, fy, float(A[0, 2]), float(A[1, 2])


def distortion_from(model: str | None, coefficients: Iterable[float] | None, where: str) -> Distortion | None:
    """A :class:`~frontal3d.camera.Distortion` from a tool's model name and coefficients.

    Parameters
    ----------
    model : str or None
        ``plumb_bob``, ``rational_polynomial``, ``radtan`` (...) or ``equidistant``, ``fisheye``
        (...); None or empty is radial-tangential.
    coefficients : iterable of float or None
        None or empty: no distortion. All zeros is no distortion too.
    where : str
        Prefix of the messages.

    Raises
    ------
    CalibrationError
        An unknown model name or coefficients the model does not take.
    """
    if coefficients is None:
        return None
    try:
        c = [float(v) for v in np.asarray(list(coefficients), dtype=np.float64).reshape(-1)]
    except (TypeError, ValueError) as exc:
        raise CalibrationError(
            f"{where}: distortion coefficients: expected numbers, got {coefficients!r:.80}") from exc
    if not c:
        return None
    name = (model or "radtan").strip().lower()
    if name not in _MODEL_NAMES:
        raise CalibrationError(
            f"{where}: distortion model {model!r}: expected one of {', '.join(sorted(_MODEL_NAMES))}"
        )
    try:
        d = Distortion(_MODEL_NAMES[name], tuple(c))  # type: ignore[arg-type]
    except CalibrationError as exc:
        raise CalibrationError(f"{where}: {exc}") from exc
    return None if d.is_zero else d


def check_keys(
    doc: Mapping[str, Any], known: Iterable[str], where: str, *, hints: Mapping[str, str] | None = None
) -> None:
    """Refuse a key that looks like a misspelling of a known one; warn about (and ignore) the others.

    A key within :func:`difflib.get_close_matches` of a known key (``camera_height`` for
    ``camera_height_m``), or one of ``hints`` (a key users write for something the format states
    elsewhere), is a :class:`CalibrationError` naming the key to use: read silently, it would leave a
    default in place (1.65 m for a misspelt camera height). Any other unknown key is logged as ignored.
    """
    names = list(known)
    hints = hints or {}
    for key in doc:
        if key in names:
            continue
        if key in hints:
            raise CalibrationError(f"{where}: unknown key {key!r}: {hints[key]}")
        close = difflib.get_close_matches(key, names, n=1, cutoff=0.75) or difflib.get_close_matches(
            key.lower(), [n.lower() for n in names], n=1, cutoff=0.75)
        if close:
            good = next(n for n in names if n.lower() == close[0].lower())
            raise CalibrationError(
                f"{where}: unknown key {key!r}; did you mean {good!r}? (known keys: {', '.join(names)})"
            )
        log.warning("%s: unknown key %r ignored (known keys: %s)", where, key, ", ".join(names))


def plausibility_notes(intr: CameraIntrinsics, where: str) -> list[str]:
    """Warnings about intrinsics that are unlikely for their image; refuse absurd ones.

    Principal point: a warning when it is more than a quarter of the image size from the image
    centre (an ordinary lens's axis meets the sensor near its middle: intrinsics for another image
    size or crop?), an error when more than a whole image size. Horizontal field of view (pinhole
    ``2 atan(w / 2 fx)``; fisheye ``w / fx``): a warning outside :data:`HFOV_WARN_DEG`, an error
    outside :data:`HFOV_ERROR_DEG` (fisheye: below 2 degrees or above 360).

    Raises
    ------
    CalibrationError
        Absurd values (see above).
    """
    w, h = intr.width_px, intr.height_px
    notes: list[str] = []
    centre = ((w - 1) / 2.0, (h - 1) / 2.0)
    off = (abs(intr.cx - centre[0]) / w, abs(intr.cy - centre[1]) / h)
    pp = f"principal point ({intr.cx:.1f}, {intr.cy:.1f}) px"
    if max(off) > 1.0:
        raise CalibrationError(
            f"{where}: the {pp} is more than an image size from the centre ({centre[0]:.1f}, "
            f"{centre[1]:.1f}) px of the {w}x{h} px frames: intrinsics for another image size, or not in px"
        )
    if max(off) > 0.25:
        hint = ""
        for f in (2, 3, 4, 0.5, 1 / 3, 0.25):
            if abs(intr.cx / f - centre[0]) < 0.1 * w and abs(intr.cy / f - centre[1]) < 0.1 * h:
                hint = (f" (divided by {f:g} it would be near the centre: intrinsics of an image "
                        f"{f:g}x as large?)" if f > 1 else f" (times {1 / f:g} it would be near the centre)")
                break
        notes.append(f"{where}: the {pp} is {max(off):.0%} of the image size from the centre "
                     f"({centre[0]:.1f}, {centre[1]:.1f}) px of the {w}x{h} px frames{hint}; lateral "
                     "distances and the horizon follow it")
    fisheye = intr.distortion is not None and intr.distortion.model == "fisheye"
    hfov = math.degrees(w / intr.fx) if fisheye else math.degrees(2.0 * math.atan(w / (2.0 * intr.fx)))
    lo, hi = (HFOV_ERROR_DEG[0], 360.0) if fisheye else HFOV_ERROR_DEG
    text = f"fx {intr.fx:g} px gives a horizontal field of view of {hfov:.1f} deg on {w} px"
    if not lo <= hfov <= hi:
        raise CalibrationError(
            f"{where}: {text}, outside {lo:g}-{hi:g} deg: a focal length in other units (mm?) or for "
            "another image size; in px it is fx_mm * width_px / sensor_width_mm"
        )
    wlo, whi = HFOV_WARN_DEG if not fisheye else (HFOV_WARN_DEG[0], 240.0)
    if not wlo <= hfov <= whi:
        notes.append(f"{where}: {text}, outside the usual {wlo:g}-{whi:g} deg: check the focal length "
                     "(distances scale with it)")
    return notes


def kitti_reduction(sizes: Iterable[tuple[int, int]], width: int, height: int) -> tuple[int, float] | None:
    """The integer ``n`` with frames of ``width x height`` = one of ``sizes`` / ``n`` (within 2 px).

    Returns ``(n, largest mismatch in px)``, or None when no ``n`` in 1..16 fits.
    """
    best: tuple[int, float] | None = None
    for W, H in sizes:
        for n in range(1, _MAX_REDUCTION + 1):
            miss = max(abs(width - W / n), abs(height - H / n))
            if miss <= 2.0 and (best is None or miss < best[1]):
                best = (n, miss)
    return best


# ====================================================================== fitting a file to the frames
def fit_to_frames(
    fx: float | None, fy: float | None, cx: float | None, cy: float | None, width_px: int, height_px: int, *,
    where: str, description: str, size_px: tuple[int | None, int | None] = (None, None),
    scale_sizes: tuple[tuple[int, int], ...] = (), hfov_deg: float | None = None,
    distortion: Distortion | None = None, size_tolerance_px: int = SIZE_TOLERANCE_PX, check: bool = True,
) -> ResolvedCamera:
    """A camera file's intrinsics for frames of ``width_px`` x ``height_px`` px, with warnings about them.

    KITTI (``scale_sizes``): the frames must be ``1/n`` of one of the sizes (module docstring), the
    intrinsics are divided by ``n``. Otherwise a stated size (``size_px``) must be the frames' up to
    ``size_tolerance_px`` a side (then the intrinsics are used unchanged, with a warning: OpenCV's
    even-size crop of a video). Values: the focal length from ``hfov_deg``, the principal point at
    the image centre when not given. With ``check``, the result is checked by :func:`plausibility_notes`.

    Raises
    ------
    CalibrationError
        Another image size, frames that are no integer fraction of a KITTI size, implausible intrinsics.
    """
    w, h = int(width_px), int(height_px)
    notes: list[str] = []
    desc = description
    if fx is None:  # a field of view
        fx = fy = (w / 2.0) / math.tan(math.radians(float(hfov_deg or 0.0)) / 2.0)
        half = math.radians(float(hfov_deg or 0.0)) / 2.0
        per_deg = 100.0 * (math.pi / 360.0) / (math.sin(half) * math.cos(half))  # d fx / fx per degree
        notes.append(f"--hfov-deg {hfov_deg:g} gives fx = fy = {fx:.1f} px on {w} px: every distance scales "
                     f"with the focal length (a field of view 1 deg too wide makes them {per_deg:.1f} % "
                     "short); calibrate the camera when you can (docs/camera_files.md)")
    fy = fx if fy is None else fy
    cx = (w - 1) / 2.0 if cx is None else cx
    cy = (h - 1) / 2.0 if cy is None else cy
    if scale_sizes:
        fit = kitti_reduction(scale_sizes, w, h)
        if fit is None:
            sizes = ", ".join(f"{a}x{b}" for a, b in scale_sizes)
            raise CalibrationError(
                f"{where}: the {desc} intrinsics are for {sizes} px images; frames of {w}x{h} px are not an "
                "integer fraction 1/n of that (n = 1..16, within 2 px a side): resize the frames, or write a "
                "plain intrinsics JSON for them (docs/camera_files.md)"
            )
        n, miss = fit
        fx, fy, cx, cy = fx / n, fy / n, cx / n, cy / n  # KITTI: the first two rows of P over n
        desc += "" if n == 1 else f", scaled 1/{n}"
        if miss >= 1.0:
            notes.append(f"{where}: frames of {w}x{h} px taken as 1/{n} of the KITTI size, {miss:.1f} px off "
                         "(cropped?)")
    else:
        for key, want, got in (("width_px", size_px[0], w), ("height_px", size_px[1], h)):
            if want is not None and abs(want - got) > size_tolerance_px:
                raise CalibrationError(f"{where}: {key} = {want} but the frames are {w}x{h} px; scale the "
                                       "intrinsics to the frames (or calibrate on them)")
        stated = (size_px[0] or w, size_px[1] or h)
        if stated != (w, h):
            notes.append(f"{where}: the frames are {w}x{h} px, the file says {stated[0]}x{stated[1]} px: "
                         "accepted "
                         f"as a crop of at most {size_tolerance_px} px (e.g. OpenCV's even-size crop of a "
                         "video), intrinsics unchanged")
    intr = CameraIntrinsics(fx=fx, fy=fy, cx=cx, cy=cy, width_px=w, height_px=h, distortion=distortion)
    if check:
        notes += plausibility_notes(intr, where)
    return ResolvedCamera(intr, tuple(notes), desc)
