"""Drawing one view of the aerial world: the ground by one homography, then people and their shadows.

Per frame, for a :class:`~sitl.scenes.aerial.projection.Projector` (intrinsics + camera pose):

1. **Ground.** The ground plane's homography ``H`` (ground metres -> image) composed with the
   texture's ``G`` (texture pixels -> metres) maps the texture into the view; ``cv2.warpPerspective``
   draws it. Far rows of an oblique view sample the texture sparsely, so the view is cut into
   horizontal bands, each warped from the pyramid level that matches its ground sampling distance
   (bands of the same level are merged: a view straight down is one warp). Rows at or above the
   horizon (only reachable outside the scene's pitch range) are sky.
2. **Shadows.** Each person's shadow is the ground polygon of their outline cast away from the sun
   (:class:`~sitl.scenes.aerial.ground.Sun`); the shadows darken the ground (a mask, not a colour).
3. **People**, far to near: legs and torso as the convex hulls of projected elliptic rings (feet,
   hips, shoulders, neck), the head as a disc, in the person's colours. They are proper 3-D
   projections, so they shrink with altitude and lean and stretch with the pitch.
4. Sensor noise (optional).

Each person's box is the bounding box of exactly what is drawn for them (the rings' projections and
the head's disc, plus the half pixel that OpenCV's anti-aliased edge adds, :data:`AA_EDGE_PX`), in
the view's continuous pixel coordinates, unclipped; people whose box does not touch the view are
left out.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from sitl.scenes.aerial.ground import SHADOW_FACTOR, GroundTexture, Sun
from sitl.scenes.aerial.people import BODY_DEPTH_M, SHOULDER_M, Crowd, PeopleFrame
from sitl.scenes.aerial.projection import CV_OFFSET_PX, MIN_DEPTH_M, Intrinsics, Projector
from uav_tracker.geometry.boxes import Box, Target

BAND_ROWS = 24
"""Height of the bands whose pyramid level is chosen on its own."""
HORIZON_ROWS_MARGIN = 0.02
"""Rays within about a degree of the horizon are haze, not ground (their ground point is too far)."""
SKY_BGR = (235, 206, 170)
HAZE_BGR = (200, 195, 185)
SHIFT = 3
ONE = 1 << SHIFT
RING_POINTS = 8
# rings (height as a fraction of the person's height, half-width, half-depth in metres)
_RINGS = np.array(
    [
        [0.02, 0.13, 0.09],  # feet
        [0.50, 0.17, 0.11],  # hips
        [0.80, SHOULDER_M / 2, BODY_DEPTH_M / 2],  # shoulders
        [0.86, 0.09, 0.08],  # neck
    ]
)
HEAD_RADIUS_M = 0.115
AA_EDGE_PX = 0.5
"""OpenCV's anti-aliased fills reach half a pixel past the outline: the boxes include that edge."""
_LEGS, _TORSO = slice(0, 2), slice(1, 4)  # rings of the legs (feet, hips) and the torso


@dataclass(frozen=True, slots=True)
class ProjectedPeople:
    """The people of one view, far to near: crowd indices, ids, image outlines and boxes."""

    order: np.ndarray
    """Crowd indices, far to near."""
    ids: np.ndarray
    rings_px: np.ndarray
    """``(N, 4, RING_POINTS, 2)`` continuous pixels."""
    head_px: np.ndarray
    """``(N, 2)`` head centre."""
    head_r_px: np.ndarray
    shadow_px: np.ndarray
    """``(N, P, 2)`` the shadow's ground outline, projected."""
    boxes: np.ndarray
    """``(N, 4)`` left, top, right, bottom."""

    def targets(self, size: tuple[int, int]) -> tuple[Target, ...]:
        """The people whose box overlaps the view ``(width, height)``, as targets (unclipped boxes)."""
        w, h = size
        out = []
        for pid, (x0, y0, x1, y1) in zip(self.ids, self.boxes, strict=True):
            if x1 > 0 and y1 > 0 and x0 < w and y0 < h:
                out.append(Target(int(pid), Box(float(x0), float(y0), float(x1 - x0), float(y1 - y0))))
        return tuple(sorted(out, key=lambda t: t.id))


