"""The MCAP file(s) of one recording, and rotation by size or duration.

With ``rotate_size_bytes`` / ``rotate_duration_s`` the recording continues in ``<name>_001.mcap``,
``<name>_002.mcap``... (the recorder checks :meth:`McapFiles.rotation_due` at each flush, so a file
overshoots by at most one flush interval); each file is complete on its own: the recorder writes
``/run/info`` and the camera calibration into every new one.

With ``max_total_bytes`` as well, the folder is capped: before each new file opens, the oldest recordings
in the folder (by modification time) are deleted until what is left plus one full file fits. Only
recordings are candidates -- files named like ``default_log_path``'s (``20261213-045501.mcap``, ``-1``,
``_001``...) and this recording's own earlier files -- never other files, nor the file being written.

Every file is written through a :class:`~uav_tracker.log.guarded_file.GuardedFile` (unbuffered,
never raises); the writer is ``foxglove.open_mcap`` with seeking disabled, so a chunk reaches the
disk in one go once complete and nothing half-done is ever on disk.
"""

from __future__ import annotations

import logging
import re
import struct
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from uav_tracker.log.config import RecorderConfig
from uav_tracker.log.guarded_file import MCAP_MAGIC, GuardedFile

logger = logging.getLogger(__name__)


def mcap_tail() -> bytes:
    """The smallest valid end of an MCAP file: DataEnd (no CRC), a Footer without a summary, the magic.

    What a file cut back to a record boundary after a write error is closed with (MCAP spec: DataEnd
    opcode 0x0F with ``data_section_crc`` 0 = not computed; Footer opcode 0x02 with no summary).
    """
    data_end = struct.pack("<BQI", 0x0F, 4, 0)
    footer = struct.pack("<BQQQI", 0x02, 20, 0, 0, 0)
    return data_end + footer + MCAP_MAGIC


AUTO_NAMED = re.compile(r"^\d{8}-\d{6}(-\d+)?(_\d{3})?\.mcap$")
"""A recording named by ``default_log_path`` (or a rotated file of one)."""


def prune_recordings(folder: Path, keep_bytes: int, own_stem: str | None = None) -> list[Path]:
    """Delete the oldest recordings in ``folder`` until they total at most ``keep_bytes``; the deleted files.

    Candidates: auto-named recordings (:data:`AUTO_NAMED`) and files of the recording ``own_stem``
    (``own_stem.mcap``, ``own_stem_NNN.mcap``). A file that cannot be deleted is logged and skipped.
    """
    own = re.compile(rf"^{re.escape(own_stem)}(_\d{{3}})?\.mcap$") if own_stem is not None else None
    found = []
    try:
        entries = list(folder.iterdir())
    except OSError as e:
        logger.warning("flight log cap: cannot list %s: %s", folder, e)
        return []
    for path in entries:
        if not (AUTO_NAMED.match(path.name) or (own is not None and own.match(path.name))):
            continue
        try:
            st = path.stat()
        except OSError:
            continue
        found.append((st.st_mtime_ns, path.name, st.st_size, path))
    found.sort()
    total = sum(size for _, _, size, _ in found)
    deleted = []
    for _, _, size, path in found:
        if total <= keep_bytes:
            break
        try:
            path.unlink()
        except OSError as e:
            logger.warning("flight log cap: cannot delete %s: %s", path, e)
            continue
        total -= size
        deleted.append(path)
    return deleted


def rotated_path(path: Path, index: int) -> Path:
    """File ``index`` of a rotated recording: ``flight.mcap``, ``flight_001.mcap``, ..."""
    return path if index == 0 else path.with_name(f"{path.stem}_{index:03d}{path.suffix}")


