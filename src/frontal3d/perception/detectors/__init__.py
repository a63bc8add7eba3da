"""Object detectors behind one :class:`~frontal3d.perception.detectors.base.Detector` protocol.

``ssd`` (default, offline, shipped weights), ``onnx`` (YOLOv5/v8/v11 exports), ``darknet``
(YOLOv3 cfg + weights) and ``ultralytics`` (optional package). :func:`build_detector` builds one
from the text the command line takes (``"ssd"``, ``"onnx:PATH"``, ``"darknet:CFG,WEIGHTS"``,
``"ultralytics:PATH"``; :func:`parse_detector_spec`), :func:`make_detector` by name and paths; the
modules are imported only when used.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from frontal3d.errors import InputDataError
from frontal3d.perception.detectors.base import VEHICLE_CLASSES, Detector, parse_classes

__all__ = [
    "DEFAULT_EXTEND_SCORES",
    "DEFAULT_SCORES",
    "DETECTOR_KINDS",
    "Detector",
    "DetectorSpec",
    "build_detector",
    "make_detector",
    "parse_classes",
    "parse_detector_spec",
    "score_thresholds",
]

DetectorKind = Literal["ssd", "onnx", "darknet", "ultralytics"]
#: The names :func:`make_detector` accepts.
DETECTOR_KINDS: tuple[str, ...] = ("ssd", "onnx", "darknet", "ultralytics")
#: The form of each kind in a detector spec (:func:`parse_detector_spec`).
SPEC_FORMS: dict[str, str] = {
    "ssd": "ssd", "onnx": "onnx:PATH", "darknet": "darknet:CFG,WEIGHTS", "ultralytics": "ultralytics:PATH",
}  # fmt: skip
#: Each kind's default minimum confidence (``--score``): what a detection needs to start a track.
DEFAULT_SCORES: dict[str, float] = {"ssd": 0.4, "onnx": 0.25, "darknet": 0.25, "ultralytics": 0.25}
#: The default floor of the two-threshold association (``--extend-score``): detections between it
#: and the start score only extend tracks. Kinds not listed: the start score (one threshold). None
#: is listed: on KITTI 0000 every floor from 0.1 to 0.3 under the SSD's 0.4 lowered the precision
#: and added id switches without raising the recall (docs/framework.md), so it is opt-in.
DEFAULT_EXTEND_SCORES: dict[str, float] = {}


@dataclass(frozen=True)
class DetectorSpec:
    """A parsed detector spec (:func:`parse_detector_spec`).

    Attributes
    ----------
    kind : {"ssd", "onnx", "darknet", "ultralytics"}
    weights : pathlib.Path or None
        The model file (for ``ssd``: an optional folder with its two files).
    config : pathlib.Path or None
        The Darknet ``.cfg``.
    names : pathlib.Path or None
        A Darknet ``.names`` file (the model's class names, one a line); default COCO's 80.
    """

    kind: str
    weights: Path | None = None
    config: Path | None = None
    names: Path | None = None


def parse_detector_spec(spec: str) -> DetectorSpec:
    """Parse a detector spec: ``ssd[:DIR]``, ``onnx:PATH``, ``darknet:CFG,WEIGHTS``, ``ultralytics:PATH``.

    Parameters
    ----------
    spec : str
        The kind, then after the first ``:`` its model file(s). ``darknet:WEIGHTS`` alone takes the
        cfg beside it (same name, suffix ``.cfg``), ``darknet:CFG,WEIGHTS,NAMES`` a model trained on
        other classes than COCO's (a ``.names`` file); ``ssd:DIR`` a folder holding the SSD files.

    Returns
    -------
    DetectorSpec
        ``(kind, weights, config)``; the files are not checked here.

    Raises
    ------
    InputDataError
        An unknown kind, a model file missing from the spec, or a malformed darknet pair.
    """
    text = str(spec).strip()
    kind, sep, rest = text.partition(":")
    kind = kind.strip().lower()
    forms = ", ".join(SPEC_FORMS.values())
    if kind not in DETECTOR_KINDS:
        raise InputDataError(f"detector: expected one of {forms}, got {spec!r}")
    rest = rest.strip()
    if kind == "ssd":
        return DetectorSpec("ssd", Path(rest) if rest else None, None)
    if not rest:
        raise InputDataError(
            f"the {kind!r} detector needs weights (a model file): give {SPEC_FORMS[kind]}, got {spec!r}"
        )
    if kind != "darknet":
        return DetectorSpec(kind, Path(rest), None)
    parts = [p.strip() for p in rest.split(",")]
    if len(parts) == 1:
        weights = Path(parts[0])
        return DetectorSpec("darknet", weights, weights.with_suffix(".cfg"))
    if len(parts) not in (2, 3) or not all(parts):
        raise InputDataError(
            f"detector: expected darknet:CFG,WEIGHTS (two paths, or a third: NAMES), got {spec!r}"
        )
    names = Path(parts[2]) if len(parts) == 3 else None
    return DetectorSpec("darknet", Path(parts[1]), Path(parts[0]), names)


def build_detector(
    spec: str | DetectorSpec = "ssd",
    *,
    classes: Sequence[str] = VEHICLE_CLASSES,
    score_threshold: float | None = None,
    tiles: int | None = None,
    enhance: str | None = None,
) -> Detector:
    """Build a detector from a spec (``--detector``, ``--classes``, ``--score``, ``--tiles``, ``--enhance``).

    Parameters
    ----------
    spec : str or DetectorSpec, default "ssd"
        ``ssd``, ``onnx:PATH``, ``darknet:CFG,WEIGHTS`` or ``ultralytics:PATH``
        (:func:`parse_detector_spec`).
    classes : sequence of str, default ("car", "bus", "truck"), keyword-only
        Class names kept (COCO names for the shipped SSD and COCO-trained models).
    score_threshold : float, optional, keyword-only
        Minimum confidence in ``[0, 1]`` (default: each detector's own: 0.4 for ``ssd``, 0.25 for
        the YOLO adapters).
    tiles : int, optional, keyword-only
        ``ssd`` only: windows side by side across the frame, each run at 300x300 (1: the whole
        frame in one pass); default ``round(aspect / 1.6)`` (2 for a KITTI frame, 1 for 16:9).
    enhance : str, optional, keyword-only
        Detector input conditioning, one of ``auto`` (default: dehaze a hazy frame, brighten a
        dark one), ``none``, ``clahe``, ``gamma``, ``stretch``, ``dehaze``: but for ``none`` the
        detector is wrapped in a
        :class:`~frontal3d.perception.detectors.conditioned.ConditionedDetector` (docs/adverse.md).

    With ``person`` and ``bicycle`` or ``motorcycle`` among the classes, the detector runs with the
    threshold :data:`~frontal3d.perception.detectors.riders.PARTNER_MIN_SCORE` inside a
    :class:`~frontal3d.perception.detectors.riders.RiderJoiningDetector`: a rider and the
    two-wheeler it sits on come out as one box of the two-wheeler's class, every other detection
    needs ``score_threshold`` as before.

    Returns
    -------
    Detector

    Raises
    ------
    InputDataError
        A malformed spec, a model file that does not exist, an unknown class, a score outside
        ``[0, 1]``, ``tiles`` for another kind than ``ssd`` or below 1, an unknown ``enhance``.
    DependencyError
        The detector's optional package is not installed (the message names the extra:
        ``pip install 'frontal3d[onnx]'``, ``pip install 'frontal3d[ultralytics]'``).
    """
    from frontal3d.perception.detectors.conditioned import ConditionedDetector, parse_enhance
    from frontal3d.perception.detectors.riders import PARTNER_MIN_SCORE, RiderJoiningDetector, joins_riders

    mode = parse_enhance(enhance)
    parsed = spec if isinstance(spec, DetectorSpec) else parse_detector_spec(spec)
    if joins_riders(classes):  # the inner detector lets low-scoring two-wheelers through to the join
        start = DEFAULT_SCORES[parsed.kind] if score_threshold is None else _check_score(score_threshold)
        inner = _build(parsed, classes=classes, score_threshold=min(start, PARTNER_MIN_SCORE), tiles=tiles)
        det: Detector = RiderJoiningDetector(inner, min_score=start)
    else:
        det = _build(parsed, classes=classes, score_threshold=score_threshold, tiles=tiles)
    return det if mode == "none" else ConditionedDetector(det, mode)


def _build(
    spec: str | DetectorSpec, *, classes: Sequence[str], score_threshold: float | None, tiles: int | None
) -> Detector:
    parsed = spec if isinstance(spec, DetectorSpec) else parse_detector_spec(spec)
    for what, path in (("model file", parsed.weights), ("Darknet cfg", parsed.config),
                       ("Darknet names file", parsed.names)):  # fmt: skip
        if path is None:
            continue
        if parsed.kind == "ssd":
            if not path.is_dir():
                raise InputDataError(f"detector ssd: model folder not found: {str(path)!r}")
        elif not path.is_file():
            raise InputDataError(f"detector {parsed.kind}: {what} not found: {str(path)!r}")
    if parsed.names is None:
        return make_detector(parsed.kind, weights=parsed.weights,  # type: ignore[arg-type]
                             config=parsed.config, score_threshold=score_threshold, classes=tuple(classes),
                             tiles=tiles)  # fmt: skip
    from frontal3d.perception.detectors.darknet import DarknetYoloDetector

    if tiles is not None:
        raise InputDataError(f"tiles: only the ssd detector tiles its input, got tiles={tiles!r} for darknet")
    model_names = [n.strip() for n in parsed.names.read_text().splitlines() if n.strip()]
    extra = {} if score_threshold is None else {"score_threshold": _check_score(score_threshold)}
    return DarknetYoloDetector(parsed.config, parsed.weights, classes=tuple(classes),  # type: ignore[arg-type]
                               class_names=model_names, **extra)  # fmt: skip


def score_thresholds(
    kind: str, *, score: float | None = None, extend_score: float | None = None
) -> tuple[float, float]:
    """The two thresholds of a detector kind: start a track, extend one (ByteTrack's high and low).

    Parameters
    ----------
    kind : str
        A detector kind (:data:`DETECTOR_KINDS`).
    score : float, optional, keyword-only
        Minimum confidence to start a track (default :data:`DEFAULT_SCORES`).
    extend_score : float, optional, keyword-only
        Minimum confidence to extend a track (default :data:`DEFAULT_EXTEND_SCORES`, else the start
        score); above the start score it is the start score.

    Returns
    -------
    (float, float)
        ``(start, floor)``: build the detector with ``score_threshold=floor`` and give the tracker
        ``start_score=start``.

    Raises
    ------
    InputDataError
        An unknown kind or a score outside ``[0, 1]``.
    """
    if kind not in DETECTOR_KINDS:
        raise InputDataError(f"detector: expected one of {list(DETECTOR_KINDS)}, got {kind!r}")
    start = DEFAULT_SCORES[kind] if score is None else _check_score(score)
    if extend_score is None:
        floor = DEFAULT_EXTEND_SCORES.get(kind, start)
    else:
        floor = _check_score(extend_score, "extend_score")
    return start, min(floor, start)


def _check_score(score_threshold: float, name: str = "score_threshold") -> float:
    if isinstance(score_threshold, bool) or not 0.0 <= float(score_threshold) <= 1.0:
        raise InputDataError(f"{name}: expected a confidence in [0, 1], got {score_threshold!r}")
    return float(score_threshold)


def make_detector(
    kind: DetectorKind = "ssd",
    *,
    weights: str | Path | None = None,
    config: str | Path | None = None,
    score_threshold: float | None = None,
    classes: tuple[str, ...] = VEHICLE_CLASSES,
    tiles: int | None = None,
) -> Detector:
    """Build a detector by name.

    Parameters
    ----------
    kind : {"ssd", "onnx", "darknet", "ultralytics"}, default "ssd"
        Which detector.
    weights : path, optional
        Model file: required for ``onnx``, ``darknet`` (``.weights``) and ``ultralytics``; for
        ``ssd`` an optional folder holding the two SSD files.
    config : path, optional
        Darknet ``.cfg``; default: ``weights`` with the suffix ``.cfg``.
    score_threshold : float, optional
        Minimum confidence in ``[0, 1]`` (default: each detector's own).
    classes : tuple of str, default ("car", "bus", "truck")
        COCO class names kept.
    tiles : int, optional
        ``ssd`` only: number of windows (1: the whole frame); default its ``layout="auto"``.

    Returns
    -------
    Detector

    Raises
    ------
    InputDataError
        On an unknown kind, missing weights, a bad score or tile count.
    DependencyError
        When the detector's package or model files are not installed.
    """
    if kind not in DETECTOR_KINDS:
        raise InputDataError(f"detector: expected one of {list(DETECTOR_KINDS)}, got {kind!r}")
    extra = {} if score_threshold is None else {"score_threshold": _check_score(score_threshold)}
    if tiles is not None:
        if kind != "ssd":
            raise InputDataError(
                f"tiles: only the ssd detector tiles its input, got tiles={tiles!r} for the {kind!r} detector"
            )
        if isinstance(tiles, bool) or int(tiles) != tiles or tiles < 1:
            raise InputDataError(f"tiles: expected an integer >= 1 (1: the whole frame), got {tiles!r}")
    if kind == "ssd":
        from frontal3d.perception.detectors.ssd_mobilenet import SsdMobilenetDetector

        layout = "auto" if tiles is None else "full" if int(tiles) == 1 else "tiles"
        return SsdMobilenetDetector(model_dir=weights, classes=classes, layout=layout,  # type: ignore[arg-type]
                                    n_tiles=2 if tiles is None else int(tiles), **extra)  # fmt: skip
    if weights is None:
        raise InputDataError(f"the {kind!r} detector needs weights (a model file); none given")
    if kind == "onnx":
        from frontal3d.perception.detectors.yolo_onnx import YoloOnnxDetector

        return YoloOnnxDetector(weights, classes=classes, **extra)
    if kind == "darknet":
        from frontal3d.perception.detectors.darknet import DarknetYoloDetector

        cfg = Path(config) if config is not None else Path(weights).with_suffix(".cfg")
        return DarknetYoloDetector(cfg, weights, classes=classes, **extra)
    from frontal3d.perception.detectors.ultralytics import UltralyticsDetector

    return UltralyticsDetector(weights, classes=classes, **extra)
