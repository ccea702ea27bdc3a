"""The MAVLink command protocol as the SITL speaks it: a command's params, its COMMAND_ACK, the log line.

COMMAND_LONG and COMMAND_INT arrive as one :class:`Command` (COMMAND_INT's ``x`` / ``y`` become
params 5 / 6 as floats); every command addressed to us gets exactly one COMMAND_ACK from the
component it was addressed to; a command that is not ACCEPTED is logged (UNSUPPORTED and refused
message requests at debug level, the rest as warnings).
"""

from __future__ import annotations

from dataclasses import dataclass

from sitl.messages import (
    CMD_REQUEST_MESSAGE,
    CMD_SET_MESSAGE_INTERVAL,
    MAV_RESULT_ACCEPTED,
    MAV_RESULT_NAMES,
    MAV_RESULT_UNSUPPORTED,
    Incoming,
    Level,
    Outgoing,
    is_finite,
)


@dataclass(frozen=True, slots=True)
class Command:
    """A decoded COMMAND_LONG / COMMAND_INT: the command id, params 1..7 as floats, the target component."""

    command: int
    p: tuple[float, float, float, float, float, float, float]
    is_int: bool
    target_component: int

    @classmethod
    def decode(cls, msg: Incoming) -> Command:
        """The command in ``msg``; KeyError / TypeError / ValueError for missing or unusable fields."""
        f = msg.fields
        target_component = int(f.get("target_component", 0))
        if msg.msg_type == "COMMAND_INT":
            p = (f["param1"], f["param2"], f["param3"], f["param4"], float(f["x"]), float(f["y"]), f["z"])
        else:
            p = tuple(f[f"param{i}"] for i in range(1, 8))
        params = (int(f["command"]), tuple(float(v) for v in p))  # in this order, as the errors go
        return cls(params[0], params[1], msg.msg_type == "COMMAND_INT", target_component)  # type: ignore[arg-type]


def command_ack(cmd: Command, result: int, msg: Incoming, src_component: int) -> Outgoing:
    """The COMMAND_ACK of ``cmd`` to its sender, from ``src_component``."""
    return Outgoing(
        "COMMAND_ACK",
        {
            "command": cmd.command,
            "result": result,
            "progress": 0,
            "result_param2": 0,
            "target_system": msg.src_system,
            "target_component": msg.src_component,
        },
        src_component,
    )


def refusal_event(cmd: Command, result: int, msg: Incoming) -> tuple[Level, str] | None:
    """The log line of a command that was not ACCEPTED, None for an accepted one."""
    if result == MAV_RESULT_ACCEPTED:
        return None
    level: Level = "debug" if result == MAV_RESULT_UNSUPPORTED else "warning"
    what = f"command {cmd.command}"
    if cmd.command in (CMD_REQUEST_MESSAGE, CMD_SET_MESSAGE_INTERVAL) and is_finite(cmd.p[0]):
        what += f" (message {int(cmd.p[0])})"
        level = "debug"
    sender = f"{msg.src_system}/{msg.src_component}"
    return level, f"{what} to {cmd.target_component} from {sender}: {MAV_RESULT_NAMES[result]}"
