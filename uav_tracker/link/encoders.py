"""Setpoint encoders: one class per MAVLink gimbal protocol, chosen once when the link is discovered.

Each turns an :class:`~uav_tracker.types.AngleCommand` or :class:`~uav_tracker.types.RateCommand`
into the one message that carries it and the :class:`~uav_tracker.types.Sent` record of what that
message says. The rules every encoder keeps (and :func:`uav_tracker.link.checks.check_link` checks):

* angles are clamped to the manager's limits; an angle command with a non-finite angle is not sent
  (None): NaN on the wire means "no change" to a gimbal manager, which is not what a NaN from the
  control law means;
* a rate command whose rate is NaN sends 0 deg/s for that axis (stop, never "keep turning");
* a protocol without rate setpoints (legacy DO_MOUNT_CONTROL) sends the rate command's ``target``
  angles instead, clamped; without a target it sends nothing.

The three protocols (MAVLink gimbal protocol v2, https://mavlink.io/en/services/gimbal_v2.html):

* :class:`MountControlEncoder` -- legacy ``MAV_CMD_DO_MOUNT_CONTROL`` (205) in a COMMAND_LONG:
  degrees, ``MAV_MOUNT_MODE_MAVLINK_TARGETING``; both autopilots still accept it
  (PX4 ``vmount`` / ``gimbal`` input_mavlink, ArduPilot ``AP_Mount::handle_command_do_mount_control``).
* :class:`PitchYawEncoder` -- ``GIMBAL_MANAGER_SET_PITCHYAW`` (287): radians / rad/s, NaN for the
  unused half. ArduPilot's manager (``AP_Mount::handle_gimbal_manager_set_pitchyaw``) takes it;
  PX4's ``gimbal`` module ignores 287 (it only handles 282).
* :class:`AttitudeEncoder` -- ``GIMBAL_MANAGER_SET_ATTITUDE`` (282): a quaternion for angles (NaN
  quaternion for a rate setpoint) plus angular velocities; both major managers accept it.

v2 setpoints carry ``ROLL_LOCK | PITCH_LOCK | YAW_IN_VEHICLE_FRAME``: yaw relative to the vehicle's
nose, as :class:`~uav_tracker.types.AngleCommand` is. A command that names the vehicle's heading it
was computed at (``heading_deg``) goes out locked to North instead: ``ROLL_LOCK | PITCH_LOCK |
YAW_LOCK | YAW_IN_EARTH_FRAME`` with the yaw ``yaw_deg + heading_deg`` (wrapped into +-180), so the
gimbal manager holds that direction while the vehicle turns. Both autopilots take the earth frame
from the YAW_LOCK bit (ArduPilot ``AP_Mount::handle_gimbal_manager_set_pitchyaw`` /
``_set_attitude``: ``yaw_is_earth_frame``; PX4 ``input_mavlink.cpp``: AngleAbsoluteFrame); the
YAW_IN_EARTH_FRAME bit says the same to managers that read the newer flags. The angles are clamped
to the limits in the vehicle frame first (the limits are the mount's). A rate command with a heading
turns an earth-frame direction (the same flags, the rates as they are). Legacy DO_MOUNT_CONTROL has
no yaw lock (ArduPilot: "param3: yaw (body-frame, degrees)"): it sends the vehicle-frame yaw and its
:class:`~uav_tracker.types.Sent` names no heading.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any, ClassVar

from uav_tracker.geometry.angles import wrap_deg
from uav_tracker.geometry.rotations import quaternion_from_euler_deg
from uav_tracker.link import wire
from uav_tracker.types import AngleCommand, AngleLimits, Command, RateCommand, Sent

_NAN = float("nan")
_SETPOINT_FLAGS = (
    wire.GIMBAL_MANAGER_FLAGS_ROLL_LOCK
    | wire.GIMBAL_MANAGER_FLAGS_PITCH_LOCK
    | wire.GIMBAL_MANAGER_FLAGS_YAW_IN_VEHICLE_FRAME
)
_EARTH_SETPOINT_FLAGS = (
    wire.GIMBAL_MANAGER_FLAGS_ROLL_LOCK
    | wire.GIMBAL_MANAGER_FLAGS_PITCH_LOCK
    | wire.GIMBAL_MANAGER_FLAGS_YAW_LOCK
    | wire.GIMBAL_MANAGER_FLAGS_YAW_IN_EARTH_FRAME
)


def _heading(value: float | None, locks: bool) -> float | None:
    """The heading to lock to North with: None unless the protocol can and the value is a finite number."""
    return value if locks and value is not None and math.isfinite(value) else None


@dataclass(frozen=True, kw_only=True, slots=True)
class SetpointTarget:
    """Where setpoints go: the autopilot's sysid, the gimbal manager's compid, the gimbal device id."""

    system_id: int
    component_id: int
    gimbal_device_id: int = 0


class SetpointEncoder(ABC):
    """Encodes commands for one gimbal protocol; :meth:`encode` -> ``(message, Sent)`` or None."""

    msg_id: ClassVar[int]
    """The message or command id that carries the setpoint (``Sent.msg_id``)."""
    protocol: ClassVar[str]
    """Its name in logs and status: ``legacy``, ``v2-287``, ``v2-282``."""
    needs_primary_control: ClassVar[bool]
    """True for the gimbal-manager protocols: take primary control first, yield when another takes it."""
    carries_rates: ClassVar[bool]
    """False: a rate command is sent as its ``target`` angles."""
    locks_yaw: ClassVar[bool] = False
    """True: a command with a ``heading_deg`` goes out with its yaw locked to North (YAW_LOCK)."""

    def __init__(self, target: SetpointTarget) -> None:
        self.target = target

    def encode(self, builder: Any, command: Command, limits: AngleLimits) -> tuple[Any, Sent] | None:
        """The message for ``command`` and the record of what it sends; None when nothing can be sent.

        ``builder`` is a MAVLink protocol object (:func:`uav_tracker.link.wire.mavlink2_protocol`).
        """
        if isinstance(command, RateCommand):
            if self.carries_rates:
                pitch_rate_rad_s = math.radians(_finite_or_zero(command.pitch_rate_deg_s))
                yaw_rate_rad_s = math.radians(_finite_or_zero(command.yaw_rate_deg_s))
                heading = _heading(command.heading_deg, self.locks_yaw)
                sent = RateCommand(
                    pitch_rate_deg_s=math.degrees(pitch_rate_rad_s),
                    yaw_rate_deg_s=math.degrees(yaw_rate_rad_s),
                    heading_deg=heading,
                )
                flags = _SETPOINT_FLAGS if heading is None else _EARTH_SETPOINT_FLAGS
                return self._rate_message(builder, pitch_rate_rad_s, yaw_rate_rad_s, flags), Sent(sent, self.msg_id)
            if command.target is None:
                return None
            command = command.target
        if not (math.isfinite(command.pitch_deg) and math.isfinite(command.yaw_deg)):  # math: no numpy per frame
            return None
        pitch_deg, yaw_deg = limits.clamp(command.pitch_deg, command.yaw_deg)
        heading = _heading(command.heading_deg, self.locks_yaw)
        sent = AngleCommand(pitch_deg=pitch_deg, yaw_deg=yaw_deg, heading_deg=heading)
        if heading is None:
            return self._angle_message(builder, pitch_deg, yaw_deg, _SETPOINT_FLAGS), Sent(sent, self.msg_id)
        earth_yaw_deg = wrap_deg(yaw_deg + heading)
        return self._angle_message(builder, pitch_deg, earth_yaw_deg, _EARTH_SETPOINT_FLAGS), Sent(sent, self.msg_id)

    @abstractmethod
    def _angle_message(self, builder: Any, pitch_deg: float, yaw_deg: float, flags: int) -> Any:
        """The message pointing the gimbal at these (clamped, finite) angles, in the frame ``flags`` say."""

    def _rate_message(self, builder: Any, pitch_rate_rad_s: float, yaw_rate_rad_s: float, flags: int) -> Any:
        """The message turning the gimbal at these (finite) rates; only when ``carries_rates``."""
        raise NotImplementedError(f"{self.protocol} carries no rate setpoints")

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.target})"


class MountControlEncoder(SetpointEncoder):
    """Legacy ``MAV_CMD_DO_MOUNT_CONTROL`` (205): pitch and yaw in degrees, MAVLink targeting mode."""

    msg_id = wire.MAV_CMD_DO_MOUNT_CONTROL
    protocol = "legacy"
    needs_primary_control = False
    carries_rates = False

    def _angle_message(self, builder: Any, pitch_deg: float, yaw_deg: float, flags: int) -> Any:
        t = self.target
        return builder.command_long_encode(
            t.system_id,
            t.component_id,
            wire.MAV_CMD_DO_MOUNT_CONTROL,
            0,  # confirmation: a setpoint is never retried
            pitch_deg,  # param1: pitch (deg)
            0.0,  # param2: roll
            yaw_deg,  # param3: yaw (deg)
            0.0,
            0.0,
            0.0,
            float(wire.MAV_MOUNT_MODE_MAVLINK_TARGETING),  # param7: mount mode
        )


class PitchYawEncoder(SetpointEncoder):
    """``GIMBAL_MANAGER_SET_PITCHYAW`` (287): angles in rad with NaN rates, or rates in rad/s with NaN angles."""

    msg_id = wire.MSG_GIMBAL_MANAGER_SET_PITCHYAW
    protocol = "v2-287"
    needs_primary_control = True
    carries_rates = True
    locks_yaw = True

    def _angle_message(self, builder: Any, pitch_deg: float, yaw_deg: float, flags: int) -> Any:
        return self._message(builder, flags, math.radians(pitch_deg), math.radians(yaw_deg), _NAN, _NAN)

    def _rate_message(self, builder: Any, pitch_rate_rad_s: float, yaw_rate_rad_s: float, flags: int) -> Any:
        return self._message(builder, flags, _NAN, _NAN, pitch_rate_rad_s, yaw_rate_rad_s)

    def _message(self, builder: Any, flags: int, pitch: float, yaw: float, pitch_rate: float, yaw_rate: float) -> Any:
        t = self.target
        return builder.gimbal_manager_set_pitchyaw_encode(
            t.system_id, t.component_id, flags, t.gimbal_device_id, pitch, yaw, pitch_rate, yaw_rate
        )


class AttitudeEncoder(SetpointEncoder):
    """``GIMBAL_MANAGER_SET_ATTITUDE`` (282): a quaternion with NaN rates, or a NaN quaternion with rates."""

    msg_id = wire.MSG_GIMBAL_MANAGER_SET_ATTITUDE
    protocol = "v2-282"
    needs_primary_control = True
    carries_rates = True
    locks_yaw = True

    def _angle_message(self, builder: Any, pitch_deg: float, yaw_deg: float, flags: int) -> Any:
        q = quaternion_from_euler_deg(0.0, pitch_deg, yaw_deg)
        return self._message(builder, flags, list(q.wxyz()), _NAN, _NAN, _NAN)

    def _rate_message(self, builder: Any, pitch_rate_rad_s: float, yaw_rate_rad_s: float, flags: int) -> Any:
        # roll rate 0 (roll is locked), q NaN: "no attitude setpoint, follow the rates"
        return self._message(builder, flags, [_NAN, _NAN, _NAN, _NAN], 0.0, pitch_rate_rad_s, yaw_rate_rad_s)

    def _message(
        self, builder: Any, flags: int, q: list[float], roll_rate: float, pitch_rate: float, yaw_rate: float
    ) -> Any:
        t = self.target
        return builder.gimbal_manager_set_attitude_encode(
            t.system_id, t.component_id, flags, t.gimbal_device_id, q, roll_rate, pitch_rate, yaw_rate
        )


def _finite_or_zero(v: float) -> float:
    return v if math.isfinite(v) else 0.0


__all__ = ["AttitudeEncoder", "MountControlEncoder", "PitchYawEncoder", "SetpointEncoder", "SetpointTarget"]
