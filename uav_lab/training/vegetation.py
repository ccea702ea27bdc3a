"""Vegetation distractors: procedural shrubs, flowering bushes, hedges and flower beds pasted into windows.

Drone views of parks and plazas are full of vegetation: round dark-green shrubs, bushes covered in
white or pink flowers, hedges and beds of soil and plants. None of the training scenes shows them
from an oblique drone view, and a network that never saw them can take a flowering bush for a group
of people (UAV123 group1_1: the camera leaves the group for a white-flowered tree and rests there,
presence about 1). This module draws such vegetation, with its shadow, into a training window where
it covers no labelled person, so the label stays exact: the window shows the same people, and one
more thing that is not a person.

    img = paste_vegetation(img, boxes, rng)   # boxes: (N, 4) xywh of the people in the window
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np

KINDS = ("shrub", "flowering", "hedge", "bed")
KIND_P = (0.3, 0.35, 0.15, 0.2)

_FLOWERS_BGR: tuple[tuple[float, float, float], ...] = (
    (245.0, 245.0, 245.0), (235.0, 240.0, 250.0), (200.0, 170.0, 250.0), (180.0, 120.0, 235.0), (60.0, 210.0, 245.0),
    (90.0, 60.0, 200.0), (230.0, 200.0, 240.0))
"""White, cream, pink, magenta, yellow, red, lilac (BGR)."""


@dataclass(frozen=True, slots=True)
class Patch:
    """One drawn distractor: its kind and its box ``(left, top, width, height)`` in the window, shadow included."""

    kind: str
    box: tuple[int, int, int, int]
    origin: tuple[int, int]
    """Where the patch's ``layers`` (colour, alpha, shadow) were placed: their top-left pixel, maybe outside."""
    layers: tuple[np.ndarray, np.ndarray, np.ndarray] = field(repr=False, compare=False)