def person_points(crowd: Crowd, people: PeopleFrame, sun: Sun) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """World points of everyone in ``people``: rings ``(N, 4, R, 3)``, heads ``(N, 3)``, shadows ``(N, P, 3)``."""
    idx = people.index
    n = len(idx)
    height = crowd.height_m[idx]
    build = crowd.build[idx]
    h = people.heading_rad
    fwd = np.stack([np.sin(h), np.cos(h)], axis=1)
    right = np.stack([np.cos(h), -np.sin(h)], axis=1)
    a = np.linspace(0.0, 2 * math.pi, RING_POINTS, endpoint=False)
    ca, sa = np.cos(a), np.sin(a)
    z = _RINGS[:, 0][None, :] * height[:, None]  # (N, 4)
    half_w = _RINGS[:, 1][None, :] * build[:, None]
    half_d = _RINGS[:, 2][None, :] * build[:, None]
    # (N, 4, R, 2): centre + right * w cos + fwd * d sin
    off = (
        right[:, None, None, :] * (half_w[..., None] * ca)[..., None]
        + fwd[:, None, None, :] * (half_d[..., None] * sa)[..., None]
    )
    xy = people.xy_m[:, None, None, :] + off
    rings = np.concatenate([xy, np.broadcast_to(z[..., None, None], (n, 4, RING_POINTS, 1))], axis=-1)
    head_r = HEAD_RADIUS_M * height / 1.72
    head = np.concatenate([people.xy_m, (height - head_r)[:, None]], axis=1)
    # shadow: the feet ring on the ground, the shoulders and the head cast along the sun's offset
    sh = sun.shadow_m_per_m
    cast = rings[:, 2].copy()
    cast[..., :2] += cast[..., 2:3] * sh
    head_ring = head[:, None, :2] + np.stack([ca, sa], axis=1)[None] * head_r[:, None, None]
    head_cast = head_ring + (head[:, 2:3] * sh)[:, None, :]
    shadow2 = np.concatenate([rings[:, 0, :, :2], cast[..., :2], head_cast], axis=1)
    shadow = np.concatenate([shadow2, np.zeros((*shadow2.shape[:2], 1))], axis=-1)
    return rings, head, shadow


def project_people(proj: Projector, crowd: Crowd, people: PeopleFrame, sun: Sun) -> ProjectedPeople:
    """Project everyone in ``people`` into ``proj``'s view; people at or behind the camera are left out."""
    w, h = proj.intrinsics.size
    if len(people.index) == 0:
        return _empty()
    rings, head, shadow = person_points(crowd, people, sun)
    rings_px, rings_z = proj.project(rings)
    head_px, head_z = proj.project(head)
    shadow_px, shadow_z = proj.project(shadow)
    ok = np.flatnonzero(
        (rings_z > MIN_DEPTH_M).all(axis=(1, 2)) & (head_z > MIN_DEPTH_M) & (shadow_z > MIN_DEPTH_M).all(axis=1)
    )
    head_r_px = proj.intrinsics.fx * (HEAD_RADIUS_M * crowd.height_m[people.index] / 1.72) / np.maximum(head_z, 1e-6)
    rp, hp, hr, sp = rings_px[ok], head_px[ok], head_r_px[ok], shadow_px[ok]
    lo = np.minimum(rp.min(axis=(1, 2)), hp - hr[:, None]) - AA_EDGE_PX
    hi = np.maximum(rp.max(axis=(1, 2)), hp + hr[:, None]) + AA_EDGE_PX
    boxes = np.concatenate([lo, hi], axis=1)
    # drawn when the person or the shadow can touch the view
    s_lo, s_hi = sp.min(axis=1), sp.max(axis=1)
    near = (np.maximum(hi, s_hi) > -2).all(axis=1) & (np.minimum(lo, s_lo) < np.array([w + 2, h + 2])).all(axis=1)
    keep = ok[near]
    boxes = boxes[near]
    if len(keep) == 0:
        return _empty()
    far_first = np.argsort(-head_z[keep], kind="stable")
    keep, boxes = keep[far_first], boxes[far_first]
    return ProjectedPeople(
        order=people.index[keep],
        ids=people.ids[keep],
        rings_px=rings_px[keep],
        head_px=head_px[keep],
        head_r_px=head_r_px[keep],
        shadow_px=shadow_px[keep],
        boxes=boxes,
    )


