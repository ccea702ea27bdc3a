"""Frames from a folder of images, in sorted file-name order."""

from __future__ import annotations

import logging
import time
from pathlib import Path

import cv2
import numpy as np

from uav_tracker.errors import ConfigError, SourceError
from uav_tracker.sources.base import FrameSource, SourceStats
from uav_tracker.types import Frame

log = logging.getLogger(__name__)

IMAGE_EXTENSIONS = (".jpg", ".jpeg", ".png", ".bmp", ".tif", ".tiff", ".webp")


class ImageFolderSource(FrameSource):
    """Every image of ``folder`` once, sorted by name; unreadable files are skipped and counted.

    ``loop=True`` starts again after the last image (then the source never ends). ``fps`` paces
    delivery like a camera (a monotonic-clock timer); None delivers as fast as they are read. A
    paced read whose timeout ends before the next frame is due returns None, like a camera.
    """

    def __init__(self, folder: str | Path, *, loop: bool = False, fps: float | None = None) -> None:
        if fps is not None and not fps > 0:
            raise ConfigError(f"fps must be > 0, got {fps}")
        self.folder = Path(folder)
        self.loop = loop
        self.fps = fps
        self._next_ns: int | None = None
        self.stats = SourceStats()
        self._files: list[Path] = []
        self._pos = 0
        self._index = 0
        self._pending: np.ndarray | None = None
        """Decoded, not yet due (a paced read that timed out keeps it for the next one)."""
        self._open = False

    def open(self) -> None:
        if not self.folder.is_dir():
            raise SourceError(f"{self.folder}: no such image folder")
        self._files = sorted(p for p in self.folder.iterdir() if p.suffix.lower() in IMAGE_EXTENSIONS)
        if not self._files:
            raise SourceError(f"{self.folder}: no images ({', '.join(IMAGE_EXTENSIONS)})")
        self._pos = 0
        self._pending = None
        self._open = True

    @property
    def is_open(self) -> bool:
        return self._open

    @property
    def ended(self) -> bool:
        return self._open and not self.loop and self._pos >= len(self._files) and self._pending is None

    def read(self, timeout_s: float = 1.0) -> Frame | None:
        if not self._open:
            raise SourceError(f"{self.folder}: read() before open()")
        deadline_ns = time.monotonic_ns() + int(max(timeout_s, 0.0) * 1e9)
        if self._pending is None:
            self._pending = self._decode_next()
        if self.fps is not None:
            now = time.monotonic_ns()
            if self._next_ns is not None and now < self._next_ns:
                if self._next_ns > deadline_ns:  # not due within the timeout: keep it for the next read
                    time.sleep(max(deadline_ns - now, 0) / 1e9)
                    return None
                time.sleep((self._next_ns - now) / 1e9)
                now = self._next_ns
            self._next_ns = max(now, self._next_ns or now) + int(1e9 / self.fps)
        image, self._pending = self._pending, None
        frame = Frame(image=image, t_ns=time.monotonic_ns(), index=self._index)
        self._index += 1
        self.stats.frames_read += 1
        return frame

    def _decode_next(self) -> np.ndarray:
        """The next image that decodes (unreadable files are skipped and counted)."""
        while True:
            if self._pos >= len(self._files):
                if not self.loop:
                    raise SourceError(f"{self.folder}: no more images")
                self._pos = 0
            path = self._files[self._pos]
            self._pos += 1
            image = cv2.imread(str(path), cv2.IMREAD_COLOR)
            if image is None or image.size == 0:
                self.stats.decode_errors += 1
                self.last_error = f"{path}: cannot decode, skipped"
                log.warning(self.last_error)
                if self.loop and self.stats.decode_errors >= len(self._files) and self.stats.frames_read == 0:
                    raise SourceError(f"{self.folder}: no image decodes")
                continue
            return image

    def close(self) -> None:
        self._open = False
