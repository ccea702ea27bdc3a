"""The SITL's configuration: one kw-only dataclass, validated at construction (built once from the CLI)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from sitl.flavours import check_flavour
from sitl.gimbal import GimbalMode, GimbalParams
from sitl.mav import check_url
from sitl.video import parse_video_url
from uav_tracker.errors import ConfigError
from uav_tracker.geometry.camera import CameraConfig
from uav_tracker.link.wire import read_signing_key


@dataclass(frozen=True, kw_only=True)
class SitlConfig:
    """How the SITL runs. See the module docstring for the lock-step protocol."""

    mavlink_url: str = "udpout:127.0.0.1:14550"
    flavour: str = "ardupilot"
    """The simulated autopilot: a name in :data:`sitl.flavours.FLAVOURS`."""
    gimbal: GimbalMode = "ideal"
    gimbal_params: GimbalParams | None = None
    camera: CameraConfig = field(default_factory=CameraConfig)
    lockstep: bool = True
    lockstep_timeout_s: float = 0.5
    initial_pitch_deg: float = 0.0
    initial_yaw_deg: float = 0.0
    max_frames: int | None = None
    speed: float = 1.0
    video_url: str | None = None
    attitude_rate_hz: float = 10.0
    """ardupilot's 285 stream rate (SRx_EXTRA3); px4 streams at its own 1 Hz unless told otherwise."""
    status_rate_hz: float = 5.0
    """ardupilot's 281 rate; px4 streams 281 at 0.5 Hz unless told otherwise."""
    system_id: int = 1
    signing_key_path: str | None = None
    """MAVLink 2 signing key file (32 raw bytes or 64 hex digits): sign everything sent, drop what
    is not signed with it; None: no signing."""
    vehicle_yaw_deg: float = 0.0
    """The hovering vehicle's heading (0 = North): an earth-frame (YAW_LOCK) yaw setpoint is turned
    into the body frame with it; the camera and the scene are in the body frame."""

    def __post_init__(self) -> None:
        check_url(self.mavlink_url)
        check_flavour(self.flavour)
        if self.gimbal not in ("ideal", "realistic"):
            raise ConfigError(f"gimbal must be 'ideal' or 'realistic', got {self.gimbal!r}")
        if not (math.isfinite(self.lockstep_timeout_s) and self.lockstep_timeout_s > 0):
            raise ConfigError(f"lockstep_timeout_s must be > 0, got {self.lockstep_timeout_s}")
        if not (math.isfinite(self.speed) and self.speed > 0):
            raise ConfigError(f"speed must be > 0, got {self.speed}")
        if self.max_frames is not None and self.max_frames < 1:
            raise ConfigError(f"max_frames must be >= 1 or None, got {self.max_frames}")
        if self.video_url is not None:
            parse_video_url(self.video_url)
        if self.signing_key_path is not None:
            read_signing_key(self.signing_key_path)  # ConfigError naming the file
        for name in ("initial_pitch_deg", "initial_yaw_deg", "attitude_rate_hz", "status_rate_hz", "vehicle_yaw_deg"):
            if not math.isfinite(getattr(self, name)):
                raise ConfigError(f"{name} must be finite, got {getattr(self, name)}")
        if not 1 <= self.system_id <= 255:
            raise ConfigError(f"system_id must be 1..255, got {self.system_id}")


__all__ = ["SitlConfig"]
