"""The queue drive: stop-and-go behind a lead car that the host closes on from 25 m to 3 m.

A scenario for the cues that fail in slow queued traffic (:func:`queue_scenario`): vehicles seen
over the lead car's roof (their lower part hidden by it, so the bottom of their visible part is the
lead car's roof line, not their contact with the road), a lead car so close that its box is cut
at the image's lower border, a truck beside the host cut at the image's right and top borders,
and a car that cuts in between the host and the lead car and out again.

Same road model, camera and frames as :func:`~frontal3d.sim.drive_scenario.default_scenario`
(960x540 px, ``fx = fy = 768``, camera 1.5 m high pitched down 0.02 rad, 1.6 m ahead of the
host's reference point; 30 s at 10 Hz), on a straight road with three lanes in the host's
direction (3.6 m; right, host's, left).
"""

from __future__ import annotations

import numpy as np

from frontal3d.sim.drive_scenario import CameraRig, DriveScenario, VehicleSpec, default_intrinsics
from frontal3d.sim.road import LANE_WIDTH_M, Motion, Ramp, Road

__all__ = ["QUEUE_LEAD_ID", "QUEUE_VAN_ID", "QUEUE_TRUCK_ID", "QUEUE_CUT_IN_ID", "queue_scenario"]

#: Id of the lead car the host closes on (25 m to 3 m, nearest footprint point).
QUEUE_LEAD_ID = 1
#: Id of the van right ahead of the lead car, seen over its roof.
QUEUE_VAN_ID = 2
#: Id of the truck in the right lane beside the host.
QUEUE_TRUCK_ID = 4
#: Id of the car that cuts in between the host and the lead car.
QUEUE_CUT_IN_ID = 5

#: Forward offset of the camera on the host (m), as the default scenario's.
_CAM_OFFSET_M = 1.6


def _shifted(ramps: tuple[Ramp, ...], dt_s: float) -> tuple[Ramp, ...]:
    return tuple(Ramp(r.t0_s + dt_s, r.duration_s, r.delta) for r in ramps)


