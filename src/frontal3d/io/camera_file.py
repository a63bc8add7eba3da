"""Camera files: the calibration JSON of ``frontal3d calibrate`` and the plain intrinsics JSON.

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
     "intrinsics": {"fx_px", "fy_px", "cx_px", "cy_px", "width_px", "height_px"},
     "camera_height_m": float > 0,
     "ground_plane": {"pitch_rad": float, "horizon_row_px"?: float, "gain_px_m"?: float},
     "double_exponential": null | {"a1_px", "b1_per_m", "a2_px", "b2_per_m", "c0_px"},
     "depth_range_m": null | [lo, hi],     # depths of the data the fit saw
     "source": str, "report"?: {...}}      # free-form fit report, not read back

``horizon_row_px`` and ``gain_px_m`` are derived from the pitch and written for readers; when
present they must agree with it.

The camera file of ``frontal3d run --calib`` is read by :func:`load_camera_file`, the one reader
of both formats: the calibration above, or a plain intrinsics JSON (documented there). It is
what :mod:`frontal3d.pipeline.framework` uses.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from frontal3d.camera import CameraIntrinsics
from frontal3d.errors import CalibrationError, InputDataError
from frontal3d.io.files import write_atomic
from frontal3d.models.observation import DoubleExponential, GroundPlane, VerticalModel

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
    "CameraFile",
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
    out: dict[str, Any] = {
        "format": CALIBRATION_FORMAT,
        "version": CALIBRATION_VERSION,
        "intrinsics": {
            "fx_px": intr.fx, "fy_px": intr.fy, "cx_px": intr.cx, "cy_px": intr.cy,
            "width_px": intr.width_px, "height_px": intr.height_px,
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
        On a wrong format or version, a missing key, a wrong type, a non-finite value, a focal
        length or camera height that is not positive, an inconsistent derived value.
    """
    if not isinstance(doc, dict):
        raise CalibrationError(f"{where}: expected a JSON object, got {type(doc).__name__}")
    fmt = _get(doc, "format", where)
    if fmt != CALIBRATION_FORMAT:
        raise CalibrationError(f"{where}.format: expected {CALIBRATION_FORMAT!r}, got {_show(fmt)}")
    version = _integer(doc, "version", where)
    if version != CALIBRATION_VERSION:
        raise CalibrationError(f"{where}.version: expected {CALIBRATION_VERSION}, got {_show(version)}")
    wi = f"{where}.intrinsics"
    intr_d = _object(doc, "intrinsics", where)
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
    intr = CameraIntrinsics(fx=fx, fy=fy, cx=_number(intr_d, "cx_px", wi),
                            cy=_number(intr_d, "cy_px", wi), width_px=w, height_px=h)
    height = _number(doc, "camera_height_m", where)
    if height <= 0:
        raise CalibrationError(f"{where}.camera_height_m: expected a positive height in m, got {height!r}")
    wg = f"{where}.ground_plane"
    gp_d = _object(doc, "ground_plane", where)
    pitch = _number(gp_d, "pitch_rad", wg)
    if abs(pitch) >= MAX_PITCH_RAD:
        raise CalibrationError(f"{wg}.pitch_rad: expected |pitch| < {MAX_PITCH_RAD} rad, got {pitch!r}")
    de_d = _object(doc, "double_exponential", where, nullable=True)
    de = None
    if de_d is not None:
        wd = f"{where}.double_exponential"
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
@dataclass(frozen=True)
class CameraFile:
    """A camera file as ``frontal3d run --calib`` reads it (:func:`load_camera_file`).

    Attributes
    ----------
    path : pathlib.Path
    kind : {"calibration", "intrinsics"}
        A ``frontal3d calibrate`` file, or a plain intrinsics JSON.
    fx_px, fy_px, cx_px, cy_px : float
        Intrinsics (px).
    width_px, height_px : int or None
        Image size the intrinsics are for (always given by a calibration).
    camera_height_m : float or None
        Height of the optical centre above the road (m).
    pitch_rad : float or None
        Camera pitch, positive looking down (rad).
    fps : float or None
        Frame rate of an image folder (intrinsics JSON only).
    calibration : Calibration or None
        The whole calibration (``kind == "calibration"``), with its fitted model if any.
    """

    path: Path
    kind: Literal["calibration", "intrinsics"]
    fx_px: float
    fy_px: float
    cx_px: float
    cy_px: float
    width_px: int | None = None
    height_px: int | None = None
    camera_height_m: float | None = None
    pitch_rad: float | None = None
    fps: float | None = None
    calibration: Calibration | None = None

    def intrinsics(self, width_px: int, height_px: int) -> CameraIntrinsics:
        """The intrinsics for frames of ``width_px`` x ``height_px`` px.

        Raises
        ------
        CalibrationError
            When the file states another image size.
        """
        for key, want, got in (("width_px", self.width_px, width_px),
                               ("height_px", self.height_px, height_px)):  # fmt: skip
            if want is not None and want != got:
                raise CalibrationError(
                    f"{self.path}: {key} = {want} but the frames are {width_px}x{height_px} px; scale "
                    "the intrinsics to the frames (or calibrate on them)"
                )
        return CameraIntrinsics(fx=self.fx_px, fy=self.fy_px, cx=self.cx_px, cy=self.cy_px,
                                width_px=int(width_px), height_px=int(height_px))  # fmt: skip

    def check_intrinsics(self, intrinsics: CameraIntrinsics, *, tol_px: float = 0.5) -> None:
        """Check that the file is for a camera with these intrinsics (KITTI: the sequence's own).

        Raises
        ------
        CalibrationError
            When a focal length or the principal point differs by more than ``tol_px`` px, or the
            image size differs.
        """
        ours = {"fx": self.fx_px, "fy": self.fy_px, "cx": self.cx_px, "cy": self.cy_px}
        off = {k: (v, float(getattr(intrinsics, k))) for k, v in ours.items()
               if abs(v - float(getattr(intrinsics, k))) > tol_px}  # fmt: skip
        if off:
            raise CalibrationError(
                f"{self.path}: the file is for another camera or image scale: "
                + ", ".join(f"{k} {a:.3f} px vs {b:.3f} px" for k, (a, b) in off.items())
                + " (file vs images); calibrate on these images (e.g. the same --camera)"
            )
        self.intrinsics(intrinsics.width_px, intrinsics.height_px)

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
                what = "a plain intrinsics file" if self.calibration is None else "a calibration without one"
                raise CalibrationError(
                    f"{self.path}: --vertical fitted needs the fitted double exponential of "
                    f"`frontal3d calibrate`; this is {what}"
                )
            return self.calibration.double_exponential
        raise CalibrationError(f"vertical: expected 'ground_plane' or 'fitted', got {kind!r}")


