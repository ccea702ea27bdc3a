"""MCAP flight recorder with Foxglove well-known schemas.

Why ``foxglove-sdk`` (and not ``mcap`` + ``foxglove-schemas-protobuf``): the SDK is already a
dependency, ships every well-known schema (``foxglove.CompressedImage``, ``ImageAnnotations``,
``FrameTransform``, ``Log``, ``CameraCalibration``) with a native encoder, writes chunked,
compressed MCAP in Rust, exposes ``flush()`` to close a chunk on our timer, and serves the same
channels live over Foxglove's WebSocket protocol when asked (``live_port``). The alternative
needs the extra ``foxglove-schemas-protobuf`` package and pure-Python chunk writing. Reading back
uses the plain ``mcap`` reader with ``mcap-protobuf-support``, which rebuilds the message classes
from the descriptor sets stored in the file (:mod:`uav_tracker.log.reader`).

Channels (topic: schema): ``/camera/image`` foxglove.CompressedImage (JPEG, every Nth frame),
``/camera/annotations`` foxglove.ImageAnnotations (image centre, predicted motion arrows, SITL
truth boxes + centroid; same ``timestamp`` as the image), ``/camera/calibration``
foxglove.CameraCalibration (pinhole from the FoV), ``/camera/mount`` and ``/gimbal/attitude`` /
``/gimbal/command`` foxglove.FrameTransform (reported / commanded attitude, FRD ``vehicle`` frame),
``/events`` foxglove.Log; JSON (with JSON Schema): ``/controller/step``, ``/run/info``,
``/sitl/truth``, ``/sitl/metrics``, ``/recorder/stats``, ``/mavlink/{in,out}/<MSG>`` (decoded
fields) and ``/mavlink/raw`` (base64 packet + direction, for ``log export --tlog``).

Threading: every ``record_*`` method runs on the caller's (control) thread and only puts a small
item on a bounded queue (a frame is copied; at most ``max_pending_frames`` wait). One writer
thread does the JPEG encoding, the message encoding and the file writes. When the queue is full
the item is dropped and counted; the caller never blocks.

Crash safety: chunks are LZ4-compressed and closed when they reach ``chunk_size_bytes`` or every
``flush_interval_s``, whichever comes first, and written straight to the kernel (unbuffered file),
so a SIGKILL loses at most the open chunk (about one flush interval) and the file stays readable by
a streaming MCAP reader (:mod:`uav_tracker.log.reader`). :meth:`McapRecorder.close` writes the
summary and footer; it is idempotent and nothing global (signal handlers, atexit) is registered:
the caller closes the recorder on SIGINT/SIGTERM. A write error (disk full, I/O error, read-only
directory) logs one error, stops recording, and never raises into the caller.

Rotation: with ``rotate_size_bytes`` / ``rotate_duration_s`` the recording continues in
``<name>_001.mcap``, ``<name>_002.mcap``... (checked at each flush, so a file overshoots by at most
one flush interval); each file is complete on its own and starts with ``/run/info`` and the
camera calibration again.

Time base: every ``log_time`` and every message ``timestamp`` is the caller's
``time.monotonic_ns()``; ``/run/info`` holds the wall-clock time of the same instant so tools can
convert (the ``.tlog`` export does).
"""

from __future__ import annotations

import base64
import json
import logging
import math
import queue
import threading
import time
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import cv2
import numpy as np

from uav_tracker import __version__
from uav_tracker.errors import ConfigError
from uav_tracker.geometry import vertical_fov_deg
from uav_tracker.log import topics
from uav_tracker.log.annotations import build_annotations, foxglove_timestamp
from uav_tracker.recording import Direction, Level, StepRecord, TruthRecord

logger = logging.getLogger(__name__)

Compression = Literal["lz4", "zstd", "none"]


