"""The paper's monitoring metrics, the single-target metrics, and the still-image error.

Which monitoring metrics a run can report depends on how its scene is annotated
(:data:`ANNOTATION_KINDS`): where every person in view is boxed (PETS, TUD, the synthetic plaza),
the paper's multi-target metrics (:class:`MonitoringMetrics`); where one person per frame is
labelled and others walk unlabelled (OTB, UAV123), only that target can be scored
(:class:`SingleTargetMetrics`): counting "targets in view" there would count one person of a group.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Literal

from uav_tracker.errors import DataError
from uav_tracker.geometry.truth import ViewTruth
from uav_tracker.types import Displacement

AnnotationKind = Literal["multi", "single"]
ANNOTATION_KINDS: tuple[AnnotationKind, ...] = ("multi", "single")
"""``multi``: every person in view is boxed; ``single``: one labelled target per frame, others unlabelled."""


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


@dataclass(frozen=True, slots=True)
class SingleTargetResult:
    """Summary of a closed-loop run on a single-target scene: the labelled target only."""

    frames: int
    annotated_frames: int
    """Frames in which the target is annotated (frames where the annotation says hidden are left out)."""
    target_in_fov_pct: float | None
    """Percent of the annotated frames with more than half of the target's box in view (None: none annotated)."""
    target_distance_px: float | None
    """Mean distance from the image centre to the target's box centre, over the frames it is in view."""

    def as_dict(self) -> dict[str, float | int | None]:
        return asdict(self)


@dataclass
class SingleTargetMetrics:
    """Accumulates :class:`SingleTargetResult` frame by frame from the view's ground truth.

    The view's annotated targets (:attr:`ViewTruth.visible` + :attr:`ViewTruth.hidden`) are the
    labelled target or nothing; more than one is a :class:`DataError` (the scene is not single-target).
    "In view" is :func:`uav_tracker.geometry.truth.is_visible`: more than half of the box inside.
    """

    frames: int = 0
    annotated_frames: int = 0
    in_view_frames: int = 0
    distance_sum_px: float = 0.0

    def update(self, truth: ViewTruth) -> None:
        """Add one frame's view."""
        annotated = len(truth.visible) + len(truth.hidden)
        if annotated > 1:
            ids = sorted(t.id for t in (*truth.visible, *truth.hidden))
            raise DataError(f"single-target metrics: {annotated} targets annotated in one frame (ids {ids})")
        self.frames += 1
        if annotated == 0:
            return
        self.annotated_frames += 1
        distance = truth.centroid_distance_px
        if distance is not None:
            self.in_view_frames += 1
            self.distance_sum_px += distance

    def result(self) -> SingleTargetResult:
        return SingleTargetResult(
            frames=self.frames,
            annotated_frames=self.annotated_frames,
            target_in_fov_pct=100.0 * self.in_view_frames / self.annotated_frames if self.annotated_frames else None,
            target_distance_px=self.distance_sum_px / self.in_view_frames if self.in_view_frames else None,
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
