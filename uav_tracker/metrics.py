"""The paper's monitoring metrics and the still-image error."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

from uav_tracker.types import Displacement


@dataclass(frozen=True, slots=True)
class MonitoringResult:
    """Summary of a closed-loop run."""

    frames: int
    avg_targets_in_fov: float
    monitoring_time: float
    """Percent of frames with at least one visible target."""
    avg_centroid_distance_px: float | None
    """Mean distance from the image centre to the visible targets' centroid, over monitored frames."""

    def as_dict(self) -> dict[str, float | int | None]:
        return asdict(self)


@dataclass
class MonitoringMetrics:
    """Accumulates the paper's three monitoring metrics frame by frame."""

    frames: int = 0
    targets_sum: int = 0
    monitored_frames: int = 0
    distance_sum_px: float = 0.0

    def update(self, visible_count: int, centroid_distance_px: float | None) -> None:
        """Add one frame: the number of visible targets and the centroid distance (None if none)."""
        self.frames += 1
        self.targets_sum += visible_count
        if visible_count > 0:
            self.monitored_frames += 1
            if centroid_distance_px is not None:
                self.distance_sum_px += centroid_distance_px

    def result(self) -> MonitoringResult:
        n = max(self.frames, 1)
        return MonitoringResult(
            frames=self.frames,
            avg_targets_in_fov=self.targets_sum / n,
            monitoring_time=100.0 * self.monitored_frames / n,
            avg_centroid_distance_px=(
                self.distance_sum_px / self.monitored_frames if self.monitored_frames else None
            ),
        )


@dataclass
class StillImageError:
    """Mean and max absolute error of each normalised component (paper Table 2)."""

    n: int = 0
    sum_abs: list[float] = field(default_factory=lambda: [0.0, 0.0])
    max_abs: list[float] = field(default_factory=lambda: [0.0, 0.0])

    def update(self, predicted: Displacement, truth: Displacement) -> None:
        for k, (p, t) in enumerate(((predicted.x, truth.x), (predicted.y, truth.y))):
            e = abs(p - t)
            if not math.isfinite(e):
                e = float("inf")
            self.sum_abs[k] += e
            self.max_abs[k] = max(self.max_abs[k], e)
        self.n += 1

    def result(self) -> dict[str, float | int]:
        n = max(self.n, 1)
        return {
            "n": self.n,
            "mean_x": self.sum_abs[0] / n,
            "mean_y": self.sum_abs[1] / n,
            "max_x": self.max_abs[0],
            "max_y": self.max_abs[1],
        }
