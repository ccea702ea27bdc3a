"""``log export --video``: the recorded camera frames with their overlays, at the recorded frame rate."""

from __future__ import annotations

import itertools
import logging
import statistics
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from uav_tracker.errors import LogError
from uav_tracker.log import topics
from uav_tracker.log.export.overlay import draw_annotations
from uav_tracker.log.export.result import ExportResult
from uav_tracker.log.reader import LogReader

logger = logging.getLogger(__name__)


def _stamp_ns(ts: dict[str, int] | None) -> int | None:
    if not ts:
        return None
    return int(ts.get("seconds", 0)) * 1_000_000_000 + int(ts.get("nanos", 0))


def _open_video(path: Path, fps: float, size: tuple[int, int]) -> tuple[Any, Path, str]:
    if path.suffix.lower() in (".mp4", ".m4v", ".mov"):
        writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), fps, size)
        if writer.isOpened():
            return writer, path, ""
        writer.release()
        fallback = path.with_suffix(".avi")
        note = f"mp4v encoder not available in this OpenCV build; wrote MJPG to {fallback}"
        logger.warning("%s", note)
        path = fallback
    else:
        note = ""
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), fps, size)
    if not writer.isOpened():
        raise LogError(f"cannot open a video writer for {path} (neither mp4v nor MJPG available)")
    return writer, path, note


def export_video(log_path: str | Path, out: str | Path, *, overlays: bool = True) -> ExportResult:
    """Frames of ``/camera/image`` with ``/camera/annotations`` drawn on, at the recorded frame rate."""
    # Two passes, so a long flight's images never sit in memory: annotations and frame times
    # first, then the images streamed into the encoder.
    reader = LogReader(log_path)
    anns: dict[int, dict[str, Any]] = {}
    times: list[int] = []
    for m in reader.iter_messages([topics.CAMERA_IMAGE, topics.CAMERA_ANNOTATIONS] if overlays
                                  else [topics.CAMERA_IMAGE]):
        if m.topic == topics.CAMERA_IMAGE:
            times.append(m.log_time_ns)
        else:
            d = m.decode()
            anns[_stamp_ns(d.get("timestamp")) or m.log_time_ns] = d
    if not times:
        note = f"; {reader.problems[0]}" if reader.problems else ""
        raise LogError(f"{reader.path}: no camera frames ({topics.CAMERA_IMAGE}) in this log{note}")
    times.sort()
    dts = [(b - a) / 1e9 for a, b in itertools.pairwise(times) if b > a]
    fps = 1.0 / statistics.median(dts) if dts else 10.0
    fps = float(min(max(round(fps, 2), 1.0), 60.0))
    writer = None
    out_path = Path(out)
    out_path.parent.mkdir(parents=True, exist_ok=True)
    note = ""
    written = bad = 0
    size: tuple[int, int] | None = None
    try:
        for m in reader.iter_messages([topics.CAMERA_IMAGE]):
            msg = m.decode()
            img = cv2.imdecode(np.frombuffer(msg.get("data", b""), dtype=np.uint8), cv2.IMREAD_COLOR)
            if img is None:
                bad += 1
                continue
            if size is None:
                size = (img.shape[1], img.shape[0])
                writer, out_path, note = _open_video(out_path, fps, size)
            elif (img.shape[1], img.shape[0]) != size:
                img = cv2.resize(img, size)
            ann = anns.get(_stamp_ns(msg.get("timestamp")) or m.log_time_ns)
            if ann is not None:
                draw_annotations(img, ann)
            writer.write(img)
            written += 1
    finally:
        if writer is not None:
            writer.release()
    if written == 0:
        raise LogError(f"{reader.path}: none of the {len(times)} camera frames could be decoded")
    notes = [n for n in (note, f"{bad} undecodable frames skipped" if bad else "",
                         "; ".join(reader.problems)) if n]
    return ExportResult(str(out_path), written, "; ".join(notes))
