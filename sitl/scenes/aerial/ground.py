"""The ground of the aerial world: a seeded layout and its texture, with a mip pyramid for the renderer.

The world is a square of ``size_m`` metres centred on the origin (East, North), drawn at ``res_m``
metres per texture pixel: grass with patches, a paved plaza in the middle (where people gather),
footpaths radiating from it, a ring path, two roads with sidewalks and markings, a parking lot,
small paved squares, and trees (canopies seen from above) with their shadows cast away from the
sun. The sun (azimuth, elevation) is part of the layout: the people's shadows use it too.

Texture pixel ``(i, j)`` (OpenCV: pixel centres on integers) is the ground point
``east = x0 + i * res``, ``north = y0 - j * res`` (North up); level ``L`` of the pyramid
(``cv2.pyrDown`` ``L`` times) has ``res * 2**L`` with the same ``x0, y0``
(:meth:`GroundTexture.texture_to_ground`).

Trees stay out of the activity area around the plaza (``activity_radius_m``): people are drawn
over the ground and are never hidden by a canopy, so nobody walks under one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from uav_tracker.errors import ConfigError

PYRAMID_LEVELS = 5
SHADOW_FACTOR = 0.55
"""Brightness of the ground in a shadow (sunlit = 1)."""
AA = cv2.LINE_AA


@dataclass(frozen=True, kw_only=True)
class GroundConfig:
    """Size and resolution of the ground texture; the activity area kept free of trees."""

    size_m: float = 240.0
    res_m: float = 0.08
    activity_radius_m: float = 36.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.size_m) and 60.0 <= self.size_m <= 1000.0):
            raise ConfigError(f"ground size_m={self.size_m} must be in [60, 1000] m")
        if not (math.isfinite(self.res_m) and 0.02 <= self.res_m <= 0.5):
            raise ConfigError(f"ground res_m={self.res_m} must be in [0.02, 0.5] m per pixel")
        if self.size_m / self.res_m > 8192:
            raise ConfigError(
                f"ground texture {self.size_m:g} m at {self.res_m:g} m/px is over 8192 px wide: raise res_m"
            )
        if not (math.isfinite(self.activity_radius_m) and 5.0 <= self.activity_radius_m <= self.size_m / 2):
            raise ConfigError(f"ground activity_radius_m={self.activity_radius_m} must be in [5, size_m / 2]")

    @property
    def pixels(self) -> int:
        return round(self.size_m / self.res_m)


@dataclass(frozen=True, slots=True)
class Sun:
    """Where the sun is: azimuth clockwise from North, elevation above the horizon (degrees)."""

    azimuth_deg: float
    elevation_deg: float

    @property
    def shadow_m_per_m(self) -> np.ndarray:
        """Ground offset ``(east, north)`` of the shadow of a point 1 m up (away from the sun)."""
        a = math.radians(self.azimuth_deg)
        k = 1.0 / math.tan(math.radians(self.elevation_deg))
        return np.array([-math.sin(a) * k, -math.cos(a) * k])


@dataclass(frozen=True, slots=True)
class Tree:
    east_m: float
    north_m: float
    radius_m: float
    height_m: float


@dataclass(frozen=True, slots=True)
class Layout:
    """What is where on the ground (metres)."""

    plaza_radius_m: float
    paths: tuple[np.ndarray, ...]
    """Footpath centre lines ``(N, 2)`` (east, north), from the plaza outwards, plus the ring path."""
    path_width_m: float
    roads: tuple[np.ndarray, ...]
    road_width_m: float
    squares: tuple[tuple[float, float, float, float], ...]
    """Small paved squares ``(east, north, half side, angle deg)``."""
    parking: tuple[float, float, float, float, float]
    """``(east, north, width, depth, angle deg)`` of the parking lot."""
    trees: tuple[Tree, ...]
    sun: Sun


def _bezier(p0: np.ndarray, p1: np.ndarray, p2: np.ndarray, n: int = 40) -> np.ndarray:
    t = np.linspace(0.0, 1.0, n)[:, None]
    return (1 - t) ** 2 * p0 + 2 * (1 - t) * t * p1 + t**2 * p2


def make_layout(rng: np.random.Generator, cfg: GroundConfig) -> Layout:
    """A seeded layout: plaza, paths, roads, squares, parking, trees, sun."""
    half = cfg.size_m / 2.0
    plaza_r = float(rng.uniform(14.0, 19.0))
    # footpaths radiating from the plaza, bent, out past the world's edge
    n_paths = int(rng.integers(4, 7))
    base = rng.uniform(0, 2 * math.pi)
    angles = base + np.arange(n_paths) * 2 * math.pi / n_paths + rng.uniform(-0.35, 0.35, n_paths)
    paths = []
    for a in angles:
        d = np.array([math.sin(a), math.cos(a)])
        n = np.array([d[1], -d[0]])
        p0 = d * plaza_r * 0.8
        p2 = d * half * 1.1 + n * rng.uniform(-0.25, 0.25) * half
        p1 = d * half * 0.5 + n * rng.uniform(-0.2, 0.2) * half
        paths.append(_bezier(p0, p1, p2))
    ring_r = plaza_r + float(rng.uniform(7.0, 11.0))
    t = np.linspace(0, 2 * math.pi, 97)
    paths.append(np.stack([ring_r * np.sin(t), ring_r * np.cos(t)], axis=1))
    # two roads beyond the activity area, one roughly East-West, one roughly North-South
    roads = []
    r_off = cfg.activity_radius_m + 12.0
    for along_north in (False, True):
        off = float(rng.uniform(r_off, max(r_off + 1.0, half * 0.75))) * float(rng.choice([-1.0, 1.0]))
        tilt = float(rng.uniform(-0.25, 0.25))
        s = np.linspace(-half * 1.2, half * 1.2, 3)
        if along_north:
            roads.append(np.stack([off + s * tilt, s], axis=1))
        else:
            roads.append(np.stack([s, off + s * tilt], axis=1))
    squares = []
    for _ in range(int(rng.integers(2, 4))):
        p = paths[int(rng.integers(n_paths))]
        k = int(rng.integers(len(p) // 3, len(p) - 5))
        squares.append((float(p[k, 0]), float(p[k, 1]), float(rng.uniform(4.0, 7.0)), float(rng.uniform(0, 90))))
    road = roads[int(rng.integers(2))]
    d = road[-1] - road[0]
    d = d / np.linalg.norm(d)
    n = np.array([d[1], -d[0]])
    if float(n @ road[1]) < 0:  # the lot lies on the far side of the road from the plaza
        n = -n
    c = road[1] + d * rng.uniform(-0.3, 0.3) * half + n * 14.0
    parking = (float(c[0]), float(c[1]), float(rng.uniform(28.0, 40.0)), 20.0, math.degrees(math.atan2(d[0], d[1])))
    sun = Sun(azimuth_deg=float(rng.uniform(0.0, 360.0)), elevation_deg=float(rng.uniform(35.0, 62.0)))
    trees = _place_trees(rng, cfg, paths, roads, parking, plaza_r)
    return Layout(
        plaza_radius_m=plaza_r,
        paths=tuple(paths),
        path_width_m=float(rng.uniform(2.2, 3.0)),
        roads=tuple(roads),
        road_width_m=7.0,
        squares=tuple(squares),
        parking=parking,
        trees=tuple(trees),
        sun=sun,
    )


def _segment_distance(pts: np.ndarray, line: np.ndarray) -> np.ndarray:
    """Distance of each point ``(N, 2)`` to the polyline ``line``."""
    a, b = line[:-1], line[1:]
    ab = b - a
    ap = pts[:, None, :] - a[None]
    t = np.clip((ap * ab[None]).sum(-1) / np.maximum((ab * ab).sum(-1), 1e-9)[None], 0, 1)
    proj = a[None] + t[..., None] * ab[None]
    return np.linalg.norm(pts[:, None, :] - proj, axis=-1).min(axis=1)


def _place_trees(
    rng: np.random.Generator,
    cfg: GroundConfig,
    paths: list[np.ndarray],
    roads: list[np.ndarray],
    parking: tuple[float, float, float, float, float],
    plaza_r: float,
) -> list[Tree]:
    """Groves and scattered trees, off the roads, paths, parking and the activity area."""
    half = cfg.size_m / 2.0
    n_target = int(cfg.size_m * cfg.size_m / 380.0)
    centres = rng.uniform(-half, half, (max(3, n_target // 12), 2))
    cand = [rng.uniform(-half, half, (n_target, 2))]
    for c in centres:  # groves: dense clusters
        cand.append(c + rng.normal(0, 9.0, (14, 2)))
    pts = np.concatenate(cand)
    pts = pts[(np.abs(pts) < half).all(axis=1)]
    keep = np.hypot(pts[:, 0], pts[:, 1]) > max(cfg.activity_radius_m + 4.0, plaza_r + 10.0)
    for line in paths:
        keep &= _segment_distance(pts, line) > 3.5
    for line in roads:
        keep &= _segment_distance(pts, line) > 7.0
    pe, pn, pw, pd, _ = parking
    keep &= np.hypot(pts[:, 0] - pe, pts[:, 1] - pn) > max(pw, pd) * 0.75
    pts = pts[keep]
    out: list[Tree] = []
    for p in pts:
        r = float(rng.uniform(1.8, 4.2))
        if out and min(math.hypot(p[0] - t.east_m, p[1] - t.north_m) - t.radius_m for t in out[-40:]) < r * 0.4:
            continue
        out.append(Tree(float(p[0]), float(p[1]), r, float(rng.uniform(2.2, 3.2)) * r))
    return out


class GroundTexture:
    """The ground drawn from a layout: a BGR image pyramid and the texture <-> ground mapping."""

    def __init__(self, layout: Layout, cfg: GroundConfig, rng: np.random.Generator) -> None:
        self.layout = layout
        self.config = cfg
        self.res_m = cfg.res_m
        n = cfg.pixels
        self.x0 = -cfg.size_m / 2.0 + cfg.res_m / 2.0
        self.y0 = cfg.size_m / 2.0 - cfg.res_m / 2.0
        base = _draw(layout, cfg, rng, n, self)
        base.flags.writeable = False
        levels = [base]
        while len(levels) < PYRAMID_LEVELS and min(levels[-1].shape[:2]) > 64:
            lv = cv2.pyrDown(levels[-1])
            lv.flags.writeable = False
            levels.append(lv)
        self.levels: tuple[np.ndarray, ...] = tuple(levels)

    @property
    def image(self) -> np.ndarray:
        """The full-resolution texture (read-only BGR)."""
        return self.levels[0]

    def texture_to_ground(self, level: int = 0) -> np.ndarray:
        """``G`` (3x3): texture pixel ``(i, j, 1)`` of ``level`` -> ground ``(east, north, 1)`` metres."""
        s = self.res_m * (1 << level)
        return np.array([[s, 0.0, self.x0], [0.0, -s, self.y0], [0.0, 0.0, 1.0]])

    def to_pixels(self, pts_m: np.ndarray, level: int = 0) -> np.ndarray:
        """Ground points ``(N, 2)`` metres -> texture pixel coordinates (OpenCV convention) of ``level``."""
        s = self.res_m * (1 << level)
        p = np.asarray(pts_m, float)
        return np.stack([(p[..., 0] - self.x0) / s, (self.y0 - p[..., 1]) / s], axis=-1)


# --- drawing -----------------------------------------------------------------------------------

SHIFT = 2
ONE = 1 << SHIFT


def _fx(pts: np.ndarray) -> np.ndarray:
    return np.round(np.asarray(pts) * ONE).astype(np.int32)


def _pt(p: np.ndarray) -> tuple[int, int]:
    """One fixed-point point as OpenCV wants it (Python ints)."""
    q = np.round(np.asarray(p, float) * ONE).astype(np.int64)
    return int(q[0]), int(q[1])


def _noise(rng: np.random.Generator, n: int, cells: int) -> np.ndarray:
    """Smooth value noise ``(n, n)`` float32, about unit variance, features ``n / cells`` px wide."""
    g = rng.standard_normal((cells + 1, cells + 1)).astype(np.float32)
    return cv2.resize(g, (n, n), interpolation=cv2.INTER_CUBIC)


def _add_grain(img: np.ndarray, rng: np.random.Generator, sigma: float, tile_px: int = 512) -> None:
    """Add per-pixel grain in place: one tile repeated (cheap, invisible at these scales), block by block."""
    tile = np.round(rng.normal(0.0, sigma, (tile_px, tile_px, 1))).astype(np.int16)
    h, w = img.shape[:2]
    for j in range(0, h, tile_px):
        for i in range(0, w, tile_px):
            block = img[j : j + tile_px, i : i + tile_px]
            bh, bw = block.shape[:2]
            block[...] = np.clip(block.astype(np.int16) + tile[:bh, :bw], 0, 255).astype(np.uint8)


def _lerp_colour(t: np.ndarray, a: tuple[float, float, float], b: tuple[float, float, float]) -> np.ndarray:
    """Per-pixel colour ``a + t (b - a)``, ``t`` in [0, 1] ``(h, w)``, as float32 ``(h, w, 3)``."""
    aa = np.asarray(a, np.float32)
    return aa + t[..., None] * (np.asarray(b, np.float32) - aa)


def _draw(layout: Layout, cfg: GroundConfig, rng: np.random.Generator, n: int, tex: GroundTexture) -> np.ndarray:
    px = 1.0 / cfg.res_m
    # grass: colour field at a quarter of the resolution (it is smooth), grain at full resolution later
    q = max(n // 4, 16)
    t = np.clip(0.5 + 0.22 * _noise(rng, q, 7) + 0.12 * _noise(rng, q, 31), 0.0, 1.0)
    grass_q = _lerp_colour(t, (48.0, 112.0, 70.0), (78.0, 140.0, 128.0))
    light = 1.0 + 0.06 * _noise(rng, q, 60)[..., None]
    img = cv2.resize(np.clip(grass_q * light, 0, 255).astype(np.uint8), (n, n), interpolation=cv2.INTER_LINEAR)

    def p_px(pt_m: np.ndarray) -> tuple[int, int]:
        return _pt(tex.to_pixels(np.asarray(pt_m, float)))

    def poly_px(pts_m: np.ndarray) -> np.ndarray:
        return _fx(tex.to_pixels(pts_m))

    def seg(a: np.ndarray, b: np.ndarray, colour: tuple[float, float, float], width_m: float) -> None:
        cv2.line(img, p_px(a), p_px(b), colour, max(1, int(width_m * px)), AA, SHIFT)

    # roads with sidewalks, edge lines and a dashed centre line
    for road in layout.roads:
        p = poly_px(road)
        cv2.polylines(img, [p], False, (150, 152, 155), int((layout.road_width_m + 4.0) * px), AA, SHIFT)
        cv2.polylines(img, [p], False, (66, 68, 72), int(layout.road_width_m * px), AA, SHIFT)
        d = road[-1] - road[0]
        length = float(np.linalg.norm(d))
        d = d / length
        nrm = np.array([d[1], -d[0]])
        for side in (-1.0, 1.0):
            edge = road + nrm * side * (layout.road_width_m / 2.0 - 0.35)
            cv2.polylines(img, [poly_px(edge)], False, (215, 220, 220), max(1, int(0.15 * px)), AA, SHIFT)
        for s in np.arange(0.0, length, 9.0):
            a = road[0] + d * s
            seg(a, a + d * 3.0, (225, 230, 230), 0.15)
    # parking lot: asphalt and stall lines
    pe, pn, pw, pd, pa = layout.parking
    centre = np.array([pe, pn])
    a = math.radians(pa)
    u = np.array([math.sin(a), math.cos(a)])  # along the road
    v = np.array([u[1], -u[0]])
    corners = np.stack([centre + su * u * pw / 2 + sv * v * pd / 2 for su, sv in ((-1, -1), (1, -1), (1, 1), (-1, 1))])
    cv2.fillConvexPoly(img, poly_px(corners), (80, 82, 86), AA, SHIFT)
    for s in np.arange(-pw / 2 + 2.5, pw / 2 - 1.0, 2.6):
        for side in (-1.0, 1.0):
            p0 = centre + u * s + v * side * (pd / 2 - 0.5)
            seg(p0, p0 - v * side * 5.0, (210, 214, 214), 0.12)
    # footpaths (gravel) and the ring path
    for path in layout.paths:
        cv2.polylines(img, [poly_px(path)], False, (140, 165, 182), int(layout.path_width_m * px), AA, SHIFT)
    # small paved squares on the paths
    for se, sn, sh_m, sa in layout.squares:
        b = math.radians(sa)
        u2 = np.array([math.sin(b), math.cos(b)]) * sh_m
        v2 = np.array([u2[1], -u2[0]])
        c2 = np.array([se, sn])
        sq = np.stack([c2 - u2 - v2, c2 + u2 - v2, c2 + u2 + v2, c2 - u2 + v2])
        cv2.fillConvexPoly(img, poly_px(sq), (160, 168, 176), AA, SHIFT)
    # the plaza: a darker border, paving tiles (1 m), a fountain basin in the middle
    origin = np.zeros(2)
    c = tex.to_pixels(origin)
    r_px = layout.plaza_radius_m * px
    cv2.circle(img, p_px(origin), int(r_px * ONE), (150, 158, 165), -1, AA, SHIFT)
    cv2.circle(img, p_px(origin), int((r_px - 0.6 * px) * ONE), (172, 180, 188), -1, AA, SHIFT)
    i0, i1 = max(int(c[0] - r_px), 0), min(int(c[0] + r_px) + 1, n)
    j0, j1 = max(int(c[1] - r_px), 0), min(int(c[1] + r_px) + 1, n)
    jj, ii = np.mgrid[j0:j1, i0:i1]
    inside = np.hypot(ii - c[0], jj - c[1]) < r_px - 0.7 * px
    tile = px
    joint = inside & (((ii % tile) < max(1.0, 0.05 * px)) | ((jj % tile) < max(1.0, 0.05 * px)))
    checker = inside & ~joint & (((ii // tile).astype(int) + (jj // tile).astype(int)) % 2 == 0)
    sub = img[j0:j1, i0:i1]
    sub[joint] = (sub[joint] * 0.82).astype(np.uint8)
    sub[checker] = np.clip(sub[checker].astype(np.int16) - 8, 0, 255).astype(np.uint8)
    cv2.circle(img, p_px(origin), int(3.2 * px * ONE), (120, 125, 130), -1, AA, SHIFT)
    cv2.circle(img, p_px(origin), int(2.7 * px * ONE), (150, 120, 80), -1, AA, SHIFT)  # water
    _add_grain(img, rng, 5.0)
    # tree shadows (darken the ground, soft edges), then the canopies
    shadow = np.zeros((n, n), np.uint8)
    sh = layout.sun.shadow_m_per_m
    for tr in layout.trees:
        base = np.array([tr.east_m, tr.north_m])
        top = base + sh * (tr.height_m - tr.radius_m * 0.8)
        cv2.line(shadow, p_px(base), p_px(top), 255, max(1, int(0.35 * px)), AA, SHIFT)
        cv2.circle(shadow, p_px(top), int(tr.radius_m * px * ONE), 255, -1, AA, SHIFT)
    shadow = cv2.GaussianBlur(shadow, (0, 0), max(0.4 * px, 1.0))
    keep = cv2.convertScaleAbs(shadow, alpha=-(1.0 - SHADOW_FACTOR), beta=255.0)  # 255 lit .. 140 shaded
    img = cv2.multiply(img, cv2.merge([keep, keep, keep]), scale=1.0 / 255.0)
    sun_dir = -sh / max(float(np.linalg.norm(sh)), 1e-9)
    for tr in layout.trees:
        centre = np.array([tr.east_m, tr.north_m])
        g = float(rng.uniform(0.8, 1.15))
        base_col = np.array([38.0, 92.0, 52.0]) * g
        cv2.circle(img, p_px(centre), int(tr.radius_m * px * ONE), _bgr(base_col * 0.8), -1, AA, SHIFT)
        for _ in range(int(rng.integers(5, 9))):
            off = rng.normal(0, 0.3, 2) * tr.radius_m
            rr = tr.radius_m * float(rng.uniform(0.3, 0.55))
            lit = 1.0 + 0.25 * float(np.dot(off / max(tr.radius_m, 1e-6), sun_dir))
            cv2.circle(
                img,
                p_px(centre + off),
                int(rr * px * ONE),
                _bgr(base_col * float(rng.uniform(0.85, 1.2)) * lit),
                -1,
                AA,
                SHIFT,
            )
        cv2.circle(
            img,
            p_px(centre + sun_dir * tr.radius_m * 0.35),
            int(tr.radius_m * 0.35 * px * ONE),
            _bgr(base_col * 1.35),
            -1,
            AA,
            SHIFT,
        )
    return np.ascontiguousarray(img)


def _bgr(col: np.ndarray) -> tuple[float, float, float]:
    c = np.clip(col, 0, 255)
    return float(c[0]), float(c[1]), float(c[2])


__all__ = ["PYRAMID_LEVELS", "SHADOW_FACTOR", "GroundConfig", "GroundTexture", "Layout", "Sun", "Tree", "make_layout"]
