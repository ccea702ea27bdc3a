"""The autopilot's gimbal-limit parameters: PARAM_SET / PARAM_REQUEST_READ / PARAM_REQUEST_LIST. Pure logic.

Only the parameters a flavour names in :attr:`sitl.flavours.FlavourRules.limit_params` exist
(ArduPilot: MNT1_PITCH_MIN/MAX, MNT1_YAW_MIN/MAX in degrees, AP_Mount_Params.cpp); PX4's gimbal
limits come from its gimbal device and are not parameters here. As on ArduPilot
(GCS_Param.cpp ``handle_param_set``):

* a PARAM_SET for a name we do not have, or with a non-finite value, is ignored (no answer);
* an accepted PARAM_SET is answered with PARAM_VALUE holding the value now in force, sent to
  everyone (the caller broadcasts it);
* PARAM_REQUEST_READ by name (or by index, ``param_index >= 0``) answers that parameter,
  PARAM_REQUEST_LIST all of them.

A value is stored the way the flavour's parameter type holds it (:func:`stored_value`,
:attr:`sitl.flavours.FlavourRules.limit_param_type`): ArduPilot's MNT1_* are AP_Int16, whole degrees,
so PARAM_SET -31.22 leaves -31 and PARAM_VALUE says ``param_type`` INT16. A value that would put a
minimum above its maximum is not taken (the answer carries the old one) and logged: the SITL's
limits must stay an interval.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

from sitl.flavours import FlavourRules
from sitl.messages import MANAGER_COMPID, MAV_PARAM_TYPE_INT16, MAV_PARAM_TYPE_REAL32, Incoming, Outgoing, Reaction
from uav_tracker.errors import ConfigError
from uav_tracker.types import AngleLimits

PARAM_MESSAGES = ("PARAM_SET", "PARAM_REQUEST_READ", "PARAM_REQUEST_LIST")
INTEGER_RANGES = {MAV_PARAM_TYPE_INT16: (-32768, 32767)}
"""The integer parameter types the SITL stores, and their ranges."""
ROUNDING_ADDITION = 0.01
"""AP_Param::set_float adds this (away from zero) before it casts a float to an integer parameter."""


def stored_value(value: float, param_type: int) -> float:
    """What a PARAM_SET of the finite ``value`` leaves in a parameter of ``param_type``.

    REAL32 keeps it; an integer type does what ArduPilot's AP_Param::set_float does: ``value`` moved
    :data:`ROUNDING_ADDITION` away from zero (so 4.999 is 5, not 4), clamped to the type's range,
    truncated towards zero (-31.22 -> -31, 20.7 -> 20).
    """
    if param_type == MAV_PARAM_TYPE_REAL32:
        return value
    lo, hi = INTEGER_RANGES[param_type]
    nudged = value - ROUNDING_ADDITION if value < 0 else value + ROUNDING_ADDITION
    return float(math.trunc(min(max(nudged, lo), hi)))


def _name(raw: Any) -> str:
    if isinstance(raw, bytes | bytearray):
        raw = raw.decode("ascii", "replace")
    return str(raw).split("\x00", 1)[0].strip()


class MountParams:
    """The limit parameters of one flavour and the :class:`AngleLimits` they make (``limits``)."""

    def __init__(self, rules: FlavourRules, limits: AngleLimits, *, system_id: int = 1) -> None:
        self.names = tuple(rules.limit_params)
        self._fields = dict(rules.limit_params)
        self.param_type = rules.limit_param_type
        if self.param_type != MAV_PARAM_TYPE_REAL32 and self.param_type not in INTEGER_RANGES:
            raise ConfigError(f"{rules.name}: limit_param_type {self.param_type} is not a type the SITL stores")
        self.limits = limits
        self.system_id = system_id

    def handle(self, msg: Incoming) -> Reaction:
        """React to a PARAM_* message addressed to the autopilot (others: an empty reaction)."""
        r = Reaction()
        f = msg.fields
        if msg.msg_type not in PARAM_MESSAGES or not self.names:
            return r
        if int(f.get("target_system", 0)) not in (0, self.system_id):
            return r
        if int(f.get("target_component", 0)) not in (0, MANAGER_COMPID):
            return r
        if msg.msg_type == "PARAM_REQUEST_LIST":
            r.replies.extend(self._value(n) for n in self.names)
            return r
        if msg.msg_type == "PARAM_REQUEST_READ":
            index = int(f.get("param_index", -1))
            name = self.names[index] if 0 <= index < len(self.names) else _name(f.get("param_id", ""))
            if name in self._fields:
                r.replies.append(self._value(name))
            return r
        name = _name(f.get("param_id", ""))
        value = float(f.get("param_value", math.nan))
        if name not in self._fields or not math.isfinite(value):
            return r
        stored = stored_value(value, self.param_type)
        new = replace(self.limits, **{self._fields[name]: stored})
        asked = f"PARAM_SET {name}={value:g}" + ("" if stored == value else f" (stored as {stored:g})")
        if new.pitch_min_deg > new.pitch_max_deg or new.yaw_min_deg > new.yaw_max_deg:
            r.events.append(("warning", f"{asked} refused: minimum above maximum ({new})"))
        elif new != self.limits:
            self.limits = new
            r.events.append(("info", f"{asked} by {msg.src_system}/{msg.src_component}"))
        r.replies.append(self._value(name))
        return r

    def _value(self, name: str) -> Outgoing:
        return Outgoing(
            "PARAM_VALUE",
            {
                "param_id": name.encode(),
                "param_value": float(getattr(self.limits, self._fields[name])),
                "param_type": self.param_type,
                "param_count": len(self.names),
                "param_index": self.names.index(name),
            },
        )


__all__ = ["PARAM_MESSAGES", "MountParams", "stored_value"]
