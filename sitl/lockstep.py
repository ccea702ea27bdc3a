"""The SITL's lock-step frame feed: an in-process :class:`FrameSource` (frames through a queue).

The vehicle puts frame ``k`` and then waits for the consumer to take it and answer with a gimbal
setpoint over MAVLink; the consumer reads frames like from any camera. After the last frame the
feed is ended: :attr:`ended` is True and :meth:`read` raises ``SourceError("simulation finished")``.
"""

from __future__ import annotations

import threading
import time
from collections import deque

from uav_tracker.errors import SourceError
from uav_tracker.sources.base import FrameSource, SourceStats
from uav_tracker.types import Frame


class LockstepFeed(FrameSource):
    """Frames handed over in-process; the newest frame wins if several are waiting."""

    def __init__(self, name: str = "sitl-lockstep") -> None:
        self.name = name
        self.stats = SourceStats()
        self._cond = threading.Condition()
        self._frames: deque[Frame] = deque()
        self._open = False
        self._ended = False
        self._taken = 0  # frames handed to the consumer

    # --- consumer side ------------------------------------------------------------------
    def open(self) -> None:
        with self._cond:
            self._open = True

    @property
    def is_open(self) -> bool:
        return self._open

    @property
    def ended(self) -> bool:
        with self._cond:
            return self._ended and not self._frames

    def read(self, timeout_s: float = 1.0) -> Frame | None:
        """The newest frame, None on timeout; SourceError once the simulation has finished."""
        deadline = time.monotonic() + max(timeout_s, 0.0)
        with self._cond:
            while not self._frames:
                if self._ended:
                    raise SourceError(f"{self.name}: simulation finished")
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    return None
                self._cond.wait(remaining)
            while len(self._frames) > 1:
                self._frames.popleft()
                self.stats.frames_dropped += 1
            frame = self._frames.popleft()
            self.stats.frames_read += 1
            self._taken += 1
            self._cond.notify_all()
            return frame

    def close(self) -> None:
        with self._cond:
            self._open = False
            self._cond.notify_all()

    # --- producer side (the vehicle) ------------------------------------------------------
    def put(self, frame: Frame) -> int:
        """Offer a frame; returns the number of frames taken so far (for :meth:`wait_taken`)."""
        with self._cond:
            self._frames.append(frame)
            self._cond.notify_all()
            return self._taken

    def wait_taken(self, taken_before: int, timeout_s: float | None, stop: threading.Event | None = None) -> bool:
        """Wait until the consumer took a frame after ``taken_before`` (or the queue emptied)."""
        deadline = None if timeout_s is None else time.monotonic() + timeout_s
        with self._cond:
            while self._taken <= taken_before and self._frames:
                if stop is not None and stop.is_set():
                    return False
                remaining = 0.1 if deadline is None else min(0.1, deadline - time.monotonic())
                if remaining <= 0:
                    return False
                self._cond.wait(remaining)
            return True

    def end(self) -> None:
        """No more frames: readers get SourceError once the queue is empty."""
        with self._cond:
            self._ended = True
            self._cond.notify_all()
