"""A scene whose people stand still: one frame of another scene, repeated (``--still-frame K``).

:class:`HeldScene` wraps any :class:`~sitl.scene.Scene` and shows its frame ``index`` (pixels and
boxes) ``frames`` times at the scene's frame rate and annotation kind. With nothing moving in the
picture, whatever the camera sees change comes from the vehicle and the gimbal: the scene for
checking that the view holds while the vehicle turns.
"""

from __future__ import annotations

import numpy as np

from sitl.scene import Box, Scene, Target
from uav_tracker.errors import ConfigError


class HeldScene(Scene):
    """Frame ``index`` of ``inner``, ``frames`` times (default: as many as ``inner`` has)."""

    def __init__(self, inner: Scene, index: int, frames: int | None = None) -> None:
        if not 0 <= index < inner.frame_count:
            raise ConfigError(f"{inner.name}: still frame {index} is outside 0..{inner.frame_count - 1}")
        n = inner.frame_count if frames is None else frames
        if n < 1:
            raise ConfigError(f"{inner.name}: a held scene needs >= 1 frames, got {n}")
        self.inner = inner
        self.index = index
        self._n = n
        self.name = f"{inner.name}@{index}"
        self.annotation = inner.annotation

    @property
    def frame_count(self) -> int:
        return self._n

    @property
    def fps(self) -> float:
        return self.inner.fps

    @property
    def frame_size(self) -> tuple[int, int]:
        return self.inner.frame_size

    def frame(self, index: int) -> np.ndarray:
        self._check_index(index)
        return self.inner.frame(self.index)

    def frame_region(self, index: int, window: Box) -> np.ndarray:
        self._check_index(index)
        return self.inner.frame_region(self.index, window)

    def targets(self, index: int) -> tuple[Target, ...]:
        self._check_index(index)
        return self.inner.targets(self.index)

    def close(self) -> None:
        self.inner.close()


__all__ = ["HeldScene"]
