"""The frame-source seam. The SITL's lock-step feed and real cameras implement the same ABC."""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

from uav_tracker.types import Frame


@dataclass
class SourceStats:
    """Counters a source keeps for the status line and the log."""

    frames_read: int = 0
    frames_dropped: int = 0
    """Frames replaced by a newer one before the consumer took them (latest frame wins)."""
    decode_errors: int = 0
    """Frames that did not decode and were skipped (the controller counts them as skipped frames)."""
    reconnects: int = 0


class FrameSource(ABC):
    """A lifecycle: ``open()`` -> ``read()``... -> ``close()``; also a context manager.

    ``read`` returns the newest frame, waiting at most ``timeout_s``; ``None`` when no frame arrived
    in time. It raises :class:`~uav_tracker.errors.SourceError` once the source has ended for good
    (end of file, SITL finished) -- check :attr:`ended` to tell the end from a failure.
    """

    stats: SourceStats
    last_error: str | None = None
    """What the source last skipped over and why (a file that does not decode, a failed read), for the
    controller's log event; None when nothing was skipped. Counted in ``stats.decode_errors``."""

    @abstractmethod
    def open(self) -> None:
        """Open the source; raise SourceError naming the URL/path when it cannot."""

    @property
    @abstractmethod
    def is_open(self) -> bool:
        """True between a successful open() and close()."""

    @abstractmethod
    def read(self, timeout_s: float = 1.0) -> Frame | None:
        """The newest frame, or None when none arrived within ``timeout_s``."""

    @property
    def ended(self) -> bool:
        """True when the source has no more frames (a file or a finished simulation)."""
        return False

    @abstractmethod
    def close(self) -> None:
        """Release the source; idempotent."""

    def __enter__(self) -> FrameSource:
        self.open()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
