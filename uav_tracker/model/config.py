"""The C3Net layer sizes, saved with the weights so a checkpoint rebuilds its network."""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields
from typing import Any

from uav_tracker.errors import ConfigError


@dataclass(frozen=True, kw_only=True)
class C3NetConfig:
    """Layer sizes of C3Net.

    The feature extractor is ``len(channels)`` blocks of conv + ReLU + batch norm; block ``i`` has
    ``channels[i]`` filters of ``kernels[i]`` x ``kernels[i]`` with stride ``strides[i]`` (padding ``(k - 1) // 2``).
    Dropout ``dropout_features`` follows block ``dropout_after`` (1-based). The controller multiplies the
    channel means of the last two blocks into an activity map, flattens it and applies the dense layers
    ``dense`` (LeakyReLU + dropout ``dropout_dense`` between), then a 2-unit tanh output.
    With ``presence`` a second small head on the same activity map (``presence_hidden`` units) gives a
    third output, the probability that at least one target is visible; the displacement is unchanged.
    """

    input_size: tuple[int, int] = (320, 240)
    """``(width, height)`` of the network input."""
    channels: tuple[int, ...] = (16, 24, 32, 48, 48, 48)
    kernels: tuple[int, ...] = (5, 3, 3, 3, 3, 3)
    strides: tuple[int, ...] = (4, 2, 2, 1, 1, 1)
    dropout_after: int = 3
    dropout_features: float = 0.2
    dense: tuple[int, ...] = (100, 50, 10)
    dropout_dense: float = 0.2
    leaky_slope: float = 0.01
    presence: bool = False
    presence_hidden: int = 16
    frames: int = 1
    """Frames in the input: 1 (RGB, ``Nx3xHxW``) or 2 (the current frame's RGB, then the previous frame's:
    ``Nx6xHxW``), so the network can see what moves."""

    def __post_init__(self) -> None:
        n = len(self.channels)
        if not 5 <= n <= 8:
            raise ConfigError(f"C3Net needs 5 to 8 conv blocks, got {n}")
        if len(self.kernels) != n or len(self.strides) != n:
            raise ConfigError(
                f"channels/kernels/strides must have the same length, got {n}/{len(self.kernels)}/{len(self.strides)}"
            )
        if any(c <= 0 for c in self.channels) or any(k <= 0 for k in self.kernels):
            raise ConfigError(f"channels and kernels must be positive: {self.channels} {self.kernels}")
        if any(s <= 0 for s in self.strides):
            raise ConfigError(f"strides must be positive: {self.strides}")
        if not 1 <= self.dropout_after <= n:
            raise ConfigError(f"dropout_after={self.dropout_after} must name a block 1..{n}")
        for name in ("dropout_features", "dropout_dense"):
            v = getattr(self, name)
            if not 0.0 <= v < 1.0:
                raise ConfigError(f"{name}={v} must be in [0, 1)")
        if not self.dense or any(d <= 0 for d in self.dense):
            raise ConfigError(f"dense sizes must be positive, got {self.dense}")
        if self.frames not in (1, 2):
            raise ConfigError(f"frames must be 1 or 2, got {self.frames}")
        if self.presence_hidden <= 0:
            raise ConfigError(f"presence_hidden must be positive, got {self.presence_hidden}")
        w, h = self.input_size
        if w <= 0 or h <= 0:
            raise ConfigError(f"input_size must be positive, got {self.input_size}")

    @property
    def in_channels(self) -> int:
        """Input channels: 3 per frame."""
        return 3 * self.frames

    def feature_sizes(self) -> list[tuple[int, int]]:
        """``(width, height)`` of each block's output map."""
        w, h = self.input_size
        out = []
        for k, s in zip(self.kernels, self.strides):
            p = (k - 1) // 2
            w = (w + 2 * p - k) // s + 1
            h = (h + 2 * p - k) // s + 1
            out.append((w, h))
        return out

    def activity_size(self) -> tuple[int, int]:
        """``(width, height)`` of the activity map (the last block's map size)."""
        return self.feature_sizes()[-1]

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON dict (tuples become lists)."""
        return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self).items()}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> C3NetConfig:
        """Inverse of :meth:`to_dict`; unknown keys raise ConfigError."""
        known = {f.name for f in fields(cls)}
        unknown = set(data) - known
        if unknown:
            raise ConfigError(f"unknown C3Net config keys: {sorted(unknown)}")
        kw = {k: tuple(v) if isinstance(v, list) else v for k, v in data.items()}
        return cls(**kw)
