"""The pinhole camera on a stabilised gimbal above a flat ground: pose, projection, ground homography.

World frame: metres, ``east`` (x), ``north`` (y), ``up`` (z); the ground is ``z = 0``. A heading is
clockwise from North (as the NED yaw of an autopilot). The camera looks along

    forward = (sin h cos p, cos h cos p, sin p)

with ``h`` the camera's heading (vehicle yaw + gimbal yaw, the gimbal yaw being in the body frame)
and ``p`` the gimbal pitch relative to the horizon (negative down, -90 = straight down). The gimbal
is stabilised: the vehicle's roll and pitch do not reach the camera, and the camera never rolls.
Camera axes (OpenCV): ``x`` right, ``y`` down, ``z`` forward.

Image coordinates are *continuous*: pixel ``i`` covers ``[i, i + 1)``, the image centre is
``(W / 2, H / 2)`` -- the convention of :class:`~uav_tracker.geometry.boxes.Box` and of the ground
truth. OpenCV's drawing and warping functions put pixel centres on integers, so they get the same
coordinates shifted by half a pixel (:data:`CV_OFFSET_PX`). The focal lengths follow the virtual
camera of the fixed scenes: ``f_x = (W / 2) / tan(FoV_h / 2)``, ``f_y = (H / 2) / tan(FoV_v / 2)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from uav_tracker.errors import ConfigError
from uav_tracker.geometry.camera import CameraConfig
from uav_tracker.geometry.image import FieldOfView

CV_OFFSET_PX = 0.5
"""OpenCV pixel centres sit on integers: ``cv = continuous - 0.5``."""
MIN_DEPTH_M = 0.5
"""Points closer to the camera plane than this are not projected (behind or at the lens)."""


@dataclass(frozen=True, slots=True)
class CameraPose:
    """Where the camera is and where it looks: position over the ground and the gimbal's earth-frame angles."""

    east_m: float
    north_m: float
    altitude_m: float
    heading_deg: float
    """The camera's heading, clockwise from North: vehicle yaw + gimbal yaw (body frame)."""
    pitch_deg: float
    """The gimbal pitch relative to the horizon: negative down, -90 straight down."""

    def __post_init__(self) -> None:
        for name in ("east_m", "north_m", "altitude_m", "heading_deg", "pitch_deg"):
            if not math.isfinite(getattr(self, name)):
                raise ConfigError(f"camera pose {name} must be finite, got {getattr(self, name)}")
        if self.altitude_m <= 0:
            raise ConfigError(f"camera altitude_m must be > 0 (above the ground), got {self.altitude_m}")

    @property
    def position(self) -> np.ndarray:
        return np.array([self.east_m, self.north_m, self.altitude_m])

    def rotation(self) -> np.ndarray:
        """``R`` (3x3): world vector -> camera axes (rows: right, down, forward)."""
        h, p = math.radians(self.heading_deg), math.radians(self.pitch_deg)
        forward = np.array([math.sin(h) * math.cos(p), math.cos(h) * math.cos(p), math.sin(p)])
        right = np.array([math.cos(h), -math.sin(h), 0.0])
        down = np.cross(forward, right)
        return np.stack([right, down, forward])


@dataclass(frozen=True, slots=True)
class Intrinsics:
    """A pinhole camera's image size and focal lengths in pixels (principal point at the centre)."""

    width: int
    height: int
    fx: float
    fy: float

    @classmethod
    def from_camera(cls, camera: CameraConfig) -> Intrinsics:
        """The intrinsics of the SITL's camera config (its output size and field of view)."""
        w, h = camera.output_size
        return cls.from_fov(w, h, camera.fov)

    @classmethod
    def from_fov(cls, width: int, height: int, fov: FieldOfView) -> Intrinsics:
        if width <= 0 or height <= 0:
            raise ConfigError(f"image size must be positive, got {width}x{height}")
        fx = (width / 2.0) / math.tan(math.radians(fov.h_deg) / 2.0)
        fy = (height / 2.0) / math.tan(math.radians(fov.v_deg) / 2.0)
        return cls(width=width, height=height, fx=fx, fy=fy)

    @property
    def size(self) -> tuple[int, int]:
        return self.width, self.height

    @property
    def half_fov_v_deg(self) -> float:
        return math.degrees(math.atan((self.height / 2.0) / self.fy))

    def matrix(self, offset_px: float = 0.0) -> np.ndarray:
        """``K`` with the principal point at the centre, minus ``offset_px`` (:data:`CV_OFFSET_PX` for OpenCV)."""
        return np.array(
            [
                [self.fx, 0.0, self.width / 2.0 - offset_px],
                [0.0, self.fy, self.height / 2.0 - offset_px],
                [0.0, 0.0, 1.0],
            ]
        )


