"""Nanosecond times as Foxglove message timestamps."""

from __future__ import annotations

from typing import Any


def foxglove_timestamp(t_ns: int) -> Any:
    """``foxglove.messages.Timestamp`` of a nanosecond time."""
    from foxglove.messages import Timestamp

    return Timestamp(t_ns // 1_000_000_000, t_ns % 1_000_000_000)
