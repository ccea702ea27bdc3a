"""ArduPilot's gimbal manager, as the SITL reproduces it (libraries/AP_Mount, AP_Mount.cpp / AP_Mount_Backend.cpp).

287, 282, 1000 and 205 are accepted from anyone: 1001 is optional, only stored and reported in
281. AP reports instance+1 = 1 as ``gimbal_device_id`` in 280/281/283/285, all from the autopilot
(compid 1). YAW_LOCK makes a setpoint's yaw earth-frame (``yaw_is_earth_frame``), held against the
vehicle's turns by the backend (``MountAngleTarget::get_bf_yaw``); 285 always carries the yaw in the
vehicle frame: ROLL_LOCK | PITCH_LOCK | YAW_IN_VEHICLE_FRAME, plus YAW_LOCK while the target is
earth-frame, and ``delta_yaw`` NaN (``AP_Mount_Backend::get_gimbal_device_flags`` and
``send_gimbal_device_attitude_status``: the servo backend of AP's own SITL has no attitude deltas).

Streams go by group at the SRx / MAVx rates a ground station sets (GCS_MAVLink_Parameters.cpp):
ATTITUDE in EXTRA1, GLOBAL_POSITION_INT and LOCAL_POSITION_NED in POSITION, 285 in EXTRA3; Copter's own
defaults are 0 and the ground station asks (MAVProxy one rate for all), so the SITL takes the rates it
is configured with.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from types import MappingProxyType

from sitl.flavours.base import Decision, FlavourRules, yaw_lock_of
from sitl.gimbal import AngleSetpoint, RateSetpoint
from sitl.messages import (
    MANAGER_COMPID,
    MAV_AUTOPILOT_ARDUPILOTMEGA,
    MAV_PARAM_TYPE_INT16,
    MAV_RESULT_ACCEPTED,
    MAV_RESULT_FAILED,
    DropReason,
    is_finite,
    is_nan,
)
from uav_tracker.geometry.angles import FULL_TURN_DEG, HALF_TURN_DEG
from uav_tracker.types import AngleLimits

RATE_TIMEOUT_S = 3.0


class ArduPilotRules(FlavourRules):
    """ArduPilot: one component, setpoints from anyone, strict angle-or-rate readings."""

    name = "ardupilot"

    autopilot_type = MAV_AUTOPILOT_ARDUPILOTMEGA
    manager_device_id = 1
    status_source = (MANAGER_COMPID, 1)
    device_ids = frozenset({0, 1})
    """0 = the primary mount, 1 = the first mount; anything else addresses a mount that does not
    exist: commands get FAILED, messages are ignored."""

    cannot_send_result = MAV_RESULT_FAILED
    """handle_command_request_message answers FAILED for a message it cannot send."""
    unknown_device_result = MAV_RESULT_FAILED

    mount_limits = AngleLimits(pitch_min_deg=-90.0, pitch_max_deg=20.0, yaw_min_deg=-180.0, yaw_max_deg=180.0)
    """Angles are clamped to the mount limits (MNT1_PITCH_MIN/MAX default -90..20)."""
    rate_timeout_s = RATE_TIMEOUT_S
    """Rate targets stop 3 s after the last rate command (applied by the gimbal model)."""
    limit_params = MappingProxyType(
        {
            "MNT1_PITCH_MIN": "pitch_min_deg",
            "MNT1_PITCH_MAX": "pitch_max_deg",
            "MNT1_YAW_MIN": "yaw_min_deg",
            "MNT1_YAW_MAX": "yaw_max_deg",
        }
    )
    """AP_Mount_Params; the backend clamps every target to them and 280 reports them."""
    limit_param_type = MAV_PARAM_TYPE_INT16
    """Whole degrees: AP_Mount_Params.h declares them AP_Int16, so a PARAM_SET of -31.22 leaves -31
    (AP_Param::set_float: nudged 0.01 away from zero, then truncated towards it)."""

    earth_frame_status = False

    def default_interval_s(self, msg_id: int, configured_rate_hz: float) -> float:
        """The configured rate (SRx_EXTRA3 for 285, SRx_EXTRA1 for ATTITUDE, SRx_POSITION for the positions)."""
        return 1.0 / configured_rate_hz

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
        """1001 only stores the primary controller: -2 = the caller, -3 = release if the caller is in control.

        p1/p2 outside -3..255 or an unknown device id (p7) -> FAILED; p3/p4 are ignored and the
        secondary controller is always reported as 0 (send_gimbal_manager_status).
        """
        if (int(p7) if is_finite(p7) else -1) not in self.device_ids:
            return MAV_RESULT_FAILED, None
        if p1 < -3 or p1 > 255 or p2 < -3 or p2 > 255:
            return MAV_RESULT_FAILED, None
        s = int(p1)
        if s == -1:
            return MAV_RESULT_ACCEPTED, None
        if s == -2:
            return MAV_RESULT_ACCEPTED, sender
        if s == -3:
            return MAV_RESULT_ACCEPTED, ((0, 0) if primary == sender else None)
        return MAV_RESULT_ACCEPTED, (int(p1), max(int(p2), 0))

    def pitchyaw_command(self, pitch: float, yaw: float, pitch_rate: float, yaw_rate: float, flags: int) -> Decision:
        """Both p1/p2 non-NaN -> angles (rates ignored); else both p3/p4 non-NaN -> rates [deg/s].

        All NaN -> YAW_LOCK state only, ACCEPTED; a partial set -> FAILED.
        """
        lock = yaw_lock_of(flags)
        if not is_nan(pitch) and not is_nan(yaw):
            return Decision(AngleSetpoint(pitch, yaw), yaw_lock=lock)
        if not is_nan(pitch_rate) and not is_nan(yaw_rate):
            return Decision(RateSetpoint(pitch_rate, yaw_rate), yaw_lock=lock)
        if all(is_nan(v) for v in (pitch, yaw, pitch_rate, yaw_rate)):
            return Decision(yaw_lock=lock)
        return Decision(result=MAV_RESULT_FAILED)

    def set_pitchyaw(self, pitch: float, yaw: float, pitch_rate: float, yaw_rate: float, flags: int) -> Decision:
        """287: angles and rates all non-NaN -> ignored ("do not allow both angle and rate").

        So angles must come with NaN rates -- **287 with angles and zero rates is ignored**. Else
        both angles non-NaN -> angle target; else both rates non-NaN -> rate target; all four NaN ->
        only the yaw-lock state changes; anything else does nothing.
        """
        values = (pitch, yaw, pitch_rate, yaw_rate)
        if not any(math.isnan(v) for v in values):
            return Decision(
                dropped=DropReason.ANGLE_AND_RATE,
                detail="287 with both angles and rates (ardupilot ignores it; send NaN rates)",
            )
        lock = yaw_lock_of(flags)
        if not math.isnan(pitch) and not math.isnan(yaw):
            return Decision(AngleSetpoint(math.degrees(pitch), math.degrees(yaw)), yaw_lock=lock)
        if not math.isnan(pitch_rate) and not math.isnan(yaw_rate):
            return Decision(RateSetpoint(math.degrees(pitch_rate), math.degrees(yaw_rate)), yaw_lock=lock)
        if all(math.isnan(v) for v in values):
            return Decision(yaw_lock=lock)
        return Decision(dropped=DropReason.PARTIAL_SETPOINT, detail="287 with a partial angle/rate set")

    def set_attitude(self, q: Sequence[float], rates: Sequence[float], flags: int) -> Decision:
        """282: a quaternion with no NaN and rates with no NaN together -> ignored; else the common reading."""
        if not any(math.isnan(v) for v in q) and not any(math.isnan(v) for v in rates):
            return Decision(
                dropped=DropReason.ANGLE_AND_RATE, detail="282 with both attitude and rates (ardupilot ignores it)"
            )
        return self.attitude_target(q, rates, flags)

    def mount_targets_ok(self, pitch: float, roll: float, yaw: float) -> bool:
        """MAVLINK_TARGETING: |pitch| > 90, |roll| > 180 or |yaw| > 360 -> FAILED (it catches centidegrees)."""
        return not (abs(pitch) > 90 or abs(roll) > 180 or abs(yaw) > 360)

    def mount_gps_point_ok(self, p: Sequence[float]) -> bool:
        """GPS_POINT with lat/lon in p1/p2 (the AP-4.2 bug) instead of x/y (p5/p6) -> FAILED."""
        return not (p[0] != 0 and p[1] != 0 and p[4] == 0 and p[5] == 0)

    def wrap_yaw_deg(self, yaw: float) -> float:
        """AP_Mount_Backend::set_angle_target wraps body-frame yaw first, its own way (> 180 -> -360).

        "Custom wrap code (instead of wrap_180) to better handle yaw of <= -180": +180 itself and anything
        below -180 are left for the clamp, unlike :func:`~uav_tracker.geometry.angles.wrap_deg`.
        """
        return yaw - FULL_TURN_DEG if yaw > HALF_TURN_DEG else yaw
