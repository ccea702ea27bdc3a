"""Part of a scene: frames ``start`` to ``end`` (exclusive) of another, renumbered from 0.

:class:`RangeScene` is how a held-out stretch of a recorded sequence (PETS2009 S2L2 frames 370-435,
the last part of S1L1-1) runs in closed loop without the frames trained on: the camera starts at its
first frame, and frame ``k`` of the range is frame ``start + k`` of the inner scene, pixels and boxes.
"""

from __future__ import annotations

from sitl.scene import Scene
from sitl.scenes.wrapped import WrappedScene
from uav_tracker.errors import ConfigError


class RangeScene(WrappedScene):
    """Frames ``start`` .. ``end - 1`` of ``inner`` (``end`` None: to the last frame)."""

    def __init__(self, inner: Scene, start: int, end: int | None = None) -> None:
        n = inner.frame_count
        stop = n if end is None else end
        if not 0 <= start < stop <= n:
            raise ConfigError(f"{inner.name}: frame range {start}:{stop} is not inside 0:{n}")
        super().__init__(inner, stop - start, f"{inner.name}@{start}:{stop}")
        self.start = start

    def inner_index(self, index: int) -> int:
        return self.start + index


__all__ = ["RangeScene"]
