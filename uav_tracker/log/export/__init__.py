"""``log export``: the camera with overlays as a video, numeric channels as CSV, MAVLink as a .tlog.

One module per output: :mod:`.video` (with the overlays drawn by :mod:`.overlay`), :mod:`.tables`
(CSV), :mod:`.tlog`; each returns :class:`~.result.ExportResult`.
"""

from __future__ import annotations

from uav_tracker.log.export.overlay import draw_annotations
from uav_tracker.log.export.result import ExportResult
from uav_tracker.log.export.tables import export_csv, transform_euler_deg
from uav_tracker.log.export.tlog import export_tlog
from uav_tracker.log.export.video import export_video

__all__ = ["ExportResult", "draw_annotations", "export_csv", "export_tlog", "export_video", "transform_euler_deg"]
