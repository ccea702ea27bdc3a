"""What an autopilot flavour decides in the SITL's gimbal manager: the :class:`FlavourRules` contract.

The manager (:mod:`sitl.manager`) owns the state (primary controller, YAW_LOCK, stream intervals)
and the flow every flavour shares: addressing, COMMAND_ACK, RETRACT/NEUTRAL, clamping to the
limits, non-finite values never reaching the gimbal. A flavour says everything that differs:

* **ids** -- the HEARTBEAT autopilot type, which ``gimbal_device_id`` the manager reports, which
  component sends 283/285 with which id, and the device ids it accepts;
* **streams** -- the default 281/285 and vehicle-telemetry intervals, and the yaw frame of 285;
* **control gating** -- which setpoints it ignores altogether and which it takes from the primary
  controller only; what DO_GIMBAL_MANAGER_CONFIGURE (1001) means;
* **quirks** -- how it reads 1000, 287 and 282 (units, NaN, angles-and-rates), its DO_MOUNT_CONTROL
  (205) checks and its yaw wrap;
* **result codes** -- what a command gets when the message cannot be sent or the device is unknown;
* **limits** -- its default mount limits, the parameters that set them and its rate timeout.

Rules hold no state: one instance can serve any number of managers. A rule method returns a
:class:`Decision`; the manager applies it.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType
from typing import ClassVar

from sitl.gimbal import AngleSetpoint, RateSetpoint, Setpoint
from sitl.messages import FLAG_YAW_LOCK, MAV_PARAM_TYPE_REAL32, MAV_RESULT_ACCEPTED, MAV_RESULT_DENIED, DropReason
from uav_tracker.geometry.rotations import euler_deg_from_quaternion
from uav_tracker.types import AngleLimits


@dataclass(frozen=True, slots=True)
class Decision:
    """A flavour's reading of one gimbal setpoint (1000, 287 or 282) that passed the gating."""

    setpoint: Setpoint | None = None
    """Angles in degrees before clamping (a None axis keeps its target), or rates in deg/s."""
    yaw_lock: bool | None = None
    """The new YAW_LOCK state; None leaves it unchanged."""
    result: int = MAV_RESULT_ACCEPTED
    """The COMMAND_ACK result (1000 only; messages get no answer)."""
    dropped: DropReason | None = None
    """Why the setpoint is ignored, or None."""
    detail: str = ""
    """A human account of the drop for the logs."""


def yaw_lock_of(flags: int) -> bool:
    """The YAW_LOCK bit of GIMBAL_MANAGER_FLAGS."""
    return bool(flags & FLAG_YAW_LOCK)