class McapFiles:
    """Opens, flushes, rotates and closes the MCAP files of one recording on one foxglove ``Context``.

    Problems come back as one-line messages (``close``, ``write_error``) or as ``OSError``
    (``open``); what to do about them (stop recording, log once) is the recorder's business.
    """

    def __init__(self, config: RecorderConfig, context: Any) -> None:
        self.config = config
        self._ctx = context
        self.files: list[str] = []
        """Every file opened so far, in order."""
        self._file: GuardedFile | None = None
        self._writer: Any = None
        self._opened_s = 0.0
        self._closed_bytes = 0

    @property
    def is_open(self) -> bool:
        """True while a file is open."""
        return self._file is not None

    @property
    def next_path(self) -> Path:
        """The file :meth:`open` opens next."""
        return rotated_path(self.config.path, len(self.files))

    @property
    def bytes_written(self) -> int:
        """Bytes that reached the kernel, all files together (cheap; any thread)."""
        file = self._file
        return self._closed_bytes + (file.bytes_written if file is not None else 0)

    def open(self) -> None:
        """Open the next file of the recording; OSError when it cannot be created."""
        from foxglove import open_mcap
        from foxglove.mcap import MCAPCompression, MCAPWriteOptions

        compression = {"lz4": MCAPCompression.Lz4, "zstd": MCAPCompression.Zstd, "none": None}
        options = MCAPWriteOptions(
            compression=compression[self.config.compression],
            chunk_size=self.config.chunk_size_bytes,
            disable_seeking=True,  # a chunk is written in one go once complete: nothing half-done on disk
            compression_threads=0,
            profile="",
        )
        path = self.next_path
        self._keep_under_cap()
        file = GuardedFile(path)
        try:
            self._writer = open_mcap(file, context=self._ctx, writer_options=options)
        except Exception:
            file.close()
            raise
        self._file = file
        self.files.append(str(path))
        self._opened_s = time.monotonic()

    def _keep_under_cap(self) -> None:
        """``max_total_bytes``: make room for one more full file by deleting the folder's oldest recordings."""
        cfg = self.config
        if cfg.max_total_bytes is None or cfg.rotate_size_bytes is None:
            return
        deleted = prune_recordings(cfg.path.parent, cfg.max_total_bytes - cfg.rotate_size_bytes, cfg.path.stem)
        if deleted:
            logger.warning("flight logs at the %.1f MB cap of %s: deleted the oldest %d: %s",
                           cfg.max_total_bytes / (1 << 20), cfg.path.parent, len(deleted),
                           ", ".join(p.name for p in deleted))

    def write_error(self) -> str | None:
        """The first write error of the open file, as a one-line message; None while all is well."""
        file = self._file
        if file is not None and file.error is not None:
            return f"flight log {file.path}: write failed: {file.error}"
        return None

    def flush(self) -> None:
        """Close the open chunk (written straight to the kernel). Raises what the writer raises."""
        self._writer.flush()

    def write_metadata(self, name: str, metadata: Mapping[str, str]) -> None:
        """An MCAP Metadata record in the open file. Raises what the writer raises."""
        self._writer.write_metadata(name, dict(metadata))

    def rotation_due(self) -> bool:
        """True when the open file reached ``rotate_size_bytes`` or ``rotate_duration_s``."""
        cfg, file = self.config, self._file
        if file is None:
            return False
        too_big = cfg.rotate_size_bytes is not None and file.bytes_written >= cfg.rotate_size_bytes
        too_long = cfg.rotate_duration_s is not None and time.monotonic() - self._opened_s >= cfg.rotate_duration_s
        return too_big or too_long

    def close(self) -> str | None:
        """Write the summary and footer and close the open file; the first problem as a message, or None.

        A file whose writes failed is cut back to its last whole record and closed with
        :func:`mcap_tail`: it keeps what it has and ends properly.
        """
        file = self._file
        if file is None:
            return None
        problem = None
        try:
            self._writer.close()
        except Exception as e:
            if file.error is None:
                problem = f"flight log {file.path}: close failed: {e}"
        sealed = file.seal(mcap_tail())
        if sealed is not None:
            logger.info("flight log %s: closed at byte %d with the records written before the error", file.path, sealed)
        file.close()
        if problem is None:
            problem = self.write_error()
        self._closed_bytes += file.bytes_written
        self._file = None
        self._writer = None
        return problem
