"""Configuration of the procedural PETS-like plaza generator."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

from uav_tracker.errors import ConfigError

SCENARIOS = ("plaza", "stranding")
"""The synthetic scenarios (:attr:`SyntheticConfig.scenario`)."""


@dataclass(frozen=True, kw_only=True)
class SyntheticConfig:
    """Settings of :class:`~sitl.scenes.synth.scene.SyntheticScene`.

    Everything random (layout, lighting, people, noise) follows from ``seed``; the same config
    gives the same frames and boxes, in any order of access.

    ``mean_people`` is the average number of people in the frame (it varies over time between
    zero and about twice that); ``quiet_fraction`` is the share of time with no arrivals, so the
    plaza empties now and then; ``group_fraction`` the share of arrivals that come in groups.
    """

    seed: int = 0
    frames: int = 600
    size: tuple[int, int] = (768, 576)
    fps: float = 7.0
    mean_people: float = 14.0
    quiet_fraction: float = 0.12
    group_fraction: float = 0.35
    sensor_noise: bool = True
    cache_frames: int = 64
    scenario: Literal["plaza", "stranding"] = "plaza"

    def __post_init__(self) -> None:
        if self.scenario not in SCENARIOS:
            raise ConfigError(f"synthetic scenario must be one of {SCENARIOS}, got {self.scenario!r}")
        if self.frames < 1:
            raise ConfigError(f"synthetic scene frames={self.frames} must be >= 1")
        w, h = self.size
        if w < 64 or h < 48:
            raise ConfigError(f"synthetic scene size {w}x{h} is too small (>= 64x48)")
        if not (math.isfinite(self.fps) and self.fps > 0):
            raise ConfigError(f"synthetic scene fps={self.fps} must be > 0")
        if not 0 <= self.mean_people <= 200:
            raise ConfigError(f"synthetic scene mean_people={self.mean_people} must be in [0, 200]")
        for name in ("quiet_fraction", "group_fraction"):
            v = getattr(self, name)
            if not 0.0 <= v <= 1.0:
                raise ConfigError(f"synthetic scene {name}={v} must be in [0, 1]")
        if self.cache_frames < 0:
            raise ConfigError(f"synthetic scene cache_frames={self.cache_frames} must be >= 0")
