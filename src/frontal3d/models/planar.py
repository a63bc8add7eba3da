"""The reduced planar car model with its contact-point and box-height observations (DESIGN.md §5).

On a road the relevant motion is planar: camera forward speed ``v3``, lateral speed ``v1`` and yaw
rate ``w2`` (about the camera's down axis). The contact point lies on the ground, so its vertical
ratio is not a state (``s2`` follows from ``s3`` through the observation model). States, in order:

=====  ==========  ===========================================================
index  name        meaning
=====  ==========  ===========================================================
0      ``s1``      lateral ratio ``X/Z`` of the contact point (camera frame)
1      ``s3``      inverse depth ``1/Z`` (1/m)
2      ``q1``      object velocity along camera x (m/s), random walk
3      ``q3``      object velocity along camera z (m/s), random walk
4      ``h_obj``   object height (m), random walk — only with the ``"height"`` cue
next   ``w_obj``   object width (m), random walk — only with the ``"width"`` cue
last   ``v_h``     horizon row (px), random walk — only with the ``"contact"`` cue on a
                   :class:`~frontal3d.models.observation.GroundPlane` and ``estimate_horizon``
=====  ==========  ===========================================================

Input ``u = [v1, v2, v3, w1, w2, w3, 1]`` (the SFM model's layout; ``v2, w1, w3`` are ignored).
Dynamics (eq. 61 with ``s2`` eliminated, ``w1 = w3 = 0``), explicit Euler with the real sample
period ``dt_s`` (the paper's printed matrices [70]-[73] carry ``T/2`` where an Euler step carries
``T``; here ``dt_s`` is the true frame interval)::

    ds1/dt = −w2 − w2 s1² + (v3 s1 − v1) s3 + q1 s3 − s1 q3 s3
    ds3/dt = v3 s3² − w2 s1 s3 − q3 s3²

SDC factorisation of the dynamics: ``A[0] = [1 − dt w2 s1, dt (v3 s1 − v1), dt s3, −dt s1 s3]``,
``A[1] = [0, 1 + dt (v3 s3 − w2 s1), 0, −dt s3²]``, ``B[0, w2] = −dt``. The lateral parallax term
sits in the ``s3`` column so depth is observable from lateral camera motion as well.

Measurement rows (:attr:`PlanarCarModel.rows`), in this order, those of the enabled ``cues``:

=========  ==========================================  =========================================
row        model (px)                                  cue
=========  ==========================================  =========================================
``u``      ``fx s1 + cx`` (box centre column)          always
``v``      contact row ``v(s3)`` (+ ``v_h`` offset)    ``"contact"``
``h``      box height ``fy h_obj s3``                  ``"height"``
``vt``     top (roof) row ``v(s3) − fy h_obj s3``      ``"contact"``, ``"height"``, ``"width"``
``w``      box width ``fx w_obj s3``                   ``"width"``
``ul``     left edge ``fx (s1 − w_obj s3 / 2) + cx``   ``"width"``
``ur``     right edge ``fx (s1 + w_obj s3 / 2) + cx``  ``"width"``
=========  ==========================================  =========================================

Not every row is observed in every frame: the caller decides per observation which rows are
valid (a box cut by the image border, a bottom hidden by a nearer object) and masks the others
(:class:`frontal3d.models.masked.MaskedRows`). The redundant rows (``vt`` beside ``v`` and ``h``,
``ul``/``ur`` beside ``u`` and ``w``) exist for those frames and are not meant to be valid together
with the rows they duplicate. The rows of a cut box (``vt``, ``ul``, ``ur``) come with the width cue,
so a model without it has the rows ``[u, v?, h?]`` of the contact and height cues alone.

For the measurement we use the SDC factorisation whose ``C`` is the local
Jacobian and whose known-input column carries the rest (``D(x)·1 = h(x) − C(x) x``; Remark 1
allows it): it keeps every state in ``C`` (so ``h_obj`` and ``s3`` are both observable through
``h = fy h_obj s3``) and gives the correct sensitivity. Constant offsets (``cx``, a fixed horizon)
enter through the constant input, so ``y = C x + D u`` stays defined as ``s1 → 0``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from frontal3d.errors import CalibrationError
from frontal3d.models.observation import GroundPlane, VerticalModel

__all__ = ["PlanarCarModel", "CUES", "ROWS", "measurement_rows"]

CUES = ("contact", "height", "width")
#: Every measurement row a model may have, in the order :attr:`PlanarCarModel.rows` keeps.
ROWS = ("u", "v", "h", "vt", "w", "ul", "ur")
_W2, _V1, _V3, _ONE = 4, 0, 2, 6


def measurement_rows(cues: tuple[str, ...] | list[str]) -> tuple[str, ...]:
    """The measurement rows (:data:`ROWS` names, in order) of a model with these ``cues``."""
    cs = set(cues)
    rows = ["u"] + (["v"] if "contact" in cs else []) + (["h"] if "height" in cs else [])
    rows += ["vt"] if {"contact", "height", "width"} <= cs else []
    rows += ["w", "ul", "ur"] if "width" in cs else []
    return tuple(rows)


@dataclass(frozen=True)
class PlanarCarModel:
    """Planar car model in SDC form with its observation model.

    Parameters
    ----------
    dt_s : float
        Frame interval (s), > 0.
    fx_px, cx_px : float
        Horizontal focal length and principal-point column (px).
    fy_px : float
        Vertical focal length (px), used by the box-height cue.
    vertical : VerticalModel
        Contact-row model (:class:`~frontal3d.models.observation.GroundPlane` or
        :class:`~frontal3d.models.observation.DoubleExponential`).
    cues : tuple of {"contact", "height", "width"}, default ("contact", "height")
        Which cues are measured (the rows of the module docstring).
    estimate_horizon : bool, default True
        With a ground plane, estimate the horizon row as a state (absorbs pitch and road slope).
    """

    dt_s: float
    fx_px: float
    cx_px: float
    fy_px: float
    vertical: VerticalModel
    cues: tuple[str, ...] = ("contact", "height")
    estimate_horizon: bool = True
    n_x: int = field(init=False)
    n_u: int = field(init=False, default=7)
    n_y: int = field(init=False)
    index: dict = field(init=False, repr=False)
    rows: tuple[str, ...] = field(init=False)
    _row_index: dict = field(init=False, repr=False, compare=False)
    _eye: NDArray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not (np.isfinite(self.dt_s) and self.dt_s > 0):
            raise CalibrationError(f"dt_s: expected a positive frame interval in s, got {self.dt_s!r}")
        for name in ("fx_px", "fy_px"):
            val = getattr(self, name)
            if not (np.isfinite(val) and val > 0):
                raise CalibrationError(f"{name}: expected a positive focal length in px, got {val!r}")
        cues = tuple(self.cues)
        if not cues or any(c not in CUES for c in cues) or len(set(cues)) != len(cues):
            raise CalibrationError(f"cues: expected a non-empty subset of {CUES}, got {self.cues!r}")
        cues = tuple(c for c in CUES if c in cues)
        object.__setattr__(self, "cues", cues)
        index = {"s1": 0, "s3": 1, "q1": 2, "q3": 3}
        if "height" in cues:
            index["h_obj"] = len(index)
        if "width" in cues:
            index["w_obj"] = len(index)
        if self.has_horizon_state:
            index["v_h"] = len(index)
        rows = measurement_rows(cues)
        object.__setattr__(self, "index", index)
        object.__setattr__(self, "rows", rows)
        object.__setattr__(self, "n_x", len(index))
        object.__setattr__(self, "n_y", len(rows))
        object.__setattr__(self, "_row_index", {name: i for i, name in enumerate(rows)})
        object.__setattr__(self, "_eye", np.eye(len(index)))

    @property
    def has_horizon_state(self) -> bool:
        """True when the horizon row is a state."""
        return "contact" in self.cues and self.estimate_horizon and isinstance(self.vertical, GroundPlane)

    # -- dynamics -----------------------------------------------------------------------------
    def _batch(self, x: NDArray, u: NDArray) -> tuple[int, ...]:
        bx, bu = np.shape(x)[:-1], np.shape(u)[:-1]
        if bx == bu or not bu:  # the bank's and the study's calls: no broadcasting to work out
            return bx
        return np.broadcast_shapes(bx, bu)

    def A(self, x: NDArray, u: NDArray) -> NDArray:  # noqa: D102
        x, u = np.asarray(x, dtype=float), np.asarray(u, dtype=float)
        dt = self.dt_s
        s1, s3 = x[..., 0], x[..., 1]
        v1, v3, w2 = u[..., _V1], u[..., _V3], u[..., _W2]
        A = np.empty(self._batch(x, u) + (self.n_x, self.n_x))
        A[...] = self._eye
        A[..., 0, 0] = 1.0 - dt * w2 * s1
        A[..., 0, 1] = dt * (v3 * s1 - v1)
        A[..., 0, 2] = dt * s3
        A[..., 0, 3] = -dt * s1 * s3
        A[..., 1, 1] = 1.0 + dt * (v3 * s3 - w2 * s1)
        A[..., 1, 3] = -dt * s3**2
        return A

    def B(self, x: NDArray, u: NDArray) -> NDArray:  # noqa: D102
        B = np.zeros(self._batch(x, u) + (self.n_x, self.n_u))
        B[..., 0, _W2] = -self.dt_s
        return B

    def step(self, x: NDArray, u: NDArray) -> NDArray:
        """Explicit Euler step of the planar dynamics."""
        x, u = np.asarray(x, dtype=float), np.asarray(u, dtype=float)
        s1, s3, q1, q3 = x[..., 0], x[..., 1], x[..., 2], x[..., 3]
        v1, v3, w2 = u[..., _V1], u[..., _V3], u[..., _W2]
        ds1 = -w2 - w2 * s1**2 + (v3 * s1 - v1) * s3 + q1 * s3 - s1 * q3 * s3
        ds3 = v3 * s3**2 - w2 * s1 * s3 - q3 * s3**2
        shape = self._batch(x, u) + (self.n_x,)
        out = x.copy() if x.shape == shape else np.broadcast_to(x, shape).copy()
        out[..., 0] += self.dt_s * ds1
        out[..., 1] += self.dt_s * ds3
        return out

    def step_jacobian(self, x: NDArray, u: NDArray) -> NDArray:  # noqa: D102
        x, u = np.asarray(x, dtype=float), np.asarray(u, dtype=float)
        dt = self.dt_s
        s1, s3, q1, q3 = x[..., 0], x[..., 1], x[..., 2], x[..., 3]
        v1, v3, w2 = u[..., _V1], u[..., _V3], u[..., _W2]
        J = np.empty(self._batch(x, u) + (self.n_x, self.n_x))
        J[...] = self._eye
        J[..., 0, 0] = 1.0 + dt * (-2 * w2 * s1 + v3 * s3 - q3 * s3)
        J[..., 0, 1] = dt * (v3 * s1 - v1 + q1 - s1 * q3)
        J[..., 0, 2] = dt * s3
        J[..., 0, 3] = -dt * s1 * s3
        J[..., 1, 0] = -dt * w2 * s3
        J[..., 1, 1] = 1.0 + dt * (2 * v3 * s3 - w2 * s1 - 2 * q3 * s3)
        J[..., 1, 3] = -dt * s3**2
        return J

    # -- measurement --------------------------------------------------------------------------
    def _contact_row(self, x: NDArray) -> NDArray:
        """Contact row (px) of state ``x`` (its slope ``dv/ds3``: ``vertical.row_slope``)."""
        v = self.vertical.row(x[..., 1])
        if self.has_horizon_state:
            v = v - self.vertical.horizon_row_px + x[..., self.index["v_h"]]
        return v

    def measure(self, x: NDArray, u: NDArray) -> NDArray:
        """The rows :attr:`rows` of state ``x`` (px), stacked on the last axis."""
        x = np.asarray(x, dtype=float)
        out = np.empty(self._batch(x, u) + (self.n_y,))
        r = self._row_index
        s1, s3 = x[..., 0], x[..., 1]
        uc = self.fx_px * s1 + self.cx_px
        out[..., r["u"]] = uc
        if "contact" in self.cues:
            out[..., r["v"]] = v = self._contact_row(x)
        if "height" in self.cues:
            out[..., r["h"]] = h = self.fy_px * x[..., self.index["h_obj"]] * s3
        if "vt" in r:
            out[..., r["vt"]] = v - h
        if "width" in self.cues:
            half = 0.5 * self.fx_px * x[..., self.index["w_obj"]] * s3
            out[..., r["w"]], out[..., r["ul"]], out[..., r["ur"]] = 2.0 * half, uc - half, uc + half
        return out

    def measure_jacobian(self, x: NDArray, u: NDArray) -> NDArray:  # noqa: D102
        x = np.asarray(x, dtype=float)
        H = np.zeros(self._batch(x, u) + (self.n_y, self.n_x))
        r = self._row_index
        s3 = x[..., 1]
        H[..., r["u"], 0] = self.fx_px
        if "contact" in self.cues:
            H[..., r["v"], 1] = self.vertical.row_slope(s3)
            if self.has_horizon_state:
                H[..., r["v"], self.index["v_h"]] = 1.0
        if "height" in self.cues:
            ih = self.index["h_obj"]
            H[..., r["h"], 1] = self.fy_px * x[..., ih]
            H[..., r["h"], ih] = self.fy_px * s3
        if "vt" in r:
            H[..., r["vt"], :] = H[..., r["v"], :] - H[..., r["h"], :]
        if "width" in self.cues:
            iw = self.index["w_obj"]
            dw_ds3, dw_dw = self.fx_px * x[..., iw], self.fx_px * s3
            H[..., r["w"], 1], H[..., r["w"], iw] = dw_ds3, dw_dw
            for name, sign in (("ul", -0.5), ("ur", 0.5)):
                H[..., r[name], 0] = self.fx_px
                H[..., r[name], 1] = sign * dw_ds3
                H[..., r[name], iw] = sign * dw_dw
        return H

    def C(self, x: NDArray, u: NDArray) -> NDArray:  # noqa: D102
        return self.measure_jacobian(x, u)

    def D(self, x: NDArray, u: NDArray) -> NDArray:  # noqa: D102
        x = np.asarray(x, dtype=float)
        C = self.C(x, u)
        rest = self.measure(x, u) - (C @ x[..., None])[..., 0]
        D = np.zeros(self._batch(x, u) + (self.n_y, self.n_u))
        D[..., :, _ONE] = rest
        return D
