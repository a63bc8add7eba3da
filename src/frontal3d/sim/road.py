"""The road of the synthetic drive and trajectories in road coordinates, in closed form.

* **Road** (:class:`Road`). A centreline (the centre of the host's lane) given by a piecewise-linear
  curvature profile ``kappa(s)`` over arc length ``s`` (straights, clothoid transitions, circular
  arcs), so the heading ``phi(s)`` is piecewise quadratic; its position is a Gauss-Legendre
  quadrature of the heading over short cells, exact to ~1e-13 m. Lanes are offsets ``d`` from it
  (positive to the left).
* **Motions** (:class:`Motion`) of the vehicles (the host included) in road coordinates
  ``(s(t), d(t))``: a speed with smooth (raised-cosine, :class:`Ramp`) changes, lane changes as
  smooth lateral steps, swerves as a sine under a smooth envelope (:class:`Weave`). Where a motion
  puts a vehicle in the world, and the camera, is :mod:`frontal3d.sim.drive`'s job.

World frame: x east, y north, z up (m).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike, NDArray

from frontal3d.errors import InputDataError

__all__ = ["LANE_WIDTH_M", "Ramp", "Weave", "Motion", "Road"]

#: Lane width of the default road (m).
LANE_WIDTH_M = 3.6

# 16-point Gauss-Legendre rule on [0, 1] (exact for polynomials of degree 31).
_GL_X, _GL_W = np.polynomial.legendre.leggauss(16)
_GL_X = 0.5 * (_GL_X + 1.0)
_GL_W = 0.5 * _GL_W


# ====================================================================== smooth primitives
def _ramp(x: NDArray) -> NDArray:
    """Raised-cosine step: 0 for x <= 0, (1 - cos(pi x)) / 2 on [0, 1], 1 for x >= 1."""
    xc = np.clip(x, 0.0, 1.0)
    return 0.5 * (1.0 - np.cos(np.pi * xc))


def _ramp_rate(x: NDArray) -> NDArray:
    """d/dx of :func:`_ramp`."""
    return np.where((x > 0.0) & (x < 1.0), 0.5 * np.pi * np.sin(np.pi * np.clip(x, 0.0, 1.0)), 0.0)


def _ramp_integral(x: NDArray) -> NDArray:
    """Integral of :func:`_ramp` from -inf to x."""
    xc = np.clip(x, 0.0, 1.0)
    inner = 0.5 * (xc - np.sin(np.pi * xc) / np.pi)
    return inner + np.maximum(x - 1.0, 0.0)


@dataclass(frozen=True)
class Ramp:
    """A smooth (raised-cosine) change by ``delta`` over ``[t0_s, t0_s + duration_s]``.

    Parameters
    ----------
    t0_s : float
        Start of the change (s).
    duration_s : float
        Its duration (s), > 0.
    delta : float
        The total change (m/s for a speed, m for a lateral offset).
    """

    t0_s: float
    duration_s: float
    delta: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.duration_s) and self.duration_s > 0):
            raise InputDataError(f"Ramp.duration_s: expected a duration > 0 s, got {self.duration_s!r}")

    def value(self, t_s: NDArray) -> NDArray:
        """The change accumulated by time ``t_s``."""
        return self.delta * _ramp((np.asarray(t_s, float) - self.t0_s) / self.duration_s)

    def rate(self, t_s: NDArray) -> NDArray:
        """Its time derivative (per s)."""
        x = (np.asarray(t_s, float) - self.t0_s) / self.duration_s
        return self.delta / self.duration_s * _ramp_rate(x)

    def integral(self, t_s: NDArray) -> NDArray:
        """Integral of :meth:`value` from 0 to ``t_s`` (unit times s)."""
        x = (np.asarray(t_s, float) - self.t0_s) / self.duration_s
        x0 = -self.t0_s / self.duration_s
        return self.delta * self.duration_s * (_ramp_integral(x) - _ramp_integral(np.asarray(x0)))


@dataclass(frozen=True)
class Weave:
    """A lateral swerve ``A env(t) sin(2 pi (t - t0) / period)`` (m).

    The envelope rises smoothly from 0 to 1 over ``ramp_s`` after ``t0_s`` and falls back to 0
    over the ``ramp_s`` before ``t1_s``.

    Parameters
    ----------
    t0_s, t1_s : float
        Start and end of the swerve (s), ``t1_s - t0_s >= 2 ramp_s``.
    amplitude_m : float
        Lateral amplitude (m).
    period_s : float
        Period of one left-right cycle (s), > 0.
    ramp_s : float
        Rise and fall time of the envelope (s), > 0.
    """

    t0_s: float
    t1_s: float
    amplitude_m: float
    period_s: float
    ramp_s: float = 1.0

    def __post_init__(self) -> None:
        if not (self.period_s > 0 and self.ramp_s > 0 and self.t1_s - self.t0_s >= 2 * self.ramp_s):
            raise InputDataError(
                f"Weave: expected period_s > 0, ramp_s > 0 and t1_s - t0_s >= 2 ramp_s, got "
                f"period {self.period_s!r} s, ramp {self.ramp_s!r} s over [{self.t0_s}, {self.t1_s}] s"
            )

    def _env(self, t: NDArray) -> tuple[NDArray, NDArray]:
        a = (t - self.t0_s) / self.ramp_s
        b = (t - (self.t1_s - self.ramp_s)) / self.ramp_s
        env = _ramp(a) - _ramp(b)
        denv = (_ramp_rate(a) - _ramp_rate(b)) / self.ramp_s
        return env, denv

    def value(self, t_s: NDArray) -> NDArray:
        """Lateral offset (m)."""
        t = np.asarray(t_s, float)
        env, _ = self._env(t)
        return self.amplitude_m * env * np.sin(2 * np.pi * (t - self.t0_s) / self.period_s)

    def rate(self, t_s: NDArray) -> NDArray:
        """Lateral speed (m/s)."""
        t = np.asarray(t_s, float)
        env, denv = self._env(t)
        w = 2 * np.pi / self.period_s
        ph = w * (t - self.t0_s)
        return self.amplitude_m * (denv * np.sin(ph) + env * w * np.cos(ph))


@dataclass(frozen=True)
class Motion:
    """A trajectory in road coordinates: arc length ``s(t)`` and lateral offset ``d(t)`` (m).

    Parameters
    ----------
    s0_m : float
        Arc length at ``t = 0`` (m).
    speed0_mps : float
        Speed along the road at ``t = 0`` (m/s); negative for a vehicle driving towards ``s = 0``
        (oncoming).
    speed_changes : tuple of Ramp
        Smooth speed changes (``delta`` in m/s).
    d0_m : float
        Lateral offset at ``t = 0`` (m, positive left of the centreline).
    lateral_moves : tuple of Ramp
        Lane changes (``delta`` in m).
    weaves : tuple of Weave
        Swerves.
    """

    s0_m: float
    speed0_mps: float
    speed_changes: tuple[Ramp, ...] = ()
    d0_m: float = 0.0
    lateral_moves: tuple[Ramp, ...] = ()
    weaves: tuple[Weave, ...] = ()

    def s(self, t_s: ArrayLike) -> NDArray[np.float64]:
        """Arc length (m) at ``t_s``."""
        t = np.asarray(t_s, float)
        out = self.s0_m + self.speed0_mps * t
        for r in self.speed_changes:
            out = out + r.integral(t)
        return out

    def s_rate(self, t_s: ArrayLike) -> NDArray[np.float64]:
        """Speed along the road ``ds/dt`` (m/s)."""
        t = np.asarray(t_s, float)
        out = np.full(t.shape, float(self.speed0_mps))
        for r in self.speed_changes:
            out = out + r.value(t)
        return out

    def d(self, t_s: ArrayLike) -> NDArray[np.float64]:
        """Lateral offset (m, left positive)."""
        t = np.asarray(t_s, float)
        out = np.full(t.shape, float(self.d0_m))
        for r in self.lateral_moves:
            out = out + r.value(t)
        for w in self.weaves:
            out = out + w.value(t)
        return out

    def d_rate(self, t_s: ArrayLike) -> NDArray[np.float64]:
        """Lateral speed ``dd/dt`` (m/s)."""
        t = np.asarray(t_s, float)
        out = np.zeros(t.shape)
        for r in self.lateral_moves:
            out = out + r.rate(t)
        for w in self.weaves:
            out = out + w.rate(t)
        return out


# ====================================================================== road
@dataclass(frozen=True)
class Road:
    """A road centreline with a piecewise-linear curvature profile, and its lanes.

    Parameters
    ----------
    knots_s_m : tuple of float
        Increasing arc lengths (m) at which the curvature is given; it is linear in between and
        constant outside.
    curvature_per_m : tuple of float
        Curvature at the knots (1/m, positive turning left).
    lane_centres_m : tuple of float
        Lateral offsets of the lane centres (m, left positive); the centreline is the host lane.
    lane_directions : tuple of int
        +1 for lanes driven towards increasing ``s``, -1 for oncoming lanes.
    lane_width_m : float
    heading0_rad : float
        Heading of the centreline at ``s = 0`` (rad, from east, counter-clockwise).
    """

    knots_s_m: tuple[float, ...] = (0.0, 1.0)
    curvature_per_m: tuple[float, ...] = (0.0, 0.0)
    lane_centres_m: tuple[float, ...] = (-LANE_WIDTH_M, 0.0, LANE_WIDTH_M)
    lane_directions: tuple[int, ...] = (1, 1, -1)
    lane_width_m: float = LANE_WIDTH_M
    heading0_rad: float = 0.0
    s_range_m: tuple[float, float] = (-600.0, 2400.0)
    _cell_m: float = field(default=4.0, repr=False)

    def __post_init__(self) -> None:
        k = np.asarray(self.knots_s_m, float)
        if k.ndim != 1 or k.size < 2 or np.any(np.diff(k) <= 0) or len(self.curvature_per_m) != k.size:
            raise InputDataError(
                f"Road: expected >= 2 increasing knots and one curvature per knot, got knots "
                f"{list(self.knots_s_m)} and curvatures {list(self.curvature_per_m)}"
            )
        if len(self.lane_centres_m) != len(self.lane_directions):
            raise InputDataError("Road: one direction per lane expected")

    @property
    def edges_m(self) -> tuple[float, float]:
        """Lateral offsets of the right and left road edges (m)."""
        half = 0.5 * self.lane_width_m
        return (min(self.lane_centres_m) - half, max(self.lane_centres_m) + half)

    # -- heading and curvature (closed form) ---------------------------------------------------
    @cached_property
    def _phi_offset(self) -> float:
        # heading at s = 0 must be heading0: integral of kappa from knot 0 to 0
        return float(self._kappa_int(np.asarray(0.0), base=0.0))

    def _kappa_int(self, s: NDArray, base: float) -> NDArray:
        k = np.asarray(self.knots_s_m, float)
        c = np.asarray(self.curvature_per_m, float)
        seg = 0.5 * (c[:-1] + c[1:]) * np.diff(k)
        cum = np.concatenate([[0.0], np.cumsum(seg)])
        s = np.asarray(s, float)
        i = np.clip(np.searchsorted(k, s, side="right") - 1, 0, k.size - 2)
        ds = s - k[i]
        slope = (c[i + 1] - c[i]) / (k[i + 1] - k[i])
        inside = base + cum[i] + c[i] * ds + 0.5 * slope * ds**2
        before = base + c[0] * (s - k[0])
        after = base + cum[-1] + c[-1] * (s - k[-1])
        return np.where(s < k[0], before, np.where(s > k[-1], after, inside))

    def curvature(self, s_m: ArrayLike) -> NDArray[np.float64]:
        """Curvature ``kappa(s)`` (1/m)."""
        s = np.asarray(s_m, float)
        return np.interp(s, np.asarray(self.knots_s_m, float), np.asarray(self.curvature_per_m, float))

    def heading(self, s_m: ArrayLike) -> NDArray[np.float64]:
        """Heading ``phi(s)`` of the centreline (rad)."""
        return self._kappa_int(np.asarray(s_m, float), base=self.heading0_rad - self._phi_offset)

    # -- position (Gauss-Legendre over short cells) ---------------------------------------------
    def _cell_integral(self, a: NDArray, b: NDArray) -> NDArray:
        """Integral of (cos phi, sin phi) from a to b, shape (..., 2)."""
        a = np.asarray(a, float)
        b = np.asarray(b, float)
        s = a[..., None] + (b - a)[..., None] * _GL_X
        ph = self.heading(s)
        w = (b - a)[..., None] * _GL_W
        return np.stack([np.sum(w * np.cos(ph), axis=-1), np.sum(w * np.sin(ph), axis=-1)], axis=-1)

    @cached_property
    def _table(self) -> tuple[NDArray, NDArray]:
        lo, hi = self.s_range_m
        grid = np.arange(lo, hi + self._cell_m, self._cell_m)
        cells = self._cell_integral(grid[:-1], grid[1:])
        cum = np.concatenate([np.zeros((1, 2)), np.cumsum(cells, axis=0)])
        # reference: c(0) = (0, 0)
        j0 = int(np.floor((0.0 - lo) / self._cell_m))
        c0 = cum[j0] + self._cell_integral(np.asarray(grid[j0]), np.asarray(0.0))
        return grid, cum - c0

    def centre(self, s_m: ArrayLike) -> NDArray[np.float64]:
        """Centreline point ``c(s)`` in the world plane (m), shape ``(..., 2)``."""
        s = np.asarray(s_m, float)
        grid, cum = self._table
        lo, hi = self.s_range_m
        if np.any(s < lo) or np.any(s > hi):
            raise InputDataError(f"s_m: expected arc lengths in [{lo}, {hi}] m, got [{s.min()}, {s.max()}]")
        j = np.clip(np.floor((s - lo) / self._cell_m).astype(np.int64), 0, grid.size - 2)
        return cum[j] + self._cell_integral(grid[j], s)

    def point(self, s_m: ArrayLike, d_m: ArrayLike) -> NDArray[np.float64]:
        """World-plane point at arc length ``s`` and lateral offset ``d`` (m), shape ``(..., 2)``."""
        s, d = np.broadcast_arrays(np.asarray(s_m, float), np.asarray(d_m, float))
        ph = self.heading(s)
        n = np.stack([-np.sin(ph), np.cos(ph)], axis=-1)
        return self.centre(s) + d[..., None] * n