def _plain_number(raw: Mapping[str, Any], key: str, where: str) -> float:
    val = raw[key]
    if isinstance(val, bool) or not isinstance(val, int | float):
        raise CalibrationError(f"{where}: {key}: expected a number, got {_show(val)}")
    return _finite(val, f"{where}: {key}")


def _intrinsics_file(p: Path, raw: dict[str, Any]) -> CameraFile:
    where = str(p)
    vals: dict[str, float] = {}
    if "K" in raw and not all(k in raw for k in ("fx", "fy", "cx", "cy")):
        K = raw["K"]
        rows = K if isinstance(K, list) and len(K) == 3 and all(isinstance(r, list) and len(r) == 3
                                                               for r in K) else None  # fmt: skip
        if rows is None:
            raise CalibrationError(f"{where}: K: expected a 3x3 matrix (list of 3 rows of 3), got {_show(K)}")
        cells = {f"K[{i}][{j}]": rows[i][j] for i in range(3) for j in range(3)}
        num = {k: _plain_number(cells, k, where) for k in cells}
        vals = {"fx": num["K[0][0]"], "fy": num["K[1][1]"], "cx": num["K[0][2]"], "cy": num["K[1][2]"]}
    else:
        missing = [k for k in ("fx", "fy", "cx", "cy") if k not in raw]
        if missing:
            raise CalibrationError(
                f"{where}: missing intrinsics {missing}; expected keys fx, fy, cx, cy (px) or K (3x3), "
                f"or a `frontal3d calibrate` file; found {sorted(raw)}"
            )
        vals = {k: _plain_number(raw, k, where) for k in ("fx", "fy", "cx", "cy")}
    for k in ("fx", "fy"):
        if vals[k] <= 0:
            raise CalibrationError(f"{where}: {k}: expected a positive focal length in px, got {vals[k]!r}")
    opt = {k: _plain_number(raw, k, where) for k in ("width_px", "height_px", "camera_height_m", "pitch_rad",
                                                     "fps") if k in raw}  # fmt: skip
    size: dict[str, int] = {}
    for k in ("width_px", "height_px"):
        if k in opt:
            if opt[k] != int(opt[k]) or not 1 <= opt[k] <= _MAX_IMAGE_PX:
                raise CalibrationError(
                    f"{where}: {k}: expected a positive integer of at most {_MAX_IMAGE_PX} px, got {raw[k]!r}"
                )
            size[k] = int(opt[k])
    for k, unit in (("camera_height_m", "height in m"), ("fps", "frame rate")):
        if k in opt and opt[k] <= 0:
            raise CalibrationError(f"{where}: {k}: expected a positive {unit}, got {raw[k]!r}")
    if "pitch_rad" in opt and abs(opt["pitch_rad"]) >= MAX_PITCH_RAD:
        raise CalibrationError(
            f"{where}: pitch_rad: expected |pitch| < {MAX_PITCH_RAD} rad, got {raw['pitch_rad']!r}"
        )
    return CameraFile(
        path=p, kind="intrinsics", fx_px=vals["fx"], fy_px=vals["fy"], cx_px=vals["cx"], cy_px=vals["cy"],
        width_px=size.get("width_px"), height_px=size.get("height_px"),
        camera_height_m=opt.get("camera_height_m"), pitch_rad=opt.get("pitch_rad"), fps=opt.get("fps"),
    )  # fmt: skip


