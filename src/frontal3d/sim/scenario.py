"""Scenario definitions of the simulation study (paper §IV), loaded from a TOML data file.

The study's scenarios live in ``frontal3d/sim/scenarios/study.toml`` (documented key by key in
``docs/simulation.md``). The file has a ``[common]`` table (sample period, duration, initial point,
metric transient), the ``[motion.*]`` tables (camera twist and object velocity as sums of
sinusoids), one ``[design]`` table shared by every scenario (Q, R, P0, switching period, UIO poles),
a ``[divergence]`` table, and one ``[scenarios.NAME]`` table per scenario, which may also override
any key of ``[common]``. Every value is checked; a bad file raises
:class:`~frontal3d.errors.InputDataError` naming the file, the key, the value and what was expected.

Frames and units: camera frame (x right, y down, z forward), metres, seconds, radians; the state
is ``s = [X/Z, Y/Z, 1/Z]``.
"""

from __future__ import annotations

import dataclasses
import math
import sys
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from frontal3d.errors import InputDataError
from frontal3d.validation import read_text

__all__ = [
    "DEFAULT_STUDY_FILE",
    "Sinusoids",
    "Motion",
    "FilterDesign",
    "DivergenceBound",
    "Scenario",
    "Study",
    "load_study",
    "parse_study",
]

#: The study file shipped with the package (``importlib.resources`` traversable).
DEFAULT_STUDY_FILE = "scenarios/study.toml"

_WAVES = ("sin", "cos")


@dataclass(frozen=True)
class Sinusoids:
    """A 3-vector signal ``v_i(t) = offset_i + amplitude_i * wave_i(frequency_i * t)``.

    Parameters
    ----------
    waveform : tuple of {"sin", "cos"}, length 3
    amplitude : numpy.ndarray, shape (3,)
        In the signal's unit (m/s or rad/s).
    frequency_radps : numpy.ndarray, shape (3,)
        Angular frequency (rad/s).
    offset : numpy.ndarray, shape (3,)
        Constant part, same unit as ``amplitude``.
    """

    waveform: tuple[str, str, str]
    amplitude: NDArray
    frequency_radps: NDArray
    offset: NDArray

    @property
    def _phase(self) -> NDArray:
        return np.array([0.0 if w == "sin" else math.pi / 2 for w in self.waveform])

    def __call__(self, t_s: ArrayLike) -> NDArray:
        """Evaluate at times ``t_s`` (s), shape ``(...,)``; returns ``(..., 3)``."""
        t = np.asarray(t_s, dtype=float)[..., None]
        return self.offset + self.amplitude * np.sin(self.frequency_radps * t + self._phase)

    def integral(self, t_s: ArrayLike) -> NDArray:
        """Exact ``∫_0^t v(τ) dτ`` at times ``t_s`` (s), shape ``(..., 3)`` (unit times s)."""
        t = np.asarray(t_s, dtype=float)[..., None]
        w = self.frequency_radps
        ph = self._phase
        safe_w = np.where(w == 0, 1.0, w)
        osc = np.where(
            w == 0,
            self.amplitude * np.sin(ph) * t,
            self.amplitude * (np.cos(ph) - np.cos(w * t + ph)) / safe_w,
        )
        return self.offset * t + osc

    @property
    def is_zero(self) -> bool:
        """True when the signal is identically zero."""
        zero_amp = np.all((self.amplitude == 0) | ((self.frequency_radps == 0) & (self._phase == 0)))
        return bool(np.all(self.offset == 0) and zero_amp)


@dataclass(frozen=True)
class Motion:
    """The inputs of the true model: camera twist and the object's own velocity (camera frame)."""

    camera_velocity_mps: Sinusoids
    camera_angular_velocity_radps: Sinusoids
    object_velocity_mps: Sinusoids


