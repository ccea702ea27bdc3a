"""The ground station the SITL plays in ``replay --gcs-start``: it switches tracking on, pointing at the group.

:class:`SimulatedGroundStation` is its own MAVLink system (255/190, a GCS on the network) on its own
UDP socket (:class:`sitl.mav.MavEndpoint`), talking to the controller's camera component directly
as a ground station on the same network does. It heartbeats at 1 Hz, lists the cameras it hears
(HEARTBEAT MAV_TYPE_CAMERA), asks each for CAMERA_INFORMATION (REQUEST_MESSAGE, again every
``command_timeout_s`` until it answers) and takes the first, in the order heard, whose flags say
it can track (HAS_TRACKING_POINT or HAS_TRACKING_RECTANGLE): a camera that is silent or cannot
track is passed over, whichever heartbeats first. It sends one command and returns the result of
its COMMAND_ACK, resending it with a raised ``confirmation`` when no ACK comes (the MAVLink
command protocol).

:func:`track_command` is the pure part: the ground truth of a view -> the MAV_CMD_CAMERA_TRACK_POINT
(the visible targets' centroid; radius: half the larger side of their bounding box, over the view's
width) or MAV_CMD_CAMERA_TRACK_RECTANGLE (their bounding box, clipped to the view) that points at
the group, in the camera protocol's normalised image coordinates. When nobody is visible it points
at the centroid of everyone in the scene, clipped to the view's edge (the camera turns that way;
the rectangle is then a small box there).
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

from sitl.mav import MavEndpoint
from sitl.messages import Incoming, Outgoing
from uav_tracker.errors import ConfigError
from uav_tracker.geometry.boxes import Box, Target
from uav_tracker.geometry.truth import is_visible

log = logging.getLogger(__name__)

GcsStart = Literal["none", "point", "rectangle"]
GCS_STARTS: tuple[str, ...] = ("none", "point", "rectangle")

GCS_SYSTEM_ID = 255
GCS_COMPONENT_ID = 190  # MAV_COMP_ID_MISSIONPLANNER
MAV_TYPE_GCS = 6
MAV_TYPE_CAMERA = 30
MAV_AUTOPILOT_INVALID = 8
MAV_STATE_ACTIVE = 4
CMD_REQUEST_MESSAGE = 512
MSG_CAMERA_INFORMATION = 259
CAMERA_CAP_FLAGS_HAS_TRACKING_POINT = 512
CAMERA_CAP_FLAGS_HAS_TRACKING_RECTANGLE = 1024
TRACKING_FLAGS = CAMERA_CAP_FLAGS_HAS_TRACKING_POINT | CAMERA_CAP_FLAGS_HAS_TRACKING_RECTANGLE
CMD_CAMERA_TRACK_POINT = 2004
CMD_CAMERA_TRACK_RECTANGLE = 2005
CMD_CAMERA_STOP_TRACKING = 2010
_NAN = float("nan")
_EDGE_BOX = 0.1
"""Nobody in view: the rectangle is this wide and high (a fraction of the view) around the group's clipped centroid."""


@dataclass(frozen=True, slots=True)
class TrackCommand:
    """A camera command: its id and params 1..7 (NaN where unused), and what it asks in words."""

    command: int
    params: tuple[float, float, float, float, float, float, float]
    description: str


def _clip01(v: float) -> float:
    return min(max(v, 0.0), 1.0)


def _span(a: float, b: float, least: float = 0.02) -> tuple[float, float]:
    """``[a, b]`` inside [0, 1] and at least ``least`` wide (shifted inwards at an edge)."""
    a, b = _clip01(a), _clip01(b)
    if b - a >= least:
        return a, b
    c = min(max((a + b) / 2.0, least / 2.0), 1.0 - least / 2.0)
    return c - least / 2.0, c + least / 2.0


