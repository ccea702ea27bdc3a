"""PX4's gimbal manager, as the SITL reproduces it (src/modules/gimbal, input_mavlink.cpp).

The gimbal device is a separate component (154): it heartbeats, answers GIMBAL_DEVICE_INFORMATION
(283) and sends GIMBAL_DEVICE_ATTITUDE_STATUS (285) with ``gimbal_device_id = 0``; the manager
(compid 1) reports ``gimbal_device_id = 154`` in 280/281. PX4 forwards the device's 285 as it is
(``mavlink_receiver`` publishes it with ``received_from_mavlink`` and the GIMBAL_DEVICE_ATTITUDE_STATUS
stream skips those), so its frame is the device's: in yaw lock PX4 sends the device
GIMBAL_DEVICE_SET_ATTITUDE (284) with YAW_LOCK (``output_mavlink.cpp``) and streams it the vehicle's
attitude (AUTOPILOT_STATE_FOR_GIMBAL_DEVICE, ``mavlink_main.cpp`` MAVLINK_MODE_GIMBAL), and the
simulated device then reports the direction it holds relative to North: YAW_IN_EARTH_FRAME | YAW_LOCK
with ``delta_yaw`` = the vehicle's yaw (common.xml GIMBAL_DEVICE_ATTITUDE_STATUS: q_earth =
q_delta_yaw * q_vehicle); in follow it reports YAW_IN_VEHICLE_FRAME. Control is gated: a client must take
primary control with DO_GIMBAL_MANAGER_CONFIGURE (1001) before 282 or 1000 do anything.
DO_MOUNT_CONTROL (205) is not gated by primary control.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from types import MappingProxyType

from sitl.flavours.base import Decision, FlavourRules, yaw_lock_of
from sitl.gimbal import AngleSetpoint, RateSetpoint
from sitl.messages import (
    CMD_DO_GIMBAL_MANAGER_PITCHYAW,
    DEVICE_COMPID,
    MANAGER_COMPID,
    MAV_AUTOPILOT_PX4,
    MAV_RESULT_ACCEPTED,
    MAV_RESULT_DENIED,
    MAV_RESULT_FAILED,
    MSG_ATTITUDE,
    MSG_GIMBAL_DEVICE_ATTITUDE_STATUS,
    MSG_GIMBAL_MANAGER_SET_ATTITUDE,
    MSG_GIMBAL_MANAGER_SET_PITCHYAW,
    MSG_GIMBAL_MANAGER_STATUS,
    MSG_GLOBAL_POSITION_INT,
    MSG_LOCAL_POSITION_NED,
    DropReason,
    is_finite,
)
from uav_tracker.types import AngleLimits

DEFAULT_INTERVALS_S = {
    MSG_GIMBAL_DEVICE_ATTITUDE_STATUS: 1.0,
    MSG_GIMBAL_MANAGER_STATUS: 2.0,
    MSG_ATTITUDE: 1.0 / 15.0,
    MSG_GLOBAL_POSITION_INT: 1.0 / 5.0,
    MSG_LOCAL_POSITION_NED: 1.0,
}
"""285 at 1 Hz, 281 at 0.5 Hz, ATTITUDE at 15 Hz, GLOBAL_POSITION_INT at 5 Hz and LOCAL_POSITION_NED at 1 Hz
unless SET_MESSAGE_INTERVAL says otherwise: a normal-mode link (``Mavlink::configure_streams_to_default``,
MAVLINK_MODE_NORMAL, src/modules/mavlink/mavlink_main.cpp)."""


class Px4Rules(FlavourRules):
    """PX4: a separate gimbal device component, control gated by 1001, no 287."""

    name = "px4"

    autopilot_type = MAV_AUTOPILOT_PX4
    manager_device_id = DEVICE_COMPID
    status_source = (DEVICE_COMPID, 0)
    """MAVSDK matches a 285 with id 0 to the gimbal whose device id equals the sender compid, and it
    ignores 285 with ``gimbal_device_id > 6`` -- so 285 must come from compid 154 with id 0."""
    device_ids = frozenset({0, DEVICE_COMPID})

    ignored_setpoints = MappingProxyType({MSG_GIMBAL_MANAGER_SET_PITCHYAW: "stream 282 instead"})
    """GIMBAL_MANAGER_SET_PITCHYAW (287) is not handled at all (mavlink_receiver has no case for it)."""
    primary_only = frozenset({MSG_GIMBAL_MANAGER_SET_ATTITUDE, CMD_DO_GIMBAL_MANAGER_PITCHYAW})
    """282 from anyone but the primary controller is silently dropped; 1000 gets ACK DENIED."""

    cannot_send_result = MAV_RESULT_DENIED
    unknown_device_result = MAV_RESULT_DENIED

    mount_limits = AngleLimits(pitch_min_deg=-90.0, pitch_max_deg=90.0, yaw_min_deg=-180.0, yaw_max_deg=180.0)
    """PX4's +-90 pitch."""
    rate_timeout_s = None
    """Rate setpoints keep going until replaced."""
    earth_frame_status = True

    def default_interval_s(self, msg_id: int, configured_rate_hz: float) -> float:
        """PX4's own defaults (:data:`DEFAULT_INTERVALS_S`), whatever the SITL was configured with."""
        return DEFAULT_INTERVALS_S[msg_id]

    def configure(
        self,
        p1: float,
        p2: float,
        p7: float,
        *,
        sender: tuple[int, int],
        primary: tuple[int, int],
        own: tuple[int, int],
    ) -> tuple[int, tuple[int, int] | None]:
        """1001 reads only p1/p2 (secondary control and the device id are TODO in PX4).

        -1 = unchanged, -2 = PX4 itself takes control, -3 = release (if the sender is in control),
        0..255 = that sysid/compid. Secondary control is always reported as 0.
        """
        s, c = int(p1), int(p2)
        if s == -1 and c == -1:
            return MAV_RESULT_ACCEPTED, None
        if s == -2 or c == -2:
            return MAV_RESULT_ACCEPTED, (own[0], MANAGER_COMPID)
        if s == -3 or c == -3:
            return MAV_RESULT_ACCEPTED, ((0, 0) if primary == sender else None)
        if 0 <= s <= 255 and 0 <= c <= 255:
            return MAV_RESULT_ACCEPTED, (s, c)
        return MAV_RESULT_FAILED, None

    def pitchyaw_command(self, pitch: float, yaw: float, pitch_rate: float, yaw_rate: float, flags: int) -> Decision:
        """Any finite angle -> angles (a NaN axis keeps its target); else any finite rate -> rates.

        PX4 quirk we reproduce: p3/p4 go on without deg->rad conversion, i.e. they act as rad/s (a
        value of 0.1 means 0.1 rad/s). PX4 issue #26640 (a NaN angle makes the quaternion NaN) is
        NOT reproduced: a NaN axis keeps its current target, per the MAVLink spec.
        """
        lock = yaw_lock_of(flags)
        if is_finite(pitch) or is_finite(yaw):
            return Decision(
                AngleSetpoint(pitch if is_finite(pitch) else None, yaw if is_finite(yaw) else None), yaw_lock=lock
            )
        if is_finite(pitch_rate) or is_finite(yaw_rate):
            return Decision(
                RateSetpoint(
                    math.degrees(pitch_rate) if is_finite(pitch_rate) else 0.0,
                    math.degrees(yaw_rate) if is_finite(yaw_rate) else 0.0,
                ),
                yaw_lock=lock,
            )
        return Decision(yaw_lock=lock)

    def set_pitchyaw(self, pitch: float, yaw: float, pitch_rate: float, yaw_rate: float, flags: int) -> Decision:
        """Not reached through the manager (287 is in :attr:`ignored_setpoints`): PX4 ignores 287."""
        return Decision(dropped=DropReason.NOT_HANDLED, detail="287 not handled by px4")

    def set_attitude(self, q: Sequence[float], rates: Sequence[float], flags: int) -> Decision:
        """282 from the primary: the quaternion if it has no NaN, else the rates."""
        return self.attitude_target(q, rates, flags)

    def mount_targets_ok(self, pitch: float, roll: float, yaw: float) -> bool:
        """PX4 does not range-check 205 angles (they are clamped to the limits)."""
        return True

    def mount_gps_point_ok(self, p: Sequence[float]) -> bool:
        """PX4 takes any GPS_POINT (not simulated: the gimbal holds)."""
        return True

    def wrap_yaw_deg(self, yaw: float) -> float:
        """PX4 clamps the yaw as given."""
        return yaw
