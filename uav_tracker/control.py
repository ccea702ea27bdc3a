"""The control law: a smoothed displacement and where the gimbal points -> the command to send.

One strategy object per control mode, chosen once from the configuration
(:meth:`uav_tracker.controller.ControllerConfig.control_law`), so the controller's step has no
mode branches:

* :class:`AngleLaw` -- paper Eq. 1: setpoint = base attitude + angle delta, clamped to the gimbal
  manager's limits; sent as an :class:`~uav_tracker.types.AngleCommand`.
* :class:`RateLaw` -- the same clamped setpoint, turned into the rate that reaches it in one frame,
  ``(setpoint - base) / dt`` limited to ``+-max_rate_deg_s`` per axis; sent as a
  :class:`~uav_tracker.types.RateCommand` that also carries the setpoint (``target``), so a protocol
  without rates (legacy DO_MOUNT_CONTROL) sends that angle instead.

Both hold the gimbal where it is going with :meth:`ControlLaw.hold`: the angle law re-sends the
target angle, the rate law sends zero rates (with the target for legacy links).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import ClassVar, Literal

from uav_tracker.errors import ConfigError
from uav_tracker.geometry import FieldOfView, displacement_to_angles_deg
from uav_tracker.types import AngleCommand, AngleLimits, Command, Displacement, RateCommand

ControlMode = Literal["angle", "rate"]
"""The ``--mode`` names: :class:`AngleLaw` and :class:`RateLaw`."""
CONTROL_MODES: tuple[ControlMode, ...] = ("angle", "rate")


@dataclass(frozen=True, kw_only=True)
class ControlLaw(ABC):
    """Eq. 1 and the limits, shared by every mode; subclasses decide what the setpoint is sent as."""

    fov: FieldOfView
    exact_angles: bool = False
    """Use ``atan(label * tan(FoV/2))`` instead of ``label * FoV/2``."""

    name: ClassVar[str] = "control-law"

    def target(self, d: Displacement, base: AngleCommand, limits: AngleLimits) -> AngleCommand:
        """The angle setpoint that centres ``d``: ``base`` + the Eq. 1 delta, clamped to ``limits``."""
        d_pitch, d_yaw = displacement_to_angles_deg(d, self.fov, exact=self.exact_angles)
        pitch, yaw = limits.clamp(base.pitch_deg + d_pitch, base.yaw_deg + d_yaw)
        return AngleCommand(pitch_deg=pitch, yaw_deg=yaw)

    @abstractmethod
    def command(self, d: Displacement, base: AngleCommand, limits: AngleLimits, dt_s: float) -> Command:
        """The command that moves the gimbal from ``base`` towards ``d`` this frame (``dt_s`` since the last)."""

    @abstractmethod
    def hold(self, target: AngleCommand) -> Command:
        """The command that keeps the gimbal at (or going to) ``target``."""


@dataclass(frozen=True, kw_only=True)
class AngleLaw(ControlLaw):
    """Absolute angle setpoints (the paper's behaviour)."""

    name: ClassVar[str] = "angle"

    def command(self, d: Displacement, base: AngleCommand, limits: AngleLimits, dt_s: float) -> Command:
        return self.target(d, base, limits)

    def hold(self, target: AngleCommand) -> Command:
        return target


@dataclass(frozen=True, kw_only=True)
class RateLaw(ControlLaw):
    """Rates that reach the clamped setpoint in one frame, at most ``max_rate_deg_s`` per axis."""

    max_rate_deg_s: float = 90.0
    name: ClassVar[str] = "rate"

    def __post_init__(self) -> None:
        if not (math.isfinite(self.max_rate_deg_s) and self.max_rate_deg_s > 0):
            raise ConfigError(f"max_rate_deg_s must be a positive number, got {self.max_rate_deg_s}")

    def command(self, d: Displacement, base: AngleCommand, limits: AngleLimits, dt_s: float) -> Command:
        target = self.target(d, base, limits)
        lim = self.max_rate_deg_s
        pitch_rate = min(max((target.pitch_deg - base.pitch_deg) / dt_s, -lim), lim)
        yaw_rate = min(max((target.yaw_deg - base.yaw_deg) / dt_s, -lim), lim)
        return RateCommand(pitch_rate_deg_s=pitch_rate, yaw_rate_deg_s=yaw_rate, target=target)

    def hold(self, target: AngleCommand) -> Command:
        return RateCommand(pitch_rate_deg_s=0.0, yaw_rate_deg_s=0.0, target=target)
