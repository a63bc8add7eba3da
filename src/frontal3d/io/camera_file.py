"""Camera files: the calibration JSON of ``frontal3d calibrate`` and the camera file of ``run``.

This module reads and writes them, and nothing else: it holds the :class:`Calibration` value
(intrinsics, camera height, pitch, the fitted contact-row model), its JSON format
(:func:`calibration_to_dict`, :func:`calibration_from_dict`, :func:`save_calibration`,
:func:`load_calibration`) and the camera file of ``frontal3d run --calib``
(:class:`CameraFile`, :func:`load_camera_file`). Fitting a calibration to ground truth is
:mod:`frontal3d.eval.calibration`.

The calibration (DESIGN.md §5) holds two vertical models mapping the contact row ``v`` (px) of an
object's ground-contact point to its depth ``Z`` (m, camera z axis; camera frame x right, y down,
z forward): the fitted double exponential ``v = c0 + a1 exp(−b1 Z) + a2 exp(−b2 Z)`` (paper
eq. 76), only trustworthy inside the depth range of its data, and the pinhole ground plane
``v = g s3 + v_h`` with ``g = fy H / cos θ`` and ``v_h = cy − fy tan θ`` (``s3 = 1/Z``), given by
the camera height ``H`` and the pitch ``θ`` (positive looking down).

:func:`load_calibration` rejects malformed files with a :class:`CalibrationError` naming the
key. Schema (version 1)::

    {"format": "frontal3d-calibration", "version": 1,
     "intrinsics": {"fx_px", "fy_px", "cx_px", "cy_px", "width_px", "height_px",
                    "distortion"?: [k1, k2, p1, p2, k3...], "distortion_model"?: "radtan" | "fisheye"},
     "camera_height_m": float > 0,
     "ground_plane": {"pitch_rad": float, "horizon_row_px"?: float, "gain_px_m"?: float},
     "double_exponential": null | {"a1_px", "b1_per_m", "a2_px", "b2_per_m", "c0_px"},
     "depth_range_m": null | [lo, hi],     # depths of the data the fit saw
     "source": str, "report"?: {...}}      # free-form fit report, not read back

``horizon_row_px`` and ``gain_px_m`` are derived from the pitch and written for readers; when
present they must agree with it. ``distortion`` (OpenCV's coefficients of the recorded frames) is
written when the intrinsics have lens distortion, e.g. a self-calibration of a distorted camera.

The camera file of ``frontal3d run --calib`` is read by :func:`load_camera_file`, the one reader
of every format it takes (dispatched by content): the calibration above, a plain intrinsics JSON,
a KITTI calibration, an OpenCV FileStorage or ROS ``camera_info`` YAML
(:mod:`frontal3d.io.camera_formats`); :meth:`CameraFile.resolve` fits it to the frames
(:mod:`frontal3d.io.camera_checks`). It is what :func:`frontal3d.pipeline.sources.open_source` uses.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from frontal3d.camera import CameraIntrinsics, Distortion
from frontal3d.errors import CalibrationError, InputDataError
from frontal3d.io.camera_checks import (
    SIZE_TOLERANCE_PX,
    ResolvedCamera,
    check_keys,
    distortion_from,
    fit_to_frames,
)
from frontal3d.io.camera_formats import (
    ACCEPTED_FORMATS,
    read_filestorage,
    read_kitti_text,
    read_plain_json,
    sniff_camera_file,
    values_fields,
)
from frontal3d.io.files import write_atomic
from frontal3d.models.observation import DoubleExponential, GroundPlane, VerticalModel
from frontal3d.validation import read_text

__all__ = [
    "CALIBRATION_FORMAT",
    "CALIBRATION_VERSION",
    "MAX_PITCH_RAD",
    "VerticalKind",
    "Calibration",
    "calibration_to_dict",
    "calibration_from_dict",
    "save_calibration",
    "load_calibration",
    "CameraFileKind",
    "SIZE_TOLERANCE_PX",
    "ResolvedCamera",
    "CameraFile",
    "camera_from_values",
    "sniff_camera_file",
    "load_camera_file",
]

CALIBRATION_FORMAT = "frontal3d-calibration"
CALIBRATION_VERSION = 1
#: Largest |pitch| a camera file may state (rad): the range GroundPlane accepts, and the range the
#: ground-plane fit of :mod:`frontal3d.eval.calibration` searches.
MAX_PITCH_RAD = 0.5
#: Largest image side a calibration may state (px).
_MAX_IMAGE_PX = 100_000
#: The contact-row models a calibration or camera file can give.
VerticalKind = Literal["fitted", "ground_plane"]


# ====================================================================== calibration value
@dataclass(frozen=True)
class Calibration:
    """A camera's calibration for distance estimation.

    Parameters
    ----------
    intrinsics : CameraIntrinsics
        Of the images the observations come from (px).
    camera_height_m : float
        Height of the optical centre above the road (m), > 0.
    pitch_rad : float
        Camera pitch, positive looking down (rad), ``|pitch| < 0.5``.
    double_exponential : DoubleExponential or None
        The fitted contact-row model, if any.
    depth_range_m : (float, float) or None
        Depth range (m) of the pairs the fits saw; the fitted model extrapolates outside it.
    source : str
        Where it came from (free text).
    """

    intrinsics: CameraIntrinsics
    camera_height_m: float
    pitch_rad: float = 0.0
    double_exponential: DoubleExponential | None = None
    depth_range_m: tuple[float, float] | None = None
    source: str = ""

    def __post_init__(self) -> None:
        if not isinstance(self.intrinsics, CameraIntrinsics):
            raise CalibrationError(
                f"intrinsics: expected a CameraIntrinsics, got {type(self.intrinsics).__name__}"
            )
        # GroundPlane validates height and pitch with clear messages.
        self.ground_plane  # noqa: B018
        if self.double_exponential is not None:
            _check_double_exponential(self.double_exponential, "double_exponential")
        if self.depth_range_m is not None:
            lo, hi = (float(v) for v in self.depth_range_m)
            if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo <= hi):
                raise CalibrationError(
                    f"depth_range_m: expected 0 < lo <= hi (m), got {self.depth_range_m!r}"
                )
            object.__setattr__(self, "depth_range_m", (lo, hi))

    @property
    def ground_plane(self) -> GroundPlane:
        """The pinhole ground plane with the calibrated pitch."""
        return GroundPlane(
            fy_px=self.intrinsics.fy, cy_px=self.intrinsics.cy,
            camera_height_m=self.camera_height_m, pitch_rad=self.pitch_rad,
        )  # fmt: skip

    def vertical_model(self, kind: VerticalKind) -> VerticalModel:
        """The contact-row model ``"fitted"`` (double exponential) or ``"ground_plane"``.

        Raises
        ------
        CalibrationError
            ``"fitted"`` without a fitted model, or an unknown kind.
        """
        if kind == "ground_plane":
            return self.ground_plane
        if kind == "fitted":
            if self.double_exponential is None:
                raise CalibrationError(
                    "this calibration has no fitted double-exponential model; use the ground plane"
                )
            return self.double_exponential
        raise CalibrationError(f"kind: expected 'fitted' or 'ground_plane', got {kind!r}")


def _check_double_exponential(m: DoubleExponential, where: str) -> None:
    vals = {"a1": m.a1, "b1": m.b1, "a2": m.a2, "b2": m.b2, "c0": m.c0}
    for k, val in vals.items():
        if not math.isfinite(float(val)):
            raise CalibrationError(f"{where}.{k}: expected a finite number, got {val!r}")
    for k in ("a1", "b1", "a2", "b2"):
        if vals[k] < 0:
            raise CalibrationError(f"{where}.{k}: expected >= 0 (a row falling with depth), got {vals[k]!r}")
    if m.a1 * m.b1 + m.a2 * m.b2 <= 0:
        raise CalibrationError(
            f"{where}: the row does not change with depth (a1 b1 + a2 b2 = 0); not invertible"
        )


def calibration_to_dict(cal: Calibration, *, report: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The JSON document of ``cal`` (schema in the module docstring)."""
    intr = cal.intrinsics
    gp = cal.ground_plane
    de = cal.double_exponential
    dist = {} if intr.distortion is None else {
        "distortion": [float(c) for c in intr.distortion.coefficients],
        "distortion_model": intr.distortion.model,
    }  # fmt: skip
    out: dict[str, Any] = {
        "format": CALIBRATION_FORMAT,
        "version": CALIBRATION_VERSION,
        "intrinsics": {
            "fx_px": intr.fx, "fy_px": intr.fy, "cx_px": intr.cx, "cy_px": intr.cy,
            "width_px": intr.width_px, "height_px": intr.height_px, **dist,
        },
        "camera_height_m": cal.camera_height_m,
        "ground_plane": {
            "pitch_rad": cal.pitch_rad,
            "horizon_row_px": float(gp.horizon_row_px),
            "gain_px_m": float(gp.gain_px_m),
        },
        "double_exponential": None if de is None else {
            "a1_px": de.a1, "b1_per_m": de.b1, "a2_px": de.a2, "b2_per_m": de.b2, "c0_px": de.c0,
        },
        "depth_range_m": None if cal.depth_range_m is None else list(cal.depth_range_m),
        "source": cal.source,
    }  # fmt: skip
    if report is not None:
        out["report"] = dict(report)
    return out


