"""YOLOv3 / YOLOv3-tiny (Darknet ``.cfg`` + ``.weights``) through ``cv2.dnn.readNetFromDarknet``.

The user supplies both files; nothing is downloaded. OpenCV's YOLO layers output rows
``[cx, cy, w, h, objectness, objectness x class score...]`` normalised to the network input; the
image is resized to the input (Darknet/AlexeyAB default) or, with ``letterbox=True``, letterboxed
(pjreddie's ``letterbox_image``) and the letterbox undone on the boxes.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import cv2
import numpy as np
from numpy.typing import NDArray

from frontal3d.errors import InputDataError
from frontal3d.perception.detections import Detections
from frontal3d.perception.detectors.base import (
    COCO_NAMES,
    VEHICLE_CLASSES,
    Letterbox,
    check_frame,
    class_ids_for,
    letterbox,
)
from frontal3d.perception.detectors.riders import suppression_groups

__all__ = ["DarknetYoloDetector", "read_darknet_input_size"]


def read_darknet_input_size(cfg: str | Path) -> tuple[int, int]:
    """The ``[net]`` ``width`` and ``height`` (px) of a Darknet ``.cfg`` file."""
    values: dict[str, str] = {}
    section = None
    for raw in Path(cfg).read_text().splitlines():
        line = raw.split("#", 1)[0].split(";", 1)[0].strip()
        if not line:
            continue
        if line.startswith("["):
            if section is not None:
                break  # only the first section matters
            section = line.strip("[]").strip().lower()
            continue
        if section in ("net", "network") and "=" in line:
            key, val = (t.strip() for t in line.split("=", 1))
            values[key] = val
    try:
        return int(values["width"]), int(values["height"])
    except (KeyError, ValueError) as exc:
        raise InputDataError(
            f"{cfg}: expected width= and height= in a leading [net] section, got {values}"
        ) from exc


class DarknetYoloDetector:
    """YOLOv3 / YOLOv3-tiny Darknet model run by OpenCV.

    Parameters
    ----------
    cfg, weights : path
        The Darknet ``.cfg`` and ``.weights`` files.
    input_size_wh : (int, int), optional
        Network input; default: ``width``, ``height`` of the cfg's ``[net]`` section.
    classes : sequence of str, default ("car", "bus", "truck")
        Class names kept (merged and suppressed together).
    class_names : sequence of str, optional
        The model's class names in id order (a ``.names`` file's lines); default COCO-80.
    score_threshold : float, default 0.25
        Minimum objectness x class score.
    nms_iou : float, default 0.45
    letterbox : bool, default False
        Letterbox instead of a plain resize.

    Raises
    ------
    InputDataError
        When a file is missing or OpenCV cannot read the model.
    """

    def __init__(
        self,
        cfg: str | Path,
        weights: str | Path,
        *,
        input_size_wh: tuple[int, int] | None = None,
        classes: Sequence[str] = VEHICLE_CLASSES,
        class_names: Sequence[str] | None = None,
        score_threshold: float = 0.25,
        nms_iou: float = 0.45,
        letterbox: bool = False,
    ) -> None:
        cfg, weights = Path(cfg), Path(weights)
        for what, p in (("cfg", cfg), ("weights", weights)):
            if not p.is_file():
                raise InputDataError(f"Darknet {what} file not found: {str(p)!r}")
        self.input_size_wh = input_size_wh or read_darknet_input_size(cfg)
        try:
            self._net = cv2.dnn.readNetFromDarknet(str(cfg), str(weights))
        except cv2.error as exc:
            raise InputDataError(
                f"OpenCV cannot read Darknet model {cfg.name} + {weights.name}: {exc}"
            ) from exc
        self._outputs = list(self._net.getUnconnectedOutLayersNames())
        self.model_class_names = tuple(class_names or COCO_NAMES)
        self.class_names = class_ids_for(classes, self.model_class_names, range(len(self.model_class_names)))
        self._keep = np.array(sorted(self.class_names), dtype=np.int64)
        self.score_threshold = float(score_threshold)
        self.nms_iou = float(nms_iou)
        self.letterbox = bool(letterbox)

    def detect(self, frame_bgr: NDArray[np.uint8]) -> Detections:
        """Detect the wanted classes in one BGR frame; boxes in px of ``frame_bgr``."""
        img = check_frame(frame_bgr)
        h, w = img.shape[:2]
        nw, nh = self.input_size_wh
        if self.letterbox:
            net_img, geom = letterbox(img, (nw, nh), pad_value=127)
        else:
            net_img, geom = img, None
        blob = cv2.dnn.blobFromImage(net_img, 1.0 / 255.0, (nw, nh), swapRB=True, crop=False)
        self._net.setInput(blob)
        outs = [np.asarray(o, np.float64) for o in self._net.forward(self._outputs)]
        rows = np.concatenate([o.reshape(-1, o.shape[-1]) for o in outs])
        n_cls = rows.shape[1] - 5
        if n_cls != len(self.model_class_names):
            raise InputDataError(
                f"the Darknet model has {n_cls} classes but {len(self.model_class_names)} class "
                "names were given"
            )
        scores = rows[:, 5:]
        best = np.argmax(scores, axis=1)
        conf = scores[np.arange(rows.shape[0]), best]
        keep = np.isin(best, self._keep) & (conf >= self.score_threshold)
        rows, best, conf = rows[keep], best[keep], conf[keep]
        if rows.shape[0] == 0:
            return Detections.empty(self.class_names)
        cx, cy, bw, bh = rows[:, 0], rows[:, 1], rows[:, 2], rows[:, 3]
        norm = np.stack([cx - bw / 2, cy - bh / 2, cx + bw / 2, cy + bh / 2], axis=1)
        if geom is None:
            boxes = norm * [w, h, w, h]
        else:
            boxes = Letterbox.to_image(geom, norm * [nw, nh, nw, nh])
        boxes = np.clip(boxes, 0.0, [w, h, w, h])
        boxes[:, 2:] = np.maximum(boxes[:, 2:], boxes[:, :2])
        dets = Detections(boxes, np.clip(conf, 0.0, 1.0), best, self.class_names)
        return dets.nms(self.nms_iou, groups=suppression_groups(dets.class_ids, dets.class_names))
