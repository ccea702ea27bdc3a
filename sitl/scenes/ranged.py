"""Part of a scene: frames ``start`` to ``end`` (exclusive) of another, renumbered from 0.

:class:`RangeScene` is how a held-out stretch of a recorded sequence (PETS2009 S2L2 frames 370-435,
the last part of S1L1-1) runs in closed loop without the frames trained on: the camera starts at its
first frame, and frame ``k`` of the range is frame ``start + k`` of the inner scene, pixels and boxes.
"""

from __future__ import annotations

import numpy as np

from sitl.scene import Box, Scene, Target
from uav_tracker.errors import ConfigError


class RangeScene(Scene):
    """Frames ``start`` .. ``end - 1`` of ``inner`` (``end`` None: to the last frame)."""

    def __init__(self, inner: Scene, start: int, end: int | None = None) -> None:
        n = inner.frame_count
        stop = n if end is None else end
        if not 0 <= start < stop <= n:
            raise ConfigError(f"{inner.name}: frame range {start}:{stop} is not inside 0:{n}")
        self.inner = inner
        self.start = start
        self._n = stop - start
        self.name = f"{inner.name}@{start}:{stop}"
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
        return self.inner.frame(self.start + index)

    def frame_region(self, index: int, window: Box) -> np.ndarray:
        self._check_index(index)
        return self.inner.frame_region(self.start + index, window)

    def targets(self, index: int) -> tuple[Target, ...]:
        self._check_index(index)
        return self.inner.targets(self.start + index)

    def close(self) -> None:
        self.inner.close()


__all__ = ["RangeScene"]
