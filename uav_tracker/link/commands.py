"""COMMAND_LONG out, COMMAND_ACK back: ack matching, retries, and a readable reason for a refusal.

The MAVLink command protocol (https://mavlink.io/en/services/command.html): a command is resent
when no ack arrives within the timeout, with ``confirmation`` raised by one per try (so the receiver
can tell a retry from a new command); ``IN_PROGRESS`` extends the wait; ``TEMPORARILY_REJECTED``
is retried while tries are left; any other result is final.

:class:`CommandChannel` shares the link's condition variable: the reader thread hands every
COMMAND_ACK addressed to us to :meth:`CommandChannel.offer` and notifies the condition, the caller
of :meth:`CommandChannel.send` waits on it. The autopilot's recent STATUSTEXT lines (PX4 and
ArduPilot say *why* they refuse there, not in the ack) are appended to the refusal reason.
"""

from __future__ import annotations

import logging
import threading
import time
from collections import deque
from collections.abc import Callable
from typing import Any

from uav_tracker.link import wire

log = logging.getLogger(__name__)

RESULT_NAMES = {
    wire.MAV_RESULT_ACCEPTED: "ACCEPTED",
    wire.MAV_RESULT_TEMPORARILY_REJECTED: "TEMPORARILY_REJECTED",
    wire.MAV_RESULT_DENIED: "DENIED",
    wire.MAV_RESULT_UNSUPPORTED: "UNSUPPORTED",
    wire.MAV_RESULT_FAILED: "FAILED",
    wire.MAV_RESULT_IN_PROGRESS: "IN_PROGRESS",
}
COMMAND_NAMES = {
    wire.MAV_CMD_REQUEST_MESSAGE: "REQUEST_MESSAGE",
    wire.MAV_CMD_SET_MESSAGE_INTERVAL: "SET_MESSAGE_INTERVAL",
    wire.MAV_CMD_DO_GIMBAL_MANAGER_CONFIGURE: "DO_GIMBAL_MANAGER_CONFIGURE",
    wire.MAV_CMD_DO_MOUNT_CONTROL: "DO_MOUNT_CONTROL",
}
_STATUSTEXT_MAX_AGE_NS = 2_000_000_000  # a STATUSTEXT older than this does not explain an ack


class _AckSlot:
    __slots__ = ("ack", "command")

    def __init__(self, command: int) -> None:
        self.command = command
        self.ack: Any = None


class CommandChannel:
    """Sends COMMAND_LONGs and waits for their acks; thread-safe, one waiter list per command id.

    ``cond`` is the link's condition (the reader notifies it), ``stop`` ends every wait at once,
    ``send_msg`` puts a message on the wire, ``builder`` is a MAVLink protocol object whose
    ``command_long_encode`` builds the messages (:func:`uav_tracker.link.wire.mavlink2_protocol`).
    """

    def __init__(
        self,
        *,
        builder: Any,
        send_msg: Callable[[Any], None],
        cond: threading.Condition,
        stop: threading.Event,
        timeout_s: float,
        retries: int,
    ) -> None:
        self._builder = builder
        self._send_msg = send_msg
        self._cond = cond
        self._stop = stop
        self.timeout_s = timeout_s
        self.retries = retries
        self._waiters: dict[int, list[_AckSlot]] = {}  # guarded by cond
        self._statustext: deque[tuple[int, str]] = deque(maxlen=8)  # guarded by cond

    def send(
        self,
        command: int,
        params: tuple[float, ...],
        *,
        target: tuple[int, int],
        retries: int | None = None,
        confirmation: int = 0,
    ) -> Any:
        """COMMAND_LONG to ``target`` (sysid, compid) with retries; the final COMMAND_ACK, or None on timeout/stop."""
        if self._stop.is_set():
            return None
        retries = self.retries if retries is None else retries
        slot = _AckSlot(command)
        with self._cond:
            self._waiters.setdefault(command, []).append(slot)
        try:
            for attempt in range(retries + 1):
                msg = self._builder.command_long_encode(
                    target[0], target[1], command, min(confirmation + attempt, 255), *params
                )
                self._send_msg(msg)
                deadline = time.monotonic() + self.timeout_s
                with self._cond:
                    while not self._stop.is_set():
                        ack = slot.ack
                        if ack is not None and ack.result != wire.MAV_RESULT_IN_PROGRESS:
                            break
                        if ack is not None:  # IN_PROGRESS: extend the wait
                            slot.ack = None
                            deadline = time.monotonic() + self.timeout_s
                        remaining = deadline - time.monotonic()
                        if remaining <= 0:
                            break
                        self._cond.wait(remaining)
                    ack = slot.ack
                if ack is not None and ack.result != wire.MAV_RESULT_IN_PROGRESS:
                    if ack.result == wire.MAV_RESULT_TEMPORARILY_REJECTED and attempt < retries:
                        slot.ack = None
                        continue
                    return ack
                if self._stop.is_set():
                    return None
                log.debug("no ack for %s (try %d)", COMMAND_NAMES.get(command, command), attempt + 1)
            return None
        finally:
            with self._cond:
                waiters = self._waiters.get(command, [])
                if slot in waiters:
                    waiters.remove(slot)

    def offer(self, ack: Any) -> bool:
        """Give a COMMAND_ACK addressed to us to the senders waiting for it; False when nobody waits.

        Called by the reader thread, which notifies the condition afterwards.
        """
        with self._cond:
            waiters = self._waiters.get(ack.command)
            if not waiters:
                return False
            for slot in waiters:
                slot.ack = ack
            return True

    def note_statustext(self, text: str) -> None:
        """Remember an autopilot STATUSTEXT: it may explain the next refusal."""
        with self._cond:
            self._statustext.append((time.monotonic_ns(), text))

    def describe(self, ack: Any) -> str:
        """``DO_GIMBAL_MANAGER_CONFIGURE -> DENIED (result_param2=..): <latest STATUSTEXT>``."""
        name = COMMAND_NAMES.get(ack.command, str(ack.command))
        reason = f"{name} -> {RESULT_NAMES.get(ack.result, str(ack.result))}"
        if getattr(ack, "result_param2", 0):
            reason += f" (result_param2={ack.result_param2})"
        now = time.monotonic_ns()
        with self._cond:
            texts = [t for (t_ns, t) in self._statustext if now - t_ns < _STATUSTEXT_MAX_AGE_NS]
        if texts:
            reason += f": {texts[-1]}"
        return reason


__all__ = ["COMMAND_NAMES", "RESULT_NAMES", "CommandChannel"]
