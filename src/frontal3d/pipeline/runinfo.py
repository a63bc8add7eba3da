"""What shaped a run's distances, said once: the run summary's rows and ``run.json``.

:func:`describe_setup` collects every value a run's distances depend on and where it came from --
the intrinsics (a camera file, the KITTI sequence, command-line values, with the image size and the
field of view), the lens distortion, the camera height and the pitch (an option, the camera file,
or the default: KITTI's 1.65 m, level), the contact-row model and the frame times.
:func:`setup_rows` turns it into the lines of a run summary; :func:`run_document` and
:func:`write_run_json` write ``run.json`` into an output folder: the versions (frontal3d, numpy,
OpenCV, Python), the command and its options, that setup and the warnings of the run.
"""

from __future__ import annotations

import json
import math
import platform
from collections.abc import Mapping, Sequence
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np

from frontal3d.camera import DEFAULT_CAMERA_HEIGHT_M
from frontal3d.io.files import write_atomic
from frontal3d.models.observation import GroundPlane, VerticalModel
from frontal3d.pipeline.estimation import EstimatorConfig
from frontal3d.pipeline.sources import OpenedSource, describe_vertical

__all__ = ["RUN_JSON", "versions", "describe_setup", "setup_rows", "run_document", "write_run_json"]

#: The file every command writes into its output folder.
RUN_JSON = "run.json"
_DEFAULT_HEIGHT = f"default: KITTI's {DEFAULT_CAMERA_HEIGHT_M:g} m; --camera-height-m to set"
_DEFAULT_PITCH = "default: level; --pitch-deg to set"


def versions() -> dict[str, str]:
    """The versions of frontal3d, numpy, OpenCV and Python."""
    import cv2

    try:
        own = metadata.version("frontal3d")
    except metadata.PackageNotFoundError:  # a source checkout on PYTHONPATH
        own = "unknown (not installed)"
    return {"frontal3d": own, "numpy": np.__version__, "opencv": cv2.__version__,
            "python": platform.python_version()}  # fmt: skip


def describe_setup(
    source: OpenedSource, model: VerticalModel, *, config: EstimatorConfig | None = None
) -> dict[str, Any]:
    """Every default and value that shapes the distances of a run on ``source``, with its origin.

    Parameters
    ----------
    source : OpenedSource
        From :func:`~frontal3d.pipeline.sources.open_source` (its ``*_source`` attributes and
        ``timing`` say where each value came from).
    model : VerticalModel
        The run's contact-row model (:meth:`OpenedSource.vertical_model`).
    config : EstimatorConfig, optional, keyword-only
        The estimator settings (whether the horizon row is estimated online from the pitch).

    Returns
    -------
    dict
        ``source``, ``intrinsics`` (px, the horizontal field of view in degrees, ``source``),
        ``distortion`` (None or ``model`` and ``coefficients``), ``camera_height_m`` and ``pitch``
        (``value``/``rad``, ``deg``, ``source``), ``contact_row``, ``frame_times``; JSON-ready.
    """
    intr = source.intrinsics
    d = intr.distortion
    gp = model if isinstance(model, GroundPlane) else None
    height = gp.camera_height_m if gp is not None else (source.camera_height_m or DEFAULT_CAMERA_HEIGHT_M)
    h_src = source.camera_height_source if source.camera_height_source != "default" else _DEFAULT_HEIGHT
    pitch = float(gp.pitch_rad) if gp is not None else float(source.pitch_rad or 0.0)
    p_src = source.pitch_source if source.pitch_source != "default" else _DEFAULT_PITCH
    if gp is None:
        p_src += " (not used: the fitted contact-row model)"
    elif config is None or config.estimate_horizon:
        p_src += "; the horizon row is estimated online from it"
    cam = source.camera_file
    return {
        "source": {"kind": source.kind, "path": str(source.path), "frames": source.n_frames,
                   "image_size_px": [intr.width_px, intr.height_px]},
        "intrinsics": {"fx_px": intr.fx, "fy_px": intr.fy, "cx_px": intr.cx, "cy_px": intr.cy,
                       "width_px": intr.width_px, "height_px": intr.height_px,
                       "hfov_deg": math.degrees(2.0 * math.atan(intr.width_px / (2.0 * intr.fx))),
                       "source": source.intrinsics_source or (cam.where if cam is not None else ""),
                       "camera_file": None if cam is None or cam.path is None else str(cam.path)},
        "distortion": None if d is None else {"model": d.model, "coefficients": list(d.coefficients)},
        "camera_height_m": {"value": float(height), "source": h_src},
        "pitch": {"rad": pitch, "deg": math.degrees(pitch), "source": p_src},
        "contact_row": describe_vertical(model),
        "frame_times": {"source": source.timing, "dt_s": source.dt_s},
    }  # fmt: skip


