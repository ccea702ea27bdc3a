"""How often the SITL streams 281, 285 and the vehicle's ATTITUDE, GLOBAL_POSITION_INT and LOCAL_POSITION_NED.

Each stream runs at the flavour's default until SET_MESSAGE_INTERVAL (511) changes it: an interval
in microseconds, 0 = back to the default, -1 = off; anything else (< -1, non-finite) is FAILED.
"""

from __future__ import annotations

from sitl.flavours import FlavourRules
from sitl.messages import (
    MAV_RESULT_ACCEPTED,
    MAV_RESULT_FAILED,
    MSG_ATTITUDE,
    MSG_GIMBAL_DEVICE_ATTITUDE_STATUS,
    MSG_GIMBAL_MANAGER_STATUS,
    MSG_GLOBAL_POSITION_INT,
    MSG_LOCAL_POSITION_NED,
    is_finite,
)


class StreamIntervals:
    """The SET_MESSAGE_INTERVAL state of the streamed messages."""

    def __init__(
        self,
        rules: FlavourRules,
        *,
        attitude_rate_hz: float,
        status_rate_hz: float,
        vehicle_attitude_rate_hz: float = 10.0,
        position_rate_hz: float = 5.0,
    ) -> None:
        self._rules = rules
        self._configured_hz = {
            MSG_GIMBAL_DEVICE_ATTITUDE_STATUS: attitude_rate_hz,
            MSG_GIMBAL_MANAGER_STATUS: status_rate_hz,
            MSG_ATTITUDE: vehicle_attitude_rate_hz,
            MSG_GLOBAL_POSITION_INT: position_rate_hz,
            MSG_LOCAL_POSITION_NED: position_rate_hz,
        }
        self._intervals_us: dict[int, int] = {}

    def default_interval_s(self, msg_id: int) -> float:
        """The flavour's interval of a streamed message (KeyError for a message that is not streamed)."""
        return self._rules.default_interval_s(msg_id, self._configured_hz[msg_id])

    def interval_s(self, msg_id: int) -> float | None:
        """Current interval of a streamed message in seconds, None when switched off."""
        us = self._intervals_us.get(msg_id, 0)
        if us < 0:
            return None
        if us == 0:
            return self.default_interval_s(msg_id)
        return us / 1e6

    def set(self, msg_id: int, interval_us: float) -> int:
        """SET_MESSAGE_INTERVAL param 2 for ``msg_id``; returns the MAV_RESULT."""
        if not is_finite(interval_us):
            return MAV_RESULT_FAILED
        us = int(interval_us)
        if us < -1:
            return MAV_RESULT_FAILED
        self._intervals_us[msg_id] = us
        return MAV_RESULT_ACCEPTED
