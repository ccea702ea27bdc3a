"""``log export``: the camera with overlays as a video, numeric channels as CSV, MAVLink as a .tlog."""

from __future__ import annotations

import base64
import csv
import itertools
import json
import logging
import math
import statistics
import struct
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from uav_tracker.errors import LogError
from uav_tracker.log import topics
from uav_tracker.log.reader import LogReader

logger = logging.getLogger(__name__)


@dataclass(frozen=True, slots=True)
class ExportResult:
    """What an export wrote."""

    path: str
    count: int
    note: str = ""

    def as_dict(self) -> dict[str, Any]:
        """JSON-able form."""
        return {"path": self.path, "count": self.count, "note": self.note}


# ---------------------------------------------------------------- video


def _bgr(color: dict[str, float] | None) -> tuple[int, int, int] | None:
    if not color or float(color.get("a", 1.0)) <= 0.0:
        return None
    return (int(255 * color.get("b", 0.0)), int(255 * color.get("g", 0.0)), int(255 * color.get("r", 0.0)))


def _pt(p: dict[str, float]) -> tuple[int, int]:
    return (round(p.get("x", 0.0)), round(p.get("y", 0.0)))


def draw_annotations(image: np.ndarray, ann: dict[str, Any]) -> np.ndarray:
    """Draw a decoded ``foxglove.ImageAnnotations`` on a BGR image (in place) with cv2."""
    for c in ann.get("circles", []):
        centre = _pt(c.get("position") or {})
        radius = max(1, round(float(c.get("diameter", 0.0)) / 2.0))
        fill = _bgr(c.get("fill_color"))
        if fill is not None:
            cv2.circle(image, centre, radius, fill, -1, cv2.LINE_AA)
        outline = _bgr(c.get("outline_color"))
        if outline is not None:
            cv2.circle(image, centre, radius, outline, max(1, round(float(c.get("thickness", 1.0)))), cv2.LINE_AA)
    for p in ann.get("points", []):
        pts = [_pt(q) for q in p.get("points", [])]
        color = _bgr(p.get("outline_color")) or (255, 255, 255)
        thickness = max(1, round(float(p.get("thickness", 1.0))))
        kind = int(p.get("type", 0))
        if kind == 1:  # POINTS
            for q in pts:
                cv2.circle(image, q, thickness, color, -1)
        elif kind in (2, 3) and len(pts) >= 2:  # LINE_LOOP, LINE_STRIP
            cv2.polylines(image, [np.array(pts, dtype=np.int32)], kind == 2, color, thickness, cv2.LINE_AA)
        elif kind == 4:  # LINE_LIST
            for a, b in zip(pts[0::2], pts[1::2]):
                cv2.line(image, a, b, color, thickness, cv2.LINE_AA)
    for t in ann.get("texts", []):
        org = _pt(t.get("position") or {})
        scale = max(0.3, float(t.get("font_size", 12.0)) / 30.0)
        text = str(t.get("text", ""))
        bg = _bgr(t.get("background_color"))
        if bg is not None:  # Foxglove draws the label on its background box
            (tw, th), base = cv2.getTextSize(text, cv2.FONT_HERSHEY_SIMPLEX, scale, 1)
            alpha = float((t.get("background_color") or {}).get("a", 1.0))
            x0, y0 = max(0, org[0] - 2), max(0, org[1] - th - 2)
            x1, y1 = min(image.shape[1], org[0] + tw + 2), min(image.shape[0], org[1] + base)
            if x1 > x0 and y1 > y0:
                roi = image[y0:y1, x0:x1]
                roi[:] = (roi * (1.0 - alpha) + np.array(bg) * alpha).astype(np.uint8)
        cv2.putText(image, text, org, cv2.FONT_HERSHEY_SIMPLEX, scale,
                    _bgr(t.get("text_color")) or (255, 255, 255), 1, cv2.LINE_AA)
    return image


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


# ---------------------------------------------------------------- csv


def _flatten(d: Any, prefix: str = "") -> dict[str, Any]:
    """Nested dicts -> ``a.b`` columns; lists as JSON text; bytes as hex."""
    out: dict[str, Any] = {}
    if isinstance(d, dict):
        for k, v in d.items():
            out.update(_flatten(v, f"{prefix}.{k}" if prefix else str(k)))
    elif isinstance(d, list | tuple):
        out[prefix or "value"] = json.dumps(d)
    elif isinstance(d, bytes):
        out[prefix or "value"] = d.hex()
    else:
        out[prefix or "value"] = d
    return out