@dataclass(frozen=True)
class FilterDesign:
    """Design parameters shared by every filter and scenario (paper §IV).

    Attributes
    ----------
    Q : numpy.ndarray, shape (3, 3)
        Process-noise covariance per step (state units squared).
    R : numpy.ndarray, shape (2, 2)
        Measurement-noise covariance (normalised image coordinates squared).
    P0 : numpy.ndarray, shape (3, 3)
        Initial covariance, also the reset value of the switched SDRE filter.
    switching_period_steps : int
        ``N_s``: the switched filter resets ``P := P0`` every ``N_s`` steps.
    uio_poles_ct : tuple of float
        Continuous-time poles (1/s) of the UIO error dynamics.
    uio_unknown_input_direction : numpy.ndarray, shape (3,)
        ``D``, the state-space direction along which the unknown input enters.
    """

    Q: NDArray
    R: NDArray
    P0: NDArray
    switching_period_steps: int
    uio_poles_ct: tuple[float, ...]
    uio_unknown_input_direction: NDArray


@dataclass(frozen=True)
class DivergenceBound:
    """When a filter run counts as diverged (besides non-finite values and ``s3 <= 0``)."""

    max_abs_image_ratio: float
    max_inverse_depth_per_m: float


@dataclass(frozen=True)
class Scenario:
    """One scenario of the study, fully resolved (common keys merged in).

    Attributes
    ----------
    name, description : str
    runs : int
        Number of runs (1 for the single-run scenarios).
    seed : int
        Root seed of ``np.random.SeedSequence`` for the noise and the velocity factors.
    dt_s, duration_s : float
        Sample period and simulated time (s).
    truth_substeps : int
        RK4 substeps per sample for the true model.
    initial_point_m : numpy.ndarray, shape (3,)
        ``r(0)``, camera frame (m).
    initial_inverse_depth_factor : float
        The filters start with ``s3_hat(0) = factor * s3(0)`` and ``[s1, s2]`` from ``y(0)``.
    transient_s : float
        Time-averaged metrics use ``t >= transient_s``.
    vc_scale : numpy.ndarray, shape (3,) or None
        Fixed factor on each element of ``v_c`` given to the filters.
    vc_scale_range : tuple of float or None
        ``(lo, hi)``: per run, each element of ``v_c`` given to the filters is scaled by an
        independent ``U(lo, hi)`` factor.
    process_noise_std : numpy.ndarray, shape (3,)
        Truth random walk intensity (1/sqrt(s)): each sample adds ``std sqrt(dt) N(0, 1)``.
    measurement_noise_std : numpy.ndarray, shape (2,)
        Standard deviation of the noise on ``y = [s1, s2]``.
    motion : Motion
    design : FilterDesign
    divergence : DivergenceBound
    """

    name: str
    description: str
    runs: int
    seed: int
    dt_s: float
    duration_s: float
    truth_substeps: int
    initial_point_m: NDArray
    initial_inverse_depth_factor: float
    transient_s: float
    vc_scale: NDArray | None
    vc_scale_range: tuple[float, float] | None
    process_noise_std: NDArray
    measurement_noise_std: NDArray
    motion: Motion
    design: FilterDesign
    divergence: DivergenceBound
    source: str = field(default="", compare=False)

    @property
    def n_steps(self) -> int:
        """Number of filter steps, ``round(duration_s / dt_s)``."""
        return int(round(self.duration_s / self.dt_s))

    @property
    def t_s(self) -> NDArray:
        """Sample times ``k dt_s``, ``k = 0..n_steps`` (s), shape ``(n_steps + 1,)``."""
        return np.arange(self.n_steps + 1) * self.dt_s

    @property
    def has_noise(self) -> bool:
        """True when process or measurement noise is on."""
        return bool(np.any(self.process_noise_std > 0) or np.any(self.measurement_noise_std > 0))

    def replace(self, **changes: Any) -> Scenario:
        """Return a copy with ``changes`` applied and re-validated (e.g. ``runs=16, duration_s=2``)."""
        new = dataclasses.replace(self, **changes)
        _check_scenario(new, where=f"{self.source}: scenario {self.name!r} (overridden)")
        return new


@dataclass(frozen=True)
class Study:
    """All scenarios of one study file."""

    scenarios: Mapping[str, Scenario]
    source: str

    def scenario(self, name: str) -> Scenario:
        """The scenario called ``name``; :class:`InputDataError` listing the names otherwise."""
        try:
            return self.scenarios[name]
        except KeyError:
            raise InputDataError(
                f"{self.source}: no scenario {name!r}; the file defines {sorted(self.scenarios)}"
            ) from None


# --------------------------------------------------------------------------------------------
# parsing


_FLOAT_MAX = sys.float_info.max