def _empty() -> ProjectedPeople:
    z = np.zeros((0,))
    return ProjectedPeople(
        order=z.astype(int),
        ids=z.astype(int),
        rings_px=np.zeros((0, 4, RING_POINTS, 2)),
        head_px=np.zeros((0, 2)),
        head_r_px=z,
        shadow_px=np.zeros((0, 1, 2)),
        boxes=np.zeros((0, 4)),
    )


def _cv(pts: np.ndarray) -> np.ndarray:
    """Continuous pixel points -> OpenCV fixed-point int32."""
    return np.round((pts - CV_OFFSET_PX) * ONE).astype(np.int32)


def _colour(c: np.ndarray) -> tuple[float, float, float]:
    return float(c[0]), float(c[1]), float(c[2])


class AerialRenderer:
    """Draws views of one ground texture (and a crowd) through a camera's intrinsics."""

    def __init__(self, ground: GroundTexture, intrinsics: Intrinsics, *, noise_sigma: float = 0.0, seed: int = 0):
        self.ground = ground
        self.sun = ground.layout.sun
        self.intrinsics = intrinsics
        w, h = intrinsics.size
        self._dark_lut = np.clip(np.arange(256) * SHADOW_FACTOR, 0, 255).astype(np.uint8)
        self._shadow = np.zeros((h, w), np.uint8)
        self._noise: list[tuple[np.ndarray, np.ndarray]] = []
        if noise_sigma > 0:
            rng = np.random.default_rng(np.random.SeedSequence([seed, 0xAE51A1]))
            for _ in range(2):
                n = rng.normal(0.0, noise_sigma, (h + 32, w + 32, 3))
                self._noise.append((np.clip(n, 0, 255).astype(np.uint8), np.clip(-n, 0, 255).astype(np.uint8)))

    # --- ground ---------------------------------------------------------------------------
    def draw_ground(self, proj: Projector) -> np.ndarray:
        """The ground (and sky) of ``proj``'s view, a new BGR image."""
        w, h = self.intrinsics.size
        out = np.empty((h, w, 3), np.uint8)
        h_cv = proj.ground_homography(CV_OFFSET_PX)  # ground metres -> OpenCV image pixels
        first = self._first_ground_row(proj)
        if first > 0:
            _sky(out[: min(first, h)])
        if first >= h:
            return out
        base = h_cv @ self.ground.texture_to_ground(0)
        inv = np.linalg.inv(base)
        levels = len(self.ground.levels) - 1
        bands: list[tuple[int, int, int]] = []
        for v0 in range(first, h, BAND_ROWS):
            v1 = min(v0 + BAND_ROWS, h)
            lv = min(max(_level(inv, w / 2.0 - 0.5, float(v0)), 0), levels)
            if bands and bands[-1][2] == lv:
                bands[-1] = (bands[-1][0], v1, lv)
            else:
                bands.append((v0, v1, lv))
        for v0, v1, lv in bands:
            m = h_cv @ self.ground.texture_to_ground(lv)
            m = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, -v0], [0.0, 0.0, 1.0]]) @ m
            cv2.warpPerspective(
                self.ground.levels[lv],
                m,
                (w, v1 - v0),
                dst=out[v0:v1],
                flags=cv2.INTER_LINEAR,
                borderMode=cv2.BORDER_REFLECT_101,
            )
        return out

    def _first_ground_row(self, proj: Projector) -> int:
        """The first image row whose rays all reach the ground well below the horizon."""
        r = proj.R
        k = self.intrinsics
        # world-z of the ray through row v (continuous), for the row's worst column
        vs = np.arange(k.height) + 0.5
        zc = r[1, 2] * (vs - k.height / 2.0) / k.fy + r[2, 2]
        zx = abs(r[0, 2]) * (k.width / 2.0) / k.fx
        below = np.flatnonzero(zc + zx < -HORIZON_ROWS_MARGIN)
        # the gimbal does not roll, so rays turn down row by row: the ground rows are a suffix
        return int(below[0]) if len(below) else k.height

    # --- people ---------------------------------------------------------------------------
    def draw_people(self, img: np.ndarray, pp: ProjectedPeople, crowd: Crowd) -> None:
        """Shadows, then the people far to near, into ``img`` (in place)."""
        if len(pp.order) == 0:
            return
        mask = self._shadow
        mask[...] = 0
        shadows = _cv(pp.shadow_px)  # fixed point once for everyone
        rings = _cv(pp.rings_px)
        heads = _cv(pp.head_px)
        radii = np.maximum(np.round(pp.head_r_px * ONE), 1).astype(int)
        for poly in shadows:
            cv2.fillConvexPoly(mask, cv2.convexHull(poly), 255, cv2.LINE_8, SHIFT)
        dark = cv2.LUT(img, self._dark_lut)
        cv2.copyTo(dark, mask, img)
        for i, person in enumerate(pp.order):
            legs = rings[i, _LEGS].reshape(-1, 2)
            torso = rings[i, _TORSO].reshape(-1, 2)
            cv2.fillConvexPoly(img, cv2.convexHull(legs), _colour(crowd.bottom_bgr[person]), cv2.LINE_AA, SHIFT)
            cv2.fillConvexPoly(img, cv2.convexHull(torso), _colour(crowd.top_bgr[person]), cv2.LINE_AA, SHIFT)
            c = heads[i]
            cv2.circle(
                img, (int(c[0]), int(c[1])), int(radii[i]), _colour(crowd.hair_bgr[person]), -1, cv2.LINE_AA, SHIFT
            )

    def add_noise(self, img: np.ndarray, index: int) -> None:
        """Sensor noise in place (deterministic for a frame index)."""
        if not self._noise:
            return
        h, w = img.shape[:2]
        pos, neg = self._noise[index % 2]
        dy, dx = (index * 7) % 32, (index * 13) % 32
        cv2.add(img, pos[dy : dy + h, dx : dx + w], dst=img)
        cv2.subtract(img, neg[dy : dy + h, dx : dx + w], dst=img)

    def render(
        self, proj: Projector, crowd: Crowd, people: PeopleFrame, index: int
    ) -> tuple[np.ndarray, ProjectedPeople]:
        """The view and its projected people (``index`` seeds the noise)."""
        img = self.draw_ground(proj)
        pp = project_people(proj, crowd, people, self.sun)
        self.draw_people(img, pp, crowd)
        self.add_noise(img, index)
        return img, pp


def _sky(rows: np.ndarray) -> None:
    """Sky to haze, top to bottom, in place."""
    n = rows.shape[0]
    t = np.linspace(0.0, 1.0, n)[:, None, None] if n > 1 else np.ones((1, 1, 1))
    sky = (1 - t) * np.array(SKY_BGR, float) + t * np.array(HAZE_BGR, float)
    rows[...] = np.broadcast_to(sky, rows.shape).astype(np.uint8)


def _level(inv: np.ndarray, u: float, v: float) -> int:
    """The pyramid level whose texels match the view's pixels at ``(u, v)`` (OpenCV coordinates)."""
    p = inv @ np.array([[u, u + 1.0, u], [v, v, v + 1.0], [1.0, 1.0, 1.0]])
    q = p[:2] / p[2]
    su = float(np.hypot(*(q[:, 1] - q[:, 0])))
    sv = float(np.hypot(*(q[:, 2] - q[:, 0])))
    s = math.sqrt(max(su * sv, 1e-12))
    return math.floor(math.log2(s)) if s > 1.0 else 0


__all__ = ["AerialRenderer", "ProjectedPeople", "person_points", "project_people"]
