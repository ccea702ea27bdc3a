"""Lost-target recovery: what the gimbal does when the steering method sees nobody.

Without it the camera follows a group to the edge of its range and stays there, looking at nobody,
while other people are elsewhere (C3Net outputs about 0 on an empty view, the oracle exactly 0). A
gimbal operator would go back and look. :class:`LostTargetRecovery` is the controller stage that
does so, between the steering output and the control law, for every steering method alike:

* it reads the method's ``presence`` (:attr:`uav_tracker.types.Displacement.presence`: the
  probability that at least one target is in view) from the *raw* steering output -- the smoothing
  stages act on ``x``/``y`` only;
* while presence is at or above ``presence_threshold`` it is ``tracking``: normal steering;
* below the threshold it is ``missing`` and steering goes on as usual, until ``lost_after_s``
  seconds of frame time (the SITL's simulated time where the frames carry it, never the wall clock)
  have passed; then it is *lost* and does what ``on_lost`` says:

  - ``hold``: ``holding`` -- the gimbal stays where it points;
  - ``home``: ``homing`` -- slews back to the home attitude at ``slew_rate_deg_s`` per axis (yaw the
    short way round on a full-circle mount: 170 to -170 turns 20 deg across 180, not 340 through 0), then
    ``home`` -- stays there;
  - ``scan``: ``scanning`` -- slews to the home pitch and sweeps yaw between the gimbal's limits at
    ``slew_rate_deg_s``, turning at each limit;

* as soon as presence is back at the threshold, steering resumes and the decision says
  ``resumed``: the controller resets the smoothing (the WMA must not average the new target with
  what it saw before it was lost).

The home attitude is ``home`` when given, else the attitude the gimbal pointed at on the first step
(where the camera started). A method whose presence is ``None`` (the static camera, a two-output
C3Net) cannot tell an empty view from a centred target: it is ``inactive`` and never enters lost;
the first such step says so once (:attr:`RecoveryDecision.event`).

Lost states output an absolute angle target (:attr:`RecoveryDecision.target`); the controller
sends it through the same control law as a steering output (angle or rate mode), so the limits,
the rate cap and the link's clamping apply unchanged.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum
from typing import Literal

from uav_tracker.errors import ConfigError
from uav_tracker.geometry.angles import is_full_circle, turn_toward_deg, wrap_deg
from uav_tracker.types import AngleCommand, AngleLimits

OnLost = Literal["hold", "home", "scan"]
"""The ``--on-lost`` names."""
ON_LOST: tuple[OnLost, ...] = ("hold", "home", "scan")


class RecoveryState(StrEnum):
    """Where the recovery stage is (recorded in every ``/controller/step``)."""

    TRACKING = "tracking"
    """Presence at or above the threshold: normal steering."""
    INACTIVE = "inactive"
    """The method gives no presence (None): normal steering, never lost."""
    MISSING = "missing"
    """Presence below the threshold for less than ``lost_after_s``: normal steering still."""
    HOLDING = "holding"
    """Lost, ``on_lost=hold``: the gimbal stays where it points."""
    HOMING = "homing"
    """Lost, ``on_lost=home``: slewing back to the home attitude."""
    HOME = "home"
    """Lost, ``on_lost=home``: at the home attitude, waiting for a target."""
    SCANNING = "scanning"
    """Lost, ``on_lost=scan``: sweeping yaw between the limits."""

    @property
    def lost(self) -> bool:
        """True for the states that override steering (holding, homing, home, scanning)."""
        return self in _LOST


_LOST = frozenset({RecoveryState.HOLDING, RecoveryState.HOMING, RecoveryState.HOME, RecoveryState.SCANNING})
_LOST_STATE = {"hold": RecoveryState.HOLDING, "home": RecoveryState.HOMING, "scan": RecoveryState.SCANNING}


@dataclass(frozen=True, kw_only=True)
class RecoveryConfig:
    """Lost-target recovery settings (``--on-lost``, ``--lost-after``, ``--presence-threshold``, ...)."""

    on_lost: OnLost = "home"
    lost_after_s: float = 1.0
    """Seconds of frame time with presence below the threshold before the target counts as lost."""
    presence_threshold: float = 0.1
    """A presence below this is "nobody in view". 0.1, not 0.5: the shipped C3Net's presence dips below 0.5
    for seconds while a person stands at the border of the view (a false "lost" slews the camera away), and
    stays below 0.1 on empty views; chosen on the validation plaza (seed 100: no false episode at 0.1, 1-2
    at 0.15-0.5, monitoring 99.0 % vs 82-85 %) and the stranding scenario (99.4 % at 0.1, stranded at 0.05).
    The oracle's and the detectors' presence is 0 or 1, so it does not matter for them."""
    home: AngleCommand | None = None
    """Where ``home`` slews to and ``scan`` sweeps at (pitch); None: the attitude at the first step."""
    slew_rate_deg_s: float = 45.0
    """The largest rate per axis of a home or scan slew."""

    def __post_init__(self) -> None:
        if self.on_lost not in ON_LOST:
            raise ConfigError(f"on_lost must be one of {ON_LOST}, got {self.on_lost!r}")
        if not (math.isfinite(self.lost_after_s) and self.lost_after_s >= 0):
            raise ConfigError(f"lost_after_s must be a number >= 0, got {self.lost_after_s}")
        if not (math.isfinite(self.presence_threshold) and 0.0 < self.presence_threshold <= 1.0):
            raise ConfigError(f"presence_threshold must be in (0, 1], got {self.presence_threshold}")
        if not (math.isfinite(self.slew_rate_deg_s) and self.slew_rate_deg_s > 0):
            raise ConfigError(f"slew_rate_deg_s must be a positive number, got {self.slew_rate_deg_s}")
        if self.home is not None and not self.home.is_finite():
            raise ConfigError(f"home attitude must be finite, got {self.home}")


@dataclass(frozen=True, slots=True)
class RecoveryDecision:
    """What one step of :class:`LostTargetRecovery` decided.

    ``target``: the angle to point at this frame (lost states), None to steer normally. ``resumed``:
    a target was seen again after being lost (reset the smoothing). ``event``: a line for the log
    when the state changed (or, once, why recovery is inactive), else None.
    """

    state: RecoveryState
    target: AngleCommand | None = None
    resumed: bool = False
    event: str | None = None


@dataclass
class RecoveryStats:
    """Counters for the replay summary and the tests."""

    episodes: int = 0
    """Times the target was lost (entered holding / homing / scanning)."""
    recovered: int = 0
    """Times a target was seen again after being lost."""
    lost_s: float = 0.0
    """Frame time spent in lost states: from each entry to the frame where a target is seen again."""
    presence_steps: int = 0
    """Steps whose steering output had a presence (0: recovery was inactive the whole run)."""


def _toward(value: float, goal: float, max_step: float) -> float:
    return value + min(max(goal - value, -max_step), max_step)


class LostTargetRecovery:
    """The recovery stage (see the module docstring): ``update`` once per step with a steering output."""

    def __init__(self, config: RecoveryConfig | None = None, method: str = "steering") -> None:
        self.config = config or RecoveryConfig()
        self.method = method
        self.state = RecoveryState.TRACKING
        self.stats = RecoveryStats()
        self.home: AngleCommand | None = self.config.home
        self._missing_s = 0.0
        self._setpoint: AngleCommand | None = None
        """The slew's own setpoint (home / scan): it advances by the capped step whatever the gimbal lags."""
        self._scan_dir = 1.0
        self._said_inactive = False

    def update(
        self, presence: float | None, pointing: AngleCommand | None, limits: AngleLimits, dt_s: float
    ) -> RecoveryDecision:
        """One step.

        ``presence``: the raw steering output's; ``pointing``: where the gimbal points (None: not known
        yet); ``limits``: the gimbal's; ``dt_s``: frame time since the last step.
        """
        cfg = self.config
        if self.home is None and pointing is not None:
            self.home = pointing  # the attitude at start
        before = self.state
        if presence is None:
            return self._inactive(before)
        self.stats.presence_steps += 1
        if presence >= cfg.presence_threshold:
            self.state = RecoveryState.TRACKING
            resumed = before.lost
            if resumed:
                self.stats.recovered += 1
                self.stats.lost_s += dt_s  # the time up to this frame, where a target is seen again
            return self._decision(before, None, resumed, f"presence {presence:.2f}")
        # nobody in view
        if before.lost:
            self.stats.lost_s += dt_s
            return self._decision(before, self._lost_target(pointing, limits, dt_s), False, "at home")
        if before in (RecoveryState.TRACKING, RecoveryState.INACTIVE):
            self._missing_s = 0.0
            self.state = RecoveryState.MISSING
        else:
            self._missing_s += dt_s
        if self._missing_s < cfg.lost_after_s:
            return self._decision(before, None, False, f"presence {presence:.2f}")
        self.stats.episodes += 1
        self.state = _LOST_STATE[cfg.on_lost]
        self._setpoint = None
        target = self._lost_target(pointing, limits, dt_s)
        return self._decision(before, target, False,
                              f"presence {presence:.2f} for {self._missing_s:.1f} s; {self._plan(limits)}")

    def _plan(self, limits: AngleLimits) -> str:
        """What the lost state does, for its log line."""
        rate = f"{self.config.slew_rate_deg_s:g} deg/s"
        if self.state is RecoveryState.HOLDING:
            return "holding where the gimbal points"
        if self.state is RecoveryState.SCANNING:
            return f"sweeping yaw {limits.yaw_min_deg:+.1f}..{limits.yaw_max_deg:+.1f} deg at {rate}"
        home = self.home
        where = "home" if home is None else f"pitch {home.pitch_deg:+.1f} yaw {home.yaw_deg:+.1f} deg"
        return f"slewing home to {where} at {rate}"

    def _inactive(self, before: RecoveryState) -> RecoveryDecision:
        self.state = RecoveryState.INACTIVE
        event = None
        if not self._said_inactive:
            self._said_inactive = True
            event = (f"lost-target recovery inactive: steering {self.method!r} gives no presence "
                     f"(on-lost {self.config.on_lost} never applies)")
        elif before is not RecoveryState.INACTIVE:
            event = f"recovery: {before.value} -> inactive (no presence)"
        return RecoveryDecision(RecoveryState.INACTIVE, None, before.lost, event)

    def _decision(
        self, before: RecoveryState, target: AngleCommand | None, resumed: bool, why: str
    ) -> RecoveryDecision:
        event = None
        if self.state is not before:
            event = f"recovery: {before.value} -> {self.state.value} ({why})"
        return RecoveryDecision(self.state, target, resumed, event)

    def _lost_target(self, pointing: AngleCommand | None, limits: AngleLimits, dt_s: float) -> AngleCommand | None:
        """The setpoint of this lost step (None while nothing is known about where the gimbal points)."""
        if self._setpoint is None:
            if pointing is None:
                return None
            self._setpoint = pointing
            # a scan first turns towards the wider side of the range (away from the edge it was stranded at)
            self._scan_dir = 1.0 if pointing.yaw_deg <= (limits.yaw_min_deg + limits.yaw_max_deg) / 2.0 else -1.0
        sp = self._setpoint
        if self.state is RecoveryState.HOLDING:
            return sp
        home = self.home or sp
        step = self.config.slew_rate_deg_s * dt_s
        circle = is_full_circle(limits.yaw_min_deg, limits.yaw_max_deg)  # no stop at +-180: home the short way
        home_pitch, home_yaw = limits.clamp(home.pitch_deg, home.yaw_deg)
        if circle:
            home_yaw = wrap_deg(home.yaw_deg)
        pitch = _toward(sp.pitch_deg, home_pitch, step)
        if self.state is RecoveryState.SCANNING:
            yaw = sp.yaw_deg + self._scan_dir * step
            if not limits.yaw_min_deg < yaw < limits.yaw_max_deg:
                yaw = min(max(yaw, limits.yaw_min_deg), limits.yaw_max_deg)
                self._scan_dir = -self._scan_dir  # turn at the limit
        else:
            yaw = turn_toward_deg(sp.yaw_deg, home_yaw, step) if circle else _toward(sp.yaw_deg, home_yaw, step)
            if pitch == home_pitch and yaw == home_yaw:
                self.state = RecoveryState.HOME
        self._setpoint = AngleCommand(pitch_deg=pitch, yaw_deg=yaw)
        return self._setpoint

    def reset(self) -> None:
        """Back to ``tracking`` (the home attitude and the counters stay)."""
        self.state = RecoveryState.TRACKING
        self._missing_s = 0.0
        self._setpoint = None

    def __repr__(self) -> str:
        c = self.config
        return (f"LostTargetRecovery(on_lost={c.on_lost!r}, lost_after_s={c.lost_after_s}, "
                f"presence_threshold={c.presence_threshold}, state={self.state.value!r})")


__all__ = [
    "ON_LOST",
    "LostTargetRecovery",
    "OnLost",
    "RecoveryConfig",
    "RecoveryDecision",
    "RecoveryState",
    "RecoveryStats",
]