def _short(value: Any) -> str:
    """``repr(value)`` cut to 80 characters (the repr of an integer of > 4300 digits raises)."""
    try:
        text = repr(value)
    except ValueError:
        text = f"<{type(value).__name__} too large to show>"
    return text[:80]


def _fail(where: str, msg: str) -> InputDataError:
    return InputDataError(f"{where}: {msg}")


def _check_keys(table: Mapping[str, Any], *, required: set[str], optional: set[str], where: str) -> None:
    missing = required - set(table)
    if missing:
        raise _fail(where, f"missing key(s) {sorted(missing)}")
    unknown = set(table) - required - optional
    if unknown:
        raise _fail(where, f"unknown key(s) {sorted(unknown)}; expected {sorted(required | optional)}")


def _table(doc: Mapping[str, Any], key: str, where: str) -> Mapping[str, Any]:
    value = doc.get(key)
    if not isinstance(value, Mapping):
        raise _fail(where, f"expected a table [{key}], got {type(value).__name__}: {_short(value)}")
    return value


def _number(value: Any, *, key: str, where: str, positive: bool = False, nonneg: bool = False) -> float:
    # an integer beyond float range (TOML integers are unbounded in tomllib) is not finite either
    if isinstance(value, bool) or not isinstance(value, int | float) or not (
        abs(value) <= _FLOAT_MAX and math.isfinite(value)
    ):
        raise _fail(where, f"{key}: expected a finite number, got {_short(value)}")
    if positive and value <= 0:
        raise _fail(where, f"{key}: expected a positive number, got {value!r}")
    if nonneg and value < 0:
        raise _fail(where, f"{key}: expected a non-negative number, got {value!r}")
    return float(value)


