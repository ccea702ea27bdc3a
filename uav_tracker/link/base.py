"""The gimbal-link seam: one small ABC with a lifecycle. SITL and hardware both sit behind it."""

from __future__ import annotations

from abc import ABC, abstractmethod
from enum import StrEnum

from uav_tracker.types import AngleLimits, GimbalAttitude, MotionCommand


class LinkState(StrEnum):
    """What the status line and the log report about the link."""

    DISCONNECTED = "disconnected"
    CONNECTING = "connecting"
    READY = "ready"  # autopilot found, gimbal manager known, allowed to command
    NO_CONTROL = "no-control"  # another system holds primary control: we yield
    LOST = "lost"  # no heartbeat for the timeout: commanding stopped


class GimbalLink(ABC):
    """``connect()`` -> ``attitude()``/``send()``... -> ``disconnect()``; also a context manager."""

    @abstractmethod
    def connect(self, timeout_s: float = 10.0) -> None:
        """Find the autopilot and its gimbal, take control; raise LinkError/GimbalRefusedError when it cannot."""

    @property
    @abstractmethod
    def state(self) -> LinkState:
        """Current link state."""

    @abstractmethod
    def limits(self) -> AngleLimits:
        """Angle limits the gimbal manager reported (or the configured defaults)."""

    @abstractmethod
    def attitude(self) -> GimbalAttitude | None:
        """The latest reported gimbal attitude, or None before the first report."""

    @abstractmethod
    def wait_attitude(self, newer_than_ms: int, timeout_s: float) -> GimbalAttitude | None:
        """Block until an attitude with ``time_boot_ms >= newer_than_ms`` arrives (or timeout)."""

    @abstractmethod
    def send(self, command: MotionCommand) -> MotionCommand | None:
        """Send a setpoint; return what was actually sent (after clamping), None when not allowed now."""

    @abstractmethod
    def disconnect(self) -> None:
        """Release gimbal control and close; idempotent."""

    def __enter__(self) -> GimbalLink:
        self.connect()
        return self

    def __exit__(self, *exc: object) -> None:
        self.disconnect()
