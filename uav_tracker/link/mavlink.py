"""MAVLink gimbal link: Gimbal Protocol v2 (with the legacy mount-control fallback) over pymavlink.

This is the only ``uav_tracker`` module that imports pymavlink. :class:`MavlinkGimbalLink`:

* opens the connection by URL (``udpin:0.0.0.0:14550``, ``udpout:HOST:PORT``, ``tcp:HOST:PORT``,
  serial ``DEVICE[:BAUD]``), speaks MAVLink 2 (optionally signed) and heartbeats at 1 Hz as an
  onboard computer (``MAV_TYPE_ONBOARD_CONTROLLER``, compid 191 by default);
* runs one **reader thread** that blocks on the socket and feeds condition variables (attitude,
  acks, awaited messages), and one **supervisor thread** paced by a monotonic timer that sends the
  heartbeat, detects heartbeat loss and re-acquires the gimbal when the autopilot returns;
* discovers the autopilot (HEARTBEAT from compid 1) and its gimbal manager (REQUEST_MESSAGE 280
  for the limits and the device id; SET_MESSAGE_INTERVAL for 285 and 281), then picks the
  protocol: PX4 -> DO_GIMBAL_MANAGER_CONFIGURE (1001) then GIMBAL_MANAGER_SET_ATTITUDE (282)
  (PX4 ignores 287); ArduPilot -> 1001 (harmless) then GIMBAL_MANAGER_SET_PITCHYAW (287);
  ``legacy`` -> MAV_CMD_DO_MOUNT_CONTROL (205, degrees, MAV_MOUNT_MODE_MAVLINK_TARGETING);
* failsafes: no heartbeat for ``heartbeat_timeout_s`` -> LOST (no commands) until it returns;
  another system taking primary control (281) -> NO_CONTROL (yield); an ack DENIED/FAILED ->
  :class:`GimbalRefusedError` with the reason, or (``protocol="auto"``) the legacy fallback;
* releases control (1001 with -3) on :meth:`disconnect`.

Every message in and out goes to ``recorder.record_mavlink``; link events to ``record_event``.
"""

from __future__ import annotations

import logging
import math
import os
import select
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

os.environ.setdefault("MAVLINK20", "1")

import contextlib

from pymavlink import mavutil

from uav_tracker.errors import ConfigError, GimbalRefusedError, LinkError
from uav_tracker.link.base import GimbalLink, LinkState
from uav_tracker.recording import Level, NullRecorder, Recorder
from uav_tracker.types import AngleLimits, GimbalAttitude, MotionCommand

log = logging.getLogger(__name__)

mav = mavutil.mavlink

ProtocolChoice = Literal["auto", "v2", "legacy"]
PROTOCOLS: tuple[str, ...] = ("auto", "v2", "legacy")

MSG_GIMBAL_MANAGER_INFORMATION = 280
MSG_GIMBAL_MANAGER_STATUS = 281
MSG_GIMBAL_DEVICE_ATTITUDE_STATUS = 285

_URL_PREFIXES = ("udpin:", "udpout:", "udp:", "udpbcast:", "tcp:", "tcpin:")
_NON_AUTOPILOT_TYPES = {mav.MAV_TYPE_GCS, mav.MAV_TYPE_GIMBAL, mav.MAV_TYPE_ONBOARD_CONTROLLER}
_RESULT_NAMES = {
    mav.MAV_RESULT_ACCEPTED: "ACCEPTED",
    mav.MAV_RESULT_TEMPORARILY_REJECTED: "TEMPORARILY_REJECTED",
    mav.MAV_RESULT_DENIED: "DENIED",
    mav.MAV_RESULT_UNSUPPORTED: "UNSUPPORTED",
    mav.MAV_RESULT_FAILED: "FAILED",
    mav.MAV_RESULT_IN_PROGRESS: "IN_PROGRESS",
}
_COMMAND_NAMES = {
    mav.MAV_CMD_REQUEST_MESSAGE: "REQUEST_MESSAGE",
    mav.MAV_CMD_SET_MESSAGE_INTERVAL: "SET_MESSAGE_INTERVAL",
    mav.MAV_CMD_DO_GIMBAL_MANAGER_CONFIGURE: "DO_GIMBAL_MANAGER_CONFIGURE",
    mav.MAV_CMD_DO_MOUNT_CONTROL: "DO_MOUNT_CONTROL",
}
_SETPOINT_FLAGS = (
    mav.GIMBAL_MANAGER_FLAGS_ROLL_LOCK
    | mav.GIMBAL_MANAGER_FLAGS_PITCH_LOCK
    | mav.GIMBAL_MANAGER_FLAGS_YAW_IN_VEHICLE_FRAME
)
_NAN = float("nan")


