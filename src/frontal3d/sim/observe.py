"""Observations of a synthetic drive: degraded ground-truth boxes through the real tracker.

By default a simulated detector turns the projected ground-truth boxes of each frame into
:class:`~frontal3d.perception.detections.Detections` with the faults of a real one, and they are fed
to :class:`~frontal3d.perception.tracking.MultiObjectTracker` through its ``detections=`` argument
(:class:`ExternalDetectionFeed`), inside the framework's own perception front end
(:func:`~frontal3d.pipeline.observations.perception_observations`): the tracker, its Median-flow box
tracker between detections, the confirmed-track rule, the bottom-border rule and the ended-track
rule all run unchanged. :func:`detector_observations` runs the real SSD detector on the rendered
frames instead.

Faults of the simulated detector (:class:`DetectionNoise`), per vehicle and frame:

* **box jitter**: every box edge moves by an AR(1) error (correlated from frame to frame) whose
  std is a fraction of the box size, plus white pixel noise;
* **occlusion**: a vehicle hidden for more than half of its silhouette (by vehicles in front of it
  or trees, :func:`~frontal3d.sim.render.visibility`) is not detected, a partly hidden one is
  missed more often (its box, when detected, is the whole projected box, as a label box would be);
* **missed detections**: at random, more often for small boxes, in bursts (a miss makes the next
  one more likely);
* **late births**: a vehicle is first detected a random number of frames after it becomes
  detectable (box at least ``min_height_px`` tall);
* boxes are clipped to the image (the front end then leaves out boxes touching the lower border).

The box of a detection is the vehicle's whole projected 3-D box (``boxes="projected"``, the
default drive's, as a label box would be) or the box of its visible part (``boxes="visible"``:
:func:`~frontal3d.sim.visibility_class.visible_part_boxes`, what a detector draws around a
vehicle seen over another's roof or cut by the image border; an edge cut by the border stays on
it whatever the jitter).
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from frontal3d.errors import InputDataError
from frontal3d.io.video import Frame
from frontal3d.perception.detections import Detections
from frontal3d.perception.tracking import MultiObjectTracker, TrackStates
from frontal3d.pipeline.observations import perception_observations
from frontal3d.pipeline.types import ObservationBatch
from frontal3d.sim.drive import VEHICLE_KINDS, Drive
from frontal3d.sim.render import SceneRenderer, Visibility
from frontal3d.sim.visibility_class import visible_part_boxes

__all__ = [
    "CLASS_NAMES",
    "BOX_KINDS",
    "DetectionNoise",
    "SimulatedDetections",
    "simulate_detections",
    "ExternalDetectionFeed",
    "rendered_frames",
    "simulated_observations",
    "detector_observations",
]

#: Class ids of the simulated detector.
CLASS_NAMES: dict[int, str] = dict(enumerate(VEHICLE_KINDS))
#: What a simulated detection's box covers: the whole projected 3-D box, or the visible part.
BOX_KINDS: tuple[str, ...] = ("projected", "visible")


@dataclass(frozen=True)
class DetectionNoise:
    """Faults of the simulated detector (see the module docstring).

    Parameters
    ----------
    edge_std_px : float
        White noise on each box edge (px).
    edge_rel_std : float
        Std of the correlated edge error, as a fraction of the box width (x edges) or height
        (y edges).
    jitter_corr : float
        Frame-to-frame correlation of that error (AR(1) coefficient, in [0, 1)).
    miss_prob : float
        Probability of a missed detection of a large, visible vehicle.
    miss_prob_small : float
        Probability of a miss at ``min_height_px`` (linear up to ``small_height_px``).
    miss_burst_prob : float
        Probability of a miss right after a miss.
    min_height_px : float
        Boxes lower than this are never detected (a car 1.5 m tall at ~125 m with fy = 768 px).
    small_height_px : float
        Boxes lower than this are missed more often.
    min_visible_fraction : float
        Vehicles with less of their silhouette visible are not detected.
    miss_prob_occluded : float
        Added to the miss probability at ``min_visible_fraction`` visible (linear down to 0 when
        fully visible).
    birth_delay_max_frames : int
        The first detection comes 0..this many frames after the vehicle becomes detectable.
    """

    edge_std_px: float = 0.6
    edge_rel_std: float = 0.015
    jitter_corr: float = 0.8
    miss_prob: float = 0.05
    miss_prob_small: float = 0.5
    miss_burst_prob: float = 0.3
    min_height_px: float = 9.0
    small_height_px: float = 18.0
    min_visible_fraction: float = 0.5
    miss_prob_occluded: float = 0.3
    birth_delay_max_frames: int = 6

    def __post_init__(self) -> None:
        for name in ("miss_prob", "miss_prob_small", "miss_burst_prob", "min_visible_fraction",
                     "miss_prob_occluded"):
            v = getattr(self, name)
            if not 0.0 <= v <= 1.0:
                raise InputDataError(f"DetectionNoise.{name}: expected a probability in [0, 1], got {v!r}")
        if not 0.0 <= self.jitter_corr < 1.0:
            raise InputDataError(f"DetectionNoise.jitter_corr: expected [0, 1), got {self.jitter_corr!r}")
        if self.edge_std_px < 0 or self.edge_rel_std < 0 or self.birth_delay_max_frames < 0:
            raise InputDataError("DetectionNoise: noise levels and delays must be >= 0")

    @classmethod
    def none(cls) -> DetectionNoise:
        """A perfect detector: exact boxes, no misses, no delays (occlusion still applies)."""
        return cls(edge_std_px=0.0, edge_rel_std=0.0, miss_prob=0.0, miss_prob_small=0.0,
                   miss_burst_prob=0.0, miss_prob_occluded=0.0, birth_delay_max_frames=0)  # fmt: skip


@dataclass(frozen=True, eq=False)
class SimulatedDetections:
    """The simulated detector's output for every frame.

    Attributes
    ----------
    frames : tuple of Detections
        One per frame (class ids of :data:`CLASS_NAMES`).
    vehicle_index : tuple of numpy.ndarray of int
        For each frame, the vehicle (index into ``drive.vehicles``) of every detection row.
    """

    frames: tuple[Detections, ...]
    vehicle_index: tuple[NDArray[np.int64], ...]

    def __len__(self) -> int:
        return len(self.frames)

    @property
    def n_detections(self) -> int:
        """Detections over all frames."""
        return int(sum(len(d) for d in self.frames))


def simulate_detections(
    drive: Drive,
    vis: Visibility,
    *,
    noise: DetectionNoise | None = None,
    seed: int = 0,
    boxes: Literal["projected", "visible"] = "projected",
) -> SimulatedDetections:
    """Degrade the projected ground-truth boxes of every frame into detections.

    Parameters
    ----------
    drive : Drive
    vis : Visibility
        From :func:`frontal3d.sim.render.visibility` for the same drive.
    noise : DetectionNoise, optional, keyword-only
        Default :class:`DetectionNoise` ``()``.
    seed : int, default 0, keyword-only
        Seed of the faults (independent of the scenario's seed stream).
    boxes : {"projected", "visible"}, keyword-only
        The box a detection degrades: the whole projected 3-D box (clipped to the image) or the
        box of the visible pixels (:data:`BOX_KINDS`, module docstring).

    Returns
    -------
    SimulatedDetections
    """
    nz = noise or DetectionNoise()
    F, V = drive.n_frames, len(drive.vehicles)
    W, H = drive.intrinsics.image_size
    if vis.visible_fraction.shape != (F, V):
        raise InputDataError(
            f"vis: expected visibility of shape {(F, V)} for this drive, got {vis.visible_fraction.shape}"
        )
    if boxes not in BOX_KINDS:
        raise InputDataError(f"boxes: expected one of {BOX_KINDS}, got {boxes!r}")
    source = drive.box_xyxy_px if boxes == "projected" else visible_part_boxes(vis)
    border_lo = np.array([-0.5, -0.5, -np.inf, -np.inf])
    border_hi = np.array([np.inf, np.inf, W - 0.5, H - 0.5])
    rng = np.random.default_rng([int(seed), 77])
    kind_id = {name: i for i, name in CLASS_NAMES.items()}
    jitter = np.zeros((V, 4))
    missed = np.zeros(V, dtype=bool)
    eligible_since = np.full(V, -1)
    delay = rng.integers(0, nz.birth_delay_max_frames + 1, size=V)
    born = np.zeros(V, dtype=bool)
    rho = nz.jitter_corr
    frames: list[Detections] = []
    which: list[NDArray[np.int64]] = []
    for k in range(F):
        # draw every random number each frame, for every vehicle, so that one vehicle's fate does
        # not shift another's stream
        e_corr = rng.standard_normal((V, 4))
        e_white = rng.standard_normal((V, 4))
        u_miss = rng.random(V)
        boxes, scores, cls, idx = [], [], [], []
        for j in range(V):
            full = source[k, j]
            frac = float(vis.visible_fraction[k, j])
            if not np.isfinite(full).all() or frac <= 0.0:
                eligible_since[j] = -1 if not born[j] else eligible_since[j]
                missed[j] = False
                continue
            box = np.clip(full, -0.5, [W - 0.5, H - 0.5, W - 0.5, H - 0.5])
            w, h = box[2] - box[0], box[3] - box[1]
            size = np.array([w, h, w, h])
            jitter[j] = rho * jitter[j] + np.sqrt(1 - rho**2) * nz.edge_rel_std * size * e_corr[j]
            detectable = frac >= nz.min_visible_fraction and h >= nz.min_height_px
            if not detectable:
                missed[j] = False
                continue
            if eligible_since[j] < 0:
                eligible_since[j] = k
            if not born[j]:
                if k - eligible_since[j] < delay[j]:
                    continue
                born[j] = True
            span = max(nz.small_height_px - nz.min_height_px, 1e-9)
            small = np.clip((nz.small_height_px - h) / span, 0.0, 1.0)
            p = nz.miss_prob + (nz.miss_prob_small - nz.miss_prob) * small
            p += nz.miss_prob_occluded * (1.0 - frac) / max(1.0 - nz.min_visible_fraction, 1e-9)
            if missed[j]:
                p = max(p, nz.miss_burst_prob)
            missed[j] = bool(u_miss[j] < p)
            if missed[j]:
                continue
            b = box + jitter[j] + nz.edge_std_px * e_white[j]
            b = np.clip(b, [-0.5, -0.5, -0.5, -0.5], [W - 0.5, H - 0.5, W - 0.5, H - 0.5])
            if boxes == "visible":  # an edge cut by the image border stays there, as a detector's does
                b = np.where(box <= border_lo, border_lo, np.where(box >= border_hi, border_hi, b))
            if b[2] - b[0] < 2.0 or b[3] - b[1] < 2.0:
                continue
            boxes.append(b)
            scores.append(float(np.clip(0.5 + 0.45 * frac * min(1.0, h / 60.0), 0.0, 1.0)))
            cls.append(kind_id[drive.vehicles[j].kind])
            idx.append(j)
        frames.append(Detections(np.array(boxes).reshape(-1, 4), np.array(scores), np.array(cls, np.int64),
                                 CLASS_NAMES))
        which.append(np.array(idx, dtype=np.int64))
    return SimulatedDetections(tuple(frames), tuple(which))


class ExternalDetectionFeed:
    """A :class:`MultiObjectTracker` driven by precomputed detections (its ``detections=`` input).

    It offers what :func:`~frontal3d.pipeline.observations.perception_observations` uses of a
    tracker (``update(frame, index, t_s)``, ``detect_every``, ``max_misses``) and passes frame
    ``k``'s detections to the tracker on detector frames (``k`` a multiple of ``detect_every``, and,
    with a tracker of ``schedule="adaptive"``, the frames its
    :meth:`~frontal3d.perception.tracking.MultiObjectTracker.detection_due` asks for); in between
    the tracker's box tracker carries the boxes.

    Parameters
    ----------
    tracker : MultiObjectTracker
        Usually without a detector of its own.
    detections : sequence of Detections
        One per frame index.
    detect_every : int, default 1
    """

    def __init__(
        self, tracker: MultiObjectTracker, detections: Sequence[Detections], *, detect_every: int = 1
    ) -> None:
        if int(detect_every) != detect_every or detect_every < 1:
            raise InputDataError(f"detect_every: expected an integer >= 1, got {detect_every!r}")
        self.tracker = tracker
        self.detections = detections
        self.detect_every = int(detect_every)

    @property
    def max_misses(self) -> int:
        """The tracker's ``max_misses``."""
        return self.tracker.max_misses

    @property
    def detector(self) -> None:
        """No detector of its own: the detections come from the feed."""
        return None

    def update(
        self,
        frame_bgr: NDArray[np.uint8],
        frame_index: int,
        t_s: float,
        *,
        detections: Detections | None = None,
    ) -> TrackStates:
        """Advance the tracker to ``frame_index`` with that frame's detections on detector frames.

        ``detections``, when given, replace the feed's for this frame (the tracker's own signature).
        """
        if not 0 <= frame_index < len(self.detections):
            raise InputDataError(f"no detections for frame {frame_index} (have {len(self.detections)})")
        due = frame_index % self.detect_every == 0 or (
            self.tracker.schedule == "adaptive" and self.tracker.detection_due())
        if detections is None and due:
            detections = self.detections[frame_index]
        return self.tracker.update(frame_bgr, frame_index, t_s, detections=detections)


