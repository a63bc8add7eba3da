"""The camera-file formats: the plain intrinsics JSON, KITTI calibrations, OpenCV FileStorage, ROS.

The readers :func:`frontal3d.io.camera_file.load_camera_file` dispatches to, by content
(:func:`sniff_camera_format`), and the command-line values (:func:`values_fields`). Each returns
the keyword arguments of a :class:`~frontal3d.io.camera_file.CameraFile` (a dict), so this module
needs nothing of ``camera_file``; the checks they share are :mod:`frontal3d.io.camera_checks`.
Minimal examples of every format: ``docs/camera_files.md``.

KITTI (both formats hold four cameras; ``camera`` picks ``P<N>`` / ``P_rect_0<N>``): the tracking
calibration (``calib/SSSS.txt``) states no image size. Its matrices are for KITTI's full-resolution
images (:data:`~frontal3d.io.camera_checks.KITTI_FULL_SIZES_PX`, the sizes of the five recording
days); frames must be an
integer fraction ``1/n`` of one of them (``n = 1..16``, within 2 px a side), and the first two rows
of ``P`` are then divided by ``n`` (KITTI's own rule for resized images). The raw calibration
(``calib_cam_to_cam.txt``) states the rectified size ``S_rect_0<N>``; the same rule applies to it.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from frontal3d.errors import CalibrationError, InputDataError
from frontal3d.io.camera_checks import KITTI_FULL_SIZES_PX, check_keys, distortion_from, pinhole_from_matrix
from frontal3d.validation import read_text

__all__ = [
    "ACCEPTED_FORMATS",
    "PLAIN_KEYS",
    "sniff_camera_format",
    "sniff_camera_file",
    "read_kitti_text",
    "read_filestorage",
    "read_plain_json",
    "values_fields",
]

#: What ``--calib`` reads, for the message of a file it cannot read.
ACCEPTED_FORMATS = (
    "the JSON of `frontal3d calibrate`; a plain intrinsics JSON {\"fx\", \"fy\", \"cx\", \"cy\"} or "
    "{\"K\": [[...]]}; a KITTI tracking calib .txt (P0..P3) or KITTI raw calib_cam_to_cam.txt "
    "(P_rect_0N, S_rect_0N), both with --camera N; an OpenCV FileStorage .yaml/.xml (camera_matrix, "
    "distortion_coefficients, image_width, image_height); a ROS camera_info .yaml (camera_matrix or K, "
    "distortion_model, D); minimal examples in docs/camera_files.md"
)


# ====================================================================== sniffing
_KITTI_LINE = re.compile(r"^\s*(P[0-3]|P_rect_0[0-3])\s*:", re.MULTILINE)
_YAML_KEY = re.compile(r"^(camera_matrix|cameraMatrix|K|k|image_width|distortion_coefficients)\s*:",
                       re.MULTILINE)


def sniff_camera_format(path: Path, text: str) -> str:
    """``"json"``, ``"kitti"``, ``"filestorage"`` or ``""`` (unknown), from the content (then the suffix)."""
    head = text.lstrip("\ufeff \t\r\n")
    if head.startswith(("{", "[")):
        return "json"
    if head.startswith(("<", "%YAML", "---")) or _YAML_KEY.search(text):
        return "filestorage"
    if _KITTI_LINE.search(text):
        return "kitti"
    suffix = path.suffix.lower()
    by_suffix = {".json": "json", ".yaml": "filestorage", ".yml": "filestorage", ".xml": "filestorage"}
    return by_suffix.get(suffix, "")


def sniff_camera_file(path: str | Path) -> str:
    """The format of a camera file by its content: ``"json"``, ``"kitti"``, ``"filestorage"`` or ``""``.

    Raises
    ------
    InputDataError
        If the file does not exist.
    CalibrationError
        If it cannot be read as UTF-8 text.
    """
    p = Path(path)
    if not p.is_file():
        raise InputDataError(f"calibration: file not found: {str(p)!r}")
    return sniff_camera_format(p, read_text(p, what="camera file", error=CalibrationError))


# ====================================================================== KITTI
def _kitti_rows(text: str) -> dict[str, tuple[int, list[str]]]:
    rows: dict[str, tuple[int, list[str]]] = {}
    for lineno, line in enumerate(text.splitlines(), start=1):
        key, sep, rest = line.partition(":")
        if sep and key.strip() and " " not in key.strip():
            rows[key.strip()] = (lineno, rest.split())
    return rows


def _kitti_numbers(p: Path, rows: Mapping[str, tuple[int, list[str]]], key: str, n: int) -> np.ndarray:
    lineno, toks = rows[key]
    try:
        vals = np.array([float(t) for t in toks])
    except ValueError as exc:
        got = " ".join(toks)
        raise CalibrationError(f"{p}:{lineno}: {key}: expected {n} numbers, got {got!r:.80}") from exc
    if vals.size != n or not np.all(np.isfinite(vals)):
        raise CalibrationError(f"{p}:{lineno}: {key}: expected {n} finite numbers, got {vals.size}")
    return vals


def read_kitti_text(p: Path, text: str, camera: int | None) -> dict[str, Any]:
    """A KITTI tracking (``P0..P3``) or raw (``P_rect_0N``, ``S_rect_0N``) calibration, camera ``camera``.

    Returns the keyword arguments of a :class:`~frontal3d.io.camera_file.CameraFile` (module
    docstring: the image-size rule).

    Raises
    ------
    CalibrationError
        No camera chosen, a camera the file does not hold, malformed numbers.
    """
    rows = _kitti_rows(text)
    raw = any(k.startswith("P_rect_0") for k in rows)
    keys = [f"P_rect_0{c}" if raw else f"P{c}" for c in range(4)]
    have = [c for c, k in enumerate(keys) if k in rows]
    fmt = "KITTI raw calib_cam_to_cam" if raw else "KITTI tracking calib"
    if camera is None:
        raise CalibrationError(
            f"{p}: a {fmt} holds the cameras {have}: pass --camera N (2 = left colour, 3 = right colour)"
        )
    if camera not in range(4) or keys[camera] not in rows:
        raise CalibrationError(f"{p}: --camera {camera}: this {fmt} holds the cameras {have}")
    P = _kitti_numbers(p, rows, keys[camera], 12).reshape(3, 4)
    fx, fy, cx, cy = pinhole_from_matrix(P, f"{p}: {keys[camera]}")
    sizes = KITTI_FULL_SIZES_PX
    if raw:
        skey = f"S_rect_0{camera}"
        if skey not in rows:
            raise CalibrationError(f"{p}: missing {skey} (the rectified image size of camera {camera})")
        s = _kitti_numbers(p, rows, skey, 2)
        if not all(v == int(v) and 0 < v <= 100_000 for v in s):
            raise CalibrationError(f"{p}: {skey}: expected a positive image size in px, got {s.tolist()}")
        sizes = ((int(s[0]), int(s[1])),)
    return {
        "kind": "kitti_raw" if raw else "kitti_tracking", "fx_px": fx, "fy_px": fy, "cx_px": cx, "cy_px": cy,
        "scale_sizes": sizes, "camera": camera,
        "description": f"{fmt} {p.name}, {keys[camera]}",
    }  # fmt: skip


# ====================================================================== OpenCV FileStorage, ROS
def _storage(p: Path, text: str) -> Any:
    import cv2

    body = text.lstrip("\ufeff")
    if not body.lstrip().startswith("<"):
        lines = body.splitlines()
        if lines and lines[0].startswith("%YAML") and not lines[0].startswith("%YAML:1."):
            lines = lines[1:]  # a standard "%YAML 1.2" directive: OpenCV wants its own
        if not lines or not lines[0].startswith("%YAML:1."):
            lines.insert(0, "%YAML:1.0")
        body = "\n".join(lines) + "\n"
    try:
        fs = cv2.FileStorage(body, cv2.FILE_STORAGE_READ | cv2.FILE_STORAGE_MEMORY)
    except (cv2.error, SystemError) as exc:
        raise CalibrationError(
            f"{p}: not a readable YAML/XML camera file ({str(exc).strip().splitlines()[-1][:120]}); "
            f"accepted: {ACCEPTED_FORMATS}"
        ) from None
    if not fs.isOpened():
        raise CalibrationError(f"{p}: not a readable YAML/XML camera file; accepted: {ACCEPTED_FORMATS}")
    return fs


def _node(root: Any, *names: str) -> tuple[str, Any] | None:
    for n in names:
        node = root.getNode(n)
        if not node.empty() and not node.isNone():
            return n, node
    return None


def _numbers(node: Any, where: str) -> np.ndarray:
    """A matrix node: OpenCV's (``!!opencv-matrix``), a ROS map ``{rows, cols, data}`` or a sequence."""
    if node.isMap():
        data = node.getNode("data")
        if data.empty():
            raise CalibrationError(f"{where}: expected a matrix (rows, cols, data), got a map without data")
        if not node.getNode("dt").empty():  # an OpenCV matrix
            m = node.mat()
            return np.asarray(m if m is not None else [], dtype=np.float64).reshape(-1)
        node = data
    if node.isSeq():
        vals = [node.at(i) for i in range(node.size())]
        if not all(v.isReal() or v.isInt() for v in vals):
            raise CalibrationError(f"{where}: expected numbers")
        return np.array([v.real() for v in vals], dtype=np.float64)
    if node.isReal() or node.isInt():
        return np.array([node.real()])
    raise CalibrationError(f"{where}: expected a matrix or a list of numbers")


