"""In-memory fakes for the controller's seams (no mocks): a gimbal that obeys at once, a list source."""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from uav_tracker.errors import SourceError
from uav_tracker.link.base import GimbalLink, LinkState
from uav_tracker.sources.base import FrameSource, SourceStats
from uav_tracker.steering import SteeringMethod
from uav_tracker.types import AngleLimits, Displacement, Frame, GimbalAttitude, MotionCommand


class FakeGimbalLink(GimbalLink):
    """Reaches every commanded angle immediately; records what it was sent."""

    def __init__(self, limits: AngleLimits | None = None, attitude: GimbalAttitude | None = None) -> None:
        self._limits = limits or AngleLimits(pitch_min_deg=-30, pitch_max_deg=30, yaw_min_deg=-45, yaw_max_deg=45)
        self._attitude = attitude or GimbalAttitude(pitch_deg=0.0, yaw_deg=0.0)
        self._state = LinkState.DISCONNECTED
        self.sent: list[MotionCommand] = []

    def connect(self, timeout_s: float = 10.0) -> None:
        self._state = LinkState.READY

    @property
    def state(self) -> LinkState:
        return self._state

    def set_state(self, state: LinkState) -> None:
        self._state = state

    def limits(self) -> AngleLimits:
        return self._limits

    def attitude(self) -> GimbalAttitude | None:
        return self._attitude

    def wait_attitude(self, newer_than_ms: int, timeout_s: float) -> GimbalAttitude | None:
        return self._attitude

    def send(self, command: MotionCommand) -> MotionCommand | None:
        if self._state is not LinkState.READY:
            return None
        pitch, yaw = self._limits.clamp(command.pitch_deg, command.yaw_deg)
        sent = MotionCommand(
            pitch_deg=pitch,
            yaw_deg=yaw,
            pitch_rate_deg_s=command.pitch_rate_deg_s,
            yaw_rate_deg_s=command.yaw_rate_deg_s,
        )
        self.sent.append(sent)
        self._attitude = GimbalAttitude(pitch_deg=pitch, yaw_deg=yaw, time_boot_ms=self._attitude.time_boot_ms + 33)
        return sent

    def disconnect(self) -> None:
        self._state = LinkState.DISCONNECTED


class ListSource(FrameSource):
    """Delivers the given frames, then ends."""

    def __init__(self, frames: Iterable[Frame]) -> None:
        self.frames = list(frames)
        self.stats = SourceStats()
        self._pos = 0
        self._open = False

    def open(self) -> None:
        self._open = True

    @property
    def is_open(self) -> bool:
        return self._open

    @property
    def ended(self) -> bool:
        return self._pos >= len(self.frames)

    def read(self, timeout_s: float = 1.0) -> Frame | None:
        if self._pos >= len(self.frames):
            raise SourceError("no more frames")
        f = self.frames[self._pos]
        self._pos += 1
        self.stats.frames_read += 1
        return f

    def close(self) -> None:
        self._open = False


class ScriptedSteering(SteeringMethod):
    """Returns the displacements in order (repeating the last); a value may be an exception to raise."""

    name = "scripted"

    def __init__(self, outputs: list[Displacement | Exception]) -> None:
        self.outputs = outputs
        self.calls = 0
        self.resets = 0

    def predict(self, frame: Frame) -> Displacement:
        out = self.outputs[min(self.calls, len(self.outputs) - 1)]
        self.calls += 1
        if isinstance(out, Exception):
            raise out
        return out

    def reset(self) -> None:
        self.resets += 1


def bgr_frame(index: int = 0, w: int = 320, h: int = 240) -> Frame:
    return Frame(image=np.zeros((h, w, 3), np.uint8), t_ns=index * 33_000_000, index=index)
