"""``log export --tlog``: the MAVLink traffic as a telemetry log that pymavlink and MAVExplorer read."""

from __future__ import annotations

import base64
import struct
from pathlib import Path

from uav_tracker.errors import LogError
from uav_tracker.log import topics
from uav_tracker.log.export.result import ExportResult
from uav_tracker.log.reader import LogReader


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