def _show(val: object, limit: int = 80) -> str:
    """``repr(val)`` cut to ``limit`` characters, also for integers too long to print."""
    try:
        text = repr(val)
    except ValueError:  # an integer beyond Python's int-to-str digit limit (4300)
        inside = "" if isinstance(val, int) else f"a {type(val).__name__} holding "
        text = f"{inside}an integer of thousands of digits"
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _get(d: Mapping[str, Any], key: str, where: str) -> Any:
    if key not in d:
        raise CalibrationError(f"{where}: missing key {key!r}; found {sorted(d)}")
    return d[key]


def _number(d: Mapping[str, Any], key: str, where: str) -> float:
    val = _get(d, key, where)
    if isinstance(val, bool) or not isinstance(val, int | float):
        raise CalibrationError(f"{where}.{key}: expected a number, got {_show(val)}")
    return _finite(val, f"{where}.{key}")


def _finite(val: int | float, where: str) -> float:
    try:
        out = float(val)
    except OverflowError as exc:  # an integer beyond the float range
        digits = int(abs(int(val)).bit_length() * math.log10(2)) + 1
        raise CalibrationError(
            f"{where}: expected a finite number, got an integer of about {digits} digits"
        ) from exc
    if not math.isfinite(out):
        raise CalibrationError(f"{where}: expected a finite number, got {val!r}")
    return out


