"""Frame sources: where frames come from (a camera stream, a file, an image folder, the SITL)."""

from uav_tracker.sources.base import FrameSource

__all__ = ["FrameSource"]