def read_filestorage(p: Path, text: str, camera: int | None) -> dict[str, Any]:
    """An OpenCV FileStorage YAML/XML or a ROS ``camera_info`` YAML (the calibration file or a message).

    Keys: the camera matrix ``camera_matrix`` (OpenCV's ``!!opencv-matrix`` or ROS's
    ``{rows, cols, data}``; ``cameraMatrix``, ``K`` or ``k`` of a message), the distortion
    ``distortion_coefficients`` (``distCoeffs``, ``D``, ``d``) with ``distortion_model``
    (``plumb_bob``, ``rational_polynomial``, ``equidistant``, ``fisheye``...; OpenCV's calibration
    sample says ``fisheye_model: 1``), the size ``image_width``/``image_height`` (``width``/``height``).
    The camera matrix is that of the raw (distorted) images; for a ROS ``image_rect`` stream write a
    plain intrinsics JSON from ``projection_matrix``.

    Returns the keyword arguments of a :class:`~frontal3d.io.camera_file.CameraFile`.
    """
    if camera is not None:
        raise CalibrationError(
            f"{p}: --camera {camera} selects a camera of a KITTI calib or folder; this file holds one camera"
        )
    import cv2

    fs = _storage(p, text)
    try:
        root = fs.root()
        if not root.isMap():
            raise CalibrationError(f"{p}: expected a YAML/XML map of keys (camera_matrix...), got a "
                                   f"{'list' if root.isSeq() else 'value'}; accepted: {ACCEPTED_FORMATS}")
        is_ros = "!!opencv-matrix" not in text and "opencv-matrix" not in text
        found = _node(root, "camera_matrix", "cameraMatrix", "K", "k")
        if found is None:
            raise CalibrationError(
                f"{p}: no camera matrix (camera_matrix, or K of a ROS message); found keys "
                f"{list(root.keys())}; accepted: {ACCEPTED_FORMATS}"
            )
        kname, knode = found
        K = _numbers(knode, f"{p}: {kname}")
        if K.size != 9:
            raise CalibrationError(f"{p}: {kname}: expected 9 numbers (3x3), got {K.size}")
        fx, fy, cx, cy = pinhole_from_matrix(K.reshape(3, 3), f"{p}: {kname}")
        dist = _node(root, "distortion_coefficients", "distCoeffs", "dist_coeffs", "D", "d")
        coeffs = None if dist is None else _numbers(dist[1], f"{p}: {dist[0]}")
        model_node = _node(root, "distortion_model")
        model = model_node[1].string() if model_node is not None and model_node[1].isString() else None
        fish = _node(root, "fisheye_model")
        if model is None and fish is not None and fish[1].real() == 1:
            model = "fisheye"
        size = {}
        for key, names in (("width_px", ("image_width", "width")), ("height_px", ("image_height", "height"))):
            n = _node(root, *names)
            if n is not None:
                v = n[1].real() if (n[1].isInt() or n[1].isReal()) else float("nan")
                if not (math.isfinite(v) and v == int(v) and 0 < v <= 100_000):
                    raise CalibrationError(f"{p}: {n[0]}: expected a positive image size in px, got {v!r}")
                size[key] = int(v)
    except (cv2.error, SystemError) as exc:  # a node of another type than the key's
        why = str(exc).strip().splitlines()[-1][:100]
        raise CalibrationError(f"{p}: not a readable camera file ({why}); accepted: "
                               f"{ACCEPTED_FORMATS}") from None
    finally:
        fs.release()
    distortion = distortion_from(model, coeffs, str(p))
    what = "ROS camera_info" if is_ros else "OpenCV FileStorage"
    return {
        "kind": "ros" if is_ros else "opencv", "fx_px": fx, "fy_px": fy, "cx_px": cx, "cy_px": cy,
        "width_px": size.get("width_px"), "height_px": size.get("height_px"), "distortion": distortion,
        "description": f"{what} {p.name}",
    }  # fmt: skip