@dataclass(frozen=True, kw_only=True)
class RecorderConfig:
    """Where and how to record. Sizes in bytes, times in seconds."""

    path: Path
    jpeg_quality: int = 80
    every_nth_frame: int = 1
    chunk_size_bytes: int = 1 << 20
    flush_interval_s: float = 1.0
    rotate_size_bytes: int | None = None
    rotate_duration_s: float | None = None
    compression: Compression = "lz4"
    """``lz4`` (default: the ``mcap`` reader decompresses it with the installed ``lz4``), ``zstd``
    (needs ``zstandard`` to read back in Python), or ``none``."""
    max_pending_frames: int = 8
    max_pending_messages: int = 4096
    close_timeout_s: float = 10.0
    live_port: int | None = None
    """Also serve every channel live over the Foxglove WebSocket protocol on this port (0: any free
    port; None: off). Open ``ws://HOST:PORT`` in Foxglove; same schemas as the file."""
    live_host: str = "127.0.0.1"

    def __post_init__(self) -> None:
        object.__setattr__(self, "path", Path(self.path))
        if not 1 <= self.jpeg_quality <= 100:
            raise ConfigError(f"jpeg_quality={self.jpeg_quality} must be in 1..100")
        if self.every_nth_frame < 1:
            raise ConfigError(f"every_nth_frame={self.every_nth_frame} must be >= 1")
        if self.chunk_size_bytes < 1024:
            raise ConfigError(f"chunk_size_bytes={self.chunk_size_bytes} must be >= 1024")
        if not 0.01 <= self.flush_interval_s <= 60.0:
            raise ConfigError(f"flush_interval_s={self.flush_interval_s} must be in [0.01, 60]")
        if self.rotate_size_bytes is not None and self.rotate_size_bytes < 64 * 1024:
            raise ConfigError(f"rotate_size_bytes={self.rotate_size_bytes} must be >= 65536 or None")
        if self.rotate_duration_s is not None and self.rotate_duration_s < 1.0:
            raise ConfigError(f"rotate_duration_s={self.rotate_duration_s} must be >= 1 s or None")
        if self.compression not in ("lz4", "zstd", "none"):
            raise ConfigError(f"compression={self.compression!r} must be lz4, zstd or none")
        if self.live_port is not None and not 0 <= self.live_port <= 65535:
            raise ConfigError(f"live_port={self.live_port} must be in 0..65535 or None")
        if self.max_pending_frames < 1 or self.max_pending_messages < 16:
            raise ConfigError("max_pending_frames must be >= 1 and max_pending_messages >= 16")


@dataclass(frozen=True, slots=True)
class RecorderStats:
    """Counters of one recorder (all files of a rotated recording together)."""

    frames_offered: int
    frames_sampled: int
    frames_written: int
    frames_dropped: int
    messages_dropped: int
    bytes_written: int
    files: tuple[str, ...]
    error: str | None

    def as_dict(self) -> dict[str, Any]:
        """JSON-able form."""
        return {
            "frames_offered": self.frames_offered,
            "frames_sampled": self.frames_sampled,
            "frames_written": self.frames_written,
            "frames_dropped": self.frames_dropped,
            "messages_dropped": self.messages_dropped,
            "bytes_written": self.bytes_written,
            "files": list(self.files),
            "error": self.error,
        }


class _GuardedFile:
    """Unbuffered file the Rust writer writes through; swallows write errors and remembers the first.

    Swallowing (instead of raising into the SDK) means exactly one error message — ours — and no
    retry storm; the writer thread checks :attr:`error` after every operation and stops.
    """

    def __init__(self, path: Path) -> None:
        self.path = path
        self.error: OSError | None = None
        self.bytes_written = 0
        self._f = open(path, "wb", buffering=0)  # noqa: SIM115 - closed by close()

    def write(self, data: bytes | bytearray) -> int:
        if self.error is None:
            try:
                view = memoryview(data)
                while view:
                    n = self._f.write(view)
                    if n is None or n <= 0:
                        raise OSError(f"short write to {self.path}")
                    view = view[n:]
                self.bytes_written += len(data)
            except OSError as e:
                self.error = e
        return len(data)

    def seek(self, offset: int, whence: int = 0) -> int:
        try:
            return self._f.seek(offset, whence)
        except OSError as e:
            if self.error is None:
                self.error = e
            return self.bytes_written

    def flush(self) -> None:
        pass  # unbuffered: every write already reached the kernel

    def close(self) -> None:
        try:
            self._f.close()
        except OSError as e:
            if self.error is None:
                self.error = e


@dataclass(slots=True)
class _PendingAnnotation:
    frame_index: int
    t_ns: int
    width: int
    height: int
    step: StepRecord | None = None
    truth: TruthRecord | None = None


