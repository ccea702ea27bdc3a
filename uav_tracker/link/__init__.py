"""Gimbal links: how setpoints reach a gimbal (MAVLink to an autopilot or its SITL).

* :mod:`~uav_tracker.link.base` -- the :class:`GimbalLink` seam and :class:`LinkState`;
* :mod:`~uav_tracker.link.checks` -- ``check_link``, the seam's conformance checker;
* the MAVLink backend: :mod:`~uav_tracker.link.mavlink` (the link: threads, state, discovery flow),
  :mod:`~uav_tracker.link.config` (its config), :mod:`~uav_tracker.link.wire` (pymavlink, URLs,
  MAVLink 2, signing), :mod:`~uav_tracker.link.encoders` (one setpoint encoder per protocol),
  :mod:`~uav_tracker.link.commands` (COMMAND_LONG and acks), :mod:`~uav_tracker.link.discovery`
  (autopilot, manager information, protocol choice), :mod:`~uav_tracker.link.control` (primary control),
  :mod:`~uav_tracker.link.heartbeat` (when the autopilot counts as lost, and the timeout's default);
* our MAVLink camera on the same connection, which a ground station switches tracking with:
  :mod:`~uav_tracker.link.camera_protocol` (the camera protocol, pure) and
  :mod:`~uav_tracker.link.camera` (its thread and wiring onto the link).
"""

from uav_tracker.link.base import GimbalLink, LinkState

__all__ = ["GimbalLink", "LinkState"]
