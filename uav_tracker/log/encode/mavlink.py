"""MAVLink traffic -> ``/mavlink/{in,out}/<MSG>`` (decoded fields) and ``/mavlink/raw`` (for ``.tlog``)."""

from __future__ import annotations

import base64
from collections.abc import Mapping
from typing import Any

from uav_tracker.log import topics
from uav_tracker.log.channels import Channels


def write_mavlink(channels: Channels, t_ns: int, direction: str, msg_type: str, fields: Mapping[str, Any],
                  raw: bytes) -> None:
    """One message: its fields on its own topic (NaN as null); the packet, base64, with its direction."""
    direction = "out" if direction == "out" else "in"
    msg_type = "".join(c if c.isalnum() or c == "_" else "_" for c in str(msg_type)) or "UNKNOWN"
    body = {k: v for k, v in fields.items() if k != "mavpackettype"}
    channels.log_json(topics.mavlink_topic(direction, msg_type), topics.MAVLINK_MESSAGE_SCHEMA, t_ns, body)
    if raw:
        channels.log_json(topics.MAVLINK_RAW, topics.MAVLINK_RAW_SCHEMA, t_ns,
                          {"direction": direction, "msg_type": msg_type,
                           "data": base64.b64encode(raw).decode("ascii")})