# ====================================================================== the plain JSON, values
#: Keys of the plain intrinsics JSON.
PLAIN_KEYS: tuple[str, ...] = ("fx", "fy", "cx", "cy", "K", "width_px", "height_px", "camera_height_m",
                               "pitch_rad", "fps", "distortion", "distortion_model")
_DISTORTION_HINT = ('give the distortion as "distortion": [k1, k2, p1, p2, k3] (OpenCV\'s order), with '
                    '"distortion_model": "radtan" or "fisheye"')
_PLAIN_HINTS = {**{k: _DISTORTION_HINT for k in ("k1", "k2", "k3", "k4", "p1", "p2", "D", "d", "dist",
                                                  "dist_coeffs", "distCoeffs", "distortion_coefficients")},
                "camera_matrix": 'give the matrix as "K": [[fx, 0, cx], [0, fy, cy], [0, 0, 1]]',
                "pitch_deg": 'give the pitch in rad as "pitch_rad" (positive looking down)',
                "pitch": 'give the pitch in rad as "pitch_rad" (positive looking down)'}  # fmt: skip
#: Largest image side (px) and |pitch| (rad) a plain JSON may state (those of the calibration JSON).
_MAX_IMAGE_PX, _MAX_PITCH_RAD = 100_000, 0.5