@dataclass(slots=True)
class _Counters:
    frames_offered: int = 0
    frames_sampled: int = 0
    frames_written: int = 0
    frames_dropped: int = 0
    messages_dropped: int = 0
    lock: threading.Lock = field(default_factory=threading.Lock)


_STOP = object()
_ANNOTATION_WAIT_FRAMES = 2
"""An annotation for frame i is written once a record of frame i+2 arrives (or on close): the
step and the SITL truth of a frame may arrive in either order, slightly after the frame."""
_MAX_PENDING_ANNOTATIONS = 8


_ts = foxglove_timestamp


def _jsonable(v: Any) -> Any:
    """Plain JSON values: NaN/inf -> None, bytes -> list of ints, numpy -> Python."""
    if isinstance(v, bool) or v is None or isinstance(v, str | int):
        return v
    if isinstance(v, float):
        return v if math.isfinite(v) else None
    if isinstance(v, np.generic):
        return _jsonable(v.item())
    if isinstance(v, bytes | bytearray | memoryview):
        return list(bytes(v))
    if isinstance(v, Mapping):
        return {str(k): _jsonable(x) for k, x in v.items()}
    if isinstance(v, list | tuple | set | frozenset | np.ndarray):
        return [_jsonable(x) for x in v]
    return str(v)


def _dumps(obj: Any) -> bytes:
    return json.dumps(_jsonable(obj), separators=(",", ":"), allow_nan=False).encode()


def _quaternion_frd(roll_deg: float, pitch_deg: float, yaw_deg: float) -> tuple[float, float, float, float]:
    """ZYX Euler (MAVLink: pitch up +, yaw right +) in an FRD parent frame -> ``(x, y, z, w)``."""
    r, p, y = (math.radians(a) / 2.0 for a in (roll_deg, pitch_deg, yaw_deg))
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return (
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
        cr * cp * cy + sr * sp * sy,
    )


def rotated_path(path: Path, index: int) -> Path:
    """File ``index`` of a rotated recording: ``flight.mcap``, ``flight_001.mcap``, ..."""
    return path if index == 0 else path.with_name(f"{path.stem}_{index:03d}{path.suffix}")