def rendered_frames(drive: Drive, renderer: SceneRenderer) -> Iterator[Frame]:
    """The drive's frames, rendered on demand (``Frame(k, t_k, image)``)."""
    for k in range(drive.n_frames):
        yield Frame(index=k, t_s=float(drive.t_s[k]), image_bgr=renderer.render(k))


def simulated_observations(
    drive: Drive,
    renderer: SceneRenderer,
    detections: SimulatedDetections,
    *,
    detect_every: int = 1,
    keep_images: bool = True,
    tracker: MultiObjectTracker | None = None,
) -> Iterator[ObservationBatch]:
    """Observation batches from the simulated detector through the tracker (framework front end).

    Parameters
    ----------
    drive : Drive
    renderer : SceneRenderer
        Renders the frames (the box tracker and the video need them).
    detections : SimulatedDetections
    detect_every : int, default 1, keyword-only
        Simulated detector period in frames (the box tracker in between).
    keep_images : bool, default True, keyword-only
        Put each frame image into its batch (for the annotated video).
    tracker : MultiObjectTracker, optional, keyword-only
        Default ``MultiObjectTracker(None, detect_every=detect_every)``.

    Yields
    ------
    ObservationBatch
    """
    if len(detections) != drive.n_frames:
        raise InputDataError(f"detections for {len(detections)} frames, the drive has {drive.n_frames}")
    mot = tracker if tracker is not None else MultiObjectTracker(None, detect_every=detect_every)
    feed = ExternalDetectionFeed(mot, detections.frames, detect_every=detect_every)
    yield from perception_observations(rendered_frames(drive, renderer), feed, keep_images=keep_images)  # type: ignore[arg-type]


def detector_observations(
    drive: Drive,
    renderer: SceneRenderer,
    *,
    detector: Any = None,
    detect_every: int = 5,
    keep_images: bool = True,
) -> Iterator[ObservationBatch]:
    """Observation batches from a real detector run on the rendered frames (default SSD-MobileNet-v2).

    Raises
    ------
    DependencyError
        When the detector's model files are missing.
    """
    if detector is None:
        from frontal3d.perception.detectors.ssd_mobilenet import SsdMobilenetDetector

        detector = SsdMobilenetDetector()
    mot = MultiObjectTracker(detector, detect_every=detect_every)
    yield from perception_observations(rendered_frames(drive, renderer), mot, keep_images=keep_images)
