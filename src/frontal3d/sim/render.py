"""A road scene a person recognises, drawn with OpenCV only, for a :class:`~frontal3d.sim.drive.Drive`.

Per frame (:meth:`SceneRenderer.render`): a sky gradient above the horizon with a range of hills
that turns with the camera's yaw, grass below, the road as strips in perspective (hazier with
distance) with dashed lane lines and solid edge lines fixed to the road, reflector posts and trees
beside it, and the vehicles as shaded 3-D boxes -- body, cabin or cargo box, wheels, windows, rear
lights (head lights on oncoming vehicles), a shadow on the road -- drawn far to near (painter's
order), faces turned away culled, every polygon cut at the near plane.

:func:`visibility` draws the same scene as a label image (the silhouette of each vehicle's 3-D
box, trees as occluders, the same order) and returns, per frame and vehicle, the fraction of its
in-image silhouette that is not hidden and the bounding box of what is visible: the ground truth a
detector simulation needs for occlusion.

Image pixels: ``u`` right, ``v`` down, integer coordinates at pixel centres (the intrinsics'
convention); drawing uses 4 bits of sub-pixel precision and anti-aliased edges.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from frontal3d.sim.drive import NEAR_PLANE_M, Drive, VehicleSpec, box_corners_local

__all__ = ["RenderStyle", "SceneRenderer", "Visibility", "visibility", "clip_polygon_near"]

_SHIFT = 4
_ONE = 1 << _SHIFT


@dataclass(frozen=True)
class RenderStyle:
    """Colours (BGR) and scene dressing of the renderer.

    Parameters
    ----------
    sky_top_bgr, sky_horizon_bgr : tuple of int
        Sky gradient.
    hills_bgr : tuple of int
        Distant hills on the horizon.
    grass_near_bgr, grass_far_bgr : tuple of int
        Ground beside the road.
    road_bgr : tuple of int
        Asphalt.
    marking_bgr : tuple of int
        Lane lines.
    haze_bgr : tuple of int
        Colour things fade to with distance.
    haze_distance_m : float
        ``1 - exp(-z / haze_distance_m)`` of haze at depth ``z``.
    road_ahead_m : float
        How far ahead the road is drawn (m).
    dash_m, gap_m : float
        Dashed lane lines (m).
    tree_spacing_m : float
        Mean spacing of the trees along each side (m); 0 for none.
    """

    sky_top_bgr: tuple[int, int, int] = (200, 140, 90)
    sky_horizon_bgr: tuple[int, int, int] = (235, 215, 200)
    hills_bgr: tuple[int, int, int] = (150, 160, 150)
    grass_near_bgr: tuple[int, int, int] = (50, 115, 70)
    grass_far_bgr: tuple[int, int, int] = (120, 160, 140)
    road_bgr: tuple[int, int, int] = (95, 95, 100)
    marking_bgr: tuple[int, int, int] = (235, 235, 235)
    haze_bgr: tuple[int, int, int] = (215, 205, 200)
    haze_distance_m: float = 450.0
    road_ahead_m: float = 320.0
    dash_m: float = 3.0
    gap_m: float = 9.0
    tree_spacing_m: float = 35.0


def clip_polygon_near(points_cam: NDArray[np.float64], near_m: float = NEAR_PLANE_M) -> NDArray[np.float64]:
    """Cut a planar polygon at the plane ``z = near_m`` (Sutherland-Hodgman), keeping ``z >= near_m``.

    Parameters
    ----------
    points_cam : numpy.ndarray, shape (N, 3)
        Vertices in order, camera frame (m).
    near_m : float

    Returns
    -------
    numpy.ndarray, shape (M, 3)
        The kept part (M = 0 when all of it is behind the plane).
    """
    p = np.asarray(points_cam, float)
    z = p[:, 2]
    if np.all(z >= near_m):
        return p
    if np.all(z < near_m):
        return p[:0]
    out = []
    n = len(p)
    for i in range(n):
        a, b = p[i], p[(i + 1) % n]
        ina, inb = a[2] >= near_m, b[2] >= near_m
        if ina:
            out.append(a)
        if ina != inb:
            f = (near_m - a[2]) / (b[2] - a[2])
            out.append(a + f * (b - a))
    return np.array(out).reshape(-1, 3)


def _shade(bgr: tuple[int, ...] | NDArray, factor: float, haze: float, haze_bgr: NDArray) -> tuple[int, ...]:
    g = 1.0 - haze
    return tuple(min(255, max(0, int(g * factor * c + haze * h))) for c, h in zip(bgr, haze_bgr, strict=True))


# Faces of a hexahedron given by 8 vertices in box_corners_local order (outward winding irrelevant:
# visibility is decided from the face normal pointing away from the solid's centroid).
_FACES = ((0, 1, 2, 3), (4, 5, 6, 7), (0, 1, 5, 4), (1, 2, 6, 5), (2, 3, 7, 6), (3, 0, 4, 7))
_FACE_NAMES = ("bottom", "top", "front", "right", "rear", "left")


def _hexa(x0: float, x1: float, yw: float, z0: float, z1: float, *, x0t: float | None = None,
          x1t: float | None = None, ywt: float | None = None) -> NDArray[np.float64]:
    """Vertices (8, 3) of a box or frustum in the vehicle frame.

    Footprint ``x0..x1`` (rear..front), half-width ``yw``, heights ``z0..z1``; the top may be
    smaller (``x0t, x1t, ywt``).
    """
    x0t = x0 if x0t is None else x0t
    x1t = x1 if x1t is None else x1t
    ywt = yw if ywt is None else ywt
    return np.array([[x1, yw, z0], [x1, -yw, z0], [x0, -yw, z0], [x0, yw, z0],
                     [x1t, ywt, z1], [x1t, -ywt, z1], [x0t, -ywt, z1], [x0t, ywt, z1]])  # fmt: skip


@dataclass(frozen=True)
class _Part:
    verts: NDArray[np.float64]  # (8, 3) vehicle frame
    colour: tuple[int, int, int]
    kind: str  # "body", "glass" (faces drawn as windows), "tyre", "chassis"


def _vehicle_parts(v: VehicleSpec) -> list[_Part]:
    """Parts of a vehicle model in drawing order (vehicle frame, m), inside its 3-D box."""
    L, W, H = v.length_m, v.width_m, v.height_m
    hl, hw = L / 2, W / 2
    col = v.colour_bgr
    dark = (25, 25, 28)
    parts: list[_Part] = []
    r = 0.33 if v.kind == "car" else 0.45
    axles = (hl - 0.85, -hl + 0.85) if v.kind != "truck" else (hl - 1.2, -hl + 1.4, -hl + 2.7)
    for xa in axles:
        for side in (1, -1):
            y0 = side * (hw - 0.02)
            tyre = _hexa(xa - r, xa + r, 0.13, 0.0, 2 * r) + [0, y0 - side * 0.13, 0]
            parts.append(_Part(tyre, dark, "tyre"))
    if v.kind == "car":
        zb, zt = 0.22, 0.56 * H
        parts.append(_Part(_hexa(-hl, hl, hw, zb, zt), col, "body"))
        cabin = _hexa(-0.33 * L, 0.2 * L, hw - 0.1, zt, H, x0t=-0.24 * L, x1t=0.04 * L, ywt=hw - 0.22)
        parts.append(_Part(cabin, col, "glass"))
    elif v.kind == "van":
        zb = 0.3
        parts.append(_Part(_hexa(-hl, hl - 0.9, hw, zb, H, x1t=hl - 1.4), col, "glass_front"))
        parts.append(_Part(_hexa(hl - 0.95, hl, hw, zb, 0.5 * H), col, "body"))
    else:  # truck
        parts.append(_Part(_hexa(-hl + 0.2, hl - 0.2, hw - 0.35, 0.45, 1.05), dark, "chassis"))
        parts.append(_Part(_hexa(hl - 2.1, hl, hw - 0.05, 0.55, 0.82 * H), (60, 70, 170), "glass_front"))
        parts.append(_Part(_hexa(-hl, hl - 2.3, hw, 1.0, H), col, "cargo"))
    return parts


def _part_arrays(parts: list[_Part]) -> tuple[list[_Part], NDArray, NDArray, NDArray]:
    """Vertices (P, 8, 3), outward face normals (P, 6, 3) and face centres (P, 6, 3), vehicle frame."""
    verts = np.stack([p.verts for p in parts])
    normals = np.zeros((len(parts), 6, 3))
    centres = np.zeros((len(parts), 6, 3))
    for i, p in enumerate(parts):
        c = p.verts.mean(axis=0)
        for f, face in enumerate(_FACES):
            q = p.verts[list(face)]
            nn = np.cross(q[1] - q[0], q[3] - q[0])
            fc = q.mean(axis=0)
            if np.dot(nn, fc - c) < 0:
                nn = -nn
            normals[i, f] = nn / np.linalg.norm(nn)
            centres[i, f] = fc
    return parts, verts, normals, centres


class SceneRenderer:
    """Draw the frames of a drive.

    Parameters
    ----------
    drive : Drive
    style : RenderStyle, optional, keyword-only

    Notes
    -----
    The scene dressing (trees, posts, hills) is laid out once from ``drive.scenario.seed``; a
    renderer holds no other state, so :meth:`render` gives the same image for the same frame.
    """

    def __init__(self, drive: Drive, *, style: RenderStyle | None = None) -> None:
        self.drive = drive
        self.style = style or RenderStyle()
        intr = drive.intrinsics
        self.W, self.H = intr.image_size
        self._haze = np.asarray(self.style.haze_bgr, float)
        self.horizon_row_px = intr.cy - intr.fy * math.tan(drive.pitch_rad)
        self._background = self._make_background()
        self._parts = [_part_arrays(_vehicle_parts(v)) for v in drive.vehicles]
        self._dressing = self._layout_dressing()

    # -- static layers -------------------------------------------------------------------------
    def _make_background(self) -> NDArray[np.uint8]:
        s = self.style
        v = np.arange(self.H, dtype=float)[:, None]
        hz = self.horizon_row_px
        sky_t = np.clip((hz - v) / max(hz, 1.0), 0, 1) ** 0.7
        sky = (1 - sky_t)[..., None] * np.asarray(s.sky_horizon_bgr, float) + sky_t[..., None] * np.asarray(
            s.sky_top_bgr, float)
        g_t = np.clip((v - hz) / max(self.H - hz, 1.0), 0, 1) ** 0.5
        grass = (1 - g_t)[..., None] * np.asarray(s.grass_far_bgr, float) + g_t[..., None] * np.asarray(
            s.grass_near_bgr, float)
        col = np.where((v < hz)[..., None], sky, grass)  # (H, 1, 3)
        img = np.repeat(col, self.W, axis=1)
        # a little fixed grain on the grass, so that optical flow has texture to hold on to
        rng = np.random.default_rng(7)
        grain = rng.normal(0.0, 6.0, size=(self.H, self.W, 1))
        img = img + np.where((v > hz + 2)[..., None], grain, 0.0)
        return np.clip(img, 0, 255).astype(np.uint8)

    def _layout_dressing(self) -> dict[str, NDArray[np.float64]]:
        d = self.drive
        road = d.scenario.road
        rng = np.random.default_rng([int(d.scenario.seed), 11])
        s_lo = float(d.host_s_m.min()) - 60.0
        s_hi = float(d.host_s_m.max()) + self.style.road_ahead_m + 50.0
        right, left = road.edges_m
        posts_s = np.arange(math.floor(s_lo / 50) * 50, s_hi, 50.0)
        posts = []
        for side_d in (right - 1.0, left + 1.0):
            posts.append(np.c_[posts_s, np.full_like(posts_s, side_d)])
        trees = []
        if self.style.tree_spacing_m > 0:
            for sign, edge in ((-1, right), (1, left)):
                n = int((s_hi - s_lo) / self.style.tree_spacing_m)
                ts = np.sort(rng.uniform(s_lo, s_hi, n))
                td = edge + sign * rng.uniform(7.0, 30.0, n)
                th = rng.uniform(5.0, 11.0, n)
                trees.append(np.c_[ts, td, th, rng.uniform(0.8, 1.2, n)])
        return {"posts": np.concatenate(posts), "trees": np.concatenate(trees) if trees else np.zeros((0, 4))}

    # -- geometry helpers ----------------------------------------------------------------------
    def _to_cam(self, k: int, world_xyz: NDArray) -> NDArray:
        T = self.drive.T_world_cam[k]
        return (world_xyz - T[:3, 3]) @ T[:3, :3]

    def _project(self, p_cam: NDArray) -> NDArray:
        intr = self.drive.intrinsics
        z = p_cam[..., 2]
        return np.stack([intr.fx * p_cam[..., 0] / z + intr.cx, intr.fy * p_cam[..., 1] / z + intr.cy], -1)

    def _poly(self, img: NDArray, p_cam: NDArray, colour: tuple[int, ...], *, aa: bool = True) -> bool:
        q = clip_polygon_near(p_cam)
        if len(q) < 3:
            return False
        uv = self._project(q)
        if not np.isfinite(uv).all():
            return False
        np.clip(uv, -1e5, 1e5, out=uv)
        pts = np.rint(uv * _ONE).astype(np.int32)
        cv2.fillPoly(img, [pts], colour, lineType=cv2.LINE_AA if aa else cv2.LINE_8, shift=_SHIFT)
        return True

    def _haze_at(self, z_m: float) -> float:
        return 1.0 - math.exp(-max(z_m, 0.0) / self.style.haze_distance_m)

    def _sun_cam(self, k: int) -> NDArray:
        sun_w = np.array([-0.35, 0.45, 0.82])
        sun_w /= np.linalg.norm(sun_w)
        return self.drive.T_world_cam[k, :3, :3].T @ sun_w

    # -- layers --------------------------------------------------------------------------------
    def _draw_hills(self, img: NDArray, k: int) -> None:
        T = self.drive.T_world_cam[k]
        fwd = T[:3, 2]
        yaw = math.atan2(fwd[1], fwd[0])
        intr = self.drive.intrinsics
        u = np.arange(0, self.W + 8, 8, dtype=float)
        az = yaw - np.arctan((u - intr.cx) / intr.fx)
        h = 9 + 6 * np.sin(3 * az + 0.4) + 4 * np.sin(7 * az + 1.3) + 2.5 * np.sin(17 * az + 2.0)
        top = self.horizon_row_px - np.clip(h, 1, None) * intr.fy / 768.0
        pts = np.c_[np.r_[u, u[::-1]], np.r_[top, np.full(u.size, self.horizon_row_px + 1)]]
        cv2.fillPoly(img, [np.round(pts * _ONE).astype(np.int32)], self.style.hills_bgr, cv2.LINE_8, _SHIFT)

    def _road_samples(self, k: int) -> NDArray:
        d = self.drive
        s0 = float(d.host_s_m[k]) + d.scenario.camera.forward_offset_m
        rel = np.concatenate([np.linspace(2.0, 40.0, 20, endpoint=False),
                              np.geomspace(40.0, self.style.road_ahead_m, 36)])  # fmt: skip
        return s0 + rel

    def _road_point_cam(self, k: int, s: NDArray, d_m: float | NDArray) -> NDArray:
        p = self.drive.scenario.road.point(s, d_m)
        w = np.concatenate([p, np.zeros(p.shape[:-1] + (1,))], axis=-1)
        return self._to_cam(k, w)

    def _draw_road(self, img: NDArray, k: int) -> None:
        st = self.style
        road = self.drive.scenario.road
        s = self._road_samples(k)
        right, left = road.edges_m
        w = 0.15
        lines = (right + 0.35, left - 0.35)
        offs = np.array([left + 0.8, right - 0.8, left, right,
                         lines[0] - w / 2, lines[0] + w / 2, lines[1] - w / 2, lines[1] + w / 2])  # fmt: skip
        P = self._road_point_cam(k, s[:, None], offs[None, :])  # (S, 8, 3)
        far = self._haze_at(0.5 * self.style.road_ahead_m)
        gravel = _shade((120, 135, 140), 1.0, 0.3 * far, self._haze)
        asphalt = _shade(st.road_bgr, 1.0, 0.3 * far, self._haze)
        marking = _shade(st.marking_bgr, 1.0, 0.2 * far, self._haze)

        def strip(a: int, b: int, colour: tuple[int, ...]) -> None:
            self._poly(img, np.concatenate([P[:, a], P[::-1, b]]), colour)

        strip(0, 1, gravel)
        strip(2, 3, asphalt)
        strip(4, 5, marking)
        strip(6, 7, marking)
        # dashed lane lines between the lanes, fixed to the road
        centres = sorted(road.lane_centres_m)
        period = st.dash_m + st.gap_m
        s_a, s_b = s[0], s[-1]
        starts = np.arange(math.floor(s_a / period) * period, s_b, period)
        seg = np.stack([np.maximum(starts, s_a), np.minimum(starts + st.dash_m, s_b)], axis=1)
        seg = seg[seg[:, 1] > seg[:, 0]]
        if seg.size == 0:
            return
        dd = np.array([0.5 * (centres[j] + centres[j + 1]) for j in range(len(centres) - 1)])
        dl = np.stack([dd - w / 2, dd + w / 2], axis=1).reshape(-1)  # (2 L,)
        Q = self._road_point_cam(k, seg[:, :, None], dl[None, None, :])  # (n, 2, 2L, 3)
        for i in range(Q.shape[0]):
            col = _shade(st.marking_bgr, 1.0, self._haze_at(float(Q[i, 0, 0, 2])), self._haze)
            for j in range(dd.size):
                a, b = Q[i, :, 2 * j], Q[i, :, 2 * j + 1]
                self._poly(img, np.array([a[0], a[1], b[1], b[0]]), col)

    def _dressing_items(self, k: int) -> list[tuple[float, str, NDArray]]:
        """(depth, kind, data) of posts and trees in front of the camera."""
        d = self.drive
        road = d.scenario.road
        s_cam = float(d.host_s_m[k])
        items: list[tuple[float, str, NDArray]] = []
        for kind, arr in (("post", self._dressing["posts"]), ("tree", self._dressing["trees"])):
            if arr.size == 0:
                continue
            sel = (arr[:, 0] > s_cam - 5) & (arr[:, 0] < s_cam + self.style.road_ahead_m)
            a = arr[sel]
            if a.size == 0:
                continue
            base = self._road_point_cam(k, a[:, 0], a[:, 1])
            for i in range(len(a)):
                if base[i, 2] > 1.0:
                    items.append((float(np.linalg.norm(base[i])), kind, np.r_[base[i], a[i, 2:]]))
        del road
        return items

    def _up_cam(self, k: int) -> NDArray:
        return self.drive.T_world_cam[k, :3, :3].T @ np.array([0.0, 0.0, 1.0])

    def _draw_post(self, img: NDArray, k: int, data: NDArray) -> None:
        base = data[:3]
        up = self._up_cam(k)
        right = np.array([1.0, 0.0, 0.0]) * 0.06
        hz = self._haze_at(base[2])
        quad = np.array([base - right, base + right, base + right + up * 1.0, base - right + up * 1.0])
        self._poly(img, quad, _shade((235, 235, 235), 1.0, hz, self._haze))
        band = np.array([base - right + up * 0.75, base + right + up * 0.75, base + right + up * 0.9,
                         base - right + up * 0.9])  # fmt: skip
        self._poly(img, band, _shade((20, 20, 20), 1.0, hz, self._haze))

    def _tree_polys(self, k: int, data: NDArray) -> list[tuple[NDArray, tuple[int, int, int]]]:
        base, height, girth = data[:3], float(data[3]), float(data[4])
        up = self._up_cam(k)
        right = np.array([1.0, 0.0, 0.0])
        trunk_w = 0.18 * girth
        trunk_h = 0.35 * height
        a, b = base - right * trunk_w, base + right * trunk_w
        trunk = np.array([a, b, b + up * trunk_h, a + up * trunk_h])
        ang = np.linspace(0, 2 * np.pi, 14, endpoint=False)
        rad = 0.28 * height * girth
        centre = base + up * (trunk_h + 0.3 * height)
        crown = centre + np.outer(np.cos(ang) * rad, right) + np.outer(np.sin(ang) * 0.42 * height, up)
        return [(trunk, (40, 60, 85)), (crown, (45, 105, 55))]

    def _draw_tree(self, img: NDArray, k: int, data: NDArray) -> None:
        hz = self._haze_at(data[2])
        for poly, col in self._tree_polys(k, data):
            self._poly(img, poly, _shade(col, 1.0, hz, self._haze))

    def _vehicle_depths(self, k: int) -> NDArray:
        return np.linalg.norm(self.drive.center_cam_m[k], axis=-1)

    def _draw_vehicle(self, img: NDArray, k: int, j: int) -> None:
        d = self.drive
        R = d.R_cam_vehicle[k, j]
        t = d.center_cam_m[k, j]
        if d.corners_cam_m[k, j, :, 2].max() < NEAR_PLANE_M:
            return
        spec = d.vehicles[j]
        hz = self._haze_at(float(t[2]))
        sun = self._sun_cam(k)
        # shadow on the road, slightly larger than the footprint
        foot = box_corners_local(spec.length_m + 0.3, spec.width_m + 0.25, 0.0)[:4]
        self._poly(img, foot @ R.T + t, _shade((45, 45, 48), 1.0, hz, self._haze))
        parts, verts, normals, centres = self._parts[j]
        vc = verts @ R.T + t  # (P, 8, 3)
        n = normals @ R.T  # (P, 6, 3)
        fc = centres @ R.T + t
        facing = np.einsum("pfi,pfi->pf", n, fc) < 0
        light = 0.55 + 0.45 * np.maximum(0.0, n @ sun)
        order = list(range(len(parts)))
        if spec.kind == "truck":  # chassis, cab and cargo box: the far one first
            body = order[-3:]
            body.sort(key=lambda p: -float(np.linalg.norm(vc[p].mean(axis=0))))
            order = order[:-3] + body
        for p in order:
            part = parts[p]
            for fi in np.flatnonzero(facing[p]):
                if fi == 0:  # bottom
                    continue
                poly = vc[p][list(_FACES[fi])]
                self._poly(img, poly, _shade(part.colour, float(light[p, fi]), hz, self._haze))
                self._face_details(img, part, _FACE_NAMES[fi], poly, spec, float(light[p, fi]), hz)

    def _face_details(self, img: NDArray, part: _Part, face: str, poly: NDArray, spec: VehicleSpec,
                      light: float, hz: float) -> None:
        """Windows, lights and plates on a visible face (polygon vertices in camera coordinates)."""
        glass = (75, 55, 45)

        def inset(fx0: float, fx1: float, fy0: float, fy1: float) -> NDArray:
            # bilinear patch of a quad face: fx along edge 0->1, fy along edge 0->3 (bottom to top)
            a, b, c, d = poly[0], poly[1], poly[2], poly[3]
            def at(x: float, y: float) -> NDArray:
                return (1 - x) * (1 - y) * a + x * (1 - y) * b + x * y * c + (1 - x) * y * d
            return np.array([at(fx0, fy0), at(fx1, fy0), at(fx1, fy1), at(fx0, fy1)])

        if part.kind == "glass" and face != "top":
            w = inset(0.1, 0.9, 0.12, 0.88) if face in ("front", "rear") else inset(0.08, 0.92, 0.12, 0.85)
            self._poly(img, w, _shade(glass, 0.6 + 0.6 * light, hz, self._haze))
        if part.kind in ("glass_front",) and face == "front":
            self._poly(img, inset(0.08, 0.92, 0.55, 0.92), _shade(glass, 0.6 + 0.6 * light, hz, self._haze))
        if part.kind == "glass_front" and face == "rear" and spec.kind == "van":
            self._poly(img, inset(0.1, 0.9, 0.6, 0.9), _shade(glass, 0.6 + 0.6 * light, hz, self._haze))
        if part.kind == "glass_front" and face in ("left", "right") and spec.kind == "van":
            self._poly(img, inset(0.55, 0.9, 0.6, 0.88), _shade(glass, 0.6 + 0.6 * light, hz, self._haze))
        if part.kind == "cargo" and face == "rear":
            self._poly(img, inset(0.495, 0.505, 0.02, 0.98), _shade((120, 120, 120), 1.0, hz, self._haze))
            self._poly(img, inset(0.03, 0.97, 0.0, 0.06), _shade((30, 30, 30), 1.0, hz, self._haze))
        if part.kind in ("body", "chassis") and face == "rear":
            red = (30, 30, 210)
            self._poly(img, inset(0.04, 0.2, 0.55, 0.85), _shade(red, 1.0, hz, self._haze))
            self._poly(img, inset(0.8, 0.96, 0.55, 0.85), _shade(red, 1.0, hz, self._haze))
            self._poly(img, inset(0.38, 0.62, 0.25, 0.5), _shade((225, 225, 225), 1.0, hz, self._haze))
            self._poly(img, inset(0.0, 1.0, 0.0, 0.15), _shade((35, 35, 38), 1.0, hz, self._haze))
        if part.kind == "body" and face == "front":
            lamp = (200, 245, 255)
            self._poly(img, inset(0.04, 0.22, 0.55, 0.85), _shade(lamp, 1.0, hz, self._haze))
            self._poly(img, inset(0.78, 0.96, 0.55, 0.85), _shade(lamp, 1.0, hz, self._haze))
            self._poly(img, inset(0.3, 0.7, 0.2, 0.5), _shade((40, 40, 40), 1.0, hz, self._haze))

    # -- the frame -----------------------------------------------------------------------------
    def render(self, k: int) -> NDArray[np.uint8]:
        """The image of frame ``k`` (BGR, uint8, shape ``(height_px, width_px, 3)``)."""
        if not 0 <= int(k) < self.drive.n_frames:
            from frontal3d.errors import InputDataError

            raise InputDataError(f"frame {k!r} out of range [0, {self.drive.n_frames})")
        k = int(k)
        img = self._background.copy()
        self._draw_hills(img, k)
        self._draw_road(img, k)
        items: list[tuple[float, str, object]] = list(self._dressing_items(k))  # type: ignore[arg-type]
        depth = self._vehicle_depths(k)
        for j in range(len(self.drive.vehicles)):
            items.append((float(depth[j]), "vehicle", j))
        items.sort(key=lambda it: -it[0])
        for _, kind, data in items:
            if kind == "post":
                self._draw_post(img, k, data)  # type: ignore[arg-type]
            elif kind == "tree":
                self._draw_tree(img, k, data)  # type: ignore[arg-type]
            else:
                self._draw_vehicle(img, k, int(data))  # type: ignore[arg-type]
        return img

    def label_image(self, k: int) -> NDArray[np.int16]:
        """Vehicle silhouettes of frame ``k``: ``j + 1`` where vehicle ``j`` is seen, 0 elsewhere.

        The silhouette of a vehicle is its projected 3-D box (cut at the near plane); trees hide what
        is behind them; the order is :meth:`render`'s.
        """
        k = int(k)
        lab = np.zeros((self.H, self.W), np.int16)
        items: list[tuple[float, str, object]] = [it for it in self._dressing_items(k) if it[1] == "tree"]  # type: ignore[misc]
        depth = self._vehicle_depths(k)
        for j in range(len(self.drive.vehicles)):
            items.append((float(depth[j]), "vehicle", j))
        items.sort(key=lambda it: -it[0])
        for _, kind, data in items:
            if kind == "tree":
                for poly, _ in self._tree_polys(k, data):  # type: ignore[arg-type]
                    self._poly(lab, poly, (0,), aa=False)
            else:
                hull = self._silhouette(k, int(data))  # type: ignore[arg-type]
                if hull is not None:
                    cv2.fillConvexPoly(lab, hull, (int(data) + 1,), cv2.LINE_8, _SHIFT)  # type: ignore[call-overload]
        return lab

    def _silhouette(self, k: int, j: int) -> NDArray[np.int32] | None:
        c = self.drive.corners_cam_m[k, j]
        pts = []
        for face in _FACES:
            q = clip_polygon_near(c[list(face)])
            if len(q):
                pts.append(q)
        if not pts:
            return None
        uv = self._project(np.concatenate(pts))
        uv = np.clip(uv, -1e5, 1e5)
        hull = cv2.convexHull(np.round(uv * _ONE).astype(np.int32))
        return hull


@dataclass(frozen=True, eq=False)
class Visibility:
    """How much of each vehicle a camera sees, per frame.

    Attributes
    ----------
    visible_fraction : numpy.ndarray, shape (F, V)
        Unhidden fraction of the vehicle's silhouette inside the image (0 when none of it is in
        the image).
    visible_box_xyxy_px : numpy.ndarray, shape (F, V, 4)
        Bounding box of the unhidden silhouette pixels (``x2``, ``y2`` inclusive pixel centres;
        NaN when nothing is seen).
    silhouette_px : numpy.ndarray, shape (F, V)
        Pixels of the silhouette inside the image, hidden or not.
    """

    visible_fraction: NDArray[np.float64]
    visible_box_xyxy_px: NDArray[np.float64]
    silhouette_px: NDArray[np.int64]


def visibility(drive: Drive, *, renderer: SceneRenderer | None = None) -> Visibility:
    """Occlusion ground truth of every frame of ``drive`` (see :class:`Visibility`).

    Parameters
    ----------
    drive : Drive
    renderer : SceneRenderer, optional, keyword-only
        Its scene dressing (trees) occludes too; default a renderer with the default style.

    Returns
    -------
    Visibility
    """
    r = renderer or SceneRenderer(drive)
    F, V = drive.n_frames, len(drive.vehicles)
    frac = np.zeros((F, V))
    box = np.full((F, V, 4), np.nan)
    area = np.zeros((F, V), np.int64)
    scratch = np.zeros((r.H, r.W), np.uint8)
    for k in range(F):
        lab = r.label_image(k)
        for j in range(V):
            hull = r._silhouette(k, j)
            if hull is None:
                continue
            x, y, w, h = cv2.boundingRect(hull // _ONE)
            x0, y0 = max(x - 1, 0), max(y - 1, 0)
            x1, y1 = min(x + w + 2, r.W), min(y + h + 2, r.H)
            if x1 <= x0 or y1 <= y0:
                continue
            roi = scratch[y0:y1, x0:x1]
            roi[:] = 0
            shifted = hull - np.array([[x0 * _ONE, y0 * _ONE]], np.int32)
            cv2.fillConvexPoly(roi, shifted, (1,), cv2.LINE_8, _SHIFT)  # type: ignore[call-overload]
            total = int(np.count_nonzero(roi))
            area[k, j] = total
            if total == 0:
                continue
            mine = lab[y0:y1, x0:x1] == j + 1
            seen = int(np.count_nonzero(mine))
            frac[k, j] = seen / total
            if seen:
                ys, xs = np.nonzero(mine)
                box[k, j] = [x0 + xs.min(), y0 + ys.min(), x0 + xs.max(), y0 + ys.max()]
    return Visibility(frac, box, area)
