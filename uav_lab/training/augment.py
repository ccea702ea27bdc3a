"""Photometric augmentations of BGR uint8 windows (geometry lives in the window sampler).

Blur / sharpen, per-channel colour shift, illumination (brightness, contrast, gamma), sensor noise
and JPEG re-compression. None of these moves a pixel, so the label is unchanged.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from uav_tracker.errors import ConfigError


@dataclass(frozen=True, kw_only=True)
class PhotometricConfig:
    """Probabilities and ranges of the photometric augmentations."""

    blur_p: float = 0.2
    sharpen_p: float = 0.15
    colour_p: float = 0.6
    colour_gain: float = 0.12
    """Per-channel gain drawn from ``1 +- colour_gain``."""
    illumination_p: float = 0.7
    brightness: float = 0.25
    contrast: float = 0.25
    gamma: float = 0.3
    noise_p: float = 0.2
    noise_sigma: float = 6.0
    jpeg_p: float = 0.15

    def __post_init__(self) -> None:
        for name in ("blur_p", "sharpen_p", "colour_p", "illumination_p", "noise_p", "jpeg_p"):
            v = getattr(self, name)
            if not 0.0 <= v <= 1.0:
                raise ConfigError(f"{name}={v} must be a probability in [0, 1]")


def photometric(img: np.ndarray, rng: np.random.Generator, cfg: PhotometricConfig | None = None) -> np.ndarray:
    """Apply a random subset of the photometric augmentations; returns a new BGR uint8 image."""
    cfg = cfg or PhotometricConfig()
    out = img
    u = rng.random()
    if u < cfg.blur_p:
        k = int(rng.choice([3, 5, 7]))
        out = cv2.GaussianBlur(out, (k, k), 0)
    elif u < cfg.blur_p + cfg.sharpen_p:
        blur = cv2.GaussianBlur(out, (0, 0), 1.5)
        amount = float(rng.uniform(0.3, 1.2))
        out = cv2.addWeighted(out, 1.0 + amount, blur, -amount, 0)
    f = None
    if rng.random() < cfg.colour_p:
        f = out.astype(np.float32)
        f *= (1.0 + rng.uniform(-cfg.colour_gain, cfg.colour_gain, size=3)).astype(np.float32)
    if rng.random() < cfg.illumination_p:
        f = out.astype(np.float32) if f is None else f
        c = 1.0 + rng.uniform(-cfg.contrast, cfg.contrast)
        b = 255.0 * rng.uniform(-cfg.brightness, cfg.brightness)
        mean = f.mean()
        f = (f - mean) * c + mean + b
        g = float(np.exp(rng.uniform(-cfg.gamma, cfg.gamma)))
        f = 255.0 * np.power(np.clip(f, 0.0, 255.0) / 255.0, g)
    if rng.random() < cfg.noise_p:
        f = out.astype(np.float32) if f is None else f
        f = f + rng.normal(0.0, cfg.noise_sigma, size=f.shape).astype(np.float32)
    if f is not None:
        out = np.clip(f, 0.0, 255.0).astype(np.uint8)
    if rng.random() < cfg.jpeg_p:
        q = int(rng.integers(35, 90))
        ok, buf = cv2.imencode(".jpg", out, [cv2.IMWRITE_JPEG_QUALITY, q])
        if ok:
            out = cv2.imdecode(buf, cv2.IMREAD_COLOR)
    return out if out is not img else img.copy()
