"""Image geometry shared by training, evaluation, the SITL and the controller.

Conventions (used everywhere):

* image ``x`` grows to the right, ``y`` grows downwards;
* gimbal ``yaw`` is positive to the right, ``pitch`` positive up (MAVLink);
* the control label is the displacement from the image centre to the target centroid,
  normalised by the *maximum motion*, half the image: ``(dx / (W/2), dy / (H/2))`` in [-1, 1];
* paper Eq. 1 then reads ``angle = label * FoV / 2`` (small-angle form) or, exactly for a
  pinhole camera, ``angle = atan(label * tan(FoV / 2))``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from uav_tracker.errors import ConfigError
from uav_tracker.types import Displacement


def normalised_displacement(
    centroid_xy: tuple[float, float] | None, image_size_wh: tuple[float, float]
) -> Displacement:
    """The control label: centroid offset from the image centre over half the image, clipped to [-1, 1].

    ``centroid_xy`` is in the image's pixel coordinates; ``None`` (no visible target) gives ``(0, 0)``.
    """
    if centroid_xy is None:
        return Displacement(0.0, 0.0)
    w, h = image_size_wh
    if w <= 0 or h <= 0:
        raise ConfigError(f"image size must be positive, got {image_size_wh}")
    dx = (centroid_xy[0] - w / 2.0) / (w / 2.0)
    dy = (centroid_xy[1] - h / 2.0) / (h / 2.0)
    return Displacement(min(max(dx, -1.0), 1.0), min(max(dy, -1.0), 1.0))


def vertical_fov_deg(fov_h_deg: float, image_size_wh: tuple[float, float]) -> float:
    """Vertical FoV of a pinhole camera with square pixels, from the horizontal FoV and aspect."""
    w, h = image_size_wh
    return math.degrees(2.0 * math.atan(math.tan(math.radians(fov_h_deg) / 2.0) * h / w))


@dataclass(frozen=True, kw_only=True)
class FieldOfView:
    """Camera field of view in degrees."""

    h_deg: float = 60.0
    v_deg: float = 46.83  # vertical_fov_deg(60, (320, 240))

    def __post_init__(self) -> None:
        for name, v in (("h_deg", self.h_deg), ("v_deg", self.v_deg)):
            if not (0.0 < v < 180.0) or not math.isfinite(v):
                raise ConfigError(f"field of view {name}={v} must be in (0, 180) degrees")


def displacement_to_angles_deg(
    d: Displacement, fov: FieldOfView, *, exact: bool = False
) -> tuple[float, float]:
    """Paper Eq. 1: the gimbal motion ``(pitch_delta_deg, yaw_delta_deg)`` that centres ``d``.

    A target right of centre (``x > 0``) gives a positive yaw delta; a target below centre
    (``y > 0``, image y grows down) gives a negative pitch delta.
    """
    if exact:
        yaw = math.degrees(math.atan(d.x * math.tan(math.radians(fov.h_deg) / 2.0)))
        pitch = -math.degrees(math.atan(d.y * math.tan(math.radians(fov.v_deg) / 2.0)))
    else:
        yaw = d.x * fov.h_deg / 2.0
        pitch = -d.y * fov.v_deg / 2.0
    return pitch, yaw


def angles_to_displacement(
    pitch_delta_deg: float, yaw_delta_deg: float, fov: FieldOfView, *, exact: bool = False
) -> Displacement:
    """Inverse of :func:`displacement_to_angles_deg`: the displacement whose Eq. 1 motion is these deltas.

    Not clipped to [-1, 1]: a delta wider than half the field of view gives a component beyond 1.
    """
    if exact:
        x = math.tan(math.radians(yaw_delta_deg)) / math.tan(math.radians(fov.h_deg) / 2.0)
        y = -math.tan(math.radians(pitch_delta_deg)) / math.tan(math.radians(fov.v_deg) / 2.0)
    else:
        x = yaw_delta_deg / (fov.h_deg / 2.0)
        y = -pitch_delta_deg / (fov.v_deg / 2.0)
    return Displacement(x, y)
