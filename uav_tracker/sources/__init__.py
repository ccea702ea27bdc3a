"""Frame sources: where frames come from (a camera stream, a file, an image folder, the SITL)."""

from __future__ import annotations

from pathlib import Path

from uav_tracker.sources.base import FrameSource, SourceStats


def open_source(spec: str, *, loop: bool = False, fps: float | None = None) -> FrameSource:
    """A (not yet opened) source for a CLI spec: an image folder, a device index, a file or a stream URL.

    ``loop``/``fps`` apply to image folders (replay a folder forever, paced like a camera).
    """
    from uav_tracker.sources.folder import ImageFolderSource
    from uav_tracker.sources.opencv import VideoCaptureSource

    if Path(spec).is_dir():
        return ImageFolderSource(spec, loop=loop, fps=fps)
    return VideoCaptureSource(spec)


__all__ = ["FrameSource", "SourceStats", "open_source"]
