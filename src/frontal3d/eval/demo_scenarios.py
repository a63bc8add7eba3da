"""The scenarios of ``frontal3d demo --scenario NAME``: the drive, how it is seen, what is scored.

``drive`` (the default)
    :func:`frontal3d.sim.drive_scenario.default_scenario`: 30 s on a three-lane road with a curve,
    six vehicles, the paper's swerving oncoming car. The simulated detector's box is the whole
    projected 3-D box; scored are vehicles with at least half of their silhouette visible and a
    box not cut by the image border.
``queue``
    :func:`frontal3d.sim.queue_scenario.queue_scenario`: stop-and-go behind a lead car closed on
    from 25 m to 3 m, a van seen over its roof, a car beside it, a truck beside the host, a car
    that cuts in. The simulated detector's box is the box of the visible part
    (:func:`~frontal3d.sim.visibility_class.visible_part_boxes`: a vehicle seen over another's
    roof gets a box whose bottom is that roof line, a vehicle cut by the image border a box cut
    there); it detects vehicles with at least a fifth of their silhouette visible, and those are
    scored, truncated ones included.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

from frontal3d.errors import InputDataError
from frontal3d.sim.drive_scenario import CURLY_VEHICLE_ID, DriveScenario, default_scenario
from frontal3d.sim.observe import DetectionNoise
from frontal3d.sim.queue_scenario import QUEUE_LEAD_ID, queue_scenario

__all__ = ["DemoScenario", "DEMO_SCENARIOS", "DEFAULT_SCENARIO", "demo_scenario"]


@dataclass(frozen=True)
class DemoScenario:
    """One scenario of the demo.

    Parameters
    ----------
    name : str
        Its ``--scenario`` name.
    build : callable
        ``build(seed=...) -> DriveScenario``.
    builder : str
        The builder's dotted name (for the reports).
    boxes : {"projected", "visible"}
        The simulated detector's boxes and the truth's (matching) boxes
        (:data:`frontal3d.sim.observe.BOX_KINDS`).
    noise : DetectionNoise
        Faults of the simulated detector.
    min_visible_fraction : float
        Scored rows have at least this fraction of the silhouette visible.
    score_truncated : bool
        Also score rows whose projected box is cut by the image border.
    key_vehicle_id : int
        The vehicle the printed summary singles out (the paper's case, the lead car).
    key_vehicle_label : str
        How the summary names it.
    """

    name: str
    build: Callable[..., DriveScenario]
    builder: str
    boxes: str
    noise: DetectionNoise = field(default_factory=DetectionNoise)
    min_visible_fraction: float = 0.5
    score_truncated: bool = False
    key_vehicle_id: int = CURLY_VEHICLE_ID
    key_vehicle_label: str = ""


#: The demo's scenarios by ``--scenario`` name (the first is the default).
DEMO_SCENARIOS: Mapping[str, DemoScenario] = MappingProxyType({
    "drive": DemoScenario(
        "drive", default_scenario, "frontal3d.sim.drive.default_scenario", "projected",
        key_vehicle_id=CURLY_VEHICLE_ID,
        key_vehicle_label=f"the paper's case: vehicle {CURLY_VEHICLE_ID}, the swerving oncoming car"),
    "queue": DemoScenario(
        "queue", queue_scenario, "frontal3d.sim.queue_scenario.queue_scenario", "visible",
        noise=DetectionNoise(min_visible_fraction=0.2), min_visible_fraction=0.2, score_truncated=True,
        key_vehicle_id=QUEUE_LEAD_ID,
        key_vehicle_label=f"vehicle {QUEUE_LEAD_ID}, the lead car (25 m to 3 m)"),
})  # fmt: skip
#: The scenario ``frontal3d demo`` runs without ``--scenario``.
DEFAULT_SCENARIO = "drive"


def demo_scenario(name: str) -> DemoScenario:
    """The scenario called ``name``.

    Raises
    ------
    InputDataError
        For an unknown name (the message lists the known ones).
    """
    try:
        return DEMO_SCENARIOS[name]
    except (KeyError, TypeError):
        raise InputDataError(
            f"--scenario: expected one of {', '.join(DEMO_SCENARIOS)}, got {name!r}"
        ) from None