def _num(raw: Mapping[str, Any], key: str, where: str) -> float:
    val = raw[key]
    if isinstance(val, bool) or not isinstance(val, int | float):
        text = repr(val) if not isinstance(val, int | str) or len(str(val)) < 80 else "a long value"
        raise CalibrationError(f"{where}: {key}: expected a number, got {text[:80]}")
    try:
        out = float(val)
    except OverflowError as exc:  # an integer beyond the float range
        raise CalibrationError(f"{where}: {key}: expected a finite number, got an integer of "
                               f"about {int(abs(int(val)).bit_length() * math.log10(2)) + 1} digits") from exc
    if not math.isfinite(out):
        raise CalibrationError(f"{where}: {key}: expected a finite number, got {val!r}")
    return out


def read_plain_json(p: Path, raw: dict[str, Any]) -> dict[str, Any]:
    """The plain intrinsics JSON (keys :data:`PLAIN_KEYS`; misspelt ones refused, :func:`check_keys`).

    Returns the keyword arguments of a :class:`~frontal3d.io.camera_file.CameraFile`.
    """
    where = str(p)
    check_keys(raw, PLAIN_KEYS, where, hints=_PLAIN_HINTS)
    if "K" in raw and not all(k in raw for k in ("fx", "fy", "cx", "cy")):
        K = raw["K"]
        if not (isinstance(K, list) and len(K) == 3 and all(isinstance(r, list) and len(r) == 3 for r in K)):
            raise CalibrationError(f"{where}: K: expected a 3x3 matrix (list of 3 rows of 3), got {K!r:.80}")
        cells = {f"K[{i}][{j}]": K[i][j] for i in range(3) for j in range(3)}
        num = [[_num(cells, f"K[{i}][{j}]", where) for j in range(3)] for i in range(3)]
        vals = dict(zip(("fx", "fy", "cx", "cy"), pinhole_from_matrix(num, f"{where}: K"), strict=True))
    else:
        missing = [k for k in ("fx", "fy", "cx", "cy") if k not in raw]
        if missing:
            raise CalibrationError(
                f"{where}: missing intrinsics {missing}; expected keys fx, fy, cx, cy (px) or K (3x3), "
                f"or a `frontal3d calibrate` file; found {sorted(raw)}"
            )
        vals = {k: _num(raw, k, where) for k in ("fx", "fy", "cx", "cy")}
    for k in ("fx", "fy"):
        if vals[k] <= 0:
            raise CalibrationError(f"{where}: {k}: expected a positive focal length in px, got {vals[k]!r}")
    opt = {k: _num(raw, k, where) for k in ("width_px", "height_px", "camera_height_m", "pitch_rad", "fps")
           if k in raw}  # fmt: skip
    for k in ("width_px", "height_px"):
        if k in opt and (opt[k] != int(opt[k]) or not 1 <= opt[k] <= _MAX_IMAGE_PX):
            raise CalibrationError(
                f"{where}: {k}: expected a positive integer of at most {_MAX_IMAGE_PX} px, got {raw[k]!r}"
            )
    for k, unit in (("camera_height_m", "height in m"), ("fps", "frame rate")):
        if k in opt and opt[k] <= 0:
            raise CalibrationError(f"{where}: {k}: expected a positive {unit}, got {raw[k]!r}")
    if "pitch_rad" in opt and abs(opt["pitch_rad"]) >= _MAX_PITCH_RAD:
        raise CalibrationError(
            f"{where}: pitch_rad: expected |pitch| < {_MAX_PITCH_RAD} rad, got {raw['pitch_rad']!r}"
        )
    dist, model = raw.get("distortion"), raw.get("distortion_model")
    if dist is not None and not (isinstance(dist, list) and all(
            isinstance(v, int | float) and not isinstance(v, bool) for v in dist)):  # fmt: skip
        raise CalibrationError(f"{where}: distortion: expected a list of numbers [k1, k2, p1, p2, k3], got "
                               f"{dist!r:.80}")
    if model is not None and not isinstance(model, str):
        raise CalibrationError(f"{where}: distortion_model: expected radtan or fisheye, got {model!r:.50}")
    size = {k: int(opt[k]) for k in ("width_px", "height_px") if k in opt}
    return {
        "kind": "intrinsics", **{f"{k}_px": vals[k] for k in ("fx", "fy", "cx", "cy")},
        "width_px": size.get("width_px"), "height_px": size.get("height_px"),
        **{k: opt.get(k) for k in ("camera_height_m", "pitch_rad", "fps")},
        "distortion": distortion_from(model, dist, where), "description": f"intrinsics JSON {p.name}",
    }  # fmt: skip