class Projector:
    """One camera pose: world points -> image points, and the ground plane's homography."""

    def __init__(self, intrinsics: Intrinsics, pose: CameraPose) -> None:
        self.intrinsics = intrinsics
        self.pose = pose
        self.R = pose.rotation()
        self.t = -self.R @ pose.position
        self._k = intrinsics.matrix()

    def to_camera(self, points_m: np.ndarray) -> np.ndarray:
        """World points ``(..., 3)`` in camera axes ``(..., 3)`` (``z`` is the depth)."""
        return points_m @ self.R.T + self.t

    def project(self, points_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World points ``(..., 3)`` -> ``(image points (..., 2) continuous px, depth (...,) m)``.

        Points with a depth below :data:`MIN_DEPTH_M` get NaN image coordinates.
        """
        cam = self.to_camera(points_m)
        z = cam[..., 2]
        ok = z > MIN_DEPTH_M
        zs = np.where(ok, z, np.nan)
        u = self._k[0, 0] * cam[..., 0] / zs + self._k[0, 2]
        v = self._k[1, 1] * cam[..., 1] / zs + self._k[1, 2]
        return np.stack([u, v], axis=-1), z

    def ground_homography(self, offset_px: float = 0.0) -> np.ndarray:
        """``H`` (3x3): ground ``(east, north, 1)`` in metres -> image pixels (minus ``offset_px``)."""
        k = self.intrinsics.matrix(offset_px)
        return k @ np.column_stack([self.R[:, 0], self.R[:, 1], self.t])

    def ground_point(self, u: float, v: float) -> tuple[float, float] | None:
        """Where the ray through image point ``(u, v)`` (continuous px) meets the ground; None above the horizon."""
        ray_cam = np.array([(u - self._k[0, 2]) / self._k[0, 0], (v - self._k[1, 2]) / self._k[1, 1], 1.0])
        ray = self.R.T @ ray_cam
        if ray[2] >= -1e-9:
            return None
        s = -self.pose.altitude_m / ray[2]
        return float(self.pose.east_m + s * ray[0]), float(self.pose.north_m + s * ray[1])

    def footprint(self, max_range_m: float = 400.0) -> np.ndarray:
        """The view's outline on the ground ``(N, 2)`` metres: the image border's rays, cut at ``max_range_m``.

        Rays above the horizon (or beyond the range) end at ``max_range_m`` from the camera's ground point.
        """
        w, h = self.intrinsics.size
        border = [(u, 0.0) for u in np.linspace(0, w, 9)] + [(float(w), v) for v in np.linspace(0, h, 7)[1:]]
        border += [(u, float(h)) for u in np.linspace(w, 0, 9)[1:]] + [(0.0, v) for v in np.linspace(h, 0, 7)[1:-1]]
        out = []
        c = np.array([self.pose.east_m, self.pose.north_m])
        for u, v in border:
            g = self.ground_point(u, v)
            ray_cam = np.array([(u - self._k[0, 2]) / self._k[0, 0], (v - self._k[1, 2]) / self._k[1, 1], 1.0])
            ray = self.R.T @ ray_cam
            horiz = ray[:2] / max(float(np.hypot(ray[0], ray[1])), 1e-9)
            if g is None or float(np.hypot(g[0] - c[0], g[1] - c[1])) > max_range_m:
                g = (float(c[0] + horiz[0] * max_range_m), float(c[1] + horiz[1] * max_range_m))
            out.append(g)
        return np.asarray(out)


__all__ = ["CV_OFFSET_PX", "MIN_DEPTH_M", "CameraPose", "Intrinsics", "Projector"]
