"""Topic names and the JSON schemas of the flight log's own (non-Foxglove) channels.

One place that the recorder, the reader and the inspection tools agree on. Well-known Foxglove
schemas (``foxglove.CompressedImage`` ...) come from the ``foxglove-sdk`` package; the numeric
channels below are JSON with a JSON Schema, which Foxglove plots without any extension.
"""

from __future__ import annotations

import json
from typing import Any

CAMERA_IMAGE = "/camera/image"
CAMERA_ANNOTATIONS = "/camera/annotations"
CAMERA_CALIBRATION = "/camera/calibration"
GIMBAL_ATTITUDE = "/gimbal/attitude"
GIMBAL_COMMAND = "/gimbal/command"
EVENTS = "/events"
CONTROLLER_STEP = "/controller/step"
RUN_INFO = "/run/info"
MAVLINK_RAW = "/mavlink/raw"
MAVLINK_PREFIX = "/mavlink/"
SITL_TRUTH = "/sitl/truth"
SITL_METRICS = "/sitl/metrics"
RECORDER_STATS = "/recorder/stats"

CAMERA_FRAME_ID = "camera"
GIMBAL_PARENT_FRAME_ID = "vehicle"
GIMBAL_FRAME_ID = "gimbal"
GIMBAL_COMMAND_FRAME_ID = "gimbal_command"


def mavlink_topic(direction: str, msg_type: str) -> str:
    """``/mavlink/in/HEARTBEAT`` style topic of one MAVLink message type and direction."""
    return f"{MAVLINK_PREFIX}{direction}/{msg_type}"


_NUM_OR_NULL: dict[str, Any] = {"type": ["number", "null"]}

CONTROLLER_STEP_SCHEMA: dict[str, Any] = {
    "title": "uav_tracker.ControllerStep",
    "description": "One control-loop pass: C3Net raw output, WMA output, commanded and reported gimbal angles.",
    "type": "object",
    "properties": {
        "frame_index": {"type": "integer"},
        "raw_x": {"type": "number", "description": "C3Net output, normalised, right positive"},
        "raw_y": {"type": "number", "description": "C3Net output, normalised, down positive"},
        "wma_x": {"type": "number"},
        "wma_y": {"type": "number"},
        "commanded_pitch_deg": _NUM_OR_NULL,
        "commanded_yaw_deg": _NUM_OR_NULL,
        "reported_pitch_deg": _NUM_OR_NULL,
        "reported_yaw_deg": _NUM_OR_NULL,
        "latency_ms": {"type": "object", "additionalProperties": {"type": "number"}},
    },
}

RUN_INFO_SCHEMA: dict[str, Any] = {
    "title": "uav_tracker.RunInfo",
    "description": "Once per run (and per rotated file): configuration, model hash, software version.",
    "type": "object",
}

MAVLINK_RAW_SCHEMA: dict[str, Any] = {
    "title": "uav_tracker.MavlinkRaw",
    "description": "One MAVLink packet as sent or received, for .tlog export.",
    "type": "object",
    "properties": {
        "direction": {"type": "string", "enum": ["in", "out"]},
        "msg_type": {"type": "string"},
        "data": {"type": "string", "contentEncoding": "base64"},
    },
}

MAVLINK_MESSAGE_SCHEMA: dict[str, Any] = {
    "title": "uav_tracker.MavlinkMessage",
    "description": "Decoded fields of one MAVLink message (NaN/inf written as null).",
    "type": "object",
}

SITL_TRUTH_SCHEMA: dict[str, Any] = {
    "title": "uav_tracker.SitlTruth",
    "description": "SITL ground truth of one rendered frame, window-pixel coordinates.",
    "type": "object",
    "properties": {
        "frame_index": {"type": "integer"},
        "boxes": {
            "type": "array",
            "items": {
                "type": "object",
                "properties": {
                    "id": {"type": "integer"},
                    "left": {"type": "number"},
                    "top": {"type": "number"},
                    "width": {"type": "number"},
                    "height": {"type": "number"},
                    "visible": {"type": "boolean"},
                },
            },
        },
        "visible_count": {"type": "integer"},
        "centroid_x_px": _NUM_OR_NULL,
        "centroid_y_px": _NUM_OR_NULL,
        "label_x": {"type": "number"},
        "label_y": {"type": "number"},
        "pitch_deg": {"type": "number"},
        "yaw_deg": {"type": "number"},
    },
}

SITL_METRICS_SCHEMA: dict[str, Any] = {
    "title": "uav_tracker.SitlMetrics",
    "description": "Running monitoring metrics (paper): targets in FoV, monitoring time %, centroid distance.",
    "type": "object",
}

RECORDER_STATS_SCHEMA: dict[str, Any] = {
    "title": "uav_tracker.RecorderStats",
    "description": "The recorder's own counters, once per flush interval.",
    "type": "object",
    "properties": {
        "frames_offered": {"type": "integer"},
        "frames_sampled": {"type": "integer"},
        "frames_written": {"type": "integer"},
        "frames_dropped": {"type": "integer"},
        "messages_dropped": {"type": "integer"},
        "bytes_written": {"type": "integer"},
    },
}


def schema_bytes(schema: dict[str, Any]) -> bytes:
    """A JSON schema as the bytes an MCAP Schema record holds."""
    return json.dumps(schema, separators=(",", ":")).encode()
