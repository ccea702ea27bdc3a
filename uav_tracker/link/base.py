"""The gimbal-link seam: one small ABC with a lifecycle. SITL and hardware both sit behind it.

The contract every link keeps (:func:`uav_tracker.link.checks.check_link` checks it):

* ``state`` is DISCONNECTED before :meth:`GimbalLink.connect` and after
  :meth:`GimbalLink.disconnect`, READY after a successful ``connect`` (IDLE instead for a link
  configured to connect without taking gimbal control);
* :meth:`GimbalLink.take_control` makes an IDLE link READY (or says why it cannot),
  :meth:`GimbalLink.release_control` makes a READY link IDLE: nothing is sent and no gimbal
  control is held until it is taken again;
* :meth:`GimbalLink.send` sends only when READY (else None), clamps angles to :meth:`limits`,
  refuses non-finite angles (None), and returns the :class:`~uav_tracker.types.Sent` record of
  what actually went out: a rate command on a link without rate setpoints goes out as its
  ``target`` angles;
* :meth:`GimbalLink.wait_attitude` never returns an attitude older than ``newer_than_ms``;
* ``disconnect`` is idempotent.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from enum import StrEnum

from uav_tracker.types import AngleLimits, Command, GimbalAttitude, Sent


class LinkState(StrEnum):
    """What the status line and the log report about the link."""

    DISCONNECTED = "disconnected"
    CONNECTING = "connecting"
    READY = "ready"  # autopilot found, gimbal manager known, allowed to command
    IDLE = "idle"  # autopilot and gimbal found, but not commanding and holding no gimbal control
    NO_CONTROL = "no-control"  # another system holds primary control: we yield
    LOST = "lost"  # no heartbeat for the timeout: commanding stopped


class GimbalLink(ABC):
    """``[open()] -> connect()`` -> ``attitude()``/``send()``... -> ``disconnect()``; also a context manager."""

    def open(self) -> None:  # noqa: B027 -- an optional lifecycle step: most links have nothing to do
        """Open the transport without waiting for the peer (``connect`` opens it too); default: nothing.

        A listening link (``udpin``) binds its socket here, so it is ready before the autopilot or
        the SITL starts talking.
        """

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
        """Block until an attitude with ``time_boot_ms >= newer_than_ms`` arrives; None on timeout."""

    @abstractmethod
    def send(self, command: Command) -> Sent | None:
        """Send a setpoint; return what was actually sent (after clamping), None when not sent."""

    def take_control(self) -> str | None:
        """Start commanding (IDLE -> READY): take gimbal control where the protocol has it.

        None when the link commands afterwards, else why it cannot (not connected, autopilot lost,
        control refused). Default: a link without idle or control -- nothing to take.
        """
        return None

    def release_control(self) -> None:  # noqa: B027 -- optional: most links hold no control to release
        """Stop commanding (READY -> IDLE) and release gimbal control; idempotent. Default: nothing."""

    @property
    def protocol(self) -> str | None:
        """The setpoint protocol in use, for logs and the status line (None before connect or if unnamed)."""
        return None

    @abstractmethod
    def disconnect(self) -> None:
        """Release gimbal control and close; idempotent."""

    def __enter__(self) -> GimbalLink:
        self.connect()
        return self

    def __exit__(self, *exc: object) -> None:
        self.disconnect()
