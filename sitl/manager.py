"""Gimbal Protocol v2 manager logic of the SITL, per autopilot flavour. Pure logic: no sockets.

:class:`GimbalManager` takes decoded MAVLink messages (:class:`Incoming`) and returns a
:class:`Reaction`: the replies to send (:class:`Outgoing`, built into MAVLink by :mod:`sitl.mav`),
the gimbal setpoint to apply, and the events to log. It also builds the messages the vehicle
streams (HEARTBEAT, 281, 285) so that everything a client sees follows one flavour's rules.

The rules come from the public sources (see docs/mavlink-gimbal-v2.md in the shared docs):

``px4`` (src/modules/gimbal, input_mavlink.cpp):
  * GIMBAL_MANAGER_SET_PITCHYAW (287) is not handled at all (mavlink_receiver has no case for it).
  * GIMBAL_MANAGER_SET_ATTITUDE (282) from anyone but the primary controller is silently dropped;
    DO_GIMBAL_MANAGER_PITCHYAW (1000) from anyone but the primary gets ACK DENIED. A client must
    take control with DO_GIMBAL_MANAGER_CONFIGURE (1001) first. 1001 reads only p1/p2 (secondary
    and device id are TODO in PX4); -1 = unchanged, -2 = PX4 itself takes control, -3 = release
    (if the sender is in control). Secondary control is always reported as 0.
  * 1000 p3/p4 rates are passed on without deg->rad conversion (a PX4 quirk we reproduce: a
    value of 0.1 means 0.1 rad/s). PX4 issue #26640 (a NaN angle makes the quaternion NaN) is NOT
    reproduced: a NaN axis keeps its current target, per the MAVLink spec.
  * DO_MOUNT_CONTROL (205) is not gated by primary control.
  * Streams: 285 at 1 Hz and 281 at 0.5 Hz unless SET_MESSAGE_INTERVAL says otherwise.
  * The gimbal device is a separate component (154): it heartbeats, answers
    GIMBAL_DEVICE_INFORMATION (283) and sends GIMBAL_DEVICE_ATTITUDE_STATUS (285) with
    ``gimbal_device_id = 0``; the manager (compid 1) reports ``gimbal_device_id = 154`` in 280/281.
    MAVSDK matches a 285 with id 0 to the gimbal whose device id equals the sender compid, and it
    ignores 285 with ``gimbal_device_id > 6`` -- so 285 must come from compid 154 with id 0.

``ardupilot`` (libraries/AP_Mount, AP_Mount.cpp / AP_Mount_Backend.cpp):
  * 287, 282, 1000 and 205 are accepted from anyone; 1001 is optional, only stored and reported in
    281 (-2 = the caller, -3 = release if the caller is in control, p1/p2 outside -3..255 -> FAILED);
    p3/p4 are ignored and the secondary controller is always reported as 0 (send_gimbal_manager_status).
  * ``gimbal_device_id``: 0 = the primary mount, 1 = the first mount; anything else addresses a
    mount that does not exist: commands get FAILED, messages are ignored. AP reports instance+1 = 1
    in 280/281/283/285, all from the autopilot (compid 1).
  * 287: if pitch, yaw, pitch_rate and yaw_rate are all non-NaN the message is ignored ("do not
    allow both angle and rate"), so angles must come with NaN rates -- **287 with angles and zero
    rates is ignored**. Else both angles non-NaN -> angle target; else both rates non-NaN -> rate
    target; all four NaN -> only the yaw-lock state changes; anything else does nothing.
  * 282: a quaternion with no NaN and rates with no NaN together -> ignored; q without NaN ->
    angle target; otherwise the rates (NaN components are treated as 0 here, AP would pass NaN on).
  * 1000: both p1/p2 non-NaN -> angles (rates ignored); else both p3/p4 non-NaN -> rates [deg/s];
    all NaN -> yaw-lock state only, ACCEPTED; a partial set -> FAILED.
  * Rate targets stop 3 s after the last rate command (applied by the gimbal model).
  * Angles are clamped to the mount limits (MNT1_PITCH_MIN/MAX default -90..20).
  * 205 in MAVLINK_TARGETING: |pitch| > 90, |roll| > 180 or |yaw| > 360 -> FAILED (it catches
    centidegrees); RETRACT/NEUTRAL/RC_TARGETING/HOME_LOCATION just set the mode; GPS_POINT with
    lat/lon in p1/p2 instead of x/y -> FAILED; other modes -> FAILED.
  * The vehicle hovers with heading 0 (North), so body-frame and earth-frame yaw coincide and
    YAW_LOCK only changes the reported flags.

Both flavours: every command addressed to us gets a COMMAND_ACK (UNSUPPORTED for commands we do
not implement); commands and setpoints for another system or component are ignored (counted).
A REQUEST_MESSAGE / SET_MESSAGE_INTERVAL for a message we cannot send gets DENIED (px4) or FAILED
(ardupilot's handle_command_request_message). Non-finite values never reach the attitude.
"""

from __future__ import annotations

import math
import re
from collections import Counter
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

from sitl.gimbal import AngleSetpoint, RateSetpoint, Setpoint
from uav_tracker.errors import ConfigError
from uav_tracker.types import AngleLimits

Flavour = Literal["px4", "ardupilot"]
Level = Literal["debug", "info", "warning", "error"]