def _integer(value: Any, *, key: str, where: str, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise _fail(where, f"{key}: expected an integer >= {minimum}, got {_short(value)}")
    return int(value)


def _vector(
    value: Any, *, key: str, where: str, length: int, positive: bool = False, nonneg: bool = False
) -> NDArray:
    if not isinstance(value, list) or len(value) != length:
        raise _fail(where, f"{key}: expected a list of {length} numbers, got {_short(value)}")
    return np.array(
        [
            _number(v, key=f"{key}[{i}]", where=where, positive=positive, nonneg=nonneg)
            for i, v in enumerate(value)
        ]
    )


def _sinusoids(table: Mapping[str, Any], where: str) -> Sinusoids:
    _check_keys(
        table, required={"waveform", "amplitude", "frequency_radps"}, optional={"offset"}, where=where
    )
    wave = table["waveform"]
    if not isinstance(wave, list) or len(wave) != 3 or any(w not in _WAVES for w in wave):
        raise _fail(where, f"waveform: expected a list of 3 of {list(_WAVES)}, got {_short(wave)}")
    return Sinusoids(
        waveform=(wave[0], wave[1], wave[2]),
        amplitude=_vector(table["amplitude"], key="amplitude", where=where, length=3),
        frequency_radps=_vector(table["frequency_radps"], key="frequency_radps", where=where, length=3),
        offset=_vector(table.get("offset", [0.0, 0.0, 0.0]), key="offset", where=where, length=3),
    )


def _design(table: Mapping[str, Any], where: str) -> FilterDesign:
    keys = {
        "Q_diag",
        "R_diag",
        "P0_diag",
        "switching_period_steps",
        "uio_poles_ct",
        "uio_unknown_input_direction",
    }
    _check_keys(table, required=keys, optional=set(), where=where)
    poles = table["uio_poles_ct"]
    if not isinstance(poles, list) or len(poles) != 3:
        raise _fail(where, f"uio_poles_ct: expected a list of 3 negative numbers (1/s), got {_short(poles)}")
    poles_t = tuple(_number(p, key="uio_poles_ct", where=where) for p in poles)
    if any(p >= 0 for p in poles_t):
        raise _fail(where, f"uio_poles_ct: expected negative (stable) poles in 1/s, got {list(poles_t)}")
    d_dir = _vector(
        table["uio_unknown_input_direction"], key="uio_unknown_input_direction", where=where, length=3
    )
    if not np.any(d_dir):
        raise _fail(where, "uio_unknown_input_direction: expected a non-zero 3-vector, got all zeros")
    return FilterDesign(
        Q=np.diag(_vector(table["Q_diag"], key="Q_diag", where=where, length=3, nonneg=True)),
        R=np.diag(_vector(table["R_diag"], key="R_diag", where=where, length=2, positive=True)),
        P0=np.diag(_vector(table["P0_diag"], key="P0_diag", where=where, length=3, positive=True)),
        switching_period_steps=_integer(
            table["switching_period_steps"], key="switching_period_steps", where=where, minimum=1
        ),
        uio_poles_ct=poles_t,
        uio_unknown_input_direction=d_dir,
    )


_COMMON_KEYS = {
    "dt_s",
    "duration_s",
    "truth_substeps",
    "initial_point_m",
    "initial_inverse_depth_factor",
    "transient_s",
}
_SCENARIO_KEYS = {"description", "runs", "seed", "process_noise_std", "measurement_noise_std"}


def _check_scenario(sc: Scenario, *, where: str) -> None:
    """Cross-field checks, shared by parsing and :meth:`Scenario.replace`."""
    if not (sc.dt_s > 0 and math.isfinite(sc.dt_s)):
        raise _fail(where, f"dt_s: expected a positive sample period in s, got {sc.dt_s!r}")
    if not (sc.duration_s >= sc.dt_s):
        raise _fail(
            where, f"duration_s: expected at least one sample period ({sc.dt_s} s), got {sc.duration_s!r}"
        )
    if not (0 <= sc.transient_s < sc.duration_s):
        raise _fail(
            where,
            f"transient_s: expected 0 <= transient_s < duration_s = {sc.duration_s}, got {sc.transient_s!r}",
        )
    if sc.runs < 1 or sc.truth_substeps < 1:
        raise _fail(where, f"runs and truth_substeps: expected >= 1, got {sc.runs} and {sc.truth_substeps}")
    if sc.initial_point_m[2] <= 0:
        raise _fail(
            where,
            f"initial_point_m: expected Z > 0 (in front of the camera), got {sc.initial_point_m.tolist()}",
        )
    if not (sc.initial_inverse_depth_factor > 0):
        raise _fail(
            where, f"initial_inverse_depth_factor: expected > 0, got {sc.initial_inverse_depth_factor!r}"
        )
    if (sc.vc_scale is None) == (sc.vc_scale_range is None):
        raise _fail(
            where, "expected exactly one of vc_scale (fixed factors) and vc_scale_range (random factors)"
        )
    if sc.vc_scale_range is not None and not (0 <= sc.vc_scale_range[0] <= sc.vc_scale_range[1]):
        raise _fail(
            where, f"vc_scale_range: expected [lo, hi] with 0 <= lo <= hi, got {list(sc.vc_scale_range)}"
        )


def _scenario(
    name: str,
    table: Mapping[str, Any],
    common: Mapping[str, Any],
    *,
    motion: Motion,
    design: FilterDesign,
    divergence: DivergenceBound,
    source: str,
) -> Scenario:
    where = f"{source}: [scenarios.{name}]"
    _check_keys(
        table, required=_SCENARIO_KEYS, optional=_COMMON_KEYS | {"vc_scale", "vc_scale_range"}, where=where
    )
    merged = {**common, **table}
    desc = merged["description"]
    if not isinstance(desc, str):
        raise _fail(where, f"description: expected a string, got {_short(desc)}")
    vc_scale = vc_range = None
    if "vc_scale" in merged:
        vc_scale = _vector(merged["vc_scale"], key="vc_scale", where=where, length=3, nonneg=True)
    if "vc_scale_range" in merged:
        rng = _vector(merged["vc_scale_range"], key="vc_scale_range", where=where, length=2, nonneg=True)
        vc_range = (float(rng[0]), float(rng[1]))
    sc = Scenario(
        name=name,
        description=desc,
        runs=_integer(merged["runs"], key="runs", where=where, minimum=1),
        seed=_integer(merged["seed"], key="seed", where=where, minimum=0),
        dt_s=_number(merged["dt_s"], key="dt_s", where=where, positive=True),
        duration_s=_number(merged["duration_s"], key="duration_s", where=where, positive=True),
        truth_substeps=_integer(merged["truth_substeps"], key="truth_substeps", where=where, minimum=1),
        initial_point_m=_vector(merged["initial_point_m"], key="initial_point_m", where=where, length=3),
        initial_inverse_depth_factor=_number(
            merged["initial_inverse_depth_factor"],
            key="initial_inverse_depth_factor",
            where=where,
            positive=True,
        ),
        transient_s=_number(merged["transient_s"], key="transient_s", where=where, nonneg=True),
        vc_scale=vc_scale,
        vc_scale_range=vc_range,
        process_noise_std=_vector(
            merged["process_noise_std"], key="process_noise_std", where=where, length=3, nonneg=True
        ),
        measurement_noise_std=_vector(
            merged["measurement_noise_std"], key="measurement_noise_std", where=where, length=2, nonneg=True
        ),
        motion=motion,
        design=design,
        divergence=divergence,
        source=source,
    )
    _check_scenario(sc, where=where)
    return sc


def parse_study(doc: Mapping[str, Any], *, source: str = "<study>") -> Study:
    """Validate a parsed study document (the dict ``tomllib`` returns) and resolve its scenarios.

    Parameters
    ----------
    doc : mapping
        The parsed TOML document.
    source : str
        Name used in error messages (the file path).

    Returns
    -------
    Study

    Raises
    ------
    InputDataError
        On a missing or unknown key, a wrong type or length, or an inconsistent value.
    """
    if not isinstance(doc, Mapping):
        raise _fail(source, f"expected a document (a table), got {type(doc).__name__}")
    _check_keys(
        doc, required={"common", "motion", "design", "divergence", "scenarios"}, optional=set(), where=source
    )
    common = _table(doc, "common", source)
    _check_keys(common, required=_COMMON_KEYS, optional=set(), where=f"{source}: [common]")
    mot = _table(doc, "motion", source)
    mkeys = {"camera_velocity_mps", "camera_angular_velocity_radps", "object_velocity_mps"}
    _check_keys(mot, required=mkeys, optional=set(), where=f"{source}: [motion]")
    motion = Motion(
        **{
            k: _sinusoids(_table(mot, k, f"{source}: [motion]"), f"{source}: [motion.{k}]")
            for k in sorted(mkeys)
        }
    )
    design = _design(_table(doc, "design", source), f"{source}: [design]")
    div = _table(doc, "divergence", source)
    dwhere = f"{source}: [divergence]"
    _check_keys(
        div, required={"max_abs_image_ratio", "max_inverse_depth_per_m"}, optional=set(), where=dwhere
    )
    divergence = DivergenceBound(
        max_abs_image_ratio=_number(
            div["max_abs_image_ratio"], key="max_abs_image_ratio", where=dwhere, positive=True
        ),
        max_inverse_depth_per_m=_number(
            div["max_inverse_depth_per_m"], key="max_inverse_depth_per_m", where=dwhere, positive=True
        ),
    )
    scen = _table(doc, "scenarios", source)
    if not scen:
        raise _fail(source, "[scenarios] defines no scenario")
    scenarios = {
        name: _scenario(
            name,
            _table(scen, name, f"{source}: [scenarios]"),
            common,
            motion=motion,
            design=design,
            divergence=divergence,
            source=source,
        )
        for name in scen
    }
    return Study(scenarios=scenarios, source=source)


def load_study(path: str | Path | None = None) -> Study:
    """Load and validate a study file.

    Parameters
    ----------
    path : str or Path, optional
        A TOML study file; default: the one shipped with the package
        (``frontal3d/sim/scenarios/study.toml``).

    Returns
    -------
    Study

    Raises
    ------
    InputDataError
        When the file is missing, is not valid TOML, or fails validation.
    """
    if path is None:
        ref = resources.files("frontal3d.sim").joinpath(DEFAULT_STUDY_FILE)
        source, text = str(ref), ref.read_text(encoding="utf-8")
    else:
        p = Path(path)
        source = str(p)
        text = read_text(p, what="study file")
    try:
        doc = tomllib.loads(text)
    except (ValueError, RecursionError) as exc:  # TOMLDecodeError, or an integer of > 4300 digits
        detail = "nested too deeply" if isinstance(exc, RecursionError) else str(exc)
        raise InputDataError(f"{source}: not valid TOML ({detail:.200})") from None
    return parse_study(doc, source=source)