@dataclass(frozen=True, kw_only=True)
class MavlinkLinkConfig:
    """How to reach the autopilot and how to talk to its gimbal manager.

    ``system_id``/``component_id`` are ours: an onboard computer shares the vehicle's sysid (1) and
    uses MAV_COMP_ID_ONBOARD_COMPUTER (191). ``protocol``: ``auto`` picks v2 and falls back to legacy
    mount control when the manager does not answer or refuses; ``v2`` refuses to fall back.
    """

    url: str
    system_id: int = 1
    component_id: int = 191
    protocol: ProtocolChoice = "auto"
    target_system: int | None = None
    """Autopilot sysid to use; None = the first autopilot heard."""
    heartbeat_interval_s: float = 1.0
    heartbeat_timeout_s: float = 1.0
    command_timeout_s: float = 0.5
    retries: int = 3
    attitude_rate_hz: float = 20.0
    status_rate_hz: float = 5.0
    signing_key_path: str | None = None
    baud: int = 115200
    default_limits: AngleLimits = field(default_factory=AngleLimits)
    reclaim_control: bool = True
    """Take primary control again when the manager reports nobody holds it (after we yielded)."""

    def __post_init__(self) -> None:
        if not self.url or not isinstance(self.url, str):
            raise ConfigError(f"MAVLink URL must be a non-empty string, got {self.url!r}")
        if self.protocol not in PROTOCOLS:
            raise ConfigError(f"protocol must be one of {PROTOCOLS}, got {self.protocol!r}")
        for name in ("system_id", "component_id"):
            v = getattr(self, name)
            if not 1 <= v <= 255:
                raise ConfigError(f"{name} must be in 1..255, got {v}")
        for name in (
            "heartbeat_interval_s",
            "heartbeat_timeout_s",
            "command_timeout_s",
            "attitude_rate_hz",
            "status_rate_hz",
        ):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ConfigError(f"{name} must be a positive number, got {v}")
        if self.retries < 0:
            raise ConfigError(f"retries must be >= 0, got {self.retries}")
        if self.baud <= 0:
            raise ConfigError(f"baud must be positive, got {self.baud}")


@dataclass
class LinkStats:
    """Counters for the status line and the log."""

    messages_in: int = 0
    messages_out: int = 0
    bad_data: int = 0
    setpoints_sent: int = 0
    setpoints_refused: int = 0
    links_lost: int = 0
    control_lost: int = 0


def read_signing_key(path: str | os.PathLike[str]) -> bytes:
    """A MAVLink2 signing key: a file of 32 raw bytes, or of 64 hex digits."""
    p = Path(path)
    try:
        data = p.read_bytes()
    except OSError as e:
        raise ConfigError(f"{p}: cannot read the signing key: {e.strerror}") from e
    if len(data) == 32:
        return data
    text = data.strip()
    if len(text) == 64:
        try:
            return bytes.fromhex(text.decode("ascii"))
        except (UnicodeDecodeError, ValueError):
            pass
    raise ConfigError(f"{p}: a signing key must be 32 raw bytes or 64 hex digits, got {len(data)} bytes")


def euler_to_quaternion(roll_rad: float, pitch_rad: float, yaw_rad: float) -> tuple[float, float, float, float]:
    """Aerospace ZYX Euler angles to a quaternion ``(w, x, y, z)`` (MAVLink order)."""
    cr, sr = math.cos(roll_rad / 2), math.sin(roll_rad / 2)
    cp, sp = math.cos(pitch_rad / 2), math.sin(pitch_rad / 2)
    cy, sy = math.cos(yaw_rad / 2), math.sin(yaw_rad / 2)
    return (
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    )


def quaternion_to_euler(q: tuple[float, float, float, float]) -> tuple[float, float, float]:
    """Quaternion ``(w, x, y, z)`` to aerospace ZYX Euler angles ``(roll, pitch, yaw)`` in radians."""
    w, x, y, z = q
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return roll, pitch, yaw


def open_mavlink_connection(url: str, *, system_id: int, component_id: int, baud: int = 115200) -> Any:
    """Open a pymavlink connection for a URL; serial is ``DEVICE[:BAUD]``. Raises LinkError."""
    try:
        if url.startswith(_URL_PREFIXES):
            return mavutil.mavlink_connection(url, source_system=system_id, source_component=component_id)
        device, _, maybe_baud = url.rpartition(":")
        if device and maybe_baud.isdigit():
            baud = int(maybe_baud)
        else:
            device = url
        return mavutil.mavserial(device, baud=baud, source_system=system_id, source_component=component_id)
    except (OSError, ValueError) as e:
        raise LinkError(f"{url}: cannot open the MAVLink connection: {e}") from e
    except Exception as e:  # pyserial raises its own SerialException
        raise LinkError(f"{url}: cannot open the MAVLink connection: {e}") from e


class _AckSlot:
    __slots__ = ("ack", "command")

    def __init__(self, command: int) -> None:
        self.command = command
        self.ack: Any = None