def load_camera_file(path: str | Path) -> CameraFile:
    """Read the camera file of ``frontal3d run --calib``: a calibration, or plain intrinsics.

    Two formats, told apart by the ``"format"`` key:

    * the JSON ``frontal3d calibrate`` writes (``"format": "frontal3d-calibration"``, module
      docstring; read by :func:`calibration_from_dict`): intrinsics with the image size, camera
      height, pitch and, usually, the fitted double exponential;
    * a plain intrinsics JSON: ``fx, fy, cx, cy`` (px) -- or ``K``, a 3x3 matrix -- and optionally
      ``width_px, height_px`` (px), ``camera_height_m`` (m), ``pitch_rad`` (rad, positive down) and
      ``fps`` (frames per second, for image folders)::

          {"fx": 721.5, "fy": 721.5, "cx": 609.6, "cy": 172.9, "camera_height_m": 1.65}

    Returns
    -------
    CameraFile

    Raises
    ------
    InputDataError
        If the file does not exist.
    CalibrationError
        Malformed JSON; missing, non-numeric, non-finite or out-of-range values (the message names
        the key); a ``"format"`` other than the calibration's.
    """
    p, raw = _read_json(path)
    if not isinstance(raw, dict):
        raise CalibrationError(
            f"{p}: expected a JSON object (fx, fy, cx, cy, or a `frontal3d calibrate` file), got "
            f"{type(raw).__name__}"
        )
    if "format" not in raw:
        return _intrinsics_file(p, raw)
    cal = calibration_from_dict(raw, where=str(p))
    intr = cal.intrinsics
    return CameraFile(
        path=p, kind="calibration", fx_px=intr.fx, fy_px=intr.fy, cx_px=intr.cx, cy_px=intr.cy,
        width_px=intr.width_px, height_px=intr.height_px, camera_height_m=cal.camera_height_m,
        pitch_rad=cal.pitch_rad, calibration=cal,
    )  # fmt: skip
