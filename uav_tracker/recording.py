"""The recorder seam: what the controller and the SITL tell a flight log.

:class:`Recorder` is the protocol; :class:`NullRecorder` records nothing. The MCAP implementation
lives in :mod:`uav_tracker.log` (Foxglove well-known schemas). Every method must be cheap and must
never raise into the control loop: an implementation that fails stops recording and reports it.
Timestamps are ``time.monotonic_ns()`` of the running process (one time base for the whole log).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any, Literal, Protocol

import numpy as np


class StepOutcome(StrEnum):
    """What one controller step did with its frame."""

    STEERED = "steered"
    """The steering output went through the control law and a setpoint was sent."""
    HELD = "held"
    """The model gave no usable output (NaN, ModelError): the last setpoint was sent again."""
    SKIPPED = "skipped"
    """The frame was unusable (FrameError): counted, the last setpoint was sent again."""
    NOT_SENT = "not-sent"
    """The link refused (lost, no control) or nothing was known to send."""


@dataclass(frozen=True, slots=True)
class StepRecord:
    """One pass of the control loop, for the numeric channels and the overlays.

    Raw and smoothed outputs are NaN when the step had none (held or skipped). Exactly one of the
    commanded angle pair and the commanded rate pair is set when a setpoint was sent (what the link
    returned in :class:`uav_tracker.types.Sent`), neither when none was; ``command_msg_id`` is the
    MAVLink id that carried it.
    """

    frame_index: int
    raw_x: float
    raw_y: float
    smoothed_x: float
    smoothed_y: float
    commanded_pitch_deg: float | None
    commanded_yaw_deg: float | None
    reported_pitch_deg: float | None
    reported_yaw_deg: float | None
    latency_ms: Mapping[str, float] = field(default_factory=dict)
    """Per-stage latency, e.g. ``{"resize": .., "infer": .., "wma": .., "send": .., "total": ..}``."""
    commanded_pitch_rate_deg_s: float | None = None
    commanded_yaw_rate_deg_s: float | None = None
    command_msg_id: int | None = None
    outcome: StepOutcome = StepOutcome.STEERED


@dataclass(frozen=True, slots=True)
class TruthRecord:
    """SITL ground truth of one rendered frame (window-pixel coordinates)."""

    frame_index: int
    boxes: Sequence[tuple[int, float, float, float, float]]
    """``(id, left, top, width, height)`` of every target overlapping the window."""
    visible_ids: Sequence[int]
    centroid_px: tuple[float, float] | None
    label_x: float
    label_y: float
    pitch_deg: float
    yaw_deg: float
    metrics: Mapping[str, float | int | None] = field(default_factory=dict)
    """Running monitoring metrics so far (MonitoringResult.as_dict())."""


Direction = Literal["in", "out"]
Level = Literal["debug", "info", "warning", "error"]


class Recorder(Protocol):
    """What a flight log accepts. All methods are non-blocking and never raise."""

    def record_run_info(self, info: Mapping[str, Any]) -> None:
        """Once per run: configuration, model hash, software version, camera FoV and size."""

    def record_frame(self, t_ns: int, frame_index: int, image_bgr: np.ndarray) -> None:
        """A camera frame (the recorder decides whether to encode it: every Nth, JPEG quality)."""

    def record_step(self, t_ns: int, step: StepRecord) -> None:
        """One controller step (raw/WMA output, commands, attitude, latencies)."""

    def record_truth(self, t_ns: int, truth: TruthRecord) -> None:
        """SITL ground truth and running metrics for a frame."""

    def record_mavlink(
        self, t_ns: int, direction: Direction, msg_type: str, fields: Mapping[str, Any], raw: bytes
    ) -> None:
        """One MAVLink message sent (``out``) or received (``in``), decoded fields and raw bytes."""

    def record_event(self, t_ns: int, level: Level, message: str) -> None:
        """A link/control event: link up/down, control taken/lost, acks, errors."""

    def close(self) -> None:
        """Flush and close; idempotent."""


class NullRecorder:
    """A recorder that records nothing."""

    def record_run_info(self, info: Mapping[str, Any]) -> None:
        pass

    def record_frame(self, t_ns: int, frame_index: int, image_bgr: np.ndarray) -> None:
        pass

    def record_step(self, t_ns: int, step: StepRecord) -> None:
        pass

    def record_truth(self, t_ns: int, truth: TruthRecord) -> None:
        pass

    def record_mavlink(
        self, t_ns: int, direction: Direction, msg_type: str, fields: Mapping[str, Any], raw: bytes
    ) -> None:
        pass

    def record_event(self, t_ns: int, level: Level, message: str) -> None:
        pass

    def close(self) -> None:
        pass