def paste_vegetation_pair(img: np.ndarray, previous: np.ndarray, motion_px: tuple[float, float] | None,
                          boxes: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """:func:`paste_vegetation` into a frame and into its previous frame: the same plants, standing still.

    In ``previous`` they are where they stood before the view's centre moved by ``motion_px``
    (``(dx, dy)``; None: the same place).
    """
    out, patches = paste_vegetation(img, boxes, rng)
    before = previous.copy()
    dx, dy = (0, 0) if motion_px is None else (round(motion_px[0]), round(motion_px[1]))
    for p in patches:
        _composite(before, *p.layers, p.origin[0] + dx, p.origin[1] + dy)
    return out, before


def paste_vegetation(img: np.ndarray, boxes: np.ndarray, rng: np.random.Generator, *, count: int | None = None,
                     margin_px: int = 4) -> tuple[np.ndarray, list[Patch]]:
    """``img`` (BGR uint8) with 1-3 vegetation patches drawn where they overlap none of ``boxes``.

    ``boxes`` are the window's people as ``(N, 4)`` xywh pixels; a patch (its shadow included) keeps
    ``margin_px`` away from every one, and is dropped when no free place is found, so the pixels of
    every labelled person are left exactly as they were. Returns the new image (``img`` is not
    changed) and the patches drawn.
    """
    h, w = img.shape[:2]
    out = img.copy()
    n = int(count if count is not None else rng.integers(1, 4))
    busy = np.zeros((h, w), bool)
    for x, y, bw, bh in np.asarray(boxes, np.float64).reshape(-1, 4):
        x0, y0 = max(math.floor(x) - margin_px, 0), max(math.floor(y) - margin_px, 0)
        x1, y1 = min(math.ceil(x + bw) + margin_px, w), min(math.ceil(y + bh) + margin_px, h)
        busy[y0:y1, x0:x1] = True
    drawn: list[Patch] = []
    for _ in range(n):
        kind = KINDS[int(rng.choice(len(KINDS), p=KIND_P))]
        patch = _draw(kind, w, rng)
        if patch is None:
            continue
        colour, alpha, shadow = patch
        ph, pw = alpha.shape
        cover = np.maximum(alpha, shadow) > 0.0
        for _try in range(10):
            left = int(rng.integers(-pw // 3, w - 2 * pw // 3 + 1))
            top = int(rng.integers(-ph // 3, h - 2 * ph // 3 + 1))
            clip = _clip(left, top, alpha.shape, out.shape)
            if clip is None:
                continue
            win, own = clip
            c = cover[own]
            if (busy[win] & c).any():
                continue
            _composite(out, colour, alpha, shadow, left, top)
            busy[win] |= c
            drawn.append(Patch(kind, (win[1].start, win[0].start, c.shape[1], c.shape[0]), (left, top), patch))
            break
    return out, drawn


def _clip(left: int, top: int, patch_shape: tuple[int, ...], window_shape: tuple[int, ...]
          ) -> tuple[tuple[slice, slice], tuple[slice, slice]] | None:
    """Where a patch placed at ``(left, top)`` overlaps the window.

    The window's slices and the patch's own; None when the patch lies wholly outside.
    """
    ph, pw = patch_shape[:2]
    h, w = window_shape[:2]
    wx0, wy0, wx1, wy1 = max(left, 0), max(top, 0), min(left + pw, w), min(top + ph, h)
    if wx1 <= wx0 or wy1 <= wy0:
        return None
    return ((slice(wy0, wy1), slice(wx0, wx1)),
            (slice(wy0 - top, wy1 - top), slice(wx0 - left, wx1 - left)))


def _composite(out: np.ndarray, colour: np.ndarray, alpha: np.ndarray, shadow: np.ndarray, left: int, top: int) -> None:
    """Darken the ground under ``shadow``, then blend ``colour`` by ``alpha``, at ``(left, top)``, clipped."""
    clip = _clip(left, top, alpha.shape, out.shape)
    if clip is None:  # wholly outside (a patch moved out of the view with the camera)
        return
    win, own = clip
    region = out[win].astype(np.float32)
    dark = 1.0 - 0.45 * shadow[own][..., None]
    a = alpha[own][..., None]
    region = region * dark * (1.0 - a) + colour[own] * a
    out[win] = np.clip(region + 0.5, 0, 255).astype(np.uint8)


def _draw(kind: str, window_w: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """Colour (float BGR), alpha and shadow (0-1) of one patch of ``kind``, sized for a window ``window_w`` wide."""
    scale = window_w / 320.0
    if kind in ("shrub", "flowering"):
        size = float(math.exp(rng.uniform(math.log(22), math.log(150)))) * scale
        mask = _blob(size, rng)
    elif kind == "hedge":
        length = rng.uniform(80, 260) * scale
        mask = _strip(length, rng.uniform(12, 30) * scale, rng, ragged=True)
    else:
        length = rng.uniform(60, 240) * scale
        mask = _strip(length, rng.uniform(18, 60) * scale, rng, ragged=False)
    if mask is None:
        return None
    reach = rng.uniform(0.08, 0.3) * max(mask.shape)
    if kind != "bed":  # room for the shadow beside the canopy
        pad = math.ceil(reach) + 2
        mask = cv2.copyMakeBorder(mask, pad, pad, pad, pad, cv2.BORDER_CONSTANT, value=0.0)
    ph, pw = mask.shape
    if kind == "bed":
        colour = _soil(ph, pw, rng)
        _plants(colour, mask, rng, density=rng.uniform(0.004, 0.02), flowers=rng.random() < 0.5)
    else:
        colour = _foliage(ph, pw, rng)
        if kind == "flowering":
            _flowers(colour, mask, rng, density=rng.uniform(0.01, 0.06))
        _shade(colour, mask, rng)
    alpha = cv2.GaussianBlur(mask, (0, 0), 0.8)
    if kind == "bed":
        shadow = np.zeros_like(alpha)
    else:  # a shadow cast away from the sun, on the ground beside the canopy
        ang = rng.uniform(0, 2 * math.pi)
        m = np.float32([[1, 0, math.cos(ang) * reach], [0, 1, math.sin(ang) * reach]])
        shadow = cv2.warpAffine(mask, m, (pw, ph), flags=cv2.INTER_LINEAR, borderValue=0.0)
        shadow = cv2.GaussianBlur(shadow, (0, 0), 1.5) * (1.0 - alpha)
    return colour, alpha, shadow


def _blob(size: float, rng: np.random.Generator) -> np.ndarray | None:
    """A rounded canopy: a union of overlapping discs with a leafy, noisy edge (float mask 0/1)."""
    side = math.ceil(size * 1.6) + 4
    if side < 8:
        return None
    field = np.zeros((side, side), np.float32)
    c = side / 2.0
    for _ in range(int(rng.integers(3, 9))):
        r = size * rng.uniform(0.18, 0.4)
        ox, oy = rng.normal(0, size * 0.16, 2)
        cv2.circle(field, (round(c + ox), round(c + oy)), max(round(r), 2), 1.0, -1, cv2.LINE_AA)
    field = cv2.GaussianBlur(field, (0, 0), max(size * 0.05, 0.8))
    field += (_noise(side, side, max(side // 6, 2), rng) - 0.5) * 0.5
    return (field > 0.5).astype(np.float32)


def _strip(length: float, width: float, rng: np.random.Generator, *, ragged: bool) -> np.ndarray | None:
    """A rotated strip (a hedge, ragged, or a bed, straight-edged) as a float mask."""
    side = math.ceil(length + width) + 4
    if width < 4:
        return None
    field = np.zeros((side, side), np.float32)
    c = side / 2.0
    corners = cv2.boxPoints(((c, c), (length, width), float(rng.uniform(0, 180))))
    cv2.fillPoly(field, [np.round(corners).astype(np.int32)], 1.0)
    if ragged:
        field = cv2.GaussianBlur(field, (0, 0), max(width * 0.15, 0.8))
        field += (_noise(side, side, max(side // 8, 2), rng) - 0.5) * 0.6
    return (field > 0.5).astype(np.float32)


def _noise(h: int, w: int, cells: int, rng: np.random.Generator) -> np.ndarray:
    """Smooth value noise in [0, 1] with about ``cells`` cells across."""
    g = rng.random((cells + 1, cells + 1)).astype(np.float32)
    return cv2.resize(g, (w, h), interpolation=cv2.INTER_CUBIC).clip(0, 1)


def _foliage(h: int, w: int, rng: np.random.Generator) -> np.ndarray:
    """Leaf texture: a green of random hue and darkness, with clumps of light and shade."""
    hue = rng.uniform(30, 80)  # OpenCV hue, 0-180: yellow-green to blue-green
    sat = rng.uniform(70, 200)
    val = rng.uniform(35, 120)
    hsv = np.uint8([[[round(hue), round(sat), round(val)]]])
    base = cv2.cvtColor(hsv, cv2.COLOR_HSV2BGR).astype(np.float32)[0, 0]
    clumps = _noise(h, w, max(w // 5, 2), rng) * 0.6 + _noise(h, w, max(w // 2, 2), rng) * 0.4
    grain = rng.normal(0, 0.12, (h, w)).astype(np.float32)
    light = np.clip(0.55 + 0.9 * clumps + grain, 0.25, 1.8)
    return base[None, None, :] * light[..., None]


def _soil(h: int, w: int, rng: np.random.Generator) -> np.ndarray:
    """Bed soil or mulch: a brown of random darkness with grain."""
    brown = np.float32([rng.uniform(25, 45), rng.uniform(40, 65), rng.uniform(55, 90)]) * rng.uniform(0.6, 1.3)
    grain = 1.0 + rng.normal(0, 0.15, (h, w)).astype(np.float32) + (_noise(h, w, max(w // 6, 2), rng) - 0.5) * 0.4
    return brown[None, None, :] * grain[..., None]


def _dots(colour: np.ndarray, mask: np.ndarray, rng: np.random.Generator, n: int,
          palette: list[tuple[float, float, float]], radius: tuple[float, float]) -> None:
    ys, xs = np.nonzero(mask > 0.5)
    if len(xs) == 0 or n <= 0:
        return
    pick = rng.integers(0, len(xs), n)
    for k in pick:
        col = palette[int(rng.integers(len(palette)))]
        jitter = rng.uniform(0.8, 1.1)
        r = max(round(rng.uniform(*radius)), 1)
        cv2.circle(colour, (int(xs[k]), int(ys[k])), r, tuple(float(v) * jitter for v in col), -1, cv2.LINE_AA)


def _flowers(colour: np.ndarray, mask: np.ndarray, rng: np.random.Generator, density: float) -> None:
    """Bright flowers scattered over the canopy: one or two colours per bush."""
    k = int(rng.integers(len(_FLOWERS_BGR)))
    palette = [_FLOWERS_BGR[k], _FLOWERS_BGR[(k + int(rng.integers(0, 2))) % len(_FLOWERS_BGR)]]
    n = int(density * float(mask.sum()))
    _dots(colour, mask, rng, n, palette, (0.7, 2.6))


def _plants(colour: np.ndarray, mask: np.ndarray, rng: np.random.Generator, density: float, flowers: bool) -> None:
    """Small plants (and maybe flowers) in rows of a bed."""
    greens = [(40.0, 110.0, 60.0), (30.0, 90.0, 45.0), (50.0, 130.0, 90.0)]
    n = int(density * float(mask.sum()))
    _dots(colour, mask, rng, n, greens, (1.5, 4.0))
    if flowers:
        _dots(colour, mask, rng, n // 2, [_FLOWERS_BGR[int(rng.integers(len(_FLOWERS_BGR)))]], (0.7, 2.0))


def _shade(colour: np.ndarray, mask: np.ndarray, rng: np.random.Generator) -> None:
    """Sunlit on one side, darker on the other (the canopy's own shading)."""
    h, w = mask.shape
    ang = rng.uniform(0, 2 * math.pi)
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    t = ((xx - w / 2) * math.cos(ang) + (yy - h / 2) * math.sin(ang)) / max(w, h)
    colour *= np.clip(1.0 + 0.6 * t, 0.6, 1.4)[..., None]
