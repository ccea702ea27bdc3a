"""Rotations: the one place that turns gimbal Euler angles into quaternions and back.

Convention (MAVLink, aerospace): intrinsic **Z-Y-X** Euler angles ``(roll, pitch, yaw)`` in an FRD
parent frame (x forward, y right, z down), so pitch is positive **up** and yaw positive **right**,
the same as :class:`uav_tracker.types.GimbalAttitude`. Quaternions are :class:`Quaternion`
(Hamilton, scalar first). MAVLink messages carry ``q`` as ``[w, x, y, z]`` (:meth:`Quaternion.wxyz`);
Foxglove's ``FrameTransform.rotation`` is ``{x, y, z, w}`` (:meth:`Quaternion.xyzw`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class Quaternion:
    """A rotation quaternion, scalar first. Not forced to unit length (wire values are float32)."""

    w: float
    x: float
    y: float
    z: float

    @classmethod
    def from_wxyz(cls, q: Sequence[float]) -> Quaternion:
        """From MAVLink's ``q`` array ``[w, x, y, z]``."""
        w, x, y, z = (float(v) for v in q)
        return cls(w, x, y, z)

    @classmethod
    def from_xyzw(cls, q: Sequence[float]) -> Quaternion:
        """From a scalar-last ``[x, y, z, w]`` (Foxglove, ROS)."""
        x, y, z, w = (float(v) for v in q)
        return cls(w, x, y, z)

    def wxyz(self) -> tuple[float, float, float, float]:
        """MAVLink order."""
        return (self.w, self.x, self.y, self.z)

    def xyzw(self) -> tuple[float, float, float, float]:
        """Foxglove/ROS order."""
        return (self.x, self.y, self.z, self.w)

    def is_finite(self) -> bool:
        """True when every component is a finite number (a NaN quaternion means "no attitude")."""
        return all(math.isfinite(v) for v in (self.w, self.x, self.y, self.z))

    def norm(self) -> float:
        """Euclidean length."""
        return math.sqrt(self.w * self.w + self.x * self.x + self.y * self.y + self.z * self.z)


def quaternion_from_euler_deg(roll_deg: float, pitch_deg: float, yaw_deg: float) -> Quaternion:
    """The unit quaternion of Z-Y-X Euler angles in degrees (pitch up +, yaw right +)."""
    r, p, y = (math.radians(a) / 2.0 for a in (roll_deg, pitch_deg, yaw_deg))
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return Quaternion(
        w=cr * cp * cy + sr * sp * sy,
        x=sr * cp * cy - cr * sp * sy,
        y=cr * sp * cy + sr * cp * sy,
        z=cr * cp * sy - sr * sp * cy,
    )


def euler_deg_from_quaternion(q: Quaternion | Sequence[float]) -> tuple[float, float, float]:
    """``(roll, pitch, yaw)`` in degrees of a quaternion; a sequence is read as MAVLink ``[w, x, y, z]``.

    The quaternion is normalised first (float32 wire values are not exactly unit); pitch is
    clamped at +-90 degrees (gimbal lock) rather than raising on rounding past it.
    """
    if not isinstance(q, Quaternion):
        q = Quaternion.from_wxyz(q)
    w, x, y, z = q.wxyz()
    n = q.norm()
    if n > 0 and math.isfinite(n):
        w, x, y, z = w / n, x / n, y / n, z / n
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = math.asin(min(max(2.0 * (w * y - z * x), -1.0), 1.0))
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return math.degrees(roll), math.degrees(pitch), math.degrees(yaw)


__all__ = ["Quaternion", "euler_deg_from_quaternion", "quaternion_from_euler_deg"]