# --- MAVLink constants (plain ints: only sitl/mav.py imports pymavlink) -----------------------
MANAGER_COMPID = 1  # MAV_COMP_ID_AUTOPILOT1: the autopilot is the gimbal manager
DEVICE_COMPID = 154  # MAV_COMP_ID_GIMBAL

MAV_TYPE_QUADROTOR = 2
MAV_TYPE_GIMBAL = 26
MAV_AUTOPILOT_ARDUPILOTMEGA = 3
MAV_AUTOPILOT_PX4 = 12
MAV_AUTOPILOT_INVALID = 8
MAV_STATE_ACTIVE = 4
MAV_MODE_FLAG_CUSTOM_MODE_ENABLED = 1

MAV_RESULT_ACCEPTED = 0
MAV_RESULT_TEMPORARILY_REJECTED = 1
MAV_RESULT_DENIED = 2
MAV_RESULT_UNSUPPORTED = 3
MAV_RESULT_FAILED = 4
MAV_RESULT_NAMES = {0: "ACCEPTED", 1: "TEMPORARILY_REJECTED", 2: "DENIED", 3: "UNSUPPORTED", 4: "FAILED"}

CMD_DO_MOUNT_CONFIGURE = 204
CMD_DO_MOUNT_CONTROL = 205
CMD_SET_MESSAGE_INTERVAL = 511
CMD_REQUEST_MESSAGE = 512
CMD_REQUEST_AUTOPILOT_CAPABILITIES = 520
CMD_DO_GIMBAL_MANAGER_PITCHYAW = 1000
CMD_DO_GIMBAL_MANAGER_CONFIGURE = 1001

MSG_HEARTBEAT = 0
MSG_AUTOPILOT_VERSION = 148
MSG_CAMERA_INFORMATION = 259
MSG_VIDEO_STREAM_INFORMATION = 269
MSG_GIMBAL_MANAGER_INFORMATION = 280
MSG_GIMBAL_MANAGER_STATUS = 281
MSG_GIMBAL_DEVICE_INFORMATION = 283
MSG_GIMBAL_DEVICE_ATTITUDE_STATUS = 285
STREAMABLE = (MSG_GIMBAL_MANAGER_STATUS, MSG_GIMBAL_DEVICE_ATTITUDE_STATUS)

FLAG_RETRACT = 1
FLAG_NEUTRAL = 2
FLAG_ROLL_LOCK = 4
FLAG_PITCH_LOCK = 8
FLAG_YAW_LOCK = 16
FLAG_YAW_IN_VEHICLE_FRAME = 32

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

CAMERA_CAP_FLAGS_HAS_VIDEO_STREAM = 256
VIDEO_STREAM_TYPE_TCP_MPEG = 2
VIDEO_STREAM_STATUS_FLAGS_RUNNING = 1
MAV_PROTOCOL_CAPABILITY_COMMAND_INT = 8
MAV_PROTOCOL_CAPABILITY_MAVLINK2 = 8192
MAV_PROTOCOL_CAPABILITY_COMPONENT_IMPLEMENTS_GIMBAL_MANAGER = 262144

MOUNT_RETRACT, MOUNT_NEUTRAL, MOUNT_MAVLINK_TARGETING, MOUNT_RC_TARGETING, MOUNT_GPS_POINT = 0, 1, 2, 3, 4
MOUNT_SYSID_TARGET, MOUNT_HOME_LOCATION = 5, 6

MOUNT_LIMITS = {
    "ardupilot": AngleLimits(pitch_min_deg=-90.0, pitch_max_deg=20.0, yaw_min_deg=-180.0, yaw_max_deg=180.0),
    "px4": AngleLimits(pitch_min_deg=-90.0, pitch_max_deg=90.0, yaw_min_deg=-180.0, yaw_max_deg=180.0),
}
"""The flavours' default mount limits (AP MNT1_PITCH_MIN/MAX -90..20; PX4 +-90 pitch)."""

SETPOINT_MESSAGES = ("GIMBAL_MANAGER_SET_PITCHYAW", "GIMBAL_MANAGER_SET_ATTITUDE")
SETPOINT_COMMANDS = (CMD_DO_GIMBAL_MANAGER_PITCHYAW, CMD_DO_MOUNT_CONTROL)


# --- math ---------------------------------------------------------------------------------------
def quaternion_from_euler_deg(roll_deg: float, pitch_deg: float, yaw_deg: float) -> tuple[float, float, float, float]:
    """Quaternion ``(w, x, y, z)`` of the ZYX Euler angles (MAVLink/aerospace convention)."""
    r, p, y = (math.radians(a) / 2.0 for a in (roll_deg, pitch_deg, yaw_deg))
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return (
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    )


def euler_deg_from_quaternion(q: tuple[float, float, float, float] | list[float]) -> tuple[float, float, float]:
    """``(roll, pitch, yaw)`` in degrees of a quaternion ``(w, x, y, z)`` (not necessarily unit)."""
    w, x, y, z = (float(v) for v in q)
    n = math.sqrt(w * w + x * x + y * y + z * z)
    if n > 0 and math.isfinite(n):
        w, x, y, z = w / n, x / n, y / n, z / n
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = math.asin(min(max(2.0 * (w * y - z * x), -1.0), 1.0))
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return math.degrees(roll), math.degrees(pitch), math.degrees(yaw)