def _integer(d: Mapping[str, Any], key: str, where: str) -> int:
    val = _get(d, key, where)
    if isinstance(val, bool) or not isinstance(val, int):
        raise CalibrationError(f"{where}.{key}: expected an integer, got {_show(val)}")
    return int(val)


def _object(d: Mapping[str, Any], key: str, where: str, *, nullable: bool = False) -> Any:
    val = _get(d, key, where)
    if val is None and nullable:
        return None
    if not isinstance(val, dict):
        raise CalibrationError(
            f"{where}.{key}: expected an object{' or null' if nullable else ''}, got {_show(val)}"
        )
    return val


#: The keys of the calibration JSON, per object ("" the top level); others are refused when they look
#: like a misspelling of one (:func:`~frontal3d.io.camera_checks.check_keys`) and ignored otherwise.
_CALIBRATION_KEYS = {
    "": ("format", "version", "intrinsics", "camera_height_m", "ground_plane", "double_exponential",
         "depth_range_m", "source", "report"),
    "intrinsics": ("fx_px", "fy_px", "cx_px", "cy_px", "width_px", "height_px", "distortion",
                   "distortion_model"),
    "ground_plane": ("pitch_rad", "horizon_row_px", "gain_px_m"),
    "double_exponential": ("a1_px", "b1_per_m", "a2_px", "b2_per_m", "c0_px"),
}


