"""The SITL's MAVLink vocabulary: ids as plain ints, decoded messages in and out, reactions, drop reasons.

Only :mod:`sitl.mav` imports pymavlink; everything else speaks these plain values. The numbers are
the ones of MAVLink's ``common.xml``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import Enum
from typing import Any, Literal

from sitl.gimbal import Setpoint

Level = Literal["debug", "info", "warning", "error"]

# --- components and heartbeats ----------------------------------------------------------------
MANAGER_COMPID = 1  # MAV_COMP_ID_AUTOPILOT1: the autopilot is the gimbal manager
DEVICE_COMPID = 154  # MAV_COMP_ID_GIMBAL

MAV_TYPE_QUADROTOR = 2
MAV_TYPE_GIMBAL = 26
MAV_AUTOPILOT_ARDUPILOTMEGA = 3
MAV_AUTOPILOT_PX4 = 12
MAV_AUTOPILOT_INVALID = 8
MAV_STATE_ACTIVE = 4
MAV_MODE_FLAG_CUSTOM_MODE_ENABLED = 1

# --- command results ----------------------------------------------------------------------------
MAV_RESULT_ACCEPTED = 0
MAV_RESULT_TEMPORARILY_REJECTED = 1
MAV_RESULT_DENIED = 2
MAV_RESULT_UNSUPPORTED = 3
MAV_RESULT_FAILED = 4
MAV_RESULT_NAMES = {0: "ACCEPTED", 1: "TEMPORARILY_REJECTED", 2: "DENIED", 3: "UNSUPPORTED", 4: "FAILED"}

# --- commands and messages ----------------------------------------------------------------------
CMD_DO_MOUNT_CONFIGURE = 204
CMD_DO_MOUNT_CONTROL = 205
CMD_SET_MESSAGE_INTERVAL = 511
CMD_REQUEST_MESSAGE = 512
CMD_REQUEST_AUTOPILOT_CAPABILITIES = 520
CMD_DO_GIMBAL_MANAGER_PITCHYAW = 1000
CMD_DO_GIMBAL_MANAGER_CONFIGURE = 1001

MSG_HEARTBEAT = 0
MSG_ATTITUDE = 30
MSG_LOCAL_POSITION_NED = 32
MSG_GLOBAL_POSITION_INT = 33
MSG_AUTOPILOT_VERSION = 148
MSG_CAMERA_INFORMATION = 259
MSG_VIDEO_STREAM_INFORMATION = 269
MSG_GIMBAL_MANAGER_INFORMATION = 280
MSG_GIMBAL_MANAGER_STATUS = 281
MSG_GIMBAL_MANAGER_SET_ATTITUDE = 282
MSG_GIMBAL_DEVICE_INFORMATION = 283
MSG_GIMBAL_DEVICE_ATTITUDE_STATUS = 285
MSG_GIMBAL_MANAGER_SET_PITCHYAW = 287
VEHICLE_STREAMS = (MSG_ATTITUDE, MSG_GLOBAL_POSITION_INT, MSG_LOCAL_POSITION_NED)
"""What the autopilot streams about the vehicle itself (from compid 1)."""
STREAMABLE = (MSG_GIMBAL_MANAGER_STATUS, MSG_GIMBAL_DEVICE_ATTITUDE_STATUS, *VEHICLE_STREAMS)

# --- gimbal flags and capabilities --------------------------------------------------------------
FLAG_RETRACT = 1
FLAG_NEUTRAL = 2
FLAG_ROLL_LOCK = 4
FLAG_PITCH_LOCK = 8
FLAG_YAW_LOCK = 16
FLAG_YAW_IN_VEHICLE_FRAME = 32
FLAG_YAW_IN_EARTH_FRAME = 64

CAP_HAS_RETRACT = 1
CAP_HAS_NEUTRAL = 2
CAP_HAS_PITCH_AXIS = 32
CAP_HAS_PITCH_FOLLOW = 64
CAP_HAS_PITCH_LOCK = 128
CAP_HAS_YAW_AXIS = 256
CAP_HAS_YAW_FOLLOW = 512
CAP_HAS_YAW_LOCK = 1024
DEVICE_CAPS = (
    CAP_HAS_RETRACT
    | CAP_HAS_NEUTRAL
    | CAP_HAS_PITCH_AXIS
    | CAP_HAS_PITCH_FOLLOW
    | CAP_HAS_PITCH_LOCK
    | CAP_HAS_YAW_AXIS
    | CAP_HAS_YAW_FOLLOW
    | CAP_HAS_YAW_LOCK
)
"""GIMBAL_DEVICE_CAP_FLAGS and GIMBAL_MANAGER_CAP_FLAGS share these low bits (common.xml)."""

# --- camera, protocol, mount --------------------------------------------------------------------
CAMERA_CAP_FLAGS_HAS_VIDEO_STREAM = 256
VIDEO_STREAM_TYPE_TCP_MPEG = 2
VIDEO_STREAM_STATUS_FLAGS_RUNNING = 1
MAV_PROTOCOL_CAPABILITY_COMMAND_INT = 8
MAV_PROTOCOL_CAPABILITY_MAVLINK2 = 8192
MAV_PROTOCOL_CAPABILITY_COMPONENT_IMPLEMENTS_GIMBAL_MANAGER = 262144

MOUNT_RETRACT, MOUNT_NEUTRAL, MOUNT_MAVLINK_TARGETING, MOUNT_RC_TARGETING, MOUNT_GPS_POINT = 0, 1, 2, 3, 4
MOUNT_SYSID_TARGET, MOUNT_HOME_LOCATION = 5, 6

MAV_PARAM_TYPE_INT16 = 4
MAV_PARAM_TYPE_REAL32 = 9


# --- field values -------------------------------------------------------------------------------
def is_nan(v: Any) -> bool:
    """True for a float NaN (the MAVLink "no value" of a float field)."""
    return isinstance(v, float) and math.isnan(v)


def is_finite(v: Any) -> bool:
    """True for a finite int or float."""
    return isinstance(v, int | float) and math.isfinite(v)


# --- value objects --------------------------------------------------------------------------------
@dataclass(frozen=True, slots=True)
class Incoming:
    """One decoded message: its type name (``"COMMAND_LONG"``), sender and fields.

    ``link`` is the SITL MAVLink port it came in on (0: the first ``--mavlink``): replies go back
    there, and each port keeps its own stream intervals, as an autopilot's serial ports do.
    """

    msg_type: str
    src_system: int
    src_component: int
    fields: Mapping[str, Any]
    link: int = 0


@dataclass(frozen=True, slots=True)
class Outgoing:
    """A message to send: type name, encoder fields, and the SITL component that sends it."""

    msg_type: str
    fields: Mapping[str, Any]
    src_component: int = MANAGER_COMPID


@dataclass(frozen=True, slots=True)
class AttitudeSample:
    """The gimbal state the manager reports (yaw relative to the vehicle), and the vehicle's heading then.

    ``vehicle_yaw_deg`` None: the heading of :attr:`sitl.manager.ManagerConfig.vehicle_yaw_deg`.
    """

    pitch_deg: float
    yaw_deg: float
    pitch_rate_deg_s: float = 0.0
    yaw_rate_deg_s: float = 0.0
    vehicle_yaw_deg: float | None = None
    vehicle_yaw_rate_deg_s: float = 0.0


class DropReason(Enum):
    """Why the SITL ignored a message (or a command's setpoint). Values are stable short names."""

    OTHER_TARGET = "other_target"
    """A command or setpoint addressed to another system or component."""
    UNKNOWN_DEVICE = "unknown_device"
    """A ``gimbal_device_id`` that names no gimbal of ours."""
    NOT_PRIMARY = "not_primary"
    """A setpoint the flavour takes only from the primary controller (px4: 282 and 1000)."""
    NOT_HANDLED = "not_handled"
    """A message the flavour does not handle at all (px4: 287)."""
    ANGLE_AND_RATE = "angle_and_rate"
    """Angles and rates in one setpoint, which the flavour ignores (ardupilot: 287 and 282)."""
    PARTIAL_SETPOINT = "partial_setpoint"
    """Neither both angles nor both rates nor nothing (ardupilot: 287)."""
    MALFORMED = "malformed"
    """Missing or unusable fields."""


@dataclass
class Reaction:
    """What handling one message produced."""

    replies: list[Outgoing] = field(default_factory=list)
    setpoint: Setpoint | None = None
    answered: bool = False
    """A gimbal setpoint (287/282/1000/205) addressed to us arrived: lock-step may go on."""
    events: list[tuple[Level, str]] = field(default_factory=list)
    dropped: DropReason | None = None
    """Why the message was ignored, or None."""
    detail: str = ""
    """A human account of the drop for the logs (which message, which value)."""

    def drop(self, reason: DropReason, detail: str) -> None:
        """Mark the message as ignored."""
        self.dropped = reason
        self.detail = detail