def intersect_limits(a: AngleLimits, b: AngleLimits) -> AngleLimits:
    """The angles both limits allow."""
    return AngleLimits(
        pitch_min_deg=max(a.pitch_min_deg, b.pitch_min_deg),
        pitch_max_deg=min(a.pitch_max_deg, b.pitch_max_deg),
        yaw_min_deg=max(a.yaw_min_deg, b.yaw_min_deg),
        yaw_max_deg=min(a.yaw_max_deg, b.yaw_max_deg),
    )


def _isnan(v: Any) -> bool:
    return isinstance(v, float) and math.isnan(v)


def _finite(v: Any) -> bool:
    return isinstance(v, int | float) and math.isfinite(v)


# --- value objects --------------------------------------------------------------------------------
@dataclass(frozen=True, slots=True)
class Incoming:
    """One decoded message: its type name (``"COMMAND_LONG"``), sender and fields."""

    msg_type: str
    src_system: int
    src_component: int
    fields: Mapping[str, Any]


@dataclass(frozen=True, slots=True)
class Outgoing:
    """A message to send: type name, encoder fields, and the SITL component that sends it."""

    msg_type: str
    fields: Mapping[str, Any]
    src_component: int = MANAGER_COMPID


@dataclass(frozen=True, slots=True)
class AttitudeSample:
    """The gimbal state the manager reports."""

    pitch_deg: float
    yaw_deg: float
    pitch_rate_deg_s: float = 0.0
    yaw_rate_deg_s: float = 0.0


@dataclass
class Reaction:
    """What handling one message produced."""

    replies: list[Outgoing] = field(default_factory=list)
    setpoint: Setpoint | None = None
    answered: bool = False
    """A gimbal setpoint (287/282/1000/205) addressed to us arrived: lock-step may go on."""
    events: list[tuple[Level, str]] = field(default_factory=list)
    dropped: str | None = None
    """Why the message was ignored, or None."""


@dataclass(frozen=True, kw_only=True)
class CameraAnnouncement:
    """What CAMERA_INFORMATION / VIDEO_STREAM_INFORMATION say about the virtual camera."""

    resolution: tuple[int, int] = (320, 240)
    hfov_deg: float = 60.0
    framerate_hz: float = 7.0
    video_uri: str | None = None


