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

A value that would put a minimum above its maximum is not taken (the answer carries the old one)
and logged: the SITL's limits must stay an interval.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

from sitl.flavours import FlavourRules
from sitl.messages import MANAGER_COMPID, MAV_PARAM_TYPE_REAL32, Incoming, Outgoing, Reaction
from uav_tracker.types import AngleLimits

PARAM_MESSAGES = ("PARAM_SET", "PARAM_REQUEST_READ", "PARAM_REQUEST_LIST")


def _name(raw: Any) -> str:
    if isinstance(raw, bytes | bytearray):
        raw = raw.decode("ascii", "replace")
    return str(raw).split("\x00", 1)[0].strip()


class MountParams:
    """The limit parameters of one flavour and the :class:`AngleLimits` they make (``limits``)."""

    def __init__(self, rules: FlavourRules, limits: AngleLimits, *, system_id: int = 1) -> None:
        self.names = tuple(rules.limit_params)
        self._fields = dict(rules.limit_params)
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
        new = replace(self.limits, **{self._fields[name]: value})
        if new.pitch_min_deg > new.pitch_max_deg or new.yaw_min_deg > new.yaw_max_deg:
            r.events.append(("warning", f"PARAM_SET {name}={value:g} refused: minimum above maximum ({new})"))
        elif new != self.limits:
            self.limits = new
            r.events.append(("info", f"PARAM_SET {name}={value:g} by {msg.src_system}/{msg.src_component}"))
        r.replies.append(self._value(name))
        return r

    def _value(self, name: str) -> Outgoing:
        return Outgoing(
            "PARAM_VALUE",
            {
                "param_id": name.encode(),
                "param_value": float(getattr(self.limits, self._fields[name])),
                "param_type": MAV_PARAM_TYPE_REAL32,
                "param_count": len(self.names),
                "param_index": self.names.index(name),
            },
        )


__all__ = ["PARAM_MESSAGES", "MountParams"]
