"""Size priors of the object classes: height and width (mean, std) in metres.

The one home of the class statistics the estimator uses (the box-height cue:
:class:`~frontal3d.pipeline.estimation.TrackEstimatorBank`). The names are the detector's (COCO:
``car``, ``bus``, ``truck``, ``motorcycle``, ``person``, ``bicycle``) plus ``van`` (the KITTI label
type, fed by ``evaluate --boxes truth``) and ``vehicle``, the fallback of any other name.

``height`` is the object's vertical extent from the road to its top; ``width`` its lateral extent
as a front or rear view shows it (the width prior is not used by the estimator yet). The numbers
come from published anthropometric and vehicle data (each entry says which), not from the KITTI
sequence the project is evaluated on. A rider is part of the object: ``bicycle`` and
``motorcycle`` are the vehicle with its rider (a cyclist: a person on a bicycle), the object a
KITTI ``Cyclist`` label box shows.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

from frontal3d.errors import InputDataError

__all__ = [
    "CLASS_PRIORS", "FALLBACK_CLASS", "HEIGHT_PRIORS_M", "WIDTH_PRIORS_M", "LENGTH_PRIORS_M", "SizePrior",
    "size_prior",
]  # fmt: skip


@dataclass(frozen=True)
class SizePrior:
    """The size of an object class.

    Attributes
    ----------
    height_m : (float, float)
        Mean and standard deviation of the height above the road (m).
    width_m : (float, float)
        Mean and standard deviation of the lateral extent (m).
    """

    height_m: tuple[float, float]
    width_m: tuple[float, float]

    def __post_init__(self) -> None:
        for name in ("height_m", "width_m"):
            mean, std = getattr(self, name)
            if not (mean > 0 and std > 0):
                raise InputDataError(f"{name}: expected (mean > 0, std > 0) in m, got {getattr(self, name)}")


#: Class -> size prior (see the module docstring).
CLASS_PRIORS: Mapping[str, SizePrior] = MappingProxyType({
    # Passenger cars: saloons, hatchbacks and small SUVs are 1.40-1.70 m high and 1.70-1.90 m wide
    # without mirrors (manufacturers' specifications of the European and US fleets).
    "car": SizePrior(height_m=(1.52, 0.12), width_m=(1.80, 0.10)),
    # Vans (KITTI type; COCO has none): minivans 1.7-1.9 m, light commercial vans 1.9-2.6 m
    # (standard- and high-roof panel vans), 1.9-2.1 m wide.
    "van": SizePrior(height_m=(2.1, 0.25), width_m=(2.0, 0.10)),
    # COCO `truck` spans pickups (1.8-2.0 m) to rigid lorries and tractor units (3-4 m; 4.0 m is the
    # EU road limit of Directive 96/53/EC): a wide spread. Width: 2.55 m is that directive's limit,
    # pickups 1.9-2.0 m.
    "truck": SizePrior(height_m=(3.0, 0.6), width_m=(2.4, 0.20)),
    # Buses: city and coach buses are 2.9-3.4 m high (double-deckers up to 4.4 m), 2.55 m wide
    # (the limit of Directive 96/53/EC, which most buses use).
    "bus": SizePrior(height_m=(3.1, 0.3), width_m=(2.55, 0.05)),
    # Motorcycle with its rider: machines are 1.1-1.5 m high to the handlebar or screen, a seated
    # rider's head is 1.4-1.6 m above the road (seat heights 0.75-0.85 m); handlebars 0.7-0.9 m wide.
    "motorcycle": SizePrior(height_m=(1.4, 0.2), width_m=(0.80, 0.15)),
    # Pedestrians: mean adult stature 1.75 m (men) and 1.61 m (women) in NHANES 2015-2018 (Fryar et
    # al., Vital Health Stat 3(46), 2021), about 7 cm standard deviation within each; the mixed
    # population with footwear (+2-3 cm): 1.70 m, std 0.10 m (children are not covered). Width:
    # the bideltoid (shoulder) breadth, about 0.49 m (men) and 0.43 m (women) in ANSUR II (2012).
    "person": SizePrior(height_m=(1.70, 0.10), width_m=(0.46, 0.06)),
    # Cyclist (a person on a bicycle; COCO `bicycle` with its rider, KITTI `Cyclist`): the saddle
    # is 0.9-1.05 m above the road for adults (saddle-to-pedal-axle 0.883 x inseam, inseam
    # 0.75-0.85 m, bottom bracket 0.27 m high), the seated torso and head add 0.65 m (road bike,
    # bent) to 0.9 m (upright city bike; sitting height 0.86-0.92 m in ANSUR II): 1.55-1.95 m.
    # Width: handlebars 0.40-0.75 m (road to city and mountain bikes), shoulders about 0.46 m.
    "bicycle": SizePrior(height_m=(1.72, 0.12), width_m=(0.60, 0.12)),
    # Any other class name: a generic road vehicle (a car-sized prior with a wider spread).
    "vehicle": SizePrior(height_m=(1.6, 0.3), width_m=(1.8, 0.3)),
})

#: The class whose prior an unknown class name gets.
FALLBACK_CLASS = "vehicle"

#: Class -> (mean, std) of the height (m), for the box-height cue.
HEIGHT_PRIORS_M: Mapping[str, tuple[float, float]] = MappingProxyType(
    {name: p.height_m for name, p in CLASS_PRIORS.items()}
)
#: Class -> (mean, std) of the lateral width (m).
WIDTH_PRIORS_M: Mapping[str, tuple[float, float]] = MappingProxyType(
    {name: p.width_m for name, p in CLASS_PRIORS.items()}
)

#: Class -> (mean, std) of the length (m), for placing an oblique vehicle's footprint
#: (:mod:`frontal3d.models.footprint`). Passenger cars 3.6-5.0 m (city cars to saloons and SUVs,
#: manufacturers' specifications), vans 4.5-6 m (minivans to long panel vans), trucks from pickups
#: (5.3 m) to rigid lorries (10-12 m), buses 12 m (city buses; coaches 12-15 m), motorcycles about
#: 2.1 m, bicycles 1.7-1.8 m, a walking person's stride about 0.3 m deep; the fallback a generic
#: car-sized vehicle with a wider spread.
LENGTH_PRIORS_M: Mapping[str, tuple[float, float]] = MappingProxyType({
    "car": (4.4, 0.4), "van": (5.0, 0.5), "truck": (8.0, 3.0), "bus": (12.0, 1.0),
    "motorcycle": (2.1, 0.2), "person": (0.3, 0.1), "bicycle": (1.75, 0.1), "vehicle": (4.5, 1.0),
})


def size_prior(class_name: str) -> SizePrior:
    """The size prior of a class name (case-insensitive); :data:`FALLBACK_CLASS`'s for an unknown one."""
    return CLASS_PRIORS.get(str(class_name).lower(), CLASS_PRIORS[FALLBACK_CLASS])
