"""A scene whose people stand still: one frame of another scene, repeated (``--still-frame K``).

:class:`HeldScene` wraps any :class:`~sitl.scene.Scene` and shows its frame ``index`` (pixels and
boxes) ``frames`` times at the scene's frame rate and annotation kind. With nothing moving in the
picture, whatever the camera sees change comes from the vehicle and the gimbal: the scene for
checking that the view holds while the vehicle turns.
"""

from __future__ import annotations

from sitl.scene import Scene
from sitl.scenes.wrapped import WrappedScene
from uav_tracker.errors import ConfigError


class HeldScene(WrappedScene):
    """Frame ``index`` of ``inner``, ``frames`` times (default: as many as ``inner`` has)."""

    def __init__(self, inner: Scene, index: int, frames: int | None = None) -> None:
        if not 0 <= index < inner.frame_count:
            raise ConfigError(f"{inner.name}: still frame {index} is outside 0..{inner.frame_count - 1}")
        n = inner.frame_count if frames is None else frames
        if n < 1:
            raise ConfigError(f"{inner.name}: a held scene needs >= 1 frames, got {n}")
        super().__init__(inner, n, f"{inner.name}@{index}")
        self.index = index

    def inner_index(self, index: int) -> int:
        return self.index


__all__ = ["HeldScene"]
