"""A scene that shows another scene's frames under its own numbering (a held frame, a frame range).

Subclasses say which inner frame their frame ``index`` is (:meth:`WrappedScene.inner_index`); pixels,
boxes, rate, size and annotation kind come from the inner scene.
"""

from __future__ import annotations

import numpy as np

from sitl.scene import Box, Scene, Target


class WrappedScene(Scene):
    """``frames`` frames; frame ``index`` is frame :meth:`inner_index` of ``inner``."""

    def __init__(self, inner: Scene, frames: int, name: str) -> None:
        self.inner = inner
        self._n = frames
        self.name = name
        self.annotation = inner.annotation

    def inner_index(self, index: int) -> int:
        """The inner scene's frame shown as frame ``index``."""
        raise NotImplementedError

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
        return self.inner.frame(self.inner_index(index))

    def frame_region(self, index: int, window: Box) -> np.ndarray:
        self._check_index(index)
        return self.inner.frame_region(self.inner_index(index), window)

    def targets(self, index: int) -> tuple[Target, ...]:
        self._check_index(index)
        return self.inner.targets(self.inner_index(index))

    def close(self) -> None:
        self.inner.close()


__all__ = ["WrappedScene"]