def queue_scenario(*, seed: int = 0, duration_s: float = 30.0, fps: float = 10.0) -> DriveScenario:
    """The queue drive: 30 s of stop-and-go on a straight three-lane road, five vehicles.

    The host stops and goes three times behind the lead car, which it closes on from 25 m to 3 m
    (camera to the nearest footprint point) and stays 3 m behind for the last 2.5 s. Vehicles
    (ids):

    1. the lead car in the host's lane (25 m -> 3 m; its box is cut at the image's lower border
       below about 4.1 m);
    2. a van right ahead of it (5 m apart when moving, about 3 m when stopped), seen over the lead
       car's roof: the lower part of the van is hidden by the lead car all the drive;
    3. a car in the left lane ahead, beside the van, partly hidden beside the lead car when that is
       close;
    4. a truck (8.5 x 2.5 x 3.2 m) in the right lane beside and ahead of the host, cut at the
       image's right and top borders at first, then pulling ahead;
    5. a car that cuts in from the left lane between the host and the lead car (2.5-5.5 s), stops
       there, and cuts out again into the left lane when the queue moves (9-12 s), then drives
       away.

    The seed varies the sizes (+-4 %), colours and the offsets in their lanes (+-0.1 m) of the
    vehicles (no wander: a vehicle standing still keeps its heading along the road); the speeds
    and the layout stay, so the lead car always ends 3 m ahead.

    Parameters
    ----------
    seed : int, keyword-only
    duration_s : float, default 30, keyword-only
    fps : float, default 10, keyword-only

    Returns
    -------
    DriveScenario
    """
    rng = np.random.default_rng([int(seed), 13])
    L = LANE_WIDTH_M
    road = Road(knots_s_m=(0.0, 1.0), curvature_per_m=(0.0, 0.0), lane_directions=(1, 1, 1))
    host_ramps = (Ramp(2.0, 3.5, -6.0), Ramp(9.0, 3.0, 5.0), Ramp(15.0, 3.5, -5.0),
                  Ramp(21.5, 2.0, 3.5), Ramp(24.26, 3.2, -3.5))  # fmt: skip
    host = Motion(s0_m=0.0, speed0_mps=6.0, speed_changes=host_ramps)
    lead_ramps = (Ramp(1.5, 3.0, -4.0), Ramp(8.0, 3.0, 4.0), Ramp(14.0, 3.0, -4.0),
                  Ramp(20.5, 2.0, 3.0), Ramp(23.0, 2.0, -3.0))  # fmt: skip

    def jit(scale: float) -> float:
        return float(rng.uniform(-scale, scale))

    def off() -> float:
        # a fixed offset in the lane, not a wander: a standing vehicle that moved sideways would turn
        # across the road (its heading follows its velocity)
        return jit(0.1)

    palette = [(40, 40, 180), (180, 130, 40), (200, 200, 200), (40, 120, 40), (30, 30, 30),
               (60, 160, 220), (150, 60, 110), (110, 110, 110)]  # fmt: skip
    colours = [palette[i] for i in rng.permutation(len(palette))]
    base = {"car": (4.4, 1.8, 1.48), "van": (5.2, 2.0, 2.05), "truck": (8.5, 2.5, 3.2)}
    sizes = {i: [b * (1.0 + jit(0.04)) for b in base[k]]
             for i, k in ((1, "car"), (2, "van"), (3, "car"), (4, "truck"), (5, "car"))}  # fmt: skip

    def veh(i: int, kind: str, motion: Motion, name: str) -> VehicleSpec:
        col = (235, 235, 235) if kind == "truck" else colours[i % len(colours)]
        return VehicleSpec(i, kind, *sizes[i], colour_bgr=col, motion=motion, name=name)

    half = {i: 0.5 * s[0] for i, s in sizes.items()}
    # footprint centres (arc length, m) at t = 0: the lead car's rear 25 m ahead of the camera
    s_lead = _CAM_OFFSET_M + 25.0 + half[1]
    s_van = s_lead + half[1] + 5.0 + half[2]
    vehicles = (
        veh(QUEUE_LEAD_ID, "car",
            Motion(s_lead, 4.0, lead_ramps, d0_m=off()),
            "lead car in the host's lane, closed on from 25 m to 3 m"),
        veh(QUEUE_VAN_ID, "van",
            Motion(s_van, 4.0, _shifted(lead_ramps, -0.5), d0_m=0.2 + off()),
            "van ahead of the lead car, seen over its roof"),
        veh(3, "car",
            Motion(s_van + 1.0, 4.0, _shifted(lead_ramps, 0.3), d0_m=L - 0.3 + off()),
            "car in the left lane beside the van, partly hidden beside the lead car"),
        veh(QUEUE_TRUCK_ID, "truck",
            Motion(_CAM_OFFSET_M + 4.0 + half[4], 5.5,
                   (Ramp(2.5, 3.0, -5.5), Ramp(7.0, 3.0, 5.5), Ramp(14.0, 3.0, -5.5),
                    Ramp(19.0, 2.5, 4.0), Ramp(23.5, 3.0, -4.0)), d0_m=-L + off()),
            "truck in the right lane beside the host, pulling ahead"),
        veh(QUEUE_CUT_IN_ID, "car",
            Motion(_CAM_OFFSET_M + 1.0 + half[5], 7.0,
                   (Ramp(2.3, 3.0, -7.0), Ramp(9.0, 3.0, 6.0), Ramp(14.3, 3.0, -6.0),
                    *_shifted(lead_ramps[3:], 0.3)), d0_m=L,
                   lateral_moves=(Ramp(1.0, 3.0, -L), Ramp(10.0, 3.0, L))),
            "car that cuts in between the host and the lead car from the left lane, and out again"),
    )
    cam = CameraRig(intrinsics=default_intrinsics(), height_m=1.5, pitch_rad=0.02,
                    forward_offset_m=_CAM_OFFSET_M)
    return DriveScenario(road=road, host=host, camera=cam, vehicles=vehicles, fps=fps,
                         duration_s=duration_s, seed=int(seed))  # fmt: skip
