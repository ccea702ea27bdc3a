"""Gimbal links: how setpoints reach a gimbal (MAVLink to an autopilot or its SITL)."""

from uav_tracker.link.base import GimbalLink, LinkState

__all__ = ["GimbalLink", "LinkState"]