def values_fields(
    *, fx: float | None, fy: float | None, cx: float | None, cy: float | None, hfov_deg: float | None
) -> dict[str, Any]:
    """The camera of ``--fx --fy --cx --cy`` or ``--hfov-deg``, as keyword arguments of a CameraFile.

    ``fy`` defaults to ``fx`` (square pixels), ``cx, cy`` to the image centre; ``hfov_deg`` (the
    horizontal field of view, degrees) gives ``fx = fy = (w / 2) / tan(hfov / 2)`` at the frames'
    width ``w`` (:func:`fit_to_frames`, with a warning that every distance scales with it).

    Raises
    ------
    CalibrationError
        Neither ``fx`` nor ``hfov_deg``, both, ``fy`` with ``hfov_deg``, a value that is not a finite
        number, a focal length that is not positive, a field of view outside (0, 180) degrees.
    """
    pairs = (("--fx", fx), ("--fy", fy), ("--cx", cx), ("--cy", cy), ("--hfov-deg", hfov_deg))
    given = {k: v for k, v in pairs if v is not None}
    for k, v in given.items():
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise CalibrationError(f"{k}: expected a finite number, got {v!r}")
    if fx is None and hfov_deg is None:
        raise CalibrationError(f"{', '.join(given) or 'no value'}: give the focal length too, --fx (px) or "
                               "--hfov-deg (the horizontal field of view)")
    if fx is not None and hfov_deg is not None:
        raise CalibrationError(f"give --fx or --hfov-deg, not both (--fx {fx:g}, --hfov-deg {hfov_deg:g})")
    if hfov_deg is not None and fy is not None:
        raise CalibrationError("--hfov-deg sets fx = fy (square pixels): give --fx and --fy instead")
    for k in ("--fx", "--fy"):
        if k in given and given[k] <= 0:
            raise CalibrationError(f"{k}: expected a positive focal length in px, got {given[k]!r}")
    if hfov_deg is not None and not 0 < hfov_deg < 180:
        raise CalibrationError(f"--hfov-deg: expected a field of view in (0, 180) deg, got {hfov_deg!r}")
    centre = ("" if cx is not None and cy is not None else " (principal point at the image centre)"
              if cx is None and cy is None else " (the other principal-point coordinate at the image centre)")
    f = {f"{k[2:]}_px": None if v is None else float(v) for k, v in pairs[:4]}
    return {"kind": "values", **f, "hfov_deg": None if hfov_deg is None else float(hfov_deg),
            "description": " ".join(f"{k} {v:g}" for k, v in given.items()) + centre}


