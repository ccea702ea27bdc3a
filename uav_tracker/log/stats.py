"""What a recorder has done so far: :class:`RecorderStats` (``/recorder/stats``, ``stats()``)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True, slots=True)
class RecorderStats:
    """Counters of one recorder (all files of a rotated recording together)."""

    frames_offered: int
    frames_sampled: int
    frames_written: int
    frames_dropped: int
    messages_dropped: int
    bytes_written: int
    files: tuple[str, ...]
    error: str | None

    def as_dict(self) -> dict[str, Any]:
        """JSON-able form."""
        return {
            "frames_offered": self.frames_offered,
            "frames_sampled": self.frames_sampled,
            "frames_written": self.frames_written,
            "frames_dropped": self.frames_dropped,
            "messages_dropped": self.messages_dropped,
            "bytes_written": self.bytes_written,
            "files": list(self.files),
            "error": self.error,
        }

    def message(self) -> dict[str, Any]:
        """The ``/recorder/stats`` message: the counters, without the file list and the error."""
        d = self.as_dict()
        d.pop("files")
        d.pop("error")
        return d
