"""Results in the formats users already use, beside ``tracks.csv`` (``--format``, ``--rerun``).

One module per format, each a :class:`~frontal3d.pipeline.types.ResultSink` fed the same rows as
``tracks.csv``:

* :mod:`~frontal3d.pipeline.formats.kitti_tracking`: KITTI tracking results (``--format kitti``,
  ``tracks_kitti.txt``), with the 3-D location;
* :mod:`~frontal3d.pipeline.formats.motchallenge`: MOTChallenge CSV (``--format mot``,
  ``tracks_mot.txt``);
* :mod:`~frontal3d.pipeline.formats.rerun_recording`: a Rerun recording (``--rerun FILE.rrd``;
  the ``frontal3d[viz]`` extra).

:func:`format_sinks` builds the text formats' writers for an output folder.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from types import MappingProxyType

from numpy.typing import ArrayLike

from frontal3d.camera import CameraIntrinsics
from frontal3d.errors import InputDataError
from frontal3d.pipeline.formats.kitti_tracking import kitti_tracking_writer
from frontal3d.pipeline.formats.motchallenge import motchallenge_writer
from frontal3d.pipeline.types import ResultSink

__all__ = ["FORMATS", "FORMAT_FILES", "check_formats", "format_sinks"]

#: The ``--format`` names.
FORMATS: tuple[str, ...] = ("kitti", "mot")
#: Format -> the file it writes in the output folder.
FORMAT_FILES: Mapping[str, str] = MappingProxyType({"kitti": "tracks_kitti.txt", "mot": "tracks_mot.txt"})


def check_formats(formats: Sequence[str]) -> tuple[str, ...]:
    """The format names, each once, in the given order.

    Raises
    ------
    InputDataError
        For a name not in :data:`FORMATS`.
    """
    names = tuple(dict.fromkeys(str(f).strip().lower() for f in formats))
    bad = [f for f in names if f not in FORMATS]
    if bad:
        raise InputDataError(f"--format: expected {' or '.join(FORMATS)} (repeatable), got {bad[0]!r}; "
                             "the Rerun recording is --rerun FILE.rrd")  # fmt: skip
    return names


def format_sinks(
    out_dir: str | Path, formats: Sequence[str], *, camera: CameraIntrinsics, t_cam_m: ArrayLike | None = None
) -> tuple[list[ResultSink], dict[str, Path]]:
    """The writers of ``formats`` into ``out_dir`` (:data:`FORMAT_FILES`).

    Parameters
    ----------
    out_dir : path
        An existing folder.
    formats : sequence of str
        Names from :data:`FORMATS`.
    camera : CameraIntrinsics, keyword-only
        The run's camera.
    t_cam_m : array_like, shape (3,), optional, keyword-only
        KITTI only: the run's camera relative to KITTI's reference camera
        (:func:`~frontal3d.pipeline.formats.kitti_tracking.kitti_tracking_writer`).

    Returns
    -------
    (list of ResultSink, dict of str to pathlib.Path)
        The sinks, and each format's file.
    """
    d = Path(out_dir)
    sinks: list[ResultSink] = []
    paths: dict[str, Path] = {}
    for name in check_formats(formats):
        p = d / FORMAT_FILES[name]
        sinks.append(kitti_tracking_writer(p, camera=camera, t_cam_m=t_cam_m) if name == "kitti"
                     else motchallenge_writer(p, camera=camera))  # fmt: skip
        paths[name] = p
    return sinks, paths