def calibration_from_dict(doc: Any, *, where: str = "calibration") -> Calibration:
    """Parse and validate a calibration JSON document.

    Parameters
    ----------
    doc : object
        The parsed JSON.
    where : str, keyword-only
        Prefix of error messages (e.g. the file name).

    Raises
    ------
    CalibrationError
        On a wrong format or version, a missing or misspelt key, a wrong type, a non-finite value, a
        focal length or camera height that is not positive, an inconsistent derived value.
    """
    if not isinstance(doc, dict):
        raise CalibrationError(f"{where}: expected a JSON object, got {type(doc).__name__}")
    check_keys(doc, _CALIBRATION_KEYS[""], where)
    fmt = _get(doc, "format", where)
    if fmt != CALIBRATION_FORMAT:
        raise CalibrationError(f"{where}.format: expected {CALIBRATION_FORMAT!r}, got {_show(fmt)}")
    version = _integer(doc, "version", where)
    if version != CALIBRATION_VERSION:
        raise CalibrationError(f"{where}.version: expected {CALIBRATION_VERSION}, got {_show(version)}")
    wi = f"{where}.intrinsics"
    intr_d = _object(doc, "intrinsics", where)
    check_keys(intr_d, _CALIBRATION_KEYS["intrinsics"], wi)
    fx, fy = _number(intr_d, "fx_px", wi), _number(intr_d, "fy_px", wi)
    for name, val in (("fx_px", fx), ("fy_px", fy)):
        if val <= 0:
            raise CalibrationError(f"{wi}.{name}: expected a positive focal length in px, got {val!r}")
    w, h = _integer(intr_d, "width_px", wi), _integer(intr_d, "height_px", wi)
    if not (0 < w <= _MAX_IMAGE_PX and 0 < h <= _MAX_IMAGE_PX):
        raise CalibrationError(
            f"{wi}: expected a positive image size of at most {_MAX_IMAGE_PX} px a side, got "
            f"{_show(w, 30)}x{_show(h, 30)} px"
        )
    dist, model = intr_d.get("distortion"), intr_d.get("distortion_model")
    if dist is not None and not isinstance(dist, list):
        raise CalibrationError(f"{wi}.distortion: expected a list of numbers [k1, k2, p1, p2, k3], got "
                               f"{_show(dist)}")  # fmt: skip
    if model is not None and model not in ("radtan", "fisheye"):
        raise CalibrationError(f"{wi}.distortion_model: expected radtan or fisheye, got {_show(model)}")
    intr = CameraIntrinsics(fx=fx, fy=fy, cx=_number(intr_d, "cx_px", wi),
                            cy=_number(intr_d, "cy_px", wi), width_px=w, height_px=h,
                            distortion=distortion_from(model, dist, f"{wi}.distortion"))  # fmt: skip
    height = _number(doc, "camera_height_m", where)
    if height <= 0:
        raise CalibrationError(f"{where}.camera_height_m: expected a positive height in m, got {height!r}")
    wg = f"{where}.ground_plane"
    gp_d = _object(doc, "ground_plane", where)
    check_keys(gp_d, _CALIBRATION_KEYS["ground_plane"], wg)
    pitch = _number(gp_d, "pitch_rad", wg)
    if abs(pitch) >= MAX_PITCH_RAD:
        raise CalibrationError(f"{wg}.pitch_rad: expected |pitch| < {MAX_PITCH_RAD} rad, got {pitch!r}")
    de_d = _object(doc, "double_exponential", where, nullable=True)
    de = None
    if de_d is not None:
        wd = f"{where}.double_exponential"
        check_keys(de_d, _CALIBRATION_KEYS["double_exponential"], wd)
        de = DoubleExponential(
            a1=_number(de_d, "a1_px", wd), b1=_number(de_d, "b1_per_m", wd),
            a2=_number(de_d, "a2_px", wd), b2=_number(de_d, "b2_per_m", wd),
            c0=_number(de_d, "c0_px", wd),
        )  # fmt: skip
        _check_double_exponential(de, wd)
    rng = _get(doc, "depth_range_m", where)
    depth_range = None
    if rng is not None:
        if not (isinstance(rng, list) and len(rng) == 2 and all(
                isinstance(r, int | float) and not isinstance(r, bool) for r in rng)):
            raise CalibrationError(f"{where}.depth_range_m: expected null or [lo, hi] in m, got {_show(rng)}")
        lo, hi = (_finite(r, f"{where}.depth_range_m[{i}]") for i, r in enumerate(rng))
        depth_range = (lo, hi)
    source = doc.get("source", "")
    if not isinstance(source, str):
        raise CalibrationError(f"{where}.source: expected a string, got {_show(source)}")
    try:
        cal = Calibration(intrinsics=intr, camera_height_m=height, pitch_rad=pitch,
                          double_exponential=de, depth_range_m=depth_range, source=source)
    except CalibrationError as exc:
        raise CalibrationError(f"{where}: {exc}") from exc
    gp = cal.ground_plane
    for key, derived in (("horizon_row_px", gp.horizon_row_px), ("gain_px_m", gp.gain_px_m)):
        if key in gp_d:
            val = _number(gp_d, key, wg)
            if abs(val - float(derived)) > 1e-6 * max(1.0, abs(float(derived))):
                raise CalibrationError(
                    f"{wg}.{key}: {val!r} disagrees with the value {float(derived)!r} derived from "
                    "pitch_rad, camera_height_m and the intrinsics; remove it or make it consistent"
                )
    return cal


