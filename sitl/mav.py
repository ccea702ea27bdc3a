"""The SITL's MAVLink transport: the only ``sitl`` module that imports pymavlink.

:class:`MavEndpoint` opens a connection by URL (``udpout:host:port``, ``udpin:host:port``,
``tcp:host:port``, ``tcpin:host:port``), runs a reader thread that drains the socket continuously
(pymavlink's UDP socket buffer drops bursts otherwise), counts and logs parse errors (never
fatal), and sends messages built from :class:`sitl.messages.Outgoing` as any SITL component.
Every message in and out goes to the recorder with its decoded fields and raw bytes.

MAVLink 2 is chosen per connection (:func:`uav_tracker.link.wire.speak_mavlink2`, shared with the
onboard link), not through pymavlink's ``MAVLINK20`` environment variable, which only counts if it
is set before anything imports ``mavutil``.
"""

from __future__ import annotations

import contextlib
import logging
import select
import socket
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from pymavlink import mavutil

from sitl.messages import Incoming, Outgoing
from uav_tracker.errors import LinkError
from uav_tracker.link.wire import speak_mavlink2
from uav_tracker.recording import NullRecorder, Recorder

log = logging.getLogger(__name__)

URL_SCHEMES = ("udpout", "udpin", "tcp", "tcpin")
RECV_BUFFER_BYTES = 4 * 1024 * 1024


@dataclass
class LinkStats:
    """Counters of the transport."""

    received: int = 0
    sent: int = 0
    parse_errors: int = 0
    handler_errors: int = 0


def check_url(url: str) -> tuple[str, str, int]:
    """Split and validate ``scheme:host:port``; LinkError naming the URL when it is not one."""
    parts = url.split(":")
    if len(parts) != 3 or parts[0] not in URL_SCHEMES:
        raise LinkError(f"MAVLink URL {url!r}: expected one of {', '.join(s + ':HOST:PORT' for s in URL_SCHEMES)}")
    try:
        port = int(parts[2])
    except ValueError as e:
        raise LinkError(f"MAVLink URL {url!r}: port {parts[2]!r} is not a number") from e
    if not 0 <= port <= 65535:
        raise LinkError(f"MAVLink URL {url!r}: port {port} out of range")
    return parts[0], parts[1], port


def _fields(msg: Any) -> dict[str, Any]:
    d = msg.to_dict()
    d.pop("mavpackettype", None)
    return d


class MavEndpoint:
    """One MAVLink connection shared by the SITL's components (one encoder per component id).

    ``on_message(incoming, raw)`` is called on the reader thread for each valid message.
    """

    def __init__(
        self,
        url: str,
        *,
        system_id: int,
        on_message: Callable[[Incoming], None],
        recorder: Recorder | None = None,
    ) -> None:
        self.url = url
        check_url(url)
        self.system_id = system_id
        self._on_message = on_message
        self._recorder = recorder or NullRecorder()
        self._record = not isinstance(self._recorder, NullRecorder)
        self.stats = LinkStats()
        self._conn: Any = None
        self._encoders: dict[int, Any] = {}
        self._send_lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    # --- lifecycle ----------------------------------------------------------------------
    def open(self) -> None:
        """Open the socket and start the reader thread; LinkError naming the URL on failure."""
        try:
            self._conn = mavutil.mavlink_connection(
                self.url, source_system=self.system_id, source_component=1, autoreconnect=True
            )
        except (OSError, ValueError) as e:
            raise LinkError(f"cannot open MAVLink {self.url}: {e}") from e
        speak_mavlink2(self._conn)
        port = getattr(self._conn, "port", None)
        if isinstance(port, socket.socket) and port.type == socket.SOCK_DGRAM:
            with contextlib.suppress(OSError):
                port.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, RECV_BUFFER_BYTES)
        self._stop.clear()
        self._thread = threading.Thread(target=self._reader, name="sitl-mavlink-reader", daemon=True)
        self._thread.start()

    def close(self) -> None:
        """Stop the reader and close the socket; idempotent."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
            self._thread = None
        if self._conn is not None:
            with contextlib.suppress(OSError):
                self._conn.close()
            self._conn = None

    @property
    def local_port(self) -> int | None:
        """The bound local port (useful with ``udpin:127.0.0.1:0``)."""
        port = getattr(self._conn, "port", None) if self._conn is not None else None
        if isinstance(port, socket.socket):
            return int(port.getsockname()[1])
        listen = getattr(self._conn, "listen", None)
        if isinstance(listen, socket.socket):
            return int(listen.getsockname()[1])
        return None

    # --- sending ------------------------------------------------------------------------
    def _encoder(self, component: int) -> Any:
        enc = self._encoders.get(component)
        if enc is None:
            enc = type(self._conn.mav)(self._conn, srcSystem=self.system_id, srcComponent=component)
            self._encoders[component] = enc
        return enc

    def send(self, out: Outgoing) -> None:
        """Encode and send one message as component ``out.src_component``; errors are logged."""
        conn = self._conn
        if conn is None:
            return
        try:
            with self._send_lock:
                enc = self._encoder(out.src_component)
                msg = getattr(enc, f"{out.msg_type.lower()}_encode")(**out.fields)
                enc.send(msg)
                self.stats.sent += 1
        except Exception as e:  # a bad field must never stop the SITL
            log.error("cannot send %s: %s", out.msg_type, e)
            return
        if self._record:
            self._recorder.record_mavlink(
                time.monotonic_ns(), "out", out.msg_type, dict(out.fields), bytes(msg.get_msgbuf())
            )

    # --- receiving ----------------------------------------------------------------------
    def _reader(self) -> None:
        while not self._stop.is_set():
            conn = self._conn
            if conn is None:
                return
            try:
                fd = conn.fd
                ready, _, _ = select.select([fd], [], [], 0.1)
                if not ready:
                    continue
                data = conn.recv(65536)
            except (OSError, ValueError) as e:
                if self._stop.is_set():
                    return
                log.debug("MAVLink recv on %s: %s", self.url, e)
                time.sleep(0.05)
                continue
            if not data:
                continue
            self._parse(data if isinstance(data, bytes | bytearray) else bytes(data, "latin-1"))

    def _parse(self, data: bytes) -> None:
        conn = self._conn
        try:
            msgs = conn.mav.parse_buffer(data) or []
        except Exception as e:  # pymavlink raises MAVError and others on hostile input
            self.stats.parse_errors += 1
            log.warning("MAVLink parse error on %s (%d so far): %s", self.url, self.stats.parse_errors, e)
            conn.mav.buf = bytearray()
            conn.mav.buf_index = 0
            return
        for msg in msgs:
            mtype = msg.get_type()
            if mtype == "BAD_DATA":
                self.stats.parse_errors += 1
                if self.stats.parse_errors <= 10 or self.stats.parse_errors % 100 == 0:
                    log.warning(
                        "MAVLink bad data on %s (%d so far): %s",
                        self.url,
                        self.stats.parse_errors,
                        getattr(msg, "reason", "?"),
                    )
                continue
            self.stats.received += 1
            try:
                fields = _fields(msg)
                if self._record:
                    self._recorder.record_mavlink(time.monotonic_ns(), "in", mtype, fields, bytes(msg.get_msgbuf()))
                self._on_message(Incoming(mtype, msg.get_srcSystem(), msg.get_srcComponent(), fields))
            except Exception:
                self.stats.handler_errors += 1
                log.exception("SITL failed to handle %s", mtype)
