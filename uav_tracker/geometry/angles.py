"""Angles on the circle, in degrees: the one wrap convention, the short way round, the full-circle test.

Every yaw in this project is in [-180, 180) (:func:`wrap_deg`: +180 is -180) or, for a heading or
bearing, in [0, 360) (:func:`wrap_360`). :func:`angle_diff_deg` is the shortest signed turn between
two angles and :func:`turn_toward_deg` takes a capped step along it: the yaw of a full-circle mount
(:func:`is_full_circle`) goes the short way round across +-180, never the long way through 0.

An angle already in range is returned unchanged, bit for bit (wrapping a wrapped angle changes
nothing). The autopilots' own readings of a commanded yaw differ on purpose and stay in the SITL's
flavours (:meth:`sitl.flavours.base.FlavourRules.wrap_yaw_deg`).
"""

from __future__ import annotations

import math

FULL_TURN_DEG = 360.0
HALF_TURN_DEG = 180.0
FULL_CIRCLE_DEG = FULL_TURN_DEG - 0.01
"""Yaw limits at least this wide are the full circle (280 carries float32 radians: +-180 arrives as +-180.000005)."""


def wrap_deg(angle_deg: float) -> float:
    """``angle_deg`` in [-180, 180); unchanged (bit for bit) when it already is. NaN and +-inf give NaN."""
    if -HALF_TURN_DEG <= angle_deg < HALF_TURN_DEG:
        return angle_deg
    a = (angle_deg + HALF_TURN_DEG) % FULL_TURN_DEG - HALF_TURN_DEG
    return -HALF_TURN_DEG if a == HALF_TURN_DEG else a  # -180 - 1e-14: the % rounds to 360.0


def wrap_360(angle_deg: float) -> float:
    """``angle_deg`` in [0, 360) (a heading or a bearing); unchanged when it already is. NaN and +-inf give NaN."""
    a = angle_deg % FULL_TURN_DEG  # exact in range (-0.0 becomes 0.0)
    return 0.0 if a == FULL_TURN_DEG else a  # -1e-20 % 360 rounds to 360.0


def angle_diff_deg(a_deg: float, b_deg: float) -> float:
    """The shortest signed turn from ``b_deg`` to ``a_deg`` (``a - b`` the short way), in [-180, 180)."""
    return wrap_deg(a_deg - b_deg)


def turn_toward_deg(angle_deg: float, goal_deg: float, max_step_deg: float) -> float:
    """``angle_deg`` turned the short way towards ``goal_deg`` by at most ``max_step_deg``, in [-180, 180).

    Within reach the result is ``goal_deg`` itself (wrapped), so a caller can test ``== goal``.
    """
    goal = wrap_deg(goal_deg)
    turn = angle_diff_deg(goal, angle_deg)
    if abs(turn) <= max_step_deg:
        return goal
    return wrap_deg(angle_deg + math.copysign(max_step_deg, turn))


def is_full_circle(min_deg: float, max_deg: float) -> bool:
    """True when the range ``min_deg..max_deg`` is the whole circle (a yaw there wraps instead of stopping)."""
    return max_deg - min_deg >= FULL_CIRCLE_DEG


__all__ = [
    "FULL_CIRCLE_DEG",
    "FULL_TURN_DEG",
    "HALF_TURN_DEG",
    "angle_diff_deg",
    "is_full_circle",
    "turn_toward_deg",
    "wrap_360",
    "wrap_deg",
]