def save_calibration(
    cal: Calibration, path: str | Path, *, report: Mapping[str, Any] | None = None
) -> Path:
    """Write ``cal`` (and an optional free-form ``report``) as JSON; returns the path."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    write_atomic(p, json.dumps(calibration_to_dict(cal, report=report), indent=2, allow_nan=False) + "\n")
    return p


def _read_json(path: str | Path) -> tuple[Path, Any]:
    """Parse a JSON file; every way it can be unreadable is an error of this module's family."""
    p = Path(path)
    if not p.is_file():
        raise InputDataError(f"calibration: file not found: {str(p)!r}")
    try:
        return p, json.loads(p.read_text())
    except (ValueError, UnicodeDecodeError) as exc:  # JSONDecodeError, or > 4300-digit integers
        raise CalibrationError(f"{p}: not valid JSON: {exc}") from exc
    except RecursionError as exc:
        raise CalibrationError(f"{p}: not valid JSON: nested too deeply") from exc


def load_calibration(path: str | Path) -> Calibration:
    """Read a calibration JSON file written by :func:`save_calibration`.

    Raises
    ------
    InputDataError
        If the file does not exist.
    CalibrationError
        If it is not valid JSON or not a valid calibration (the message names the key).
    """
    p, doc = _read_json(path)
    return calibration_from_dict(doc, where=str(p))


# ====================================================================== the camera file of `run`
CameraFileKind = Literal[
    "calibration", "intrinsics", "kitti_tracking", "kitti_raw", "opencv", "ros", "values"]  # fmt: skip


