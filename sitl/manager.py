"""Gimbal Protocol v2 manager of the SITL: the state and the flow all flavours share. Pure logic: no sockets.

:class:`GimbalManager` takes decoded MAVLink messages (:class:`~sitl.messages.Incoming`) and returns a
:class:`~sitl.messages.Reaction`: the replies to send (:class:`~sitl.messages.Outgoing`, built into
MAVLink by :mod:`sitl.mav`), the gimbal setpoint to apply, and the events to log. It also builds
the messages the vehicle streams (HEARTBEAT, 281, 285, via :mod:`sitl.reports`) so that
everything a client sees follows one flavour's rules.

What differs by autopilot lives in the flavour's :class:`~sitl.flavours.FlavourRules`
(:mod:`sitl.flavours.px4`, :mod:`sitl.flavours.ardupilot`; the rules come from the public sources,
see docs/mavlink-gimbal-v2.md in the shared docs). The manager asks its rules and never names a
flavour. What every flavour shares:

* every command addressed to us gets a COMMAND_ACK (UNSUPPORTED for commands we do not
  implement); commands and setpoints for another system or component are ignored (counted);
* a setpoint (287, 282, 1000) goes through: addressing -> ``gimbal_device_id`` -> the flavour's
  gating (ignored messages, primary control) -> RETRACT/NEUTRAL (the neutral angles) -> the
  flavour's reading -> yaw wrap and clamping to the limits;
* DO_MOUNT_CONTROL (205): RETRACT/NEUTRAL/RC_TARGETING/HOME_LOCATION/SYSID_TARGET just set the
  mode; GPS_POINT and MAVLINK_TARGETING go through the flavour's checks; other modes -> FAILED;
* REQUEST_MESSAGE / SET_MESSAGE_INTERVAL for a message we cannot send get the flavour's
  ``cannot_send_result``. Non-finite values never reach the attitude;
* the yaw frame of a setpoint follows its flags: YAW_LOCK = earth frame (North), read in the body
  frame with the vehicle's heading at that instant (``AttitudeSample.vehicle_yaw_deg``, else
  ``ManagerConfig.vehicle_yaw_deg``) and handed to the gimbal as an earth-frame lock that it holds
  while the vehicle turns (:mod:`sitl.gimbal`); without it the yaw is relative to the vehicle and
  turns with it. Both autopilots read only the YAW_LOCK bit (PX4 ``input_mavlink.cpp``: frames
  AngleAbsoluteFrame; ArduPilot ``AP_Mount``: ``yaw_is_ef``), not YAW_IN_EARTH_FRAME. The flags of the
  latest setpoint are kept (``last_setpoint_flags``);
* GIMBAL_DEVICE_ATTITUDE_STATUS (285) reports the yaw in the frame the flavour reports it in
  (:attr:`~sitl.flavours.FlavourRules.earth_frame_status`);
* stream intervals are kept per MAVLink port (``Incoming.link``): SET_MESSAGE_INTERVAL on one
  port leaves the others alone, as on ArduPilot's serial channels and PX4's mavlink instances;
* :meth:`GimbalManager.reboot` forgets the control owner, the yaw lock and the stream intervals
  and restarts ``time_boot_ms`` from 0, as a rebooting autopilot does.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from sitl import reports
from sitl.commands import Command, command_ack, refusal_event
from sitl.flavours import Decision, check_flavour, rules_for
from sitl.gimbal import AngleSetpoint, RateSetpoint
from sitl.messages import (
    CMD_DO_GIMBAL_MANAGER_CONFIGURE,
    CMD_DO_GIMBAL_MANAGER_PITCHYAW,
    CMD_DO_MOUNT_CONFIGURE,
    CMD_DO_MOUNT_CONTROL,
    CMD_REQUEST_AUTOPILOT_CAPABILITIES,
    CMD_REQUEST_MESSAGE,
    CMD_SET_MESSAGE_INTERVAL,
    DEVICE_COMPID,
    FLAG_NEUTRAL,
    FLAG_PITCH_LOCK,
    FLAG_RETRACT,
    FLAG_ROLL_LOCK,
    FLAG_YAW_LOCK,
    MANAGER_COMPID,
    MAV_RESULT_ACCEPTED,
    MAV_RESULT_DENIED,
    MAV_RESULT_FAILED,
    MAV_RESULT_UNSUPPORTED,
    MOUNT_GPS_POINT,
    MOUNT_HOME_LOCATION,
    MOUNT_MAVLINK_TARGETING,
    MOUNT_NEUTRAL,
    MOUNT_RC_TARGETING,
    MOUNT_RETRACT,
    MOUNT_SYSID_TARGET,
    MSG_AUTOPILOT_VERSION,
    MSG_CAMERA_INFORMATION,
    MSG_GIMBAL_DEVICE_ATTITUDE_STATUS,
    MSG_GIMBAL_DEVICE_INFORMATION,
    MSG_GIMBAL_MANAGER_INFORMATION,
    MSG_GIMBAL_MANAGER_SET_ATTITUDE,
    MSG_GIMBAL_MANAGER_SET_PITCHYAW,
    MSG_GIMBAL_MANAGER_STATUS,
    MSG_HEARTBEAT,
    MSG_VIDEO_STREAM_INFORMATION,
    STREAMABLE,
    AttitudeSample,
    DropReason,
    Incoming,
    Outgoing,
    Reaction,
    is_finite,
)
from sitl.reports import CameraAnnouncement
from sitl.streams import StreamIntervals
from uav_tracker.errors import ConfigError
from uav_tracker.geometry.angles import wrap_deg
from uav_tracker.types import AngleLimits


@dataclass(frozen=True, kw_only=True)
class ManagerConfig:
    """The manager's identity and limits. ``limits`` are the angles the gimbal can reach."""

    flavour: str = "ardupilot"
    """A name in :data:`sitl.flavours.FLAVOURS`."""
    system_id: int = 1
    limits: AngleLimits = field(default_factory=AngleLimits)
    camera: CameraAnnouncement | None = field(default_factory=CameraAnnouncement)
    """None: no camera (CAMERA_INFORMATION / VIDEO_STREAM_INFORMATION requests get the flavour's refusal)."""
    attitude_rate_hz: float = 10.0
    status_rate_hz: float = 5.0
    vehicle_yaw_deg: float = 0.0
    """The vehicle's heading when the attitude sample does not say (a still vehicle): earth-frame
    (YAW_LOCK) yaw setpoints are turned into the body frame with it."""
    vehicle_attitude_rate_hz: float = 10.0
    """ardupilot's ATTITUDE rate (SRx_EXTRA1); px4 streams its own 15 Hz."""
    position_rate_hz: float = 5.0
    """ardupilot's GLOBAL_POSITION_INT / LOCAL_POSITION_NED rate (SRx_POSITION); px4 streams 5 Hz / 1 Hz."""

    def __post_init__(self) -> None:
        check_flavour(self.flavour)
        if not math.isfinite(self.vehicle_yaw_deg):
            raise ConfigError(f"vehicle_yaw_deg must be finite, got {self.vehicle_yaw_deg}")
        if not 1 <= self.system_id <= 255:
            raise ConfigError(f"system_id must be 1..255, got {self.system_id}")
        for name in ("attitude_rate_hz", "status_rate_hz", "vehicle_attitude_rate_hz", "position_rate_hz"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ConfigError(f"{name} must be > 0, got {v}")


class GimbalManager:
    """The gimbal manager of one flavour. Not thread-safe: the caller serialises calls."""

    def __init__(self, config: ManagerConfig) -> None:
        self.config = config
        self.rules = rules_for(config.flavour)
        self.sysid = config.system_id
        self.limits = config.limits
        self.primary: tuple[int, int] = (0, 0)
        self.yaw_lock = False
        self.mount_mode = MOUNT_MAVLINK_TARGETING
        self.dropped: Counter[DropReason] = Counter()
        self.streams = self._new_streams()
        """The stream intervals of link 0 (each link has its own: :meth:`streams_for`)."""
        self._link_streams: dict[int, StreamIntervals] = {0: self.streams}
        self._warned_ignored: set[int] = set()
        self._boot_ms = 0
        self._heading_deg = config.vehicle_yaw_deg  # the vehicle's heading at the message being handled
        self.last_setpoint_flags: int | None = None
        """GIMBAL_MANAGER_FLAGS of the latest 287 / 282 / 1000 that passed the gating (None before one)."""

    # --- streams --------------------------------------------------------------------------
    def _new_streams(self) -> StreamIntervals:
        c = self.config
        return StreamIntervals(
            self.rules,
            attitude_rate_hz=c.attitude_rate_hz,
            status_rate_hz=c.status_rate_hz,
            vehicle_attitude_rate_hz=c.vehicle_attitude_rate_hz,
            position_rate_hz=c.position_rate_hz,
        )

    def streams_for(self, link: int) -> StreamIntervals:
        """The SET_MESSAGE_INTERVAL state of one MAVLink port (ArduPilot and PX4 keep one per channel)."""
        streams = self._link_streams.get(link)
        if streams is None:
            streams = self._link_streams[link] = self._new_streams()
        return streams

    def stream_interval_s(self, msg_id: int, link: int = 0) -> float | None:
        """Current interval of a streamed message on ``link`` in seconds, None when switched off."""
        return self.streams_for(link).interval_s(msg_id)

    # --- messages the vehicle sends ---------------------------------------------------------
    def heartbeats(self) -> list[Outgoing]:
        """The autopilot heartbeat first, then the gimbal device's (MAVSDK indexes gimbals by arrival)."""
        return reports.heartbeats(self.rules)

    def _flags(self) -> int:
        return FLAG_ROLL_LOCK | FLAG_PITCH_LOCK | (FLAG_YAW_LOCK if self.yaw_lock else 0)

    def attitude_status(self, att: AttitudeSample, time_boot_ms: int) -> Outgoing:
        """GIMBAL_DEVICE_ATTITUDE_STATUS (285) of the given attitude (``time_boot_ms``: simulated time)."""
        heading = self.config.vehicle_yaw_deg if att.vehicle_yaw_deg is None else att.vehicle_yaw_deg
        return reports.attitude_status(self.rules, att, self._flags(), self._uptime_ms(time_boot_ms), heading)

    def manager_status(self, time_boot_ms: int) -> Outgoing:
        """GIMBAL_MANAGER_STATUS (281) with the control owners (``time_boot_ms``: simulated time)."""
        return reports.manager_status(self.rules, self._flags(), self.primary, self._uptime_ms(time_boot_ms))

    # --- reboot ---------------------------------------------------------------------------
    def uptime_ms(self, now_ms: int) -> int:
        """``time_boot_ms`` on the wire at simulated time ``now_ms`` (for the vehicle's own telemetry)."""
        return self._uptime_ms(now_ms)

    def _uptime_ms(self, now_ms: int) -> int:
        """``time_boot_ms`` on the wire: simulated time since the last (simulated) boot."""
        return max(0, int(now_ms) - self._boot_ms)

    def reboot(self, now_ms: int) -> None:
        """The autopilot restarted at simulated time ``now_ms``: ``time_boot_ms`` starts again from 0.

        It forgets everything it was told: nobody in primary control, YAW_LOCK off, the mount mode
        and the stream intervals back to their defaults.
        """
        self._boot_ms = int(now_ms)
        self.primary = (0, 0)
        self.yaw_lock = False
        self.mount_mode = MOUNT_MAVLINK_TARGETING
        self.last_setpoint_flags = None
        self.streams = self._new_streams()
        self._link_streams = {0: self.streams}
        self._warned_ignored.clear()

    # --- incoming -------------------------------------------------------------------------
    def handle(self, msg: Incoming, now_ms: int, attitude: AttitudeSample) -> Reaction:
        """React to one message; never raises on bad field values."""
        r = Reaction()
        heading = attitude.vehicle_yaw_deg
        self._heading_deg = self.config.vehicle_yaw_deg if heading is None or not math.isfinite(heading) else heading
        try:
            if msg.msg_type in ("COMMAND_LONG", "COMMAND_INT"):
                self._handle_command(msg, now_ms, attitude, r)
            elif msg.msg_type == "GIMBAL_MANAGER_SET_PITCHYAW":
                self._handle_287(msg, r)
            elif msg.msg_type == "GIMBAL_MANAGER_SET_ATTITUDE":
                self._handle_282(msg, r)
        except (TypeError, ValueError, OverflowError, KeyError) as e:  # malformed fields
            r.drop(DropReason.MALFORMED, f"malformed {msg.msg_type}: {e}")
        if r.dropped is not None:
            self.dropped[r.dropped] += 1
        return r

    def _addressed(self, fields: Mapping[str, Any], components: tuple[int, ...]) -> bool:
        ts = int(fields.get("target_system", 0))
        tc = int(fields.get("target_component", 0))
        return ts in (0, self.sysid) and tc in components

    def _is_primary(self, msg: Incoming) -> bool:
        return self.primary == (msg.src_system, msg.src_component)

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

    # --- setpoints: the shared tail -----------------------------------------------------------
    def _neutral(self) -> AngleSetpoint:
        return AngleSetpoint(*self.limits.clamp(0.0, 0.0))

    def _angles(self, pitch: float | None, yaw: float | None) -> AngleSetpoint:
        """Angle setpoint clamped to the limits; None/NaN axes keep their target."""
        lim = self.limits
        p = (
            min(max(pitch, lim.pitch_min_deg), lim.pitch_max_deg)
            if pitch is not None and not math.isnan(pitch)
            else None
        )
        y = None
        if yaw is not None and not math.isnan(yaw):
            y = min(max(self.rules.wrap_yaw_deg(yaw), lim.yaw_min_deg), lim.yaw_max_deg)
        return AngleSetpoint(p, y)

    def _body_yaw_deg(self, yaw: float | None) -> float | None:
        """A yaw setpoint in the body frame: an earth-frame one (YAW_LOCK) less the vehicle's heading now.

        GIMBAL_DEVICE_FLAGS_YAW_LOCK (common.xml): "the yaw angle ... relative to North (earth frame),
        else relative to the vehicle heading"; both autopilots read YAW_LOCK so (PX4
        ``input_mavlink.cpp``, ArduPilot ``AP_Mount``: ``yaw_is_ef``). With heading 0 the frames agree.
        """
        heading = self._heading_deg
        if yaw is None or math.isnan(yaw) or not self.yaw_lock or heading == 0.0:
            return yaw
        return wrap_deg(yaw - heading)

    def _apply(self, d: Decision, r: Reaction) -> int:
        """Apply a flavour's decision: the drop, YAW_LOCK, the clamped setpoint; returns the ACK result.

        Under YAW_LOCK the setpoint also carries its earth-frame yaw, which the gimbal holds while the
        vehicle turns (an angle), or says that its yaw rate turns an earth-frame direction (a rate).
        """
        if d.dropped is not None:
            r.drop(d.dropped, d.detail)
        if d.yaw_lock is not None:
            self.yaw_lock = d.yaw_lock
        sp = d.setpoint
        if isinstance(sp, AngleSetpoint):
            angles = self._angles(sp.pitch_deg, self._body_yaw_deg(sp.yaw_deg))
            earth = sp.yaw_deg if self.yaw_lock and angles.yaw_deg is not None else None
            r.setpoint = angles if earth is None else AngleSetpoint(angles.pitch_deg, angles.yaw_deg, earth)
        elif isinstance(sp, RateSetpoint):  # an infinite rate is no rate: that axis stops (as NaN does)
            r.setpoint = RateSetpoint(
                *(v if math.isfinite(v) else 0.0 for v in (sp.pitch_rate_deg_s, sp.yaw_rate_deg_s)),
                yaw_earth=self.yaw_lock,
            )
        else:
            r.setpoint = sp
        return d.result

    # --- commands ---------------------------------------------------------------------------
    def _handle_command(self, msg: Incoming, now_ms: int, att: AttitudeSample, r: Reaction) -> None:
        f = msg.fields
        if not self._addressed(f, (0, MANAGER_COMPID, DEVICE_COMPID)):
            r.drop(
                DropReason.OTHER_TARGET,
                f"command for another target {f.get('target_system')}/{f.get('target_component')}",
            )
            return
        cmd = Command.decode(msg)
        if cmd.target_component == DEVICE_COMPID:
            result = self._device_command(cmd, msg, now_ms, att, r)
            src = DEVICE_COMPID
        else:
            result = self._manager_command(cmd, msg, now_ms, att, r)
            src = MANAGER_COMPID
        r.replies.insert(0, command_ack(cmd, result, msg, src))
        event = refusal_event(cmd, result, msg)
        if event is not None:
            r.events.append(event)

    def _device_command(self, cmd: Command, msg: Incoming, now_ms: int, att: AttitudeSample, r: Reaction) -> int:
        """The gimbal device (compid 154) answers requests for its own messages."""
        if cmd.command not in (CMD_REQUEST_MESSAGE, CMD_SET_MESSAGE_INTERVAL):
            return MAV_RESULT_UNSUPPORTED
        if not is_finite(cmd.p[0]):
            return MAV_RESULT_FAILED
        msg_id = int(cmd.p[0])
        if cmd.command == CMD_SET_MESSAGE_INTERVAL:
            if msg_id != MSG_GIMBAL_DEVICE_ATTITUDE_STATUS:
                return MAV_RESULT_DENIED
            return self.streams_for(msg.link).set(msg_id, cmd.p[1])
        if msg_id == MSG_GIMBAL_DEVICE_INFORMATION:
            r.replies.append(reports.device_information(self.rules, self.limits, self._uptime_ms(now_ms)))
        elif msg_id == MSG_GIMBAL_DEVICE_ATTITUDE_STATUS:
            r.replies.append(self.attitude_status(att, now_ms))
        elif msg_id == MSG_HEARTBEAT:
            r.replies.append(self.heartbeats()[1])
        else:
            return MAV_RESULT_DENIED
        return MAV_RESULT_ACCEPTED

    def _manager_command(self, cmd: Command, msg: Incoming, now_ms: int, att: AttitudeSample, r: Reaction) -> int:
        c = cmd.command
        if c == CMD_REQUEST_MESSAGE:
            return self._request_message(cmd, now_ms, att, r)
        if c == CMD_REQUEST_AUTOPILOT_CAPABILITIES:
            r.replies.append(reports.autopilot_version())
            return MAV_RESULT_ACCEPTED
        if c == CMD_SET_MESSAGE_INTERVAL:
            if not is_finite(cmd.p[0]):
                return MAV_RESULT_FAILED
            msg_id = int(cmd.p[0])
            if msg_id not in STREAMABLE:
                return self.rules.cannot_send_result
            return self.streams_for(msg.link).set(msg_id, cmd.p[1])
        if c == CMD_DO_GIMBAL_MANAGER_CONFIGURE:
            return self._configure(cmd, msg, r)
        if c == CMD_DO_GIMBAL_MANAGER_PITCHYAW:
            r.answered = True
            return self._pitchyaw_command(cmd, msg, r)
        if c == CMD_DO_MOUNT_CONTROL:
            r.answered = True
            return self._mount_control(cmd, r)
        if c == CMD_DO_MOUNT_CONFIGURE:
            if is_finite(cmd.p[0]):
                self.mount_mode = int(cmd.p[0])
            return MAV_RESULT_ACCEPTED
        return MAV_RESULT_UNSUPPORTED

    def _request_message(self, cmd: Command, now_ms: int, att: AttitudeSample, r: Reaction) -> int:
        if not is_finite(cmd.p[0]):
            return MAV_RESULT_FAILED
        msg_id = int(cmd.p[0])
        out: Outgoing | None
        if msg_id == MSG_GIMBAL_MANAGER_INFORMATION:
            out = reports.manager_information(self.rules, self.limits, self._uptime_ms(now_ms))
        elif msg_id == MSG_GIMBAL_MANAGER_STATUS:
            out = self.manager_status(now_ms)
        elif msg_id == MSG_GIMBAL_DEVICE_INFORMATION:
            out = reports.device_information(self.rules, self.limits, self._uptime_ms(now_ms))
        elif msg_id == MSG_GIMBAL_DEVICE_ATTITUDE_STATUS:
            out = self.attitude_status(att, now_ms)
        elif msg_id == MSG_CAMERA_INFORMATION and self.config.camera is not None:
            out = reports.camera_information(self.rules, self.config.camera, self._uptime_ms(now_ms))
        elif msg_id == MSG_VIDEO_STREAM_INFORMATION and self.config.camera is not None:
            stream_id = int(cmd.p[1]) if is_finite(cmd.p[1]) else 0
            out = reports.video_stream_information(self.config.camera) if stream_id in (0, 1) else None
        elif msg_id == MSG_AUTOPILOT_VERSION:
            out = reports.autopilot_version()
        elif msg_id == MSG_HEARTBEAT:
            out = self.heartbeats()[0]
        else:
            out = None
        if out is None:
            return self.rules.cannot_send_result
        r.replies.append(out)
        return MAV_RESULT_ACCEPTED

    def _configure(self, cmd: Command, msg: Incoming, r: Reaction) -> int:
        p1, p2 = cmd.p[0], cmd.p[1]  # no flavour reads p3/p4 (secondary control)
        if not (is_finite(p1) and is_finite(p2)):
            return MAV_RESULT_FAILED
        result, new = self.rules.configure(
            p1,
            p2,
            cmd.p[6],
            sender=(msg.src_system, msg.src_component),
            primary=self.primary,
            own=(self.sysid, MANAGER_COMPID),
        )
        if new is not None:
            self._set_primary(new, msg, r)
        return result

    def _pitchyaw_command(self, cmd: Command, msg: Incoming, r: Reaction) -> int:
        pitch, yaw, prate, yrate, flags_f, _, dev_f = cmd.p
        device_id = int(dev_f) if is_finite(dev_f) else -1
        flags = int(flags_f) if is_finite(flags_f) and flags_f >= 0 else 0
        if device_id not in self.rules.device_ids:
            r.drop(DropReason.UNKNOWN_DEVICE, f"1000 for gimbal_device_id {dev_f}")
            return self.rules.unknown_device_result
        if CMD_DO_GIMBAL_MANAGER_PITCHYAW in self.rules.primary_only and not self._is_primary(msg):
            r.drop(DropReason.NOT_PRIMARY, "1000 from non-primary")
            r.events.append(
                (
                    "warning",
                    f"DENIED 1000 from {msg.src_system}/{msg.src_component}: not in primary control "
                    f"(primary is {self.primary[0]}/{self.primary[1]}; send 1001 first)",
                )
            )
            return self.rules.not_primary_result
        self.last_setpoint_flags = flags
        if flags & (FLAG_RETRACT | FLAG_NEUTRAL):
            r.setpoint = self._neutral()
            return MAV_RESULT_ACCEPTED
        return self._apply(self.rules.pitchyaw_command(pitch, yaw, prate, yrate, flags), r)

    def _mount_control(self, cmd: Command, r: Reaction) -> int:
        pitch, roll, yaw = cmd.p[0], cmd.p[1], cmd.p[2]
        if not is_finite(cmd.p[6]):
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
            if not self.rules.mount_gps_point_ok(cmd.p):
                return MAV_RESULT_FAILED
            self.mount_mode = mode
            r.events.append(("info", "mount GPS_POINT: not simulated, the gimbal holds"))
            return MAV_RESULT_ACCEPTED
        if mode != MOUNT_MAVLINK_TARGETING:
            return MAV_RESULT_FAILED
        if not self.rules.mount_targets_ok(pitch, roll, yaw):
            r.events.append(("warning", f"205 invalid angle targets pitch={pitch} roll={roll} yaw={yaw}"))
            return MAV_RESULT_FAILED
        self.mount_mode = mode
        r.setpoint = self._angles(pitch, yaw)
        return MAV_RESULT_ACCEPTED

    # --- setpoint messages --------------------------------------------------------------------
    def _setpoint_message_ok(self, setpoint_id: int, msg: Incoming, r: Reaction) -> bool:
        """Addressing, device id and the flavour's gating of a 287/282."""
        f = msg.fields
        if not self._addressed(f, (0, MANAGER_COMPID)):
            r.drop(
                DropReason.OTHER_TARGET,
                f"{msg.msg_type} for another target {f.get('target_system')}/{f.get('target_component')}",
            )
            return False
        r.answered = True
        if int(f.get("gimbal_device_id", 0)) not in self.rules.device_ids:
            r.drop(DropReason.UNKNOWN_DEVICE, f"{msg.msg_type} for gimbal_device_id {f.get('gimbal_device_id')}")
            return False
        hint = self.rules.ignored_setpoints.get(setpoint_id)
        if hint is not None:
            r.drop(DropReason.NOT_HANDLED, f"{setpoint_id} not handled by {self.rules.name}")
            if setpoint_id not in self._warned_ignored:
                self._warned_ignored.add(setpoint_id)
                r.events.append(("warning", f"{self.rules.name} ignores {msg.msg_type} ({setpoint_id}); {hint}"))
            return False
        if setpoint_id in self.rules.primary_only and not self._is_primary(msg):
            r.drop(DropReason.NOT_PRIMARY, f"{setpoint_id} from non-primary")
            return False
        return True

    def _handle_287(self, msg: Incoming, r: Reaction) -> None:
        if not self._setpoint_message_ok(MSG_GIMBAL_MANAGER_SET_PITCHYAW, msg, r):
            return
        f = msg.fields
        flags = int(f["flags"])
        pitch, yaw, prate, yrate = (float(f[k]) for k in ("pitch", "yaw", "pitch_rate", "yaw_rate"))
        self.last_setpoint_flags = flags
        if flags & (FLAG_RETRACT | FLAG_NEUTRAL):
            r.setpoint = self._neutral()
            return
        self._apply(self.rules.set_pitchyaw(pitch, yaw, prate, yrate, flags), r)

    def _handle_282(self, msg: Incoming, r: Reaction) -> None:
        if not self._setpoint_message_ok(MSG_GIMBAL_MANAGER_SET_ATTITUDE, msg, r):
            return
        f = msg.fields
        flags = int(f["flags"])
        q = [float(v) for v in f["q"]]
        rates = [float(f[k]) for k in ("angular_velocity_x", "angular_velocity_y", "angular_velocity_z")]
        self.last_setpoint_flags = flags
        if flags & (FLAG_RETRACT | FLAG_NEUTRAL):
            r.setpoint = self._neutral()
            return
        self._apply(self.rules.set_attitude(q, rates, flags), r)
