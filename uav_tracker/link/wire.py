"""The MAVLink wire: the only ``uav_tracker`` module that imports pymavlink.

It opens a connection by URL (``udpin:0.0.0.0:14550``, ``udpout:HOST:PORT``, ``tcp:HOST:PORT``,
serial ``DEVICE[:BAUD]``), makes it speak **MAVLink 2** whatever pymavlink chose at import, turns
MAVLink 2 signing on from a key file, and names the MAV_* constants the rest of the link uses.

Why MAVLink 2 is set per connection: pymavlink picks its dialect module once, when ``mavutil`` is
first imported, from the ``MAVLINK20`` environment variable. Setting that variable in our module
does nothing when anything imported pymavlink before us (MAVSDK tooling, a test, the SITL), and the
v1 dialect cannot carry message ids above 255 (GIMBAL_MANAGER_* are 280..288) nor sign. So every
connection gets its own MAVLink 2 protocol object (:func:`speak_mavlink2`): the
``pymavlink.dialects.v20.all`` dialect (pymavlink's default: common plus every autopilot's and
vendor's messages, so nothing PX4 or ArduPilot sends parses as BAD_DATA), bound to the connection
with the same source ids and robust parsing.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from pymavlink import mavutil
from pymavlink.dialects.v20 import all as mavlink2

from uav_tracker.errors import ConfigError, LinkError

MavConnection = Any
"""A pymavlink ``mavfile`` (``conn.mav`` is its protocol object: ``*_encode``, ``send``)."""

MSG_GIMBAL_MANAGER_INFORMATION: int = mavlink2.MAVLINK_MSG_ID_GIMBAL_MANAGER_INFORMATION  # 280
MSG_GIMBAL_MANAGER_STATUS: int = mavlink2.MAVLINK_MSG_ID_GIMBAL_MANAGER_STATUS  # 281
MSG_GIMBAL_MANAGER_SET_ATTITUDE: int = mavlink2.MAVLINK_MSG_ID_GIMBAL_MANAGER_SET_ATTITUDE  # 282
MSG_GIMBAL_DEVICE_ATTITUDE_STATUS: int = mavlink2.MAVLINK_MSG_ID_GIMBAL_DEVICE_ATTITUDE_STATUS  # 285
MSG_GIMBAL_MANAGER_SET_PITCHYAW: int = mavlink2.MAVLINK_MSG_ID_GIMBAL_MANAGER_SET_PITCHYAW  # 287

MAV_CMD_DO_MOUNT_CONTROL: int = mavlink2.MAV_CMD_DO_MOUNT_CONTROL  # 205
MAV_CMD_SET_MESSAGE_INTERVAL: int = mavlink2.MAV_CMD_SET_MESSAGE_INTERVAL  # 511
MAV_CMD_REQUEST_MESSAGE: int = mavlink2.MAV_CMD_REQUEST_MESSAGE  # 512
MAV_CMD_DO_GIMBAL_MANAGER_CONFIGURE: int = mavlink2.MAV_CMD_DO_GIMBAL_MANAGER_CONFIGURE  # 1001

MAV_RESULT_ACCEPTED: int = mavlink2.MAV_RESULT_ACCEPTED
MAV_RESULT_TEMPORARILY_REJECTED: int = mavlink2.MAV_RESULT_TEMPORARILY_REJECTED
MAV_RESULT_DENIED: int = mavlink2.MAV_RESULT_DENIED
MAV_RESULT_UNSUPPORTED: int = mavlink2.MAV_RESULT_UNSUPPORTED
MAV_RESULT_FAILED: int = mavlink2.MAV_RESULT_FAILED
MAV_RESULT_IN_PROGRESS: int = mavlink2.MAV_RESULT_IN_PROGRESS

MAV_AUTOPILOT_INVALID: int = mavlink2.MAV_AUTOPILOT_INVALID
MAV_AUTOPILOT_PX4: int = mavlink2.MAV_AUTOPILOT_PX4
MAV_AUTOPILOT_ARDUPILOTMEGA: int = mavlink2.MAV_AUTOPILOT_ARDUPILOTMEGA
MAV_TYPE_GCS: int = mavlink2.MAV_TYPE_GCS
MAV_TYPE_GIMBAL: int = mavlink2.MAV_TYPE_GIMBAL
MAV_TYPE_ONBOARD_CONTROLLER: int = mavlink2.MAV_TYPE_ONBOARD_CONTROLLER
MAV_STATE_ACTIVE: int = mavlink2.MAV_STATE_ACTIVE
MAV_COMP_ID_AUTOPILOT1: int = mavlink2.MAV_COMP_ID_AUTOPILOT1

MAV_MOUNT_MODE_MAVLINK_TARGETING: int = mavlink2.MAV_MOUNT_MODE_MAVLINK_TARGETING
GIMBAL_MANAGER_FLAGS_ROLL_LOCK: int = mavlink2.GIMBAL_MANAGER_FLAGS_ROLL_LOCK
GIMBAL_MANAGER_FLAGS_PITCH_LOCK: int = mavlink2.GIMBAL_MANAGER_FLAGS_PITCH_LOCK
GIMBAL_MANAGER_FLAGS_YAW_IN_VEHICLE_FRAME: int = mavlink2.GIMBAL_MANAGER_FLAGS_YAW_IN_VEHICLE_FRAME

_URL_PREFIXES = ("udpin:", "udpout:", "udp:", "udpbcast:", "tcp:", "tcpin:")


def mavlink2_protocol(*, system_id: int, component_id: int, file: Any = None) -> Any:
    """A MAVLink 2 protocol object (``*_encode`` builders, ``send``, ``parse_buffer``).

    With ``file=None`` it only builds messages: a message's sequence number, source ids and
    signature are set when a connection's ``conn.mav.send`` packs it, so one builder serves any
    connection (and the tests, which need no socket).
    """
    proto = mavlink2.MAVLink(file, srcSystem=system_id, srcComponent=component_id)
    proto.robust_parsing = True  # a corrupt frame becomes BAD_DATA, never an exception
    return proto


def speak_mavlink2(conn: MavConnection) -> None:
    """Make an open pymavlink connection send and parse MAVLink 2, whatever dialect ``mavutil`` loaded.

    Replaces ``conn.mav`` with a v2 protocol object (same source ids, ``conn.robust_parsing``) and
    marks the connection as v2, so pymavlink's auto-switch on the first received frame
    (``mavfile.auto_mavlink_version``) never swaps it back and drops the signing state.
    Call it before :func:`enable_signing`.
    """
    proto = mavlink2.MAVLink(conn, srcSystem=conn.source_system, srcComponent=conn.source_component)
    proto.robust_parsing = conn.robust_parsing
    conn.mav = proto
    conn.WIRE_PROTOCOL_VERSION = mavlink2.WIRE_PROTOCOL_VERSION
    conn.first_byte = False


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


def enable_signing(conn: MavConnection, key: bytes) -> None:
    """Sign every outgoing frame and accept only frames signed with ``key``."""
    conn.setup_signing(key, sign_outgoing=True, allow_unsigned_callback=None)


def open_connection(url: str, *, system_id: int, component_id: int, baud: int = 115200) -> MavConnection:
    """Open a MAVLink 2 connection for a URL; serial is ``DEVICE[:BAUD]``. Raises LinkError naming the URL."""
    try:
        if url.startswith(_URL_PREFIXES):
            conn = mavutil.mavlink_connection(url, source_system=system_id, source_component=component_id)
        else:
            device, _, maybe_baud = url.rpartition(":")
            if device and maybe_baud.isdigit():
                baud = int(maybe_baud)
            else:
                device = url
            conn = mavutil.mavserial(device, baud=baud, source_system=system_id, source_component=component_id)
    except (OSError, ValueError) as e:
        raise LinkError(f"{url}: cannot open the MAVLink connection: {e}") from e
    except Exception as e:  # pyserial raises its own SerialException
        raise LinkError(f"{url}: cannot open the MAVLink connection: {e}") from e
    speak_mavlink2(conn)
    return conn


__all__ = [
    "MavConnection",
    "enable_signing",
    "mavlink2_protocol",
    "open_connection",
    "read_signing_key",
    "speak_mavlink2",
]