@dataclass(frozen=True)
class CameraFile:
    """A camera as ``frontal3d run --calib`` (or ``--fx``/``--hfov-deg``) gives it (:func:`load_camera_file`).

    Attributes
    ----------
    path : pathlib.Path or None
        The file; None for values given on the command line (:func:`camera_from_values`).
    kind : {"calibration", "intrinsics", "kitti_tracking", "kitti_raw", "opencv", "ros", "values"}
        A ``frontal3d calibrate`` file, a plain intrinsics JSON, a KITTI tracking or raw
        calibration, an OpenCV FileStorage YAML/XML, a ROS ``camera_info`` YAML, or command-line values.
    fx_px, fy_px : float or None
        Focal lengths (px); None only for values given as a field of view (``hfov_deg``).
    cx_px, cy_px : float or None
        Principal point (px); None only for values: the image centre ``((w - 1) / 2, (h - 1) / 2)``.
    width_px, height_px : int or None
        Image size the intrinsics are for (always given by a calibration); frames may differ by up
        to :data:`SIZE_TOLERANCE_PX` (with a warning).
    camera_height_m : float or None
        Height of the optical centre above the road (m).
    pitch_rad : float or None
        Camera pitch, positive looking down (rad).
    fps : float or None
        Frame rate of an image folder (intrinsics JSON only).
    calibration : Calibration or None
        The whole calibration (``kind == "calibration"``), with its fitted model if any.
    distortion : Distortion or None
        Lens distortion of the recorded frames.
    hfov_deg : float or None
        Horizontal field of view (degrees) the focal length comes from (values only).
    scale_sizes : tuple of (int, int)
        KITTI: the full-resolution sizes the intrinsics are for; frames must be an integer fraction
        ``1/n`` of one of them and the intrinsics are divided by ``n``
        (:mod:`frontal3d.io.camera_formats`).
    camera : int or None
        The KITTI camera read (``P<camera>``).
    description : str
        The format and what was read, for run summaries.
    """

    path: Path | None
    kind: CameraFileKind
    fx_px: float | None
    fy_px: float | None
    cx_px: float | None
    cy_px: float | None
    width_px: int | None = None
    height_px: int | None = None
    camera_height_m: float | None = None
    pitch_rad: float | None = None
    fps: float | None = None
    calibration: Calibration | None = None
    distortion: Distortion | None = None
    hfov_deg: float | None = None
    scale_sizes: tuple[tuple[int, int], ...] = ()
    camera: int | None = None
    description: str = ""

    @property
    def where(self) -> str:
        """The file's path, or ``"the command line"`` for values."""
        return str(self.path) if self.path is not None else "the command line"

    def resolve(self, width_px: int, height_px: int, *, size_tolerance_px: int = SIZE_TOLERANCE_PX,
                check: bool = True) -> ResolvedCamera:  # fmt: skip
        """The intrinsics for frames of ``width_px`` x ``height_px`` px, with warnings about them.

        A KITTI file is scaled to the frames (:attr:`scale_sizes`); a file stating another image size
        is refused unless the frames differ by at most ``size_tolerance_px`` a side (then its
        intrinsics are used unchanged, with a warning); values fill in the focal length from the field
        of view and the principal point at the image centre. With ``check`` the result is checked for
        plausibility (:func:`frontal3d.io.camera_checks.plausibility_notes`).

        Raises
        ------
        CalibrationError
            Another image size, frames that are no integer fraction of a KITTI size, implausible
            intrinsics.
        """
        return fit_to_frames(self.fx_px, self.fy_px, self.cx_px, self.cy_px, int(width_px), int(height_px),
                             where=self.where, description=self.description or self.where,
                             size_px=(self.width_px, self.height_px), scale_sizes=self.scale_sizes,
                             hfov_deg=self.hfov_deg, distortion=self.distortion,
                             size_tolerance_px=size_tolerance_px, check=check)  # fmt: skip

    def intrinsics(self, width_px: int, height_px: int) -> CameraIntrinsics:
        """The intrinsics for frames of ``width_px`` x ``height_px`` px (:meth:`resolve`, without its notes).

        Raises
        ------
        CalibrationError
            When the file states another image size (or see :meth:`resolve`).
        """
        return self.resolve(width_px, height_px).intrinsics

    def check_intrinsics(self, intrinsics: CameraIntrinsics, *, tol_px: float = 0.5) -> None:
        """Check that the file is for a camera with these intrinsics (KITTI: the sequence's own).

        Raises
        ------
        CalibrationError
            When a focal length or the principal point differs by more than ``tol_px`` px, or the
            image size differs.
        """
        w, h = intrinsics.width_px, intrinsics.height_px
        mine = self.resolve(w, h, size_tolerance_px=0, check=False).intrinsics
        off = {k: (float(getattr(mine, k)), float(getattr(intrinsics, k))) for k in ("fx", "fy", "cx", "cy")
               if abs(float(getattr(mine, k)) - float(getattr(intrinsics, k))) > tol_px}  # fmt: skip
        if off:
            raise CalibrationError(
                f"{self.where}: the file is for another camera or image scale: "
                + ", ".join(f"{k} {a:.3f} px vs {b:.3f} px" for k, (a, b) in off.items())
                + " (file vs images); calibrate on these images (e.g. the same --camera)"
            )

    def vertical_model(
        self, kind: VerticalKind, *, intrinsics: CameraIntrinsics, camera_height_m: float
    ) -> VerticalModel:
        """The contact-row model the file gives for images with ``intrinsics``.

        Parameters
        ----------
        kind : {"ground_plane", "fitted"}
            The pinhole ground plane with the file's pitch (0 when it has none), or the fitted double
            exponential of a calibration.
        intrinsics : CameraIntrinsics, keyword-only
            Of the frames.
        camera_height_m : float, keyword-only
            Height of the camera above the road (m), for the ground plane.

        Raises
        ------
        CalibrationError
            ``"fitted"`` from a file without a fitted model, or an unknown kind.
        """
        if kind == "ground_plane":
            return GroundPlane(fy_px=intrinsics.fy, cy_px=intrinsics.cy, camera_height_m=camera_height_m,
                               pitch_rad=self.pitch_rad or 0.0)  # fmt: skip
        if kind == "fitted":
            if self.calibration is None or self.calibration.double_exponential is None:
                what = "a calibration without one" if self.calibration is not None else (
                    "a plain intrinsics file" if self.kind == "intrinsics" else f"a {self.kind} camera")
                raise CalibrationError(
                    f"{self.where}: --vertical fitted needs the fitted double exponential of "
                    f"`frontal3d calibrate`; this is {what}"
                )
            return self.calibration.double_exponential
        raise CalibrationError(f"vertical: expected 'ground_plane' or 'fitted', got {kind!r}")