class FlavourRules(ABC):
    """Everything in which one autopilot's gimbal manager differs from another's."""

    name: ClassVar[str]
    """The flavour's name in :data:`sitl.flavours.FLAVOURS` (and in GIMBAL_DEVICE_INFORMATION.custom_name)."""

    # --- ids ------------------------------------------------------------------------------
    autopilot_type: ClassVar[int]
    """HEARTBEAT.autopilot of the autopilot component (MAV_AUTOPILOT)."""
    manager_device_id: ClassVar[int]
    """``gimbal_device_id`` the manager reports in 280/281 (and CAMERA_INFORMATION)."""
    status_source: ClassVar[tuple[int, int]]
    """``(src_component, gimbal_device_id)`` of 283/285."""
    device_ids: ClassVar[frozenset[int]]
    """The ``gimbal_device_id`` values 1000/287/282 (and a flavour that checks it, 1001) may address."""

    # --- control gating -------------------------------------------------------------------
    ignored_setpoints: ClassVar[Mapping[int, str]] = MappingProxyType({})
    """Setpoint messages the flavour does not handle at all -> the hint of the one-time warning."""
    primary_only: ClassVar[frozenset[int]] = frozenset()
    """Setpoints (message or command ids) taken from the primary controller only."""

    # --- result codes ---------------------------------------------------------------------
    cannot_send_result: ClassVar[int]
    """REQUEST_MESSAGE / SET_MESSAGE_INTERVAL for a message the SITL cannot send."""
    unknown_device_result: ClassVar[int]
    """A command (1000) for a ``gimbal_device_id`` not in :attr:`device_ids`."""
    not_primary_result: ClassVar[int] = MAV_RESULT_DENIED
    """A command in :attr:`primary_only` from anyone but the primary controller."""

    # --- limits ---------------------------------------------------------------------------
    mount_limits: ClassVar[AngleLimits]
    """The default mount limits (intersected with the camera's by the vehicle)."""
    rate_timeout_s: ClassVar[float | None]
    """Rate setpoints stop this long after the last rate command; None: they run until replaced."""
    earth_frame_status: ClassVar[bool]
    """In yaw lock, GIMBAL_DEVICE_ATTITUDE_STATUS (285) carries the yaw relative to North (YAW_IN_EARTH_FRAME,
    ``delta_yaw`` = the vehicle's yaw); False: always relative to the vehicle (YAW_IN_VEHICLE_FRAME)."""
    limit_params: ClassVar[Mapping[str, str]] = MappingProxyType({})
    """Parameter name -> :class:`~uav_tracker.types.AngleLimits` field (deg) that PARAM_SET changes
    at run time (:mod:`sitl.params`); empty: the flavour's limits cannot be set by parameter."""
    limit_param_type: ClassVar[int] = MAV_PARAM_TYPE_REAL32
    """The MAV_PARAM_TYPE of :attr:`limit_params`: how a PARAM_SET value is stored (an integer type
    truncates it, :func:`sitl.params.stored_value`) and what PARAM_VALUE's ``param_type`` says."""

    # --- streams --------------------------------------------------------------------------
    @abstractmethod
    def default_interval_s(self, msg_id: int, configured_rate_hz: float) -> float:
        """Interval of stream ``msg_id`` (281, 285, 30, 33 or 32) until SET_MESSAGE_INTERVAL changes it.

        ``configured_rate_hz`` is the SITL's configured rate of that stream (``attitude_rate_hz`` /
        ``status_rate_hz`` / ``vehicle_attitude_rate_hz`` / ``position_rate_hz``); a flavour with fixed
        defaults ignores it.
        """

    # --- control --------------------------------------------------------------------------
    @abstractmethod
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
        """DO_GIMBAL_MANAGER_CONFIGURE (1001) with finite ``p1`` / ``p2``: ``(result, new primary or None)``.

        ``sender`` sent it, ``primary`` holds control now, ``own`` is the autopilot's ``(sysid, compid)``.
        """

    # --- setpoints (after addressing, device id, gating and RETRACT/NEUTRAL) ----------------
    @abstractmethod
    def pitchyaw_command(self, pitch: float, yaw: float, pitch_rate: float, yaw_rate: float, flags: int) -> Decision:
        """DO_GIMBAL_MANAGER_PITCHYAW (1000) params 1-4 as sent (deg, deg/s, NaN = unset)."""

    @abstractmethod
    def set_pitchyaw(self, pitch: float, yaw: float, pitch_rate: float, yaw_rate: float, flags: int) -> Decision:
        """GIMBAL_MANAGER_SET_PITCHYAW (287) fields as sent (rad, rad/s, NaN = unset)."""

    @abstractmethod
    def set_attitude(self, q: Sequence[float], rates: Sequence[float], flags: int) -> Decision:
        """GIMBAL_MANAGER_SET_ATTITUDE (282): ``q`` ``[w, x, y, z]`` and angular velocity x, y, z [rad/s]."""

    # --- DO_MOUNT_CONTROL (205) and angles -------------------------------------------------
    @abstractmethod
    def mount_targets_ok(self, pitch: float, roll: float, yaw: float) -> bool:
        """Whether 205 in MAVLINK_TARGETING may use these angle targets (deg); False -> FAILED."""

    @abstractmethod
    def mount_gps_point_ok(self, p: Sequence[float]) -> bool:
        """Whether 205 in GPS_POINT with params ``p`` (1..7) is accepted; False -> FAILED."""

    @abstractmethod
    def wrap_yaw_deg(self, yaw: float) -> float:
        """A commanded yaw (deg, not NaN) as the flavour reads it before clamping."""

    # --- shared readings ------------------------------------------------------------------
    @staticmethod
    def attitude_target(q: Sequence[float], rates: Sequence[float], flags: int) -> Decision:
        """282 read the common way: a quaternion without NaN -> angles, else the pitch/yaw rates.

        Rates: NaN components count as 0 (AP would pass NaN on); all NaN -> only YAW_LOCK changes.
        """
        lock = yaw_lock_of(flags)
        if not any(math.isnan(v) for v in q):
            _, pitch, yaw = euler_deg_from_quaternion(q)
            return Decision(
                AngleSetpoint(pitch if math.isfinite(pitch) else None, yaw if math.isfinite(yaw) else None),
                yaw_lock=lock,
            )
        if all(math.isnan(v) for v in rates):
            return Decision(yaw_lock=lock)  # nothing to do
        py = [math.degrees(v) if math.isfinite(v) else 0.0 for v in rates[1:]]
        return Decision(RateSetpoint(py[0], py[1]), yaw_lock=lock)