def track_command(kind: str, targets: Sequence[Target], window: Box) -> TrackCommand:
    """The point / rectangle command pointing at the targets seen in ``window`` (scene pixels; module docstring).

    ConfigError for an unknown ``kind`` or a scene without targets to point at.
    """
    if kind not in ("point", "rectangle"):
        raise ConfigError(f"gcs start must be 'point' or 'rectangle', got {kind!r}")
    visible = [t for t in targets if is_visible(t.box, window)]
    group = visible or list(targets)
    if not group:
        raise ConfigError("the ground station has no target to point at: the scene has none at this frame")
    cx = sum(t.box.centre[0] for t in group) / len(group)
    cy = sum(t.box.centre[1] for t in group) / len(group)
    px, py = _clip01((cx - window.left) / window.width), _clip01((cy - window.top) / window.height)
    left, top = min(t.box.left for t in group), min(t.box.top for t in group)
    right, bottom = max(t.box.right for t in group), max(t.box.bottom for t in group)
    if kind == "rectangle":
        if visible:
            x0, x1 = (_clip01((v - window.left) / window.width) for v in (left, right))
            y0, y1 = (_clip01((v - window.top) / window.height) for v in (top, bottom))
        else:  # the group is outside the view: a small box on the edge towards its centroid
            h = _EDGE_BOX / 2.0
            bx, by = min(max(px, h), 1.0 - h), min(max(py, h), 1.0 - h)
            x0, x1, y0, y1 = bx - h, bx + h, by - h, by + h
        (x0, x1), (y0, y1) = _span(x0, x1), _span(y0, y1)
        return TrackCommand(
            CMD_CAMERA_TRACK_RECTANGLE,
            (x0, y0, x1, y1, 0.0, _NAN, _NAN),
            f"rectangle ({x0:.2f}, {y0:.2f})-({x1:.2f}, {y1:.2f}) around {len(group)} targets"
            + ("" if visible else " (none in view)"),
        )
    radius = _clip01(max(right - left, bottom - top) / 2.0 / window.width)
    return TrackCommand(
        CMD_CAMERA_TRACK_POINT,
        (px, py, radius, 0.0, _NAN, _NAN, _NAN),
        f"point ({px:.2f}, {py:.2f}) at the centroid of {len(group)} targets" + ("" if visible else " (none in view)"),
    )