def camera_from_values(
    *, fx: float | None = None, fy: float | None = None, cx: float | None = None, cy: float | None = None,
    hfov_deg: float | None = None,
) -> CameraFile:
    """The camera of ``--fx --fy --cx --cy`` or ``--hfov-deg``, no file (``camera_formats.values_fields``).

    Raises
    ------
    CalibrationError
        Neither ``fx`` nor ``hfov_deg``, both, ``fy`` with ``hfov_deg``, a value out of range.
    """
    return CameraFile(path=None, **values_fields(fx=fx, fy=fy, cx=cx, cy=cy, hfov_deg=hfov_deg))


def load_camera_file(path: str | Path, *, camera: int | None = None) -> CameraFile:
    """Read the camera file of ``frontal3d run --calib``, in any format it accepts (by content).

    * the JSON ``frontal3d calibrate`` writes (``"format": "frontal3d-calibration"``, module
      docstring; read by :func:`calibration_from_dict`): intrinsics with the image size, camera
      height, pitch and, usually, the fitted double exponential;
    * a plain intrinsics JSON: ``fx, fy, cx, cy`` (px) -- or ``K``, a 3x3 matrix -- and optionally
      ``width_px, height_px`` (px), ``camera_height_m`` (m), ``pitch_rad`` (rad, positive down),
      ``fps`` (frames per second, for image folders), ``distortion`` (OpenCV's coefficients) and
      ``distortion_model`` (``"radtan"``, the default, or ``"fisheye"``)::

          {"fx": 721.5, "fy": 721.5, "cx": 609.6, "cy": 172.9, "camera_height_m": 1.65}

      A key that is not one of these is refused when it looks like a misspelling of one
      (``camera_height``: did you mean ``camera_height_m``?) and ignored with a warning otherwise;
    * a KITTI tracking calibration (``P0..P3``) or raw ``calib_cam_to_cam.txt`` (``P_rect_0N``,
      ``S_rect_0N``): ``camera`` picks the camera; the intrinsics are scaled to the frames
      (:mod:`frontal3d.io.camera_formats`);
    * an OpenCV FileStorage YAML/XML or a ROS ``camera_info`` YAML
      (:func:`~frontal3d.io.camera_formats.read_filestorage`), with the distortion.

    A skew in a camera matrix is dropped with a warning up to 1 % of ``fx`` and refused above
    (:func:`~frontal3d.io.camera_checks.pinhole_from_matrix`). Examples of every format:
    ``docs/camera_files.md``.

    Parameters
    ----------
    path : path
    camera : int, optional, keyword-only
        The camera of a KITTI file (required for one); refused for a file of one camera.

    Returns
    -------
    CameraFile

    Raises
    ------
    InputDataError
        If the file does not exist.
    CalibrationError
        A file of no accepted format (the message lists them); malformed values (the message names
        the key); a misspelt key; a KITTI file without ``camera``.
    """
    p = Path(path)
    fmt = sniff_camera_file(p)
    if fmt == "kitti":
        return CameraFile(path=p, **read_kitti_text(p, read_text(p, what="camera file"), camera))
    if fmt == "filestorage":
        return CameraFile(path=p, **read_filestorage(p, read_text(p, what="camera file"), camera))
    if fmt != "json":
        raise CalibrationError(f"{p}: not a camera file frontal3d reads; accepted: {ACCEPTED_FORMATS}")
    try:
        p, raw = _read_json(p)
    except CalibrationError as exc:
        raise CalibrationError(f"{exc}; accepted: {ACCEPTED_FORMATS}") from exc
    if camera is not None:
        raise CalibrationError(
            f"{p}: --camera {camera} selects a camera of a KITTI calib or folder; this JSON holds one camera"
        )
    if not isinstance(raw, dict):
        raise CalibrationError(
            f"{p}: expected a JSON object (fx, fy, cx, cy, or a `frontal3d calibrate` file), got "
            f"{type(raw).__name__}"
        )
    if not {"format", "intrinsics", "ground_plane", "double_exponential"} & set(raw):
        return CameraFile(path=p, **read_plain_json(p, raw))
    cal = calibration_from_dict(raw, where=str(p))
    intr = cal.intrinsics
    return CameraFile(
        path=p, kind="calibration", fx_px=intr.fx, fy_px=intr.fy, cx_px=intr.cx, cy_px=intr.cy,
        width_px=intr.width_px, height_px=intr.height_px, camera_height_m=cal.camera_height_m,
        pitch_rad=cal.pitch_rad, calibration=cal, distortion=intr.distortion,
        description=f"frontal3d calibration {p.name}",
    )  # fmt: skip
