"""Smoothing stages between the steering output and the angle conversion.

Every stage has the same small interface (:class:`Stage`): ``apply(Displacement) -> Displacement``
and ``reset()``. They compose with :class:`Pipeline`; the controller builds
``Pipeline([WeightedMovingAverage(k), Gain(g), DeadBand(t)])`` and resets it when the mode changes
or the link is lost. With ``g = 1`` and ``t = 0`` (the defaults) the last two are identities, which is
the paper's behaviour.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections import deque
from collections.abc import Iterable

from uav_tracker.errors import ConfigError
from uav_tracker.types import Displacement


class Stage(ABC):
    """One smoothing/shaping step."""

    @abstractmethod
    def apply(self, d: Displacement) -> Displacement:
        """Feed one displacement; return the stage's output."""

    def reset(self) -> None:  # noqa: B027 - stateless stages need no reset
        """Forget any history (target loss, mode change, link loss)."""


def wma_weights(n: int) -> tuple[float, ...]:
    """Weights ``t / sum(1..n)`` for ``t = 1..n``, oldest first (the newest gets the highest)."""
    if n < 1:
        raise ConfigError(f"a weighted moving average needs at least one sample, got {n}")
    total = n * (n + 1) / 2.0
    return tuple(t / total for t in range(1, n + 1))


class WeightedMovingAverage(Stage):
    """The paper's WMA over the ``k`` most recent outputs, newest weighted highest.

    For ``k = 3`` the weights are 1/6, 2/6, 3/6 (oldest to newest). Until ``k`` samples have been
    seen, the same formula is used over the samples there are (1 sample: weight 1; 2: 1/3, 2/3).
    """

    def __init__(self, k: int = 3) -> None:
        if k < 1:
            raise ConfigError(f"wma_k must be >= 1, got {k}")
        self.k = k
        self._history: deque[Displacement] = deque(maxlen=k)
        self._weights = {n: wma_weights(n) for n in range(1, k + 1)}

    def apply(self, d: Displacement) -> Displacement:
        self._history.append(d)
        w = self._weights[len(self._history)]
        x = sum(wi * s.x for wi, s in zip(w, self._history))
        y = sum(wi * s.y for wi, s in zip(w, self._history))
        return Displacement(x, y)

    def reset(self) -> None:
        self._history.clear()

    def __repr__(self) -> str:
        return f"WeightedMovingAverage(k={self.k})"


class Gain(Stage):
    """Multiply the displacement by ``g`` (1 = the paper's behaviour)."""

    def __init__(self, g: float = 1.0) -> None:
        if not math.isfinite(g) or g < 0:
            raise ConfigError(f"gain must be a finite number >= 0, got {g}")
        self.g = g

    def apply(self, d: Displacement) -> Displacement:
        return Displacement(d.x * self.g, d.y * self.g)

    def __repr__(self) -> str:
        return f"Gain({self.g})"


class DeadBand(Stage):
    """Zero each component whose magnitude is at most ``threshold`` (0 = off)."""

    def __init__(self, threshold: float = 0.0) -> None:
        if not math.isfinite(threshold) or not 0.0 <= threshold < 1.0:
            raise ConfigError(f"dead_band must be in [0, 1), got {threshold}")
        self.threshold = threshold

    def apply(self, d: Displacement) -> Displacement:
        if self.threshold <= 0.0:
            return d
        x = 0.0 if abs(d.x) <= self.threshold else d.x
        y = 0.0 if abs(d.y) <= self.threshold else d.y
        return Displacement(x, y)

    def __repr__(self) -> str:
        return f"DeadBand({self.threshold})"


class Pipeline(Stage):
    """Stages applied in order; ``reset`` resets all of them."""

    def __init__(self, stages: Iterable[Stage]) -> None:
        self.stages: tuple[Stage, ...] = tuple(stages)

    def apply(self, d: Displacement) -> Displacement:
        for stage in self.stages:
            d = stage.apply(d)
        return d

    def reset(self) -> None:
        for stage in self.stages:
            stage.reset()

    def __repr__(self) -> str:
        return f"Pipeline({list(self.stages)!r})"
