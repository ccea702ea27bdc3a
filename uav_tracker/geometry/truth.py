"""Ground truth of one camera view: which targets are visible, their centroid, and the label."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from uav_tracker.errors import ConfigError
from uav_tracker.geometry.boxes import Box, Target
from uav_tracker.geometry.image import normalised_displacement
from uav_tracker.types import Displacement

VISIBLE_FRACTION = 0.5
"""A target counts as in the field of view when more than this fraction of its box is inside."""


def is_visible(box: Box, window: Box, fraction: float = VISIBLE_FRACTION) -> bool:
    """True when more than ``fraction`` of the box's area lies inside the window."""
    area = box.area
    return area > 0 and box.intersection_area(window) > fraction * area


@dataclass(frozen=True, slots=True)
class ViewTruth:
    """Ground truth of one view. Coordinates are in window pixels (origin at the window's top-left)."""

    window: Box
    visible: tuple[Target, ...]
    hidden: tuple[Target, ...]
    centroid_px: tuple[float, float] | None
    label: Displacement

    @property
    def count(self) -> int:
        return len(self.visible)

    @property
    def centroid_distance_px(self) -> float | None:
        """Distance from the window centre to the centroid of the visible targets."""
        if self.centroid_px is None:
            return None
        return math.hypot(self.centroid_px[0] - self.window.width / 2.0, self.centroid_px[1] - self.window.height / 2.0)


def view_truth(targets: Sequence[Target], window: Box) -> ViewTruth:
    """Visible targets (>50% inside), centre of mass of their box centres, and the control label."""
    visible = tuple(t for t in targets if is_visible(t.box, window))
    hidden = tuple(t for t in targets if not is_visible(t.box, window))
    centroid = None
    if visible:
        cx = sum(t.box.centre[0] for t in visible) / len(visible) - window.left
        cy = sum(t.box.centre[1] for t in visible) / len(visible) - window.top
        centroid = (cx, cy)
    label = normalised_displacement(centroid, (window.width, window.height))
    return ViewTruth(window=window, visible=visible, hidden=hidden, centroid_px=centroid, label=label)


def labelled_target_label(truth: ViewTruth) -> Displacement:
    """The control label towards the one annotated target of a single-target view, in view or not.

    The oracle of a single-target scene steers to the labelled target even once it has left the
    view (it knows where it is); ``(0, 0)`` (hold) when the annotation says it is hidden. The label
    is clipped to [-1, 1] like every label. More than one annotated target is a ConfigError.
    """
    targets = (*truth.visible, *truth.hidden)
    if len(targets) > 1:
        raise ConfigError(f"labelled_target_label: a single-target view, got {len(targets)} targets")
    if not targets:
        return Displacement(0.0, 0.0)
    cx, cy = targets[0].box.centre
    window = truth.window
    return normalised_displacement((cx - window.left, cy - window.top), (window.width, window.height))
