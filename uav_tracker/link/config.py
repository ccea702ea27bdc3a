"""The MAVLink link's configuration: how to reach the autopilot and how to talk to its gimbal manager."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

from uav_tracker.errors import ConfigError
from uav_tracker.link.heartbeat import DEFAULT_HEARTBEAT_TIMEOUT_S
from uav_tracker.link.wire import parse_url
from uav_tracker.types import AngleLimits

ProtocolChoice = Literal["auto", "v2", "legacy"]
PROTOCOLS: tuple[str, ...] = ("auto", "v2", "legacy")


@dataclass(frozen=True, kw_only=True)
class MavlinkLinkConfig:
    """How to reach the autopilot and how to talk to its gimbal manager.

    ``system_id``/``component_id`` are ours: an onboard computer shares the vehicle's sysid (1) and
    uses MAV_COMP_ID_ONBOARD_COMPUTER (191). ``protocol``: ``auto`` picks v2 and falls back to legacy
    mount control when the manager does not answer or refuses; ``v2`` refuses to fall back.
    ``url`` is checked here (:func:`uav_tracker.link.wire.parse_url`): a bad scheme, host or port is
    one ConfigError naming the URL, before anything opens.
    """

    url: str
    system_id: int = 1
    component_id: int = 191
    protocol: ProtocolChoice = "auto"
    target_system: int | None = None
    """Autopilot sysid to use; None = the first autopilot heard."""
    heartbeat_interval_s: float = 1.0
    heartbeat_timeout_s: float = DEFAULT_HEARTBEAT_TIMEOUT_S
    """No autopilot HEARTBEAT for this long -> LOST (PX4 and ArduPilot heartbeat at 1 Hz: the default, 3 s,
    is three missed beats)."""
    command_timeout_s: float = 0.5
    retries: int = 3
    attitude_rate_hz: float = 20.0
    status_rate_hz: float = 5.0
    signing_key_path: str | None = None
    baud: int = 115200
    default_limits: AngleLimits = field(default_factory=AngleLimits)
    reclaim_control: bool = True
    """Take primary control again when the manager reports nobody holds it (after we yielded)."""
    control_on_connect: bool = True
    """False: ``connect`` finds the autopilot and its gimbal but takes no control and the link is
    IDLE (sends nothing) until ``take_control()`` -- ``run --start idle``, tracking switched on from
    the ground station."""

    def __post_init__(self) -> None:
        parse_url(self.url)
        if self.protocol not in PROTOCOLS:
            raise ConfigError(f"protocol must be one of {PROTOCOLS}, got {self.protocol!r}")
        for name in ("system_id", "component_id"):
            v = getattr(self, name)
            if not 1 <= v <= 255:
                raise ConfigError(f"{name} must be in 1..255, got {v}")
        for name in (
            "heartbeat_interval_s",
            "heartbeat_timeout_s",
            "command_timeout_s",
            "attitude_rate_hz",
            "status_rate_hz",
        ):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ConfigError(f"{name} must be a positive number, got {v}")
        if self.retries < 0:
            raise ConfigError(f"retries must be >= 0, got {self.retries}")
        if self.baud <= 0:
            raise ConfigError(f"baud must be positive, got {self.baud}")

    @property
    def own_id(self) -> tuple[int, int]:
        """``(system_id, component_id)``: who we are on the bus."""
        return (self.system_id, self.component_id)


__all__ = ["PROTOCOLS", "MavlinkLinkConfig", "ProtocolChoice"]