class SimulatedGroundStation:
    """A GCS on its own MAVLink connection: ``start()`` -> ``wait_camera()`` -> ``command()`` -> ``close()``."""

    def __init__(
        self,
        url: str,
        *,
        system_id: int = GCS_SYSTEM_ID,
        component_id: int = GCS_COMPONENT_ID,
        command_timeout_s: float = 2.0,
        retries: int = 3,
    ) -> None:
        if not (math.isfinite(command_timeout_s) and command_timeout_s > 0):
            raise ConfigError(f"command_timeout_s must be > 0, got {command_timeout_s}")
        self.component_id = component_id
        self.command_timeout_s = command_timeout_s
        self.retries = retries
        self._endpoint = MavEndpoint(url, system_id=system_id, on_message=self._on_message)
        self._cond = threading.Condition()
        self._cameras: list[tuple[int, int]] = []
        self._camera_flags: dict[tuple[int, int], int] = {}  # CAMERA_INFORMATION.flags of each camera that answered
        self._acks: list[Incoming] = []
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def start(self) -> None:
        """Open the socket and heartbeat (the controller's ``udpin`` answers those it heard from)."""
        self._endpoint.open()
        self._thread = threading.Thread(target=self._heartbeat, name="sitl-gcs", daemon=True)
        self._thread.start()

    def close(self) -> None:
        """Stop heartbeating and close; idempotent."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
            self._thread = None
        self._endpoint.close()

    def _heartbeat(self) -> None:
        fields = {"type": MAV_TYPE_GCS, "autopilot": MAV_AUTOPILOT_INVALID, "base_mode": 0, "custom_mode": 0,
                  "system_status": MAV_STATE_ACTIVE}
        while not self._stop.is_set():
            self._endpoint.send(Outgoing("HEARTBEAT", fields, self.component_id))
            self._stop.wait(1.0)

    def _on_message(self, msg: Incoming) -> None:
        with self._cond:
            if msg.msg_type == "HEARTBEAT" and int(msg.fields.get("type", -1)) == MAV_TYPE_CAMERA:
                src = (msg.src_system, msg.src_component)
                if src not in self._cameras:
                    self._cameras.append(src)
                    self._cond.notify_all()
            elif msg.msg_type == "CAMERA_INFORMATION":
                src = (msg.src_system, msg.src_component)
                if src in self._cameras and src not in self._camera_flags:
                    self._camera_flags[src] = int(msg.fields.get("flags", 0))
                    self._cond.notify_all()
            elif msg.msg_type == "COMMAND_ACK":
                self._acks.append(msg)
                self._cond.notify_all()

    def _tracker_locked(self) -> tuple[int, int] | None:
        return next((c for c in self._cameras if self._camera_flags.get(c, 0) & TRACKING_FLAGS), None)

    def wait_camera(self, timeout_s: float) -> tuple[int, int] | None:
        """The first camera heard (sysid, compid) that answers CAMERA_INFORMATION with a tracking flag.

        Each camera heard is asked (REQUEST_MESSAGE 259), again every ``command_timeout_s`` until it
        answers; None after ``timeout_s`` without one that can track (the cameras passed over are logged).
        """
        deadline = time.monotonic() + timeout_s
        asked: dict[tuple[int, int], float] = {}
        while True:
            now = time.monotonic()
            with self._cond:
                found = self._tracker_locked()
                due = [c for c in self._cameras if c not in self._camera_flags
                       and now - asked.get(c, -math.inf) >= self.command_timeout_s]  # fmt: skip
            if found is not None:
                return found
            if now >= deadline:
                break
            for cam in due:
                asked[cam] = now
                self._request_information(cam)
            with self._cond:
                self._cond.wait(min(self.command_timeout_s, max(deadline - time.monotonic(), 0.0)))
        with self._cond:
            passed = [
                f"{c[0]}/{c[1]} (" + (f"flags {self._camera_flags[c]}, no tracking" if c in self._camera_flags
                                      else "no CAMERA_INFORMATION") + ")"
                for c in self._cameras
            ]  # fmt: skip
        log.warning("ground station: no camera that can track within %g s; heard %s", timeout_s,
                    ", ".join(passed) or "none")  # fmt: skip
        return None

    def _request_information(self, camera: tuple[int, int]) -> None:
        fields = {
            "target_system": camera[0],
            "target_component": camera[1],
            "command": CMD_REQUEST_MESSAGE,
            "confirmation": 0,
            **{f"param{i + 1}": float(v) for i, v in enumerate((MSG_CAMERA_INFORMATION, 0, 0, 0, 0, 0, 0))},
        }
        self._endpoint.send(Outgoing("COMMAND_LONG", fields, self.component_id))

    def command(self, target: tuple[int, int], cmd: TrackCommand) -> int | None:
        """Send ``cmd`` to ``target`` (sysid, compid); the COMMAND_ACK's result, None when none came."""
        for attempt in range(self.retries + 1):
            with self._cond:
                seen = len(self._acks)
            fields = {
                "target_system": target[0],
                "target_component": target[1],
                "command": cmd.command,
                "confirmation": attempt,
                **{f"param{i + 1}": float(v) for i, v in enumerate(cmd.params)},
            }
            self._endpoint.send(Outgoing("COMMAND_LONG", fields, self.component_id))
            deadline = time.monotonic() + self.command_timeout_s
            with self._cond:
                while True:
                    for ack in self._acks[seen:]:
                        f = ack.fields
                        if (ack.src_system, ack.src_component) == target and int(f["command"]) == cmd.command:
                            return int(f["result"])
                    remaining = deadline - time.monotonic()
                    if remaining <= 0:
                        break
                    self._cond.wait(remaining)
            log.debug("ground station: no ACK for command %d (try %d)", cmd.command, attempt + 1)
        return None


__all__ = ["GCS_STARTS", "GcsStart", "SimulatedGroundStation", "TrackCommand", "track_command"]
