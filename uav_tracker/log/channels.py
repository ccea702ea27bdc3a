"""The channels of one recording: created on first use on the recording's foxglove ``Context``.

A channel outlives file rotation (it belongs to the context, and every file opened on the context
gets it), and the same context feeds the live WebSocket view when there is one.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

from uav_tracker.log import topics
from uav_tracker.log.jsonable import dumps


class Channels:
    """Logs messages by topic; :attr:`dirty` tells whether anything was logged since the last flush."""

    def __init__(self, context: Any) -> None:
        self._ctx = context
        self._channels: dict[str, Any] = {}
        self.dirty = False

    def log(self, topic: str, factory: Callable[..., Any], msg: Any, t_ns: int) -> None:
        """A Foxglove well-known message on ``topic`` (``factory``: its ``foxglove.channels`` class)."""
        ch = self._channels.get(topic)
        if ch is None:
            ch = factory(topic, context=self._ctx)
            self._channels[topic] = ch
        ch.log(msg, log_time=t_ns)
        self.dirty = True

    def log_json(self, topic: str, schema: Mapping[str, Any], t_ns: int, obj: Any) -> None:
        """``obj`` as JSON on ``topic``, whose channel carries the JSON Schema ``schema``."""
        ch = self._channels.get(topic)
        if ch is None:
            import foxglove

            fx_schema = foxglove.Schema(
                name=str(schema.get("title", topic)), encoding="jsonschema", data=topics.schema_bytes(dict(schema))
            )
            ch = foxglove.Channel(topic, schema=fx_schema, message_encoding="json", context=self._ctx)
            self._channels[topic] = ch
        ch.log(dumps(obj), log_time=t_ns)
        self.dirty = True
