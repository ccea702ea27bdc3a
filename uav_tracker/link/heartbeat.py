"""When the autopilot counts as lost: its heartbeats against a timeout, on a clock the caller gives. Pure logic.

:class:`HeartbeatWatch` is what :class:`uav_tracker.link.mavlink.MavlinkGimbalLink`'s supervisor
asks: ``beat()`` for each HEARTBEAT of the autopilot, ``check()`` for how long it has been silent,
whether that is longer than the timeout (the link is LOST) and how long until it would be. The
clock is injected (``time.monotonic_ns`` in the link, a fake one in the tests), so hours of
heartbeats are checked in no time.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

from uav_tracker.errors import ConfigError

DEFAULT_HEARTBEAT_TIMEOUT_S = 3.0
"""The one default of every link (``run --heartbeat-timeout``, replay, the bridged loop, the benchmark):
three missed beats at the 1 Hz PX4 and ArduPilot heartbeat. MAVLink's heartbeat guidance is to call a
link lost after several missed beats (four or five on telemetry radios); at 1 s, one late beat on a
busy machine stops the commanding."""


@dataclass(frozen=True, slots=True)
class HeartbeatCheck:
    """The state of the heartbeats at one instant."""

    silence_s: float
    """Since the latest HEARTBEAT."""
    lost: bool
    """``silence_s`` is longer than the timeout."""
    remaining_s: float
    """Until the silence would be longer than the timeout (0 once it is)."""


class HeartbeatWatch:
    """No HEARTBEAT for longer than ``timeout_s`` -> lost; ``clock_ns`` is a monotonic clock in ns.

    Not locked: the caller serialises ``beat`` and ``check`` (the link holds its condition's lock).
    """

    def __init__(self, timeout_s: float, clock_ns: Callable[[], int] = time.monotonic_ns) -> None:
        if not (math.isfinite(timeout_s) and timeout_s > 0):
            raise ConfigError(f"heartbeat timeout must be a positive number of seconds, got {timeout_s}")
        self.timeout_s = timeout_s
        self._clock_ns = clock_ns
        self._last_ns: int | None = None

    @property
    def heard(self) -> bool:
        """At least one HEARTBEAT so far."""
        return self._last_ns is not None

    def beat(self) -> None:
        """A HEARTBEAT arrived now."""
        self._last_ns = self._clock_ns()

    def check(self) -> HeartbeatCheck | None:
        """The silence now and what it means; None before the first HEARTBEAT (nothing to lose yet)."""
        if self._last_ns is None:
            return None
        silence_s = (self._clock_ns() - self._last_ns) / 1e9
        lost = silence_s > self.timeout_s
        return HeartbeatCheck(silence_s, lost, 0.0 if lost else self.timeout_s - silence_s)


__all__ = ["DEFAULT_HEARTBEAT_TIMEOUT_S", "HeartbeatCheck", "HeartbeatWatch"]