class MavlinkGimbalLink(GimbalLink):
    """A :class:`GimbalLink` to a MAVLink gimbal manager (autopilot, SITL or companion manager)."""

    def __init__(self, config: MavlinkLinkConfig, recorder: Recorder | None = None) -> None:
        self.config = config
        self.recorder: Recorder = recorder or NullRecorder()
        self._record = type(self.recorder) is not NullRecorder  # skip to_dict() when nobody records
        self.stats = LinkStats()
        self._conn: Any = None
        self._cond = threading.Condition()
        self._send_lock = threading.Lock()
        self._stop = threading.Event()
        self._wake = threading.Event()
        self._threads: list[threading.Thread] = []
        self._wake_r: int | None = None
        self._wake_w: int | None = None
        # guarded by _cond
        self._state = LinkState.DISCONNECTED
        self._attitude: GimbalAttitude | None = None
        self._last_hb_ns: int | None = None
        self._autopilot_id: tuple[int, int] | None = None  # (sysid, compid)
        self._autopilot_type: int | None = None
        self._manager_compid = mav.MAV_COMP_ID_AUTOPILOT1
        self._gimbal_device_id = 0
        self._limits = config.default_limits
        self._protocol: str | None = None  # "v2-282", "v2-287", "legacy"
        self._ack_waiters: dict[int, list[_AckSlot]] = {}
        self._msg_count: dict[int, int] = {}
        self._last_msg: dict[int, Any] = {}
        self._owner: tuple[int, int] | None = None
        self._owned_confirmed = False
        self._recovery_pending = False
        self._reclaim_pending = False
        self._statustext: deque[tuple[int, str]] = deque(maxlen=8)
        self._last_async_warn_ns = 0
        self._worker: threading.Thread | None = None

    # --- public API ---------------------------------------------------------------------
    @property
    def state(self) -> LinkState:
        with self._cond:
            return self._state

    @property
    def protocol(self) -> str | None:
        """The setpoint path in use: ``v2-282``, ``v2-287``, ``legacy`` (None before connect)."""
        return self._protocol

    @property
    def autopilot_type(self) -> int | None:
        """HEARTBEAT.autopilot of the autopilot found (MAV_AUTOPILOT_*)."""
        return self._autopilot_type

    @property
    def gimbal_device_id(self) -> int:
        return self._gimbal_device_id

    @property
    def primary_owner(self) -> tuple[int, int] | None:
        """``(sysid, compid)`` of the primary controller in the latest GIMBAL_MANAGER_STATUS."""
        with self._cond:
            return self._owner

    def limits(self) -> AngleLimits:
        return self._limits

    def attitude(self) -> GimbalAttitude | None:
        with self._cond:
            return self._attitude

    def wait_attitude(self, newer_than_ms: int, timeout_s: float) -> GimbalAttitude | None:
        def ready() -> bool:
            a = self._attitude
            return self._stop.is_set() or (a is not None and a.time_boot_ms >= newer_than_ms)

        with self._cond:
            self._cond.wait_for(ready, timeout=timeout_s)
            a = self._attitude
            return a if a is not None and a.time_boot_ms >= newer_than_ms else None

    def wait_state(self, states: set[LinkState] | LinkState, timeout_s: float) -> LinkState:
        """Block until the state is one of ``states`` (or timeout); return the state then."""
        wanted = {states} if isinstance(states, LinkState) else set(states)
        with self._cond:
            self._cond.wait_for(lambda: self._state in wanted, timeout=timeout_s)
            return self._state

    def open(self) -> None:
        """Open the connection and start the reader and heartbeat threads (``connect`` does it too).

        Opening first lets a ``udpin`` socket be bound before the autopilot starts talking.
        """
        if self._conn is not None:
            return
        cfg = self.config
        self._set_state(LinkState.CONNECTING, "info", f"connecting to {cfg.url}")
        conn = open_mavlink_connection(cfg.url, system_id=cfg.system_id, component_id=cfg.component_id, baud=cfg.baud)
        if cfg.signing_key_path is not None:
            try:
                key = read_signing_key(cfg.signing_key_path)
            except ConfigError:
                conn.close()
                raise
            conn.setup_signing(key, sign_outgoing=True, allow_unsigned_callback=None)
            self._event("info", f"MAVLink2 signing on (key {cfg.signing_key_path})")
        self._conn = conn
        self._stop.clear()
        self._wake_r, self._wake_w = os.pipe()
        for name, target in (("mavlink-reader", self._reader_loop), ("mavlink-supervisor", self._supervisor_loop)):
            t = threading.Thread(target=target, name=name, daemon=True)
            t.start()
            self._threads.append(t)

    def connect(self, timeout_s: float = 10.0) -> None:
        if self._protocol is not None and self._conn is not None:
            return
        self.open()
        try:
            self._wait_autopilot(timeout_s)
            self._discover()
        except BaseException:
            self._shutdown()
            self._set_state(LinkState.DISCONNECTED, "info", f"connect to {self.config.url} failed")
            raise

    def send(self, command: MotionCommand) -> MotionCommand | None:
        if self._state is not LinkState.READY:  # one attribute read: no lock on the hot path
            return None
        limits = self._limits
        pitch, yaw = command.pitch_deg, command.yaw_deg
        if math.isfinite(pitch) and math.isfinite(yaw):
            pitch, yaw = limits.clamp(pitch, yaw)
        rates = command.pitch_rate_deg_s is not None and command.yaw_rate_deg_s is not None
        proto = self._protocol
        target_sys = self._autopilot_id[0] if self._autopilot_id else 1
        if (proto == "legacy" or not rates) and not (math.isfinite(pitch) and math.isfinite(yaw)):
            return None
        if proto == "legacy":
            msg = self._mav.command_long_encode(
                target_sys,
                self._manager_compid,
                mav.MAV_CMD_DO_MOUNT_CONTROL,
                0,
                pitch,
                0.0,
                yaw,
                0.0,
                0.0,
                0.0,
                float(mav.MAV_MOUNT_MODE_MAVLINK_TARGETING),
            )
            sent = MotionCommand(pitch_deg=pitch, yaw_deg=yaw, extra={"msg_id": 205.0})
        elif rates:  # v2 rate setpoint: angles NaN (ignored), both rates set
            p_rate = math.radians(_finite_or(command.pitch_rate_deg_s, 0.0))
            y_rate = math.radians(_finite_or(command.yaw_rate_deg_s, 0.0))
            if proto == "v2-287":
                msg = self._mav.gimbal_manager_set_pitchyaw_encode(
                    target_sys, self._manager_compid, _SETPOINT_FLAGS, self._gimbal_device_id,
                    _NAN, _NAN, p_rate, y_rate,
                )
            else:  # v2-282
                msg = self._mav.gimbal_manager_set_attitude_encode(
                    target_sys, self._manager_compid, _SETPOINT_FLAGS, self._gimbal_device_id,
                    [_NAN, _NAN, _NAN, _NAN], 0.0, p_rate, y_rate,
                )
            sent = MotionCommand(
                pitch_deg=_NAN,
                yaw_deg=_NAN,
                pitch_rate_deg_s=math.degrees(p_rate),
                yaw_rate_deg_s=math.degrees(y_rate),
                extra={"msg_id": 287.0 if proto == "v2-287" else 282.0},
            )
        elif proto == "v2-287":  # angle setpoint, rates NaN
            msg = self._mav.gimbal_manager_set_pitchyaw_encode(
                target_sys, self._manager_compid, _SETPOINT_FLAGS, self._gimbal_device_id,
                math.radians(pitch), math.radians(yaw), _NAN, _NAN,
            )
            sent = MotionCommand(pitch_deg=pitch, yaw_deg=yaw, extra={"msg_id": 287.0})
        else:  # v2-282 angle setpoint: quaternion, rates NaN
            q = euler_to_quaternion(0.0, math.radians(pitch), math.radians(yaw))
            msg = self._mav.gimbal_manager_set_attitude_encode(
                target_sys, self._manager_compid, _SETPOINT_FLAGS, self._gimbal_device_id, list(q), _NAN, _NAN, _NAN
            )
            sent = MotionCommand(pitch_deg=pitch, yaw_deg=yaw, extra={"msg_id": 282.0})
        self._send_msg(msg)
        self.stats.setpoints_sent += 1
        return sent

    def disconnect(self) -> None:
        if self._conn is None:
            return
        with self._cond:
            state = self._state
            owner = self._owner
        if self._protocol and self._protocol.startswith("v2"):
            if state is LinkState.READY or (state is LinkState.NO_CONTROL and owner == self._own_id):
                self._release_control(retries=min(self.config.retries, 1))
            elif state is LinkState.LOST:
                self._release_control(retries=0)
        self._shutdown()
        self._set_state(LinkState.DISCONNECTED, "info", f"disconnected from {self.config.url}")

    # --- discovery ----------------------------------------------------------------------
    @property
    def _mav(self) -> Any:
        return self._conn.mav

    @property
    def _own_id(self) -> tuple[int, int]:
        return (self.config.system_id, self.config.component_id)

    def _wait_autopilot(self, timeout_s: float) -> None:
        with self._cond:
            found = self._cond.wait_for(lambda: self._autopilot_id is not None, timeout=timeout_s)
        if not found:
            hint = (
                " (signing is on: does the autopilot sign with the same key?)" if self.config.signing_key_path else ""
            )
            raise LinkError(f"{self.config.url}: no autopilot HEARTBEAT within {timeout_s:g} s{hint}")
        kind = {mav.MAV_AUTOPILOT_PX4: "PX4", mav.MAV_AUTOPILOT_ARDUPILOTMEGA: "ArduPilot"}.get(
            self._autopilot_type or -1, f"autopilot type {self._autopilot_type}"
        )
        self._event("info", f"found {kind} at sysid {self._autopilot_id[0]} on {self.config.url}")  # type: ignore[index]

    def _discover(self) -> None:
        cfg = self.config
        info = self._request_manager_information(attempts=cfg.retries + 1 if cfg.protocol != "legacy" else 1)
        if info is not None:
            self._apply_manager_information(info)
        self._set_intervals()
        if cfg.protocol == "legacy":
            self._use_legacy("protocol legacy requested")
            return
        if info is None:
            msg = f"{cfg.url}: no gimbal manager answered REQUEST_MESSAGE(GIMBAL_MANAGER_INFORMATION)"
            if cfg.protocol == "v2":
                raise LinkError(msg)
            self._use_legacy(msg + "; falling back to legacy DO_MOUNT_CONTROL")
            return
        refusal = self._take_control()
        if refusal is not None:
            if cfg.protocol == "v2":
                raise GimbalRefusedError(f"{cfg.url}: gimbal manager refused DO_GIMBAL_MANAGER_CONFIGURE: {refusal}")
            self._use_legacy(f"gimbal manager refused control ({refusal}); falling back to legacy DO_MOUNT_CONTROL")
            return
        self._protocol = "v2-282" if self._autopilot_type == mav.MAV_AUTOPILOT_PX4 else "v2-287"
        if self._autopilot_type not in (mav.MAV_AUTOPILOT_PX4, mav.MAV_AUTOPILOT_ARDUPILOTMEGA):
            self._protocol = "v2-282"  # both major managers accept 282
        self._set_state(
            LinkState.READY, "info", f"gimbal control ready: protocol {self._protocol}, limits {self._limits}"
        )

    def _use_legacy(self, why: str) -> None:
        self._protocol = "legacy"
        level: Level = "info" if self.config.protocol == "legacy" else "warning"
        self._event(level, why)
        self._set_state(LinkState.READY, "info", f"gimbal control ready: protocol legacy, limits {self._limits}")

    def _request_manager_information(self, attempts: int) -> Any:
        target = self._autopilot_id
        assert target is not None
        for attempt in range(attempts):
            with self._cond:
                seen = self._msg_count.get(MSG_GIMBAL_MANAGER_INFORMATION, 0)
            ack = self._command(
                mav.MAV_CMD_REQUEST_MESSAGE,
                (float(MSG_GIMBAL_MANAGER_INFORMATION), 0, 0, 0, 0, 0, 0),
                target_compid=target[1],
                retries=0,
                confirmation=attempt,
            )
            with self._cond:
                got = self._cond.wait_for(
                    lambda s=seen: self._msg_count.get(MSG_GIMBAL_MANAGER_INFORMATION, 0) > s,
                    timeout=self.config.command_timeout_s,
                )
                if got:
                    return self._last_msg[MSG_GIMBAL_MANAGER_INFORMATION]
            if ack is not None and ack.result in (
                mav.MAV_RESULT_UNSUPPORTED,
                mav.MAV_RESULT_DENIED,
                mav.MAV_RESULT_FAILED,
            ):
                self._event("warning", f"REQUEST_MESSAGE(280) answered {self._ack_reason(ack)}")
                return None
        return None

    def _apply_manager_information(self, info: Any) -> None:
        self._manager_compid = info.get_srcComponent()
        self._gimbal_device_id = int(info.gimbal_device_id)
        vals = [info.pitch_min, info.pitch_max, info.yaw_min, info.yaw_max]
        if all(math.isfinite(v) for v in vals) and info.pitch_min < info.pitch_max and info.yaw_min < info.yaw_max:
            self._limits = AngleLimits(
                pitch_min_deg=math.degrees(info.pitch_min),
                pitch_max_deg=math.degrees(info.pitch_max),
                yaw_min_deg=math.degrees(info.yaw_min),
                yaw_max_deg=math.degrees(info.yaw_max),
            )
        else:
            self._event("warning", f"gimbal manager reported unusable limits {vals}; using {self._limits}")
        lim = self._limits
        self._event(
            "info",
            f"gimbal manager at compid {self._manager_compid}: device {self._gimbal_device_id}, "
            f"cap_flags {info.cap_flags:#x}, limits pitch {lim.pitch_min_deg:.1f}..{lim.pitch_max_deg:.1f} "
            f"yaw {lim.yaw_min_deg:.1f}..{lim.yaw_max_deg:.1f} deg",
        )

    def _set_intervals(self) -> None:
        target = self._autopilot_id
        assert target is not None
        for msg_id, rate_hz in (
            (MSG_GIMBAL_DEVICE_ATTITUDE_STATUS, self.config.attitude_rate_hz),
            (MSG_GIMBAL_MANAGER_STATUS, self.config.status_rate_hz),
        ):
            ack = self._command(
                mav.MAV_CMD_SET_MESSAGE_INTERVAL,
                (float(msg_id), 1e6 / rate_hz, 0, 0, 0, 0, 0),
                target_compid=target[1],
                retries=1,
            )
            if ack is None or ack.result != mav.MAV_RESULT_ACCEPTED:
                why = "no answer" if ack is None else self._ack_reason(ack)
                self._event("warning", f"SET_MESSAGE_INTERVAL({msg_id}, {rate_hz:g} Hz): {why}")

    def _take_control(self) -> str | None:
        """Send DO_GIMBAL_MANAGER_CONFIGURE taking primary control; the refusal reason or None."""
        sysid, compid = self._own_id
        ack = self._command(
            mav.MAV_CMD_DO_GIMBAL_MANAGER_CONFIGURE,
            (float(sysid), float(compid), -1.0, -1.0, 0.0, 0.0, float(self._gimbal_device_id)),
            target_compid=self._manager_compid,
        )
        if ack is None:
            return f"no COMMAND_ACK after {self.config.retries + 1} tries"
        if ack.result != mav.MAV_RESULT_ACCEPTED:
            return self._ack_reason(ack)
        with self._cond:
            self._owned_confirmed = False
            # a 281 naming us confirms it; without one (no 281 stream) trust the ack
            self._cond.wait_for(lambda: self._owner == self._own_id, timeout=max(0.5, 3.0 / self.config.status_rate_hz))
            if self._owner == self._own_id:
                self._owned_confirmed = True
        self._event("info", f"took primary gimbal control as {sysid}/{compid}")
        return None

    def _release_control(self, retries: int) -> None:
        ack = self._command(
            mav.MAV_CMD_DO_GIMBAL_MANAGER_CONFIGURE,
            (-3.0, -3.0, -3.0, -3.0, 0.0, 0.0, float(self._gimbal_device_id)),
            target_compid=self._manager_compid,
            retries=retries,
        )
        if ack is not None and ack.result == mav.MAV_RESULT_ACCEPTED:
            self._event("info", "released gimbal control")
        else:
            self._event(
                "warning", f"release of gimbal control not acknowledged ({self._ack_reason(ack) if ack else 'no ack'})"
            )

    # --- commands -----------------------------------------------------------------------
    def _command(
        self,
        command: int,
        params: tuple[float, ...],
        *,
        target_compid: int,
        retries: int | None = None,
        confirmation: int = 0,
    ) -> Any:
        """COMMAND_LONG with ack matching and retries; the final COMMAND_ACK or None on timeout."""
        if self._stop.is_set():
            return None
        retries = self.config.retries if retries is None else retries
        target_sys = self._autopilot_id[0] if self._autopilot_id else 1
        slot = _AckSlot(command)
        with self._cond:
            self._ack_waiters.setdefault(command, []).append(slot)
        try:
            for attempt in range(retries + 1):
                msg = self._mav.command_long_encode(
                    target_sys, target_compid, command, min(confirmation + attempt, 255), *params
                )
                self._send_msg(msg)
                deadline = time.monotonic() + self.config.command_timeout_s
                with self._cond:
                    while not self._stop.is_set():
                        ack = slot.ack
                        if ack is not None and ack.result != mav.MAV_RESULT_IN_PROGRESS:
                            break
                        if ack is not None:  # IN_PROGRESS: extend the wait
                            slot.ack = None
                            deadline = time.monotonic() + self.config.command_timeout_s
                        remaining = deadline - time.monotonic()
                        if remaining <= 0:
                            break
                        self._cond.wait(remaining)
                    ack = slot.ack
                if ack is not None and ack.result != mav.MAV_RESULT_IN_PROGRESS:
                    if ack.result == mav.MAV_RESULT_TEMPORARILY_REJECTED and attempt < retries:
                        slot.ack = None
                        continue
                    return ack
                if self._stop.is_set():
                    return None
                log.debug("no ack for %s (try %d)", _COMMAND_NAMES.get(command, command), attempt + 1)
            return None
        finally:
            with self._cond:
                waiters = self._ack_waiters.get(command, [])
                if slot in waiters:
                    waiters.remove(slot)

    def _ack_reason(self, ack: Any) -> str:
        name = _COMMAND_NAMES.get(ack.command, str(ack.command))
        reason = f"{name} -> {_RESULT_NAMES.get(ack.result, str(ack.result))}"
        if getattr(ack, "result_param2", 0):
            reason += f" (result_param2={ack.result_param2})"
        now = time.monotonic_ns()
        with self._cond:
            texts = [t for (t_ns, t) in self._statustext if now - t_ns < 2_000_000_000]
        if texts:
            reason += f": {texts[-1]}"
        return reason

    def _send_msg(self, msg: Any) -> None:
        conn = self._conn
        if conn is None:
            return
        with self._send_lock:
            try:
                conn.mav.send(msg)
            except OSError as e:
                log.warning("MAVLink send failed on %s: %s", self.config.url, e)
                return
            self.stats.messages_out += 1
        if self._record:
            self.recorder.record_mavlink(
                time.monotonic_ns(), "out", msg.get_type(), msg.to_dict(), bytes(msg.get_msgbuf())
            )

    # --- threads ------------------------------------------------------------------------
    def _reader_loop(self) -> None:
        conn = self._conn
        fds = [conn.fd, self._wake_r] if conn.fd is not None else [self._wake_r]
        while not self._stop.is_set():
            try:
                msg = conn.recv_msg()
            except Exception as e:  # a closed socket or a broken serial port
                if self._stop.is_set():
                    return
                log.warning("MAVLink read failed on %s: %s", self.config.url, e)
                msg = None
                self._stop.wait(0.1)
            if msg is None:
                try:
                    select.select(fds, [], [], 1.0)
                except (OSError, ValueError):
                    if self._stop.is_set():
                        return
                continue
            try:
                self._handle(msg)
            except Exception:  # never let one odd message kill the link
                log.exception("error handling %s", msg.get_type())

    def _handle(self, msg: Any) -> None:
        mtype = msg.get_type()
        if mtype == "BAD_DATA":
            self.stats.bad_data += 1
            return
        self.stats.messages_in += 1
        if self._record:
            self.recorder.record_mavlink(time.monotonic_ns(), "in", mtype, msg.to_dict(), bytes(msg.get_msgbuf()))
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        ap = self._autopilot_id
        if mtype == "HEARTBEAT":
            self._on_heartbeat(msg, src)
            return
        if ap is None or src[0] != ap[0]:
            return
        msg_id = msg.get_msgId()
        if mtype == "GIMBAL_DEVICE_ATTITUDE_STATUS":
            self._on_attitude(msg, src)
        elif mtype == "COMMAND_ACK":
            self._on_ack(msg)
        elif mtype == "GIMBAL_MANAGER_STATUS":
            self._on_manager_status(msg)
        elif mtype == "STATUSTEXT":
            with self._cond:
                self._statustext.append((time.monotonic_ns(), str(msg.text)))
        with self._cond:
            self._msg_count[msg_id] = self._msg_count.get(msg_id, 0) + 1
            self._last_msg[msg_id] = msg
            self._cond.notify_all()

    def _on_heartbeat(self, msg: Any, src: tuple[int, int]) -> None:
        with self._cond:
            if self._autopilot_id is None:
                want = self.config.target_system
                if (
                    src[1] == mav.MAV_COMP_ID_AUTOPILOT1
                    and msg.autopilot != mav.MAV_AUTOPILOT_INVALID
                    and msg.type not in _NON_AUTOPILOT_TYPES
                    and (want is None or want == src[0])
                ):
                    self._autopilot_id = src
                    self._autopilot_type = int(msg.autopilot)
                    self._last_hb_ns = time.monotonic_ns()
                    self._cond.notify_all()
                return
            if src != self._autopilot_id:
                return
            self._last_hb_ns = time.monotonic_ns()
            if self._state is LinkState.LOST:
                self._recovery_pending = True
                self._wake.set()
            self._cond.notify_all()

    def _on_attitude(self, msg: Any, src: tuple[int, int]) -> None:
        dev = self._gimbal_device_id
        gid = int(getattr(msg, "gimbal_device_id", 0) or 0)
        if dev and gid not in (0, dev) and src[1] != dev:
            return
        q = tuple(float(v) for v in msg.q)
        if not all(math.isfinite(v) for v in q):
            return
        roll, pitch, yaw = quaternion_to_euler(q)  # type: ignore[arg-type]
        att = GimbalAttitude(
            pitch_deg=math.degrees(pitch),
            yaw_deg=math.degrees(yaw),
            roll_deg=math.degrees(roll),
            time_boot_ms=int(msg.time_boot_ms),
        )
        with self._cond:
            self._attitude = att

    def _on_ack(self, msg: Any) -> None:
        if msg.target_system not in (0, self.config.system_id) or msg.target_component not in (
            0,
            self.config.component_id,
        ):
            return
        with self._cond:
            waiters = self._ack_waiters.get(msg.command)
            if waiters:
                for slot in waiters:
                    slot.ack = msg
                return
        if msg.result not in (mav.MAV_RESULT_ACCEPTED, mav.MAV_RESULT_IN_PROGRESS):
            self.stats.setpoints_refused += 1
            now = time.monotonic_ns()
            if now - self._last_async_warn_ns > 1_000_000_000:  # rate-limited
                self._last_async_warn_ns = now
                reason = self._ack_reason(msg)
                log.warning("gimbal refused a setpoint: %s", reason)
                self.recorder.record_event(now, "warning", f"gimbal refused a setpoint: {reason}")

    def _on_manager_status(self, msg: Any) -> None:
        dev = self._gimbal_device_id
        if dev and msg.gimbal_device_id not in (0, dev):
            return
        owner = (int(msg.primary_control_sysid), int(msg.primary_control_compid))
        with self._cond:
            self._owner = owner
            if self._protocol is None or self._protocol == "legacy":
                return
            if owner == self._own_id:
                self._owned_confirmed = True
                if self._state is LinkState.NO_CONTROL:
                    self._set_state_locked(LinkState.READY, "info", "primary gimbal control is ours again")
            elif owner == (0, 0):
                if self._state is LinkState.NO_CONTROL and self.config.reclaim_control:
                    self._reclaim_pending = True
                    self._wake.set()
            elif self._state is LinkState.READY and self._owned_confirmed:
                self.stats.control_lost += 1
                self._owned_confirmed = False
                self._set_state_locked(
                    LinkState.NO_CONTROL,
                    "warning",
                    f"system {owner[0]}/{owner[1]} took primary gimbal control: yielding (no setpoints)",
                )

    def _supervisor_loop(self) -> None:
        cfg = self.config
        next_hb = time.monotonic()
        while not self._stop.is_set():
            now = time.monotonic()
            if now >= next_hb:
                self._send_heartbeat()
                next_hb = max(next_hb + cfg.heartbeat_interval_s, now)
            deadline = next_hb
            with self._cond:
                last = self._last_hb_ns
                state = self._state
                if last is not None and state in (LinkState.READY, LinkState.NO_CONTROL):
                    age_s = (time.monotonic_ns() - last) / 1e9
                    if age_s > cfg.heartbeat_timeout_s:
                        self.stats.links_lost += 1
                        self._recovery_pending = False
                        self._set_state_locked(
                            LinkState.LOST,
                            "warning",
                            f"no autopilot HEARTBEAT for {age_s:.1f} s on {cfg.url}: commanding stopped",
                        )
                    else:
                        deadline = min(deadline, now + cfg.heartbeat_timeout_s - age_s + 0.01)
                recovery, self._recovery_pending = self._recovery_pending, False
                reclaim, self._reclaim_pending = self._reclaim_pending, False
            if recovery:
                self._start_worker("mavlink-recover", self._recover)
            if reclaim:
                self._start_worker("mavlink-reclaim", self._reclaim)
            self._wake.wait(max(0.0, deadline - time.monotonic()))
            self._wake.clear()

    def _start_worker(self, name: str, fn: Callable[[], None]) -> None:
        """Run a blocking re-acquisition (acks, retries) off the heartbeat thread, one at a time."""
        with self._cond:
            if self._worker is not None and self._worker.is_alive():
                return
            self._worker = threading.Thread(target=fn, name=name, daemon=True)
            self._worker.start()

    def _send_heartbeat(self) -> None:
        if self._conn is None:
            return
        msg = self._mav.heartbeat_encode(
            mav.MAV_TYPE_ONBOARD_CONTROLLER, mav.MAV_AUTOPILOT_INVALID, 0, 0, mav.MAV_STATE_ACTIVE
        )
        self._send_msg(msg)

    def _recover(self) -> None:
        """The autopilot's heartbeat returned after a loss: re-request streams and retake control."""
        self._event("info", f"autopilot HEARTBEAT back on {self.config.url}: re-acquiring the gimbal")
        self._set_intervals()
        if self._protocol and self._protocol.startswith("v2"):
            refusal = self._take_control()
            if refusal is not None:
                self._set_state(LinkState.NO_CONTROL, "warning", f"could not retake gimbal control: {refusal}")
                return
        with self._cond:
            if self._state is LinkState.LOST:
                self._set_state_locked(LinkState.READY, "info", "gimbal control ready again")

    def _reclaim(self) -> None:
        refusal = self._take_control()
        if refusal is None:
            with self._cond:
                if self._state is LinkState.NO_CONTROL:
                    self._set_state_locked(LinkState.READY, "info", "primary gimbal control was free: taken back")
        else:
            self._event("warning", f"could not take back gimbal control: {refusal}")

    # --- state and events ---------------------------------------------------------------
    def _set_state(self, state: LinkState, level: Level, message: str) -> None:
        with self._cond:
            self._set_state_locked(state, level, message)

    def _set_state_locked(self, state: LinkState, level: Level, message: str) -> None:
        changed = state is not self._state
        self._state = state
        self._cond.notify_all()
        if changed:
            self._event(level, f"link {state.value}: {message}")

    def _event(self, level: Level, message: str) -> None:
        getattr(log, level)(message)
        self.recorder.record_event(time.monotonic_ns(), level, message)

    def _shutdown(self) -> None:
        self._stop.set()
        self._wake.set()
        if self._wake_w is not None:
            with contextlib.suppress(OSError):
                os.write(self._wake_w, b"x")
        with self._cond:
            self._cond.notify_all()
        worker = self._worker
        for t in [*self._threads, *([worker] if worker is not None else [])]:
            if t is not threading.current_thread():
                t.join(timeout=2.0)
        self._threads.clear()
        if self._conn is not None:
            try:
                self._conn.close()
            except Exception as e:  # closing a broken port must not mask the real error
                log.debug("close failed: %s", e)
        self._conn = None
        for fd in (self._wake_r, self._wake_w):
            if fd is not None:
                with contextlib.suppress(OSError):
                    os.close(fd)
        self._wake_r = self._wake_w = None


def _finite_or(v: float | None, default: float) -> float:
    return v if v is not None and math.isfinite(v) else default


__all__ = [
    "PROTOCOLS",
    "LinkStats",
    "MavlinkGimbalLink",
    "MavlinkLinkConfig",
    "euler_to_quaternion",
    "quaternion_to_euler",
    "read_signing_key",
]