def setup_rows(setup: Mapping[str, Any]) -> list[tuple[str, str]]:
    """The run summary's lines of a :func:`describe_setup` (item, value)."""
    i = setup["intrinsics"]
    d = setup["distortion"]
    h, p, t = setup["camera_height_m"], setup["pitch"], setup["frame_times"]
    dist = "none" if d is None else f"{d['model']} " + " ".join(f"{c:.4g}" for c in d["coefficients"]) + (
        " (boxes undistorted)")  # fmt: skip
    return [
        ("camera", f"fx {i['fx_px']:.2f} fy {i['fy_px']:.2f} cx {i['cx_px']:.2f} cy {i['cy_px']:.2f} px, "
                   f"{i['width_px']}x{i['height_px']} px, hfov {i['hfov_deg']:.1f}°; {i['source']}"),
        ("distortion", dist),
        ("camera height", f"{h['value']:g} m ({h['source']})"),
        ("pitch", f"{p['deg']:+.3f}° ({p['source']})"),
        ("frame times", f"{t['source']}; dt {1000.0 * t['dt_s']:.1f} ms"),
    ]  # fmt: skip


def _plain(value: Any) -> Any:
    """JSON-ready: paths as text, numpy scalars as numbers, non-finite floats as None."""
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if value is None or isinstance(value, bool | int | float | str):
        return value
    return str(value)


def run_document(
    command: str,
    *,
    options: Mapping[str, Any],
    argv: Sequence[str] = (),
    setup: Mapping[str, Any] | None = None,
    warnings: Sequence[str] = (),
    status: str = "completed",
    error: str | None = None,
    extra: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """The content of ``run.json``.

    Parameters
    ----------
    command : str
        ``"run"``, ``"evaluate"``, ``"demo"``, ``"track"``.
    options : mapping, keyword-only
        The command's options as given (defaults included).
    argv : sequence of str, keyword-only
        The command line.
    setup : mapping, optional, keyword-only
        :func:`describe_setup` (the calibration used, with its sources).
    warnings : sequence of str, keyword-only
        The warnings the run logged.
    status : str, keyword-only
        ``"completed"``, ``"interrupted"``, ``"failed"``...
    error : str, optional, keyword-only
        The error a failed run stopped with.
    extra : mapping, optional, keyword-only
        More, per command.
    """
    doc: dict[str, Any] = {
        "format": "frontal3d-run", "version": 1, "command": command, "status": status, "versions": versions(),
        "argv": list(argv), "options": dict(options), "setup": None if setup is None else dict(setup),
        "warnings": list(warnings),
    }  # fmt: skip
    if error is not None:
        doc["error"] = error
    if extra:
        doc.update(extra)
    return _plain(doc)


def write_run_json(folder: str | Path, doc: Mapping[str, Any]) -> Path:
    """Write ``doc`` (:func:`run_document`) as ``folder/run.json`` (atomically); returns the path."""
    return write_atomic(Path(folder) / RUN_JSON, json.dumps(_plain(doc), indent=2, allow_nan=False) + "\n")