class McapRecorder:
    """A :class:`~uav_tracker.recording.Recorder` that writes one (or, rotated, several) MCAP files.

    Construction opens the file; if that fails (missing permission, read-only directory) it logs one
    error and records nothing — it never raises for I/O. Invalid settings raise ConfigError.
    """

    def __init__(self, config: RecorderConfig) -> None:
        self.config = config
        self._queue: queue.Queue[Any] = queue.Queue(maxsize=config.max_pending_messages)
        self._frame_slots = threading.BoundedSemaphore(config.max_pending_frames)
        self._counters = _Counters()
        self._stopped = False  # set once: close() called or a write failed
        self._close_lock = threading.Lock()
        self._closed = False
        self._error: str | None = None
        self._files: list[str] = []
        self._bytes_closed_files = 0
        self._file: _GuardedFile | None = None
        self._writer: Any = None
        self._file_index = 0
        self._file_opened_s = 0.0
        self._thread: threading.Thread | None = None
        self._server: Any = None  # the live WebSocket view, when on
        # Writer-thread state.
        self._ctx: Any = None
        self._channels: dict[str, Any] = {}
        self._run_info: dict[str, Any] | None = None
        self._fov: tuple[float, float | None] | None = None
        self._info_size: tuple[int, int] | None = None
        self._window_size: tuple[float, float] | None = None
        self._calibrated_size: tuple[int, int] | None = None
        self._pending_ann: deque[_PendingAnnotation] = deque()
        self._recent_steps: dict[int, StepRecord] = {}
        self._recent_truth: dict[int, TruthRecord] = {}
        self._latest_index = -1
        self._dirty = False
        try:
            import foxglove  # noqa: F401 - fail early when the SDK is missing
        except ImportError as e:  # pragma: no cover - a declared dependency
            self._fail(f"foxglove-sdk is not installed ({e}); pip install foxglove-sdk")
            return
        try:
            config.path.parent.mkdir(parents=True, exist_ok=True)
            self._open_file()
        except OSError as e:
            self._fail(f"cannot create flight log {config.path}: {e}")
            return
        if config.live_port is not None:
            self._start_live_view(config.live_host, config.live_port)
        self._thread = threading.Thread(target=self._run, name="mcap-recorder", daemon=True)
        self._thread.start()

    def _start_live_view(self, host: str, port: int) -> None:
        import foxglove

        try:
            self._server = foxglove.start_server(name="uav-tracker", host=host, port=port, context=self._ctx)
        except Exception as e:  # the file still records; the live view is a convenience
            logger.warning("flight log: live view on %s:%d not started: %s", host, port, e)
            return
        logger.info("flight log: live view at ws://%s:%d (open it in Foxglove)", host, self._server.port)

    @property
    def live_port(self) -> int | None:
        """The port of the live WebSocket view, None when it is off."""
        return None if self._server is None else int(self._server.port)

    # ------------------------------------------------------------------ caller (control) thread

    @property
    def path(self) -> Path:
        """The first file of the recording."""
        return self.config.path

    @property
    def failed(self) -> bool:
        """True once recording stopped because of an error."""
        return self._error is not None

    def stats(self) -> RecorderStats:
        """Counters so far (cheap; any thread)."""
        c = self._counters
        current = self._file.bytes_written if self._file is not None else 0
        return RecorderStats(
            frames_offered=c.frames_offered,
            frames_sampled=c.frames_sampled,
            frames_written=c.frames_written,
            frames_dropped=c.frames_dropped,
            messages_dropped=c.messages_dropped,
            bytes_written=self._bytes_closed_files + current,
            files=tuple(self._files),
            error=self._error,
        )

    def record_run_info(self, info: Mapping[str, Any]) -> None:
        """Configuration, model hash, software version, camera FoV/size (``fov_h_deg``, ...)."""
        self._put(("info", time.monotonic_ns(), dict(info)))

    def record_frame(self, t_ns: int, frame_index: int, image_bgr: np.ndarray) -> None:
        """Queue every Nth frame for JPEG encoding; drop (and count) when the writer is behind."""
        if self._stopped:
            return
        c = self._counters
        n = c.frames_offered
        c.frames_offered = n + 1
        if n % self.config.every_nth_frame:
            return
        c.frames_sampled += 1
        if not isinstance(image_bgr, np.ndarray) or image_bgr.ndim not in (2, 3) or image_bgr.size == 0:
            self._count_drop(frame=True)
            return
        if not self._frame_slots.acquire(blocking=False):
            self._count_drop(frame=True)
            return
        try:
            self._queue.put_nowait(("frame", t_ns, frame_index, image_bgr.copy()))
        except queue.Full:
            self._frame_slots.release()
            self._count_drop(frame=True)

    def record_step(self, t_ns: int, step: StepRecord) -> None:
        """One controller step."""
        self._put(("step", t_ns, step))

    def record_truth(self, t_ns: int, truth: TruthRecord) -> None:
        """SITL ground truth and running metrics."""
        self._put(("truth", t_ns, truth))

    def record_mavlink(
        self, t_ns: int, direction: Direction, msg_type: str, fields: Mapping[str, Any], raw: bytes
    ) -> None:
        """One MAVLink message in or out: decoded fields and raw bytes."""
        self._put(("mavlink", t_ns, direction, msg_type, fields, bytes(raw) if raw else b""))

    def record_event(self, t_ns: int, level: Level, message: str) -> None:
        """A link/control event for ``/events`` (foxglove.Log)."""
        self._put(("event", t_ns, level, message))

    def close(self) -> None:
        """Write the open chunk, the summary and the footer; wait for the writer. Idempotent."""
        with self._close_lock:
            if self._closed:
                return
            self._closed = True
            self._stopped = True
        thread = self._thread
        if thread is None:
            return
        deadline = time.monotonic() + self.config.close_timeout_s
        while thread.is_alive():
            try:
                self._queue.put(_STOP, timeout=0.1)
                break
            except queue.Full:
                if time.monotonic() > deadline:
                    break
        thread.join(max(0.0, deadline - time.monotonic()))
        if thread.is_alive():
            logger.error(
                "flight log %s: writer did not finish within %.0f s; the file may lack its footer "
                "(it stays readable up to the last chunk)",
                self.config.path,
                self.config.close_timeout_s,
            )

    def __enter__(self) -> McapRecorder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _put(self, item: tuple[Any, ...]) -> None:
        if self._stopped:
            return
        try:
            self._queue.put_nowait(item)
        except queue.Full:
            self._count_drop(frame=False)

    def _count_drop(self, *, frame: bool) -> None:
        with self._counters.lock:
            if frame:
                self._counters.frames_dropped += 1
            else:
                self._counters.messages_dropped += 1

    def _fail(self, message: str) -> None:
        if self._error is None:
            self._error = message
            logger.error("%s; recording stopped (the controller continues)", message)
        self._stopped = True

    # ------------------------------------------------------------------ writer thread

    def _open_file(self) -> None:
        import foxglove
        from foxglove.mcap import MCAPCompression, MCAPWriteOptions

        if self._ctx is None:
            self._ctx = foxglove.Context()
        compression = {"lz4": MCAPCompression.Lz4, "zstd": MCAPCompression.Zstd, "none": None}
        options = MCAPWriteOptions(
            compression=compression[self.config.compression],
            chunk_size=self.config.chunk_size_bytes,
            disable_seeking=True,  # a chunk is written in one go once complete: nothing half-done on disk
            compression_threads=0,
            profile="",
        )
        path = rotated_path(self.config.path, self._file_index)
        file = _GuardedFile(path)
        try:
            self._writer = foxglove.open_mcap(file, context=self._ctx, writer_options=options)
        except Exception:
            file.close()
            raise
        self._file = file
        self._files.append(str(path))
        self._file_opened_s = time.monotonic()

    def _run(self) -> None:
        interval = self.config.flush_interval_s
        next_flush = time.monotonic() + interval
        while True:
            try:
                item = self._queue.get(timeout=max(0.0, next_flush - time.monotonic()))
            except queue.Empty:
                item = None
            if item is _STOP:
                break
            if item is not None and self._error is None:
                self._handle(item)
                time.sleep(0)  # release the GIL between records: the control thread never waits on us long
            now = time.monotonic()
            if now >= next_flush:
                next_flush = now + interval
                if self._error is None:
                    self._periodic()
            if self._error is not None and self._stopped:
                self._drain()
                if self._closed:
                    break
        self._finish()

    def _drain(self) -> None:
        """After a failure: discard what is queued so the frame slots are released."""
        while True:
            try:
                item = self._queue.get_nowait()
            except queue.Empty:
                return
            if item is _STOP:
                self._queue.put_nowait(_STOP)
                return
            if item[0] == "frame":
                self._frame_slots.release()

    def _handle(self, item: tuple[Any, ...]) -> None:
        kind = item[0]
        try:
            if kind == "frame":
                try:
                    self._write_frame(item[1], item[2], item[3])
                finally:
                    self._frame_slots.release()
            elif kind == "step":
                self._write_step(item[1], item[2])
            elif kind == "truth":
                self._write_truth(item[1], item[2])
            elif kind == "mavlink":
                self._write_mavlink(*item[1:])
            elif kind == "event":
                self._write_event(item[1], item[2], item[3])
            elif kind == "info":
                self._write_run_info(item[1], item[2])
        except Exception as e:  # one bad record must not stop the recording
            logger.warning("flight log: could not record a %s record: %s", kind, e)
            self._count_drop(frame=kind == "frame")
        self._check_file()

    def _check_file(self) -> None:
        if self._file is not None and self._file.error is not None:
            self._fail(f"flight log {self._file.path}: write failed: {self._file.error}")

    def _periodic(self) -> None:
        try:
            if self._dirty:
                self._log_json(topics.RECORDER_STATS, topics.RECORDER_STATS_SCHEMA, time.monotonic_ns(),
                               self._stats_message())
                self._writer.flush()
                self._dirty = False
        except Exception as e:
            self._fail(f"flight log {self.config.path}: flush failed: {e}")
            return
        self._check_file()
        if self._error is None:
            self._maybe_rotate()

    def _maybe_rotate(self) -> None:
        cfg = self.config
        assert self._file is not None
        too_big = cfg.rotate_size_bytes is not None and self._file.bytes_written >= cfg.rotate_size_bytes
        too_long = cfg.rotate_duration_s is not None and time.monotonic() - self._file_opened_s >= cfg.rotate_duration_s
        if not (too_big or too_long):
            return
        self._close_file()
        if self._error is not None:
            return
        self._file_index += 1
        try:
            self._open_file()
        except OSError as e:
            self._fail(f"cannot create flight log {rotated_path(cfg.path, self._file_index)}: {e}")
            return
        logger.info("flight log rotated to %s", self._files[-1])
        self._calibrated_size = None
        if self._run_info is not None:
            self._write_run_info(time.monotonic_ns(), self._run_info, remember=False)

    def _close_file(self) -> None:
        if self._file is None:
            return
        try:
            self._writer.close()
        except Exception as e:
            if self._file.error is None:
                self._fail(f"flight log {self._file.path}: close failed: {e}")
        self._file.close()
        self._check_file()
        self._bytes_closed_files += self._file.bytes_written
        self._file = None
        self._writer = None

    def _finish(self) -> None:
        if self._error is None and self._file is not None:
            try:
                while self._pending_ann:
                    self._write_annotation(self._pending_ann.popleft())
                self._log_json(topics.RECORDER_STATS, topics.RECORDER_STATS_SCHEMA, time.monotonic_ns(),
                               self._stats_message())
            except Exception as e:
                logger.warning("flight log: could not write the final records: %s", e)
        self._close_file()
        if self._server is not None:
            try:
                self._server.stop()
            except Exception as e:
                logger.debug("flight log: live view stop failed: %s", e)
            self._server = None
        # Release frames still queued (close after a failure, or the writer gave up).
        while True:
            try:
                item = self._queue.get_nowait()
            except queue.Empty:
                break
            if item is not _STOP and item[0] == "frame":
                self._frame_slots.release()

    def _stats_message(self) -> dict[str, Any]:
        s = self.stats()
        d = s.as_dict()
        d.pop("files")
        d.pop("error")
        return d

    # ---- channels

    def _channel(self, topic: str, factory: Any) -> Any:
        ch = self._channels.get(topic)
        if ch is None:
            ch = factory(topic, context=self._ctx)
            self._channels[topic] = ch
        return ch

    def _log_json(self, topic: str, schema: Mapping[str, Any], t_ns: int, obj: Any) -> None:
        ch = self._channels.get(topic)
        if ch is None:
            import foxglove

            fx_schema = foxglove.Schema(
                name=str(schema.get("title", topic)), encoding="jsonschema", data=topics.schema_bytes(dict(schema))
            )
            ch = foxglove.Channel(topic, schema=fx_schema, message_encoding="json", context=self._ctx)
            self._channels[topic] = ch
        ch.log(_dumps(obj), log_time=t_ns)
        self._dirty = True

    # ---- records

    def _write_run_info(self, t_ns: int, info: dict[str, Any], *, remember: bool = True) -> None:
        if remember:
            info = {
                **info,
                "software_version": info.get("software_version", __version__),
                "wall_time_ns": time.time_ns(),
                "monotonic_ns": t_ns,
                "recorder": {
                    "jpeg_quality": self.config.jpeg_quality,
                    "every_nth_frame": self.config.every_nth_frame,
                    "chunk_size_bytes": self.config.chunk_size_bytes,
                    "flush_interval_s": self.config.flush_interval_s,
                    "compression": self.config.compression,
                },
            }
            merged = {**(self._run_info or {}), **info}
            self._run_info = merged
            fov_h = topics.find_value(merged, "fov_h_deg")
            if isinstance(fov_h, int | float) and fov_h > 0:
                fov_v = topics.find_value(merged, "fov_v_deg")
                self._fov = (float(fov_h), float(fov_v) if isinstance(fov_v, int | float) and fov_v > 0 else None)
            size = topics.size_value(merged, "image_width", "image_height", "output_size")
            if size is not None:
                self._info_size = (int(size[0]), int(size[1]))
            window = topics.size_value(merged, "window_width", "window_height", "window_size")
            if window is not None:
                self._window_size = window
        self._log_json(topics.RUN_INFO, topics.RUN_INFO_SCHEMA, t_ns, info)
        try:
            self._writer.write_metadata("run_info", {str(k): json.dumps(_jsonable(v)) for k, v in info.items()})
        except Exception as e:
            logger.debug("flight log: metadata record not written: %s", e)
        if self._info_size is not None:
            self._write_calibration(t_ns, *self._info_size)

    def _write_calibration(self, t_ns: int, width: int, height: int) -> None:
        if self._fov is None or self._calibrated_size == (width, height):
            return
        from foxglove.channels import CameraCalibrationChannel
        from foxglove.messages import CameraCalibration

        fov_h, fov_v = self._fov
        if fov_v is None:
            fov_v = vertical_fov_deg(fov_h, (width, height))
        fx = (width / 2.0) / math.tan(math.radians(fov_h) / 2.0)
        fy = (height / 2.0) / math.tan(math.radians(fov_v) / 2.0)
        cx, cy = width / 2.0, height / 2.0
        msg = CameraCalibration(
            timestamp=_ts(t_ns),
            frame_id=topics.CAMERA_FRAME_ID,
            width=width,
            height=height,
            distortion_model="plumb_bob",
            D=[0.0] * 5,
            K=[fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0],
            R=[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
            P=[fx, 0.0, cx, 0.0, 0.0, fy, cy, 0.0, 0.0, 0.0, 1.0, 0.0],
        )
        self._channel(topics.CAMERA_CALIBRATION, CameraCalibrationChannel).log(msg, log_time=t_ns)
        self._calibrated_size = (width, height)
        # gimbal (FRD) -> camera optical frame (x right, y down, z forward), so Foxglove's 3D panel
        # draws the camera frustum turning with /gimbal/attitude.
        from foxglove.channels import FrameTransformChannel
        from foxglove.messages import FrameTransform, Quaternion, Vector3

        mount = FrameTransform(timestamp=_ts(t_ns), parent_frame_id=topics.GIMBAL_FRAME_ID,
                               child_frame_id=topics.CAMERA_FRAME_ID, translation=Vector3(x=0.0, y=0.0, z=0.0),
                               rotation=Quaternion(x=0.5, y=0.5, z=0.5, w=0.5))
        self._channel(topics.CAMERA_MOUNT, FrameTransformChannel).log(mount, log_time=t_ns)
        self._dirty = True

    def _write_frame(self, t_ns: int, frame_index: int, image: np.ndarray) -> None:
        from foxglove.channels import CompressedImageChannel
        from foxglove.messages import CompressedImage

        ok, jpeg = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, self.config.jpeg_quality])
        if not ok:
            raise ValueError(f"JPEG encoding failed for frame {frame_index} (shape {image.shape})")
        h, w = image.shape[:2]
        self._write_calibration(t_ns, w, h)
        msg = CompressedImage(
            timestamp=_ts(t_ns), frame_id=topics.CAMERA_FRAME_ID, data=jpeg.tobytes(), format="jpeg"
        )
        self._channel(topics.CAMERA_IMAGE, CompressedImageChannel).log(msg, log_time=t_ns)
        self._counters.frames_written += 1
        self._dirty = True
        pending = _PendingAnnotation(frame_index, t_ns, w, h)
        pending.step = self._recent_steps.get(frame_index)
        pending.truth = self._recent_truth.get(frame_index)
        self._pending_ann.append(pending)
        self._saw_index(frame_index)

    def _saw_index(self, frame_index: int) -> None:
        self._latest_index = max(self._latest_index, frame_index)
        while self._pending_ann and (
            self._pending_ann[0].frame_index + _ANNOTATION_WAIT_FRAMES <= self._latest_index
            or len(self._pending_ann) > _MAX_PENDING_ANNOTATIONS  # frame indices that never grow
        ):
            self._write_annotation(self._pending_ann.popleft())
        for recent in (self._recent_steps, self._recent_truth):
            if len(recent) > 32:
                for k in sorted(recent)[:-16]:
                    del recent[k]

    def _write_step(self, t_ns: int, step: StepRecord) -> None:
        msg = {
            "frame_index": step.frame_index,
            "raw_x": step.raw_x,
            "raw_y": step.raw_y,
            "wma_x": step.smoothed_x,
            "wma_y": step.smoothed_y,
            "commanded_pitch_deg": step.commanded_pitch_deg,
            "commanded_yaw_deg": step.commanded_yaw_deg,
            "reported_pitch_deg": step.reported_pitch_deg,
            "reported_yaw_deg": step.reported_yaw_deg,
            "latency_ms": dict(step.latency_ms),
        }
        self._log_json(topics.CONTROLLER_STEP, topics.CONTROLLER_STEP_SCHEMA, t_ns, msg)
        if step.reported_pitch_deg is not None and step.reported_yaw_deg is not None:
            self._write_transform(topics.GIMBAL_ATTITUDE, topics.GIMBAL_FRAME_ID, t_ns,
                                  step.reported_pitch_deg, step.reported_yaw_deg)
        if step.commanded_pitch_deg is not None and step.commanded_yaw_deg is not None:
            self._write_transform(topics.GIMBAL_COMMAND, topics.GIMBAL_COMMAND_FRAME_ID, t_ns,
                                  step.commanded_pitch_deg, step.commanded_yaw_deg)
        self._recent_steps[step.frame_index] = step
        for p in self._pending_ann:
            if p.frame_index == step.frame_index:
                p.step = step
        self._saw_index(step.frame_index)

    def _write_transform(self, topic: str, child: str, t_ns: int, pitch_deg: float, yaw_deg: float) -> None:
        from foxglove.channels import FrameTransformChannel
        from foxglove.messages import FrameTransform, Quaternion, Vector3

        x, y, z, w = _quaternion_frd(0.0, pitch_deg, yaw_deg)
        msg = FrameTransform(
            timestamp=_ts(t_ns),
            parent_frame_id=topics.GIMBAL_PARENT_FRAME_ID,
            child_frame_id=child,
            translation=Vector3(x=0.0, y=0.0, z=0.0),
            rotation=Quaternion(x=x, y=y, z=z, w=w),
        )
        self._channel(topic, FrameTransformChannel).log(msg, log_time=t_ns)

    def _write_truth(self, t_ns: int, truth: TruthRecord) -> None:
        visible = set(truth.visible_ids)
        centroid = truth.centroid_px
        msg = {
            "frame_index": truth.frame_index,
            "boxes": [
                {"id": int(i), "left": left, "top": top, "width": w, "height": h, "visible": int(i) in visible}
                for (i, left, top, w, h) in truth.boxes
            ],
            "visible_count": len(visible),
            "centroid_x_px": centroid[0] if centroid is not None else None,
            "centroid_y_px": centroid[1] if centroid is not None else None,
            "label_x": truth.label_x,
            "label_y": truth.label_y,
            "pitch_deg": truth.pitch_deg,
            "yaw_deg": truth.yaw_deg,
        }
        self._log_json(topics.SITL_TRUTH, topics.SITL_TRUTH_SCHEMA, t_ns, msg)
        if truth.metrics:
            self._log_json(topics.SITL_METRICS, topics.SITL_METRICS_SCHEMA, t_ns,
                           {"frame_index": truth.frame_index, **dict(truth.metrics)})
        self._recent_truth[truth.frame_index] = truth
        for p in self._pending_ann:
            if p.frame_index == truth.frame_index:
                p.truth = truth
        self._saw_index(truth.frame_index)

    def _write_mavlink(
        self, t_ns: int, direction: str, msg_type: str, fields: Mapping[str, Any], raw: bytes
    ) -> None:
        direction = "out" if direction == "out" else "in"
        msg_type = "".join(c if c.isalnum() or c == "_" else "_" for c in str(msg_type)) or "UNKNOWN"
        body = {k: v for k, v in fields.items() if k != "mavpackettype"}
        self._log_json(topics.mavlink_topic(direction, msg_type), topics.MAVLINK_MESSAGE_SCHEMA, t_ns, body)
        if raw:
            self._log_json(topics.MAVLINK_RAW, topics.MAVLINK_RAW_SCHEMA, t_ns,
                           {"direction": direction, "msg_type": msg_type,
                            "data": base64.b64encode(raw).decode("ascii")})

    def _write_event(self, t_ns: int, level: str, message: str) -> None:
        from foxglove.channels import LogChannel
        from foxglove.messages import Log, LogLevel

        lvl = {"debug": LogLevel.Debug, "info": LogLevel.Info, "warning": LogLevel.Warning,
               "error": LogLevel.Error}.get(str(level).lower(), LogLevel.Unknown)
        msg = Log(timestamp=_ts(t_ns), level=lvl, message=str(message), name="uav_tracker")
        self._channel(topics.EVENTS, LogChannel).log(msg, log_time=t_ns)
        self._dirty = True

    def _write_annotation(self, p: _PendingAnnotation) -> None:
        from foxglove.channels import ImageAnnotationsChannel

        msg = build_annotations(p.t_ns, p.width, p.height, p.step, p.truth, self._window_size, p.frame_index)
        self._channel(topics.CAMERA_ANNOTATIONS, ImageAnnotationsChannel).log(msg, log_time=p.t_ns)
        self._dirty = True