def _euler_from_quaternion(q: dict[str, float]) -> tuple[float, float, float]:
    """Inverse of the recorder's ZYX (FRD) quaternion: ``(roll, pitch, yaw)`` in degrees."""
    x, y, z, w = (float(q.get(k, 0.0)) for k in ("x", "y", "z", "w"))
    roll = math.degrees(math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y)))
    pitch = math.degrees(math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x)))))
    yaw = math.degrees(math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)))
    return roll, pitch, yaw


def export_csv(log_path: str | Path, out_dir: str | Path) -> list[ExportResult]:
    """One CSV per numeric channel (JSON channels, MAVLink messages, gimbal transforms) in ``out_dir``."""
    reader = LogReader(log_path)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    rows: dict[str, list[dict[str, Any]]] = {}
    start: int | None = None
    skip = {topics.MAVLINK_RAW, topics.RUN_INFO}
    for m in reader.iter_messages():
        if m.topic in skip:
            continue
        if m.encoding == "json":
            flat = _flatten(m.decode())
        elif m.schema_name == "foxglove.FrameTransform":
            d = m.decode()
            roll, pitch, yaw = _euler_from_quaternion(d.get("rotation") or {})
            flat = {"child_frame_id": d.get("child_frame_id"), "pitch_deg": round(pitch, 6), "yaw_deg": round(yaw, 6),
                    "roll_deg": round(roll, 6)}
        elif m.schema_name == "foxglove.Log":
            d = m.decode()
            flat = {"level": d.get("level"), "message": d.get("message")}
        else:
            continue
        start = m.log_time_ns if start is None else min(start, m.log_time_ns)
        rows.setdefault(m.topic, []).append({"log_time_ns": m.log_time_ns, **flat})
    if not rows:
        raise LogError(f"{reader.path}: no numeric channels to export" +
                       (f"; {reader.problems[0]}" if reader.problems else ""))
    results = []
    for topic, recs in sorted(rows.items()):
        recs.sort(key=lambda r: r["log_time_ns"])
        columns: dict[str, None] = {"log_time_ns": None, "t_s": None}
        for r in recs:
            r["t_s"] = round((r["log_time_ns"] - (start or 0)) / 1e9, 6)
            for k in r:
                columns.setdefault(k, None)
        path = out_dir / (topic.strip("/").replace("/", "_") + ".csv")
        with path.open("w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(columns), extrasaction="ignore")
            w.writeheader()
            for r in recs:
                w.writerow({k: ("" if v is None else v) for k, v in r.items()})
        results.append(ExportResult(str(path), len(recs)))
    return results


# ---------------------------------------------------------------- tlog


def export_tlog(log_path: str | Path, out: str | Path) -> ExportResult:
    """``/mavlink/raw`` as a telemetry log: per packet an 8-byte big-endian µs timestamp + the bytes.

    Timestamps are wall-clock (Unix epoch) when ``/run/info`` gives the offset, else the monotonic
    log time.
    """
    reader = LogReader(log_path)
    data = reader.read_all([topics.MAVLINK_RAW, topics.RUN_INFO])
    raws = data.get(topics.MAVLINK_RAW, [])
    if not raws:
        raise LogError(f"{reader.path}: no raw MAVLink traffic ({topics.MAVLINK_RAW}) in this log" +
                       (f"; {reader.problems[0]}" if reader.problems else ""))
    offset_ns = 0
    note = ""
    infos = data.get(topics.RUN_INFO, [])
    if infos:
        info = infos[0].decode()  # the offset of the first record (the clocks drift apart slowly)
        if isinstance(info.get("wall_time_ns"), int) and isinstance(info.get("monotonic_ns"), int):
            offset_ns = info["wall_time_ns"] - info["monotonic_ns"]
    if not offset_ns:
        note = "no wall-clock offset in /run/info: timestamps are monotonic"
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    n = 0
    with out.open("wb") as f:
        for m in raws:
            d = m.decode()
            try:
                packet = base64.b64decode(d.get("data", ""), validate=True)
            except (ValueError, TypeError):
                continue
            if not packet:
                continue
            f.write(struct.pack(">Q", max(0, (m.log_time_ns + offset_ns) // 1000)))
            f.write(packet)
            n += 1
    notes = "; ".join(x for x in (note, "; ".join(reader.problems)) if x)
    return ExportResult(str(out), n, notes)