@dataclass(frozen=True, kw_only=True)
class ManagerConfig:
    """The manager's identity and limits. ``limits`` are the angles the gimbal can reach."""

    flavour: Flavour = "ardupilot"
    system_id: int = 1
    limits: AngleLimits = field(default_factory=AngleLimits)
    camera: CameraAnnouncement = field(default_factory=CameraAnnouncement)
    attitude_rate_hz: float = 10.0
    status_rate_hz: float = 5.0

    def __post_init__(self) -> None:
        if self.flavour not in ("px4", "ardupilot"):
            raise ConfigError(f"flavour must be 'px4' or 'ardupilot', got {self.flavour!r}")
        if not 1 <= self.system_id <= 255:
            raise ConfigError(f"system_id must be 1..255, got {self.system_id}")
        for name in ("attitude_rate_hz", "status_rate_hz"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ConfigError(f"{name} must be > 0, got {v}")


@dataclass(frozen=True, slots=True)
class _Command:
    command: int
    p: tuple[float, float, float, float, float, float, float]
    is_int: bool


class GimbalManager:
    """The gimbal manager of one flavour. Not thread-safe: the caller serialises calls."""

    def __init__(self, config: ManagerConfig) -> None:
        self.config = config
        self.flavour: Flavour = config.flavour
        self.sysid = config.system_id
        self.limits = config.limits
        self.primary: tuple[int, int] = (0, 0)
        self.yaw_lock = False
        self.mount_mode = MOUNT_MAVLINK_TARGETING
        self.dropped: Counter[str] = Counter()
        self._intervals_us: dict[int, int] = {}
        self._warned_287 = False

    # --- identity -------------------------------------------------------------------------
    @property
    def manager_device_id(self) -> int:
        """``gimbal_device_id`` the manager reports in 280/281 (px4: the device compid; AP: instance+1)."""
        return DEVICE_COMPID if self.flavour == "px4" else 1

    @property
    def status_source(self) -> tuple[int, int]:
        """``(src_component, gimbal_device_id)`` of 283/285 as the flavour sends them."""
        return (DEVICE_COMPID, 0) if self.flavour == "px4" else (MANAGER_COMPID, 1)

    def _device_id_ok(self, device_id: int) -> bool:
        if self.flavour == "px4":
            return device_id in (0, DEVICE_COMPID)
        return device_id in (0, 1)

    # --- streams --------------------------------------------------------------------------
    def default_interval_s(self, msg_id: int) -> float:
        if msg_id == MSG_GIMBAL_DEVICE_ATTITUDE_STATUS:
            return 1.0 if self.flavour == "px4" else 1.0 / self.config.attitude_rate_hz
        if msg_id == MSG_GIMBAL_MANAGER_STATUS:
            return 2.0 if self.flavour == "px4" else 1.0 / self.config.status_rate_hz
        raise KeyError(msg_id)

    def stream_interval_s(self, msg_id: int) -> float | None:
        """Current interval of a streamed message in seconds, None when switched off."""
        us = self._intervals_us.get(msg_id, 0)
        if us < 0:
            return None
        if us == 0:
            return self.default_interval_s(msg_id)
        return us / 1e6

    # --- messages the vehicle sends ---------------------------------------------------------
    def heartbeats(self) -> list[Outgoing]:
        """The autopilot heartbeat first, then the gimbal device's (MAVSDK indexes gimbals by arrival)."""
        autopilot = MAV_AUTOPILOT_PX4 if self.flavour == "px4" else MAV_AUTOPILOT_ARDUPILOTMEGA
        return [
            Outgoing(
                "HEARTBEAT",
                {
                    "type": MAV_TYPE_QUADROTOR,
                    "autopilot": autopilot,
                    "base_mode": MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
                    "custom_mode": 0,
                    "system_status": MAV_STATE_ACTIVE,
                },
                MANAGER_COMPID,
            ),
            Outgoing(
                "HEARTBEAT",
                {
                    "type": MAV_TYPE_GIMBAL,
                    "autopilot": MAV_AUTOPILOT_INVALID,
                    "base_mode": 0,
                    "custom_mode": 0,
                    "system_status": MAV_STATE_ACTIVE,
                },
                DEVICE_COMPID,
            ),
        ]

    def _flags(self) -> int:
        return FLAG_ROLL_LOCK | FLAG_PITCH_LOCK | (FLAG_YAW_LOCK if self.yaw_lock else 0)

    def attitude_status(self, att: AttitudeSample, time_boot_ms: int) -> Outgoing:
        """GIMBAL_DEVICE_ATTITUDE_STATUS (285) of the given attitude."""
        src, dev_id = self.status_source
        q = quaternion_from_euler_deg(0.0, att.pitch_deg, att.yaw_deg)
        return Outgoing(
            "GIMBAL_DEVICE_ATTITUDE_STATUS",
            {
                "target_system": 0,
                "target_component": 0,
                "time_boot_ms": int(time_boot_ms) & 0xFFFFFFFF,
                "flags": self._flags() | FLAG_YAW_IN_VEHICLE_FRAME,
                "q": list(q),
                "angular_velocity_x": 0.0,
                "angular_velocity_y": math.radians(att.pitch_rate_deg_s),
                "angular_velocity_z": math.radians(att.yaw_rate_deg_s),
                "failure_flags": 0,
                "delta_yaw": math.radians(att.yaw_deg),
                "delta_yaw_velocity": math.radians(att.yaw_rate_deg_s),
                "gimbal_device_id": dev_id,
            },
            src,
        )

    def manager_status(self, time_boot_ms: int) -> Outgoing:
        """GIMBAL_MANAGER_STATUS (281) with the control owners."""
        secondary = (0, 0)  # neither PX4 nor ArduPilot implements secondary control
        return Outgoing(
            "GIMBAL_MANAGER_STATUS",
            {
                "time_boot_ms": int(time_boot_ms) & 0xFFFFFFFF,
                "flags": self._flags(),
                "gimbal_device_id": self.manager_device_id,
                "primary_control_sysid": self.primary[0],
                "primary_control_compid": self.primary[1],
                "secondary_control_sysid": secondary[0],
                "secondary_control_compid": secondary[1],
            },
        )

    def _limits_rad(self) -> dict[str, float]:
        lim = self.limits
        return {
            "roll_min": 0.0,
            "roll_max": 0.0,
            "pitch_min": math.radians(lim.pitch_min_deg),
            "pitch_max": math.radians(lim.pitch_max_deg),
            "yaw_min": math.radians(lim.yaw_min_deg),
            "yaw_max": math.radians(lim.yaw_max_deg),
        }

    def manager_information(self, time_boot_ms: int) -> Outgoing:
        """GIMBAL_MANAGER_INFORMATION (280): capability flags and limits in rad."""
        return Outgoing(
            "GIMBAL_MANAGER_INFORMATION",
            {
                "time_boot_ms": int(time_boot_ms) & 0xFFFFFFFF,
                "cap_flags": DEVICE_CAPS,
                "gimbal_device_id": self.manager_device_id,
                **self._limits_rad(),
            },
        )

    def device_information(self, time_boot_ms: int) -> Outgoing:
        """GIMBAL_DEVICE_INFORMATION (283), from the component the flavour sends it from."""
        src, dev_id = self.status_source
        return Outgoing(
            "GIMBAL_DEVICE_INFORMATION",
            {
                "time_boot_ms": int(time_boot_ms) & 0xFFFFFFFF,
                "vendor_name": b"uav-tracker",
                "model_name": b"SITL gimbal",
                "custom_name": self.flavour.encode(),
                "firmware_version": 0,
                "hardware_version": 0,
                "uid": 0,
                "cap_flags": DEVICE_CAPS,
                "custom_cap_flags": 0,
                **self._limits_rad(),
                "gimbal_device_id": dev_id,
            },
            src,
        )

    def camera_information(self, time_boot_ms: int) -> Outgoing:
        """CAMERA_INFORMATION (259); HAS_VIDEO_STREAM when a stream URI is configured."""
        cam = self.config.camera
        w, h = cam.resolution
        flags = CAMERA_CAP_FLAGS_HAS_VIDEO_STREAM if cam.video_uri else 0

        def name(s: str) -> list[int]:
            b = list(s.encode()[:32])
            return b + [0] * (32 - len(b))

        return Outgoing(
            "CAMERA_INFORMATION",
            {
                "time_boot_ms": int(time_boot_ms) & 0xFFFFFFFF,
                "vendor_name": name("uav-tracker"),
                "model_name": name("SITL virtual camera"),
                "firmware_version": 0,
                "focal_length": float("nan"),
                "sensor_size_h": float("nan"),
                "sensor_size_v": float("nan"),
                "resolution_h": w,
                "resolution_v": h,
                "lens_id": 0,
                "flags": flags,
                "cam_definition_version": 0,
                "cam_definition_uri": b"",
                "gimbal_device_id": self.manager_device_id,
            },
        )

    def video_stream_information(self) -> Outgoing | None:
        """VIDEO_STREAM_INFORMATION (269) of the MJPEG-over-HTTP stream, None without a stream."""
        cam = self.config.camera
        if not cam.video_uri:
            return None
        w, h = cam.resolution
        return Outgoing(
            "VIDEO_STREAM_INFORMATION",
            {
                "stream_id": 1,
                "count": 1,
                "type": VIDEO_STREAM_TYPE_TCP_MPEG,
                "flags": VIDEO_STREAM_STATUS_FLAGS_RUNNING,
                "framerate": float(cam.framerate_hz),
                "resolution_h": w,
                "resolution_v": h,
                "bitrate": 0,
                "rotation": 0,
                "hfov": round(cam.hfov_deg),
                "name": b"sitl-mjpeg",
                "uri": cam.video_uri.encode()[:160],
                "encoding": 0,
            },
        )

    def autopilot_version(self) -> Outgoing:
        caps = (
            MAV_PROTOCOL_CAPABILITY_COMMAND_INT
            | MAV_PROTOCOL_CAPABILITY_MAVLINK2
            | MAV_PROTOCOL_CAPABILITY_COMPONENT_IMPLEMENTS_GIMBAL_MANAGER
        )
        return Outgoing(
            "AUTOPILOT_VERSION",
            {
                "capabilities": caps,
                "flight_sw_version": 0,
                "middleware_sw_version": 0,
                "os_sw_version": 0,
                "board_version": 0,
                "flight_custom_version": [0] * 8,
                "middleware_custom_version": [0] * 8,
                "os_custom_version": [0] * 8,
                "vendor_id": 0,
                "product_id": 0,
                "uid": 0,
            },
        )

    # --- incoming -------------------------------------------------------------------------
    def handle(self, msg: Incoming, now_ms: int, attitude: AttitudeSample) -> Reaction:
        """React to one message; never raises on bad field values."""
        r = Reaction()
        try:
            if msg.msg_type in ("COMMAND_LONG", "COMMAND_INT"):
                self._handle_command(msg, now_ms, attitude, r)
            elif msg.msg_type == "GIMBAL_MANAGER_SET_PITCHYAW":
                self._handle_287(msg, r)
            elif msg.msg_type == "GIMBAL_MANAGER_SET_ATTITUDE":
                self._handle_282(msg, r)
        except (TypeError, ValueError, OverflowError, KeyError) as e:  # malformed fields
            r.dropped = f"malformed {msg.msg_type}: {e}"
        if r.dropped:
            # Count by kind, not by value (a fuzzer must not grow the counter without bound).
            self.dropped[re.sub(r"(target |gimbal_device_id )\S+", r"\1N", r.dropped.split(":")[0])] += 1
        return r

    def _addressed(self, fields: Mapping[str, Any], components: tuple[int, ...]) -> bool:
        ts = int(fields.get("target_system", 0))
        tc = int(fields.get("target_component", 0))
        return ts in (0, self.sysid) and tc in components

    # commands ----------------------------------------------------------------------------------
    def _handle_command(self, msg: Incoming, now_ms: int, att: AttitudeSample, r: Reaction) -> None:
        f = msg.fields
        if not self._addressed(f, (0, MANAGER_COMPID, DEVICE_COMPID)):
            r.dropped = f"command for another target {f.get('target_system')}/{f.get('target_component')}"
            return
        target_comp = int(f.get("target_component", 0))
        if msg.msg_type == "COMMAND_INT":
            p = (f["param1"], f["param2"], f["param3"], f["param4"], float(f["x"]), float(f["y"]), f["z"])
        else:
            p = tuple(f[f"param{i}"] for i in range(1, 8))
        cmd = _Command(int(f["command"]), tuple(float(v) for v in p), msg.msg_type == "COMMAND_INT")  # type: ignore[arg-type]
        if target_comp == DEVICE_COMPID:
            result = self._device_command(cmd, now_ms, att, r)
            src = DEVICE_COMPID
        else:
            result = self._manager_command(cmd, msg, now_ms, att, r)
            src = MANAGER_COMPID
        ack = Outgoing(
            "COMMAND_ACK",
            {
                "command": cmd.command,
                "result": result,
                "progress": 0,
                "result_param2": 0,
                "target_system": msg.src_system,
                "target_component": msg.src_component,
            },
            src,
        )
        r.replies.insert(0, ack)
        if result not in (MAV_RESULT_ACCEPTED,):
            level: Level = "debug" if result == MAV_RESULT_UNSUPPORTED else "warning"
            what = f"command {cmd.command}"
            if cmd.command in (CMD_REQUEST_MESSAGE, CMD_SET_MESSAGE_INTERVAL) and _finite(cmd.p[0]):
                what += f" (message {int(cmd.p[0])})"
                level = "debug"
            r.events.append(
                (
                    level,
                    f"{what} to {target_comp} from {msg.src_system}/{msg.src_component}: {MAV_RESULT_NAMES[result]}",
                )
            )

    def _cannot_send(self) -> int:
        return MAV_RESULT_DENIED if self.flavour == "px4" else MAV_RESULT_FAILED

    def _device_command(self, cmd: _Command, now_ms: int, att: AttitudeSample, r: Reaction) -> int:
        """The gimbal device (compid 154) answers requests for its own messages."""
        if cmd.command not in (CMD_REQUEST_MESSAGE, CMD_SET_MESSAGE_INTERVAL):
            return MAV_RESULT_UNSUPPORTED
        if not _finite(cmd.p[0]):
            return MAV_RESULT_FAILED
        msg_id = int(cmd.p[0])
        if cmd.command == CMD_SET_MESSAGE_INTERVAL:
            return (
                self._set_interval(msg_id, cmd.p[1])
                if msg_id == MSG_GIMBAL_DEVICE_ATTITUDE_STATUS
                else MAV_RESULT_DENIED
            )
        if msg_id == MSG_GIMBAL_DEVICE_INFORMATION:
            r.replies.append(self.device_information(now_ms))
        elif msg_id == MSG_GIMBAL_DEVICE_ATTITUDE_STATUS:
            r.replies.append(self.attitude_status(att, now_ms))
        elif msg_id == MSG_HEARTBEAT:
            r.replies.append(self.heartbeats()[1])
        else:
            return MAV_RESULT_DENIED
        return MAV_RESULT_ACCEPTED

    def _manager_command(self, cmd: _Command, msg: Incoming, now_ms: int, att: AttitudeSample, r: Reaction) -> int:
        c = cmd.command
        if c == CMD_REQUEST_MESSAGE:
            return self._request_message(cmd, now_ms, att, r)
        if c == CMD_REQUEST_AUTOPILOT_CAPABILITIES:
            r.replies.append(self.autopilot_version())
            return MAV_RESULT_ACCEPTED
        if c == CMD_SET_MESSAGE_INTERVAL:
            if not _finite(cmd.p[0]):
                return MAV_RESULT_FAILED
            msg_id = int(cmd.p[0])
            if msg_id not in STREAMABLE:
                return self._cannot_send()
            return self._set_interval(msg_id, cmd.p[1])
        if c == CMD_DO_GIMBAL_MANAGER_CONFIGURE:
            return self._configure(cmd, msg, r)
        if c == CMD_DO_GIMBAL_MANAGER_PITCHYAW:
            r.answered = True
            return self._pitchyaw_command(cmd, msg, r)
        if c == CMD_DO_MOUNT_CONTROL:
            r.answered = True
            return self._mount_control(cmd, r)
        if c == CMD_DO_MOUNT_CONFIGURE:
            if _finite(cmd.p[0]):
                self.mount_mode = int(cmd.p[0])
            return MAV_RESULT_ACCEPTED
        return MAV_RESULT_UNSUPPORTED

    def _request_message(self, cmd: _Command, now_ms: int, att: AttitudeSample, r: Reaction) -> int:
        if not _finite(cmd.p[0]):
            return MAV_RESULT_FAILED
        msg_id = int(cmd.p[0])
        out: Outgoing | None
        if msg_id == MSG_GIMBAL_MANAGER_INFORMATION:
            out = self.manager_information(now_ms)
        elif msg_id == MSG_GIMBAL_MANAGER_STATUS:
            out = self.manager_status(now_ms)
        elif msg_id == MSG_GIMBAL_DEVICE_INFORMATION:
            out = self.device_information(now_ms)
        elif msg_id == MSG_GIMBAL_DEVICE_ATTITUDE_STATUS:
            out = self.attitude_status(att, now_ms)
        elif msg_id == MSG_CAMERA_INFORMATION:
            out = self.camera_information(now_ms)
        elif msg_id == MSG_VIDEO_STREAM_INFORMATION:
            stream_id = int(cmd.p[1]) if _finite(cmd.p[1]) else 0
            out = self.video_stream_information() if stream_id in (0, 1) else None
        elif msg_id == MSG_AUTOPILOT_VERSION:
            out = self.autopilot_version()
        elif msg_id == MSG_HEARTBEAT:
            out = self.heartbeats()[0]
        else:
            out = None
        if out is None:
            return self._cannot_send()
        r.replies.append(out)
        return MAV_RESULT_ACCEPTED

    def _set_interval(self, msg_id: int, interval_us: float) -> int:
        if not _finite(interval_us):
            return MAV_RESULT_FAILED
        us = int(interval_us)
        if us < -1:
            return MAV_RESULT_FAILED
        self._intervals_us[msg_id] = us
        return MAV_RESULT_ACCEPTED

    def _set_primary(self, new: tuple[int, int], msg: Incoming, r: Reaction) -> None:
        if new != self.primary:
            r.events.append(
                (
                    "info",
                    f"gimbal primary control {self.primary[0]}/{self.primary[1]} -> {new[0]}/{new[1]}"
                    f" (by {msg.src_system}/{msg.src_component})",
                )
            )
            self.primary = new

    def _configure(self, cmd: _Command, msg: Incoming, r: Reaction) -> int:
        p1, p2 = cmd.p[0], cmd.p[1]  # both flavours ignore p3/p4 (secondary control)
        sender = (msg.src_system, msg.src_component)
        if not (_finite(p1) and _finite(p2)):
            return MAV_RESULT_FAILED
        if self.flavour == "ardupilot":
            if not self._device_id_ok(int(cmd.p[6]) if _finite(cmd.p[6]) else -1):
                return MAV_RESULT_FAILED
            if p1 < -3 or p1 > 255 or p2 < -3 or p2 > 255:
                return MAV_RESULT_FAILED
            s = int(p1)
            if s == -1:
                pass
            elif s == -2:
                self._set_primary(sender, msg, r)
            elif s == -3:
                if self.primary == sender:
                    self._set_primary((0, 0), msg, r)
            else:
                self._set_primary((int(p1), max(int(p2), 0)), msg, r)
            return MAV_RESULT_ACCEPTED
        # px4: p1/p2 only.
        s, c = int(p1), int(p2)
        if s == -1 and c == -1:
            pass
        elif s == -2 or c == -2:
            self._set_primary((self.sysid, MANAGER_COMPID), msg, r)
        elif s == -3 or c == -3:
            if self.primary == sender:
                self._set_primary((0, 0), msg, r)
        elif 0 <= s <= 255 and 0 <= c <= 255:
            self._set_primary((s, c), msg, r)
        else:
            return MAV_RESULT_FAILED
        return MAV_RESULT_ACCEPTED

    def _is_primary(self, msg: Incoming) -> bool:
        return self.primary == (msg.src_system, msg.src_component)

    def _neutral(self) -> AngleSetpoint:
        return AngleSetpoint(*self.limits.clamp(0.0, 0.0))

    def _pitchyaw_command(self, cmd: _Command, msg: Incoming, r: Reaction) -> int:
        pitch, yaw, prate, yrate, flags_f, _, dev_f = cmd.p
        device_id = int(dev_f) if _finite(dev_f) else -1
        flags = int(flags_f) if _finite(flags_f) and flags_f >= 0 else 0
        if not self._device_id_ok(device_id):
            r.dropped = f"1000 for gimbal_device_id {dev_f}"
            return MAV_RESULT_DENIED if self.flavour == "px4" else MAV_RESULT_FAILED
        if self.flavour == "px4" and not self._is_primary(msg):
            r.dropped = "1000 from non-primary"
            r.events.append(
                (
                    "warning",
                    f"DENIED 1000 from {msg.src_system}/{msg.src_component}: not in primary control "
                    f"(primary is {self.primary[0]}/{self.primary[1]}; send 1001 first)",
                )
            )
            return MAV_RESULT_DENIED
        if flags & (FLAG_RETRACT | FLAG_NEUTRAL):
            r.setpoint = self._neutral()
            return MAV_RESULT_ACCEPTED
        if self.flavour == "px4":
            self.yaw_lock = bool(flags & FLAG_YAW_LOCK)
            if _finite(pitch) or _finite(yaw):
                r.setpoint = self._angles(pitch if _finite(pitch) else None, yaw if _finite(yaw) else None)
            elif _finite(prate) or _finite(yrate):
                # PX4 quirk: p3/p4 go on without deg->rad conversion, i.e. they act as rad/s.
                r.setpoint = RateSetpoint(
                    math.degrees(prate) if _finite(prate) else 0.0, math.degrees(yrate) if _finite(yrate) else 0.0
                )
            return MAV_RESULT_ACCEPTED
        # ardupilot
        if not _isnan(pitch) and not _isnan(yaw):
            self.yaw_lock = bool(flags & FLAG_YAW_LOCK)
            r.setpoint = self._angles(pitch, yaw)
            return MAV_RESULT_ACCEPTED
        if not _isnan(prate) and not _isnan(yrate):
            self.yaw_lock = bool(flags & FLAG_YAW_LOCK)
            r.setpoint = RateSetpoint(prate, yrate)
            return MAV_RESULT_ACCEPTED
        if all(_isnan(v) for v in (pitch, yaw, prate, yrate)):
            self.yaw_lock = bool(flags & FLAG_YAW_LOCK)
            return MAV_RESULT_ACCEPTED
        return MAV_RESULT_FAILED

    def _angles(self, pitch: float | None, yaw: float | None) -> AngleSetpoint:
        """Angle setpoint clamped to the limits; None/non-finite axes keep their target."""
        lim = self.limits
        p = (
            min(max(pitch, lim.pitch_min_deg), lim.pitch_max_deg)
            if pitch is not None and not math.isnan(pitch)
            else None
        )
        y = None
        if yaw is not None and not math.isnan(yaw):
            if self.flavour == "ardupilot" and yaw > 180.0:
                yaw -= 360.0  # AP_Mount_Backend::set_angle_target wraps body-frame yaw first
            y = min(max(yaw, lim.yaw_min_deg), lim.yaw_max_deg)
        return AngleSetpoint(p, y)

    def _mount_control(self, cmd: _Command, r: Reaction) -> int:
        pitch, roll, yaw = cmd.p[0], cmd.p[1], cmd.p[2]
        if not _finite(cmd.p[6]):
            return MAV_RESULT_FAILED
        mode = int(cmd.p[6])
        if mode in (MOUNT_RETRACT, MOUNT_NEUTRAL):
            self.mount_mode = mode
            r.setpoint = self._neutral()
            return MAV_RESULT_ACCEPTED
        if mode in (MOUNT_RC_TARGETING, MOUNT_HOME_LOCATION, MOUNT_SYSID_TARGET):
            self.mount_mode = mode
            r.events.append(("info", f"mount mode {mode}: not simulated, the gimbal holds"))
            return MAV_RESULT_ACCEPTED
        if mode == MOUNT_GPS_POINT:
            if self.flavour == "ardupilot" and cmd.p[0] != 0 and cmd.p[1] != 0 and cmd.p[4] == 0 and cmd.p[5] == 0:
                return MAV_RESULT_FAILED  # lat/lon in p1/p2 (the AP-4.2 bug) instead of x/y
            self.mount_mode = mode
            r.events.append(("info", "mount GPS_POINT: not simulated, the gimbal holds"))
            return MAV_RESULT_ACCEPTED
        if mode != MOUNT_MAVLINK_TARGETING:
            return MAV_RESULT_FAILED
        if self.flavour == "ardupilot" and (abs(pitch) > 90 or abs(roll) > 180 or abs(yaw) > 360):
            r.events.append(("warning", f"205 invalid angle targets pitch={pitch} roll={roll} yaw={yaw}"))
            return MAV_RESULT_FAILED
        self.mount_mode = mode
        r.setpoint = self._angles(pitch if not math.isnan(pitch) else None, yaw if not math.isnan(yaw) else None)
        return MAV_RESULT_ACCEPTED

    # setpoint messages ----------------------------------------------------------------------
    def _setpoint_message_ok(self, msg: Incoming, r: Reaction) -> bool:
        f = msg.fields
        if not self._addressed(f, (0, MANAGER_COMPID)):
            r.dropped = f"{msg.msg_type} for another target {f.get('target_system')}/{f.get('target_component')}"
            return False
        r.answered = True
        if not self._device_id_ok(int(f.get("gimbal_device_id", 0))):
            r.dropped = f"{msg.msg_type} for gimbal_device_id {f.get('gimbal_device_id')}"
            return False
        return True

    def _handle_287(self, msg: Incoming, r: Reaction) -> None:
        if not self._setpoint_message_ok(msg, r):
            return
        f = msg.fields
        if self.flavour == "px4":
            r.dropped = "287 not handled by px4"
            if not self._warned_287:
                self._warned_287 = True
                r.events.append(("warning", "px4 ignores GIMBAL_MANAGER_SET_PITCHYAW (287); stream 282 instead"))
            return
        flags = int(f["flags"])
        pitch, yaw, prate, yrate = (float(f[k]) for k in ("pitch", "yaw", "pitch_rate", "yaw_rate"))
        if flags & (FLAG_RETRACT | FLAG_NEUTRAL):
            r.setpoint = self._neutral()
            return
        if not any(math.isnan(v) for v in (pitch, yaw, prate, yrate)):
            r.dropped = "287 with both angles and rates (ardupilot ignores it; send NaN rates)"
            return
        if not math.isnan(pitch) and not math.isnan(yaw):
            self.yaw_lock = bool(flags & FLAG_YAW_LOCK)
            r.setpoint = self._angles(math.degrees(pitch), math.degrees(yaw))
            return
        if not math.isnan(prate) and not math.isnan(yrate):
            self.yaw_lock = bool(flags & FLAG_YAW_LOCK)
            r.setpoint = RateSetpoint(math.degrees(prate), math.degrees(yrate))
            return
        if all(math.isnan(v) for v in (pitch, yaw, prate, yrate)):
            self.yaw_lock = bool(flags & FLAG_YAW_LOCK)
            return
        r.dropped = "287 with a partial angle/rate set"

    def _handle_282(self, msg: Incoming, r: Reaction) -> None:
        if not self._setpoint_message_ok(msg, r):
            return
        f = msg.fields
        if self.flavour == "px4" and not self._is_primary(msg):
            r.dropped = "282 from non-primary"
            return
        flags = int(f["flags"])
        q = [float(v) for v in f["q"]]
        rates = [float(f[k]) for k in ("angular_velocity_x", "angular_velocity_y", "angular_velocity_z")]
        if flags & (FLAG_RETRACT | FLAG_NEUTRAL):
            r.setpoint = self._neutral()
            return
        q_ok = not any(math.isnan(v) for v in q)
        rates_ok = not any(math.isnan(v) for v in rates)
        if self.flavour == "ardupilot" and q_ok and rates_ok:
            r.dropped = "282 with both attitude and rates (ardupilot ignores it)"
            return
        self.yaw_lock = bool(flags & FLAG_YAW_LOCK)
        if q_ok:
            _, pitch, yaw = euler_deg_from_quaternion(q)
            r.setpoint = self._angles(pitch if math.isfinite(pitch) else None, yaw if math.isfinite(yaw) else None)
            return
        py = [math.degrees(v) if math.isfinite(v) else 0.0 for v in rates[1:]]
        if all(math.isnan(v) for v in rates):
            return  # nothing to do
        r.setpoint = RateSetpoint(py[0], py[1])
