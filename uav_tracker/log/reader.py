"""Read flight logs back, complete or not.

Always reads the file as a stream (``mcap.stream_reader.StreamReader``), never through the
summary at the end: a log cut off by SIGKILL or power loss has no footer, and the records before
the cut are still good. Each chunk is decoded on its own, so a corrupt chunk is reported and
skipped; the first unreadable record ends the pass. What went wrong is collected in
:attr:`LogReader.problems` (one line each) and :attr:`LogReader.complete` tells whether the footer
was reached. A file that is not MCAP at all raises :class:`~uav_tracker.errors.LogError`.

Protobuf channels (the Foxglove schemas) are parsed by ``google.protobuf`` with message classes
that ``mcap_protobuf.decoder.DecoderFactory`` builds from each schema's ``FileDescriptorSet``, then
turned into plain dicts by :func:`message_to_dict`. Not ``json_format.MessageToDict``: that drops
default-valued fields, turns int64 into strings, bytes into base64 and ``Timestamp`` into an
RFC 3339 string, while readers here want every field with its proto3 default, Python ints,
``bytes`` and ``{"seconds", "nanos"}`` timestamps.
"""

from __future__ import annotations

import json
import logging
import struct
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import Any

from google.protobuf.descriptor import Descriptor, FieldDescriptor
from google.protobuf.message import DecodeError
from google.protobuf.message import Message as ProtoMessage

from uav_tracker.errors import LogError

logger = logging.getLogger(__name__)

MCAP_MAGIC = b"\x89MCAP0\r\n"


class LogMessage:
    """One message: topic, schema name, encoding, ``log_time_ns`` and raw ``data``; ``decode()``."""

    __slots__ = ("_decoder", "data", "encoding", "log_time_ns", "schema_name", "topic")

    def __init__(self, topic: str, schema_name: str | None, encoding: str, log_time_ns: int, data: bytes,
                 decoder: Callable[[bytes], Any]) -> None:
        self.topic = topic
        self.schema_name = schema_name
        self.encoding = encoding
        self.log_time_ns = log_time_ns
        self.data = data
        self._decoder = decoder

    def decode(self) -> Any:
        """JSON -> dict/list; protobuf (Foxglove schemas) -> dict; anything else -> the bytes."""
        return self._decoder(self.data)

    def __repr__(self) -> str:
        return f"LogMessage({self.topic!r}, {self.schema_name!r}, t={self.log_time_ns}, {len(self.data)} B)"


def _raw(data: bytes) -> bytes:
    return data


def _json(data: bytes) -> Any:
    return json.loads(data)


def _is_repeated(f: FieldDescriptor) -> bool:
    try:
        return bool(f.is_repeated)
    except AttributeError:  # protobuf < 5.29 has only ``label``
        return f.label == FieldDescriptor.LABEL_REPEATED


_SCALAR, _MESSAGE, _REPEATED_SCALAR, _REPEATED_MESSAGE, _MAP = range(5)
_Plans = dict[Descriptor, list[tuple[str, int]]]
"""Per message type: ``(name, kind)`` for each field in declaration order."""


def _plan(desc: Descriptor, plans: _Plans) -> list[tuple[str, int]]:
    plan = plans.get(desc)
    if plan is None:
        plan = []
        for f in desc.fields:
            is_msg = f.type == FieldDescriptor.TYPE_MESSAGE
            if _is_repeated(f):
                if is_msg and f.message_type.GetOptions().map_entry:
                    kind = _MAP
                else:
                    kind = _REPEATED_MESSAGE if is_msg else _REPEATED_SCALAR
            else:
                kind = _MESSAGE if is_msg else _SCALAR
            plan.append((f.name, kind))
        plans[desc] = plan
    return plan


def message_to_dict(msg: ProtoMessage, plans: _Plans | None = None) -> dict[str, Any]:
    """Every field of ``msg`` by its proto name: unset scalars get proto3 defaults, unset messages None.

    Enums stay numbers, int64 stays ``int``, bytes stay ``bytes``, repeated fields are lists and
    maps are lists of ``{"key", "value"}`` (their wire form). ``plans`` caches the field layout
    per message type across calls (the caller owns it, so it lives no longer than the classes).
    """
    if plans is None:
        plans = {}
    out: dict[str, Any] = {}
    for name, kind in _plan(msg.DESCRIPTOR, plans):
        value = getattr(msg, name)
        if kind == _SCALAR:
            out[name] = value
        elif kind == _MESSAGE:
            out[name] = message_to_dict(value, plans) if msg.HasField(name) else None
        elif kind == _REPEATED_SCALAR:
            out[name] = list(value)
        elif kind == _REPEATED_MESSAGE:
            out[name] = [message_to_dict(v, plans) for v in value]
        else:
            out[name] = [{"key": k, "value": message_to_dict(v, plans) if isinstance(v, ProtoMessage) else v}
                         for k, v in value.items()]
    return out


def _protobuf_decoder(topic: str, parse: Callable[[bytes], ProtoMessage],
                      plans: _Plans) -> Callable[[bytes], dict[str, Any]]:
    def decode(data: bytes) -> dict[str, Any]:
        try:
            return message_to_dict(parse(data), plans)
        except DecodeError as e:
            raise LogError(f"{topic}: undecodable protobuf message ({len(data)} B): {e}") from e

    return decode


def check_mcap(path: str | Path) -> Path:
    """Return the path if it names an MCAP file; raise LogError with a one-line reason otherwise."""
    p = Path(path)
    if not p.exists():
        raise LogError(f"{p}: no such file")
    if p.is_dir():
        raise LogError(f"{p}: is a directory, expected an .mcap file")
    try:
        with p.open("rb") as f:
            head = f.read(len(MCAP_MAGIC))
    except OSError as e:
        raise LogError(f"{p}: cannot read: {e}") from e
    if not head:
        raise LogError(f"{p}: empty file, not an MCAP flight log")
    if head != MCAP_MAGIC:
        if MCAP_MAGIC.startswith(head):
            raise LogError(f"{p}: truncated after {len(head)} bytes, nothing recoverable")
        raise LogError(f"{p}: not an MCAP file (starts with {head[:8]!r})")
    return p


class LogReader:
    """Streams the messages of one MCAP file; tolerant of truncation and corrupt chunks."""

    def __init__(self, path: str | Path) -> None:
        self.path = check_mcap(path)
        self.size_bytes = self.path.stat().st_size
        self.complete = False
        """True when the last pass reached the footer."""
        self.problems: list[str] = []
        """One line per problem found by the last pass (truncation, corrupt chunk...)."""
        self.metadata: dict[str, dict[str, str]] = {}

    def iter_messages(self, topics: Iterable[str] | None = None) -> Iterator[LogMessage]:
        """Messages in file order (per topic that is log-time order), optionally only ``topics``."""
        from mcap.records import Channel, Chunk, Footer, Message, Metadata, Schema
        from mcap.stream_reader import StreamReader, breakup_chunk
        from mcap_protobuf.decoder import DecoderFactory

        wanted = set(topics) if topics is not None else None
        self.complete = False
        self.problems = []
        schemas: dict[int, Schema] = {}
        channels: dict[int, Channel] = {}
        decoders: dict[int, Callable[[bytes], Any]] = {}
        protobuf = DecoderFactory()  # caches one message class per schema id, so one per pass
        plans: _Plans = {}
        recovered = 0

        def decoder_for(channel: Channel) -> Callable[[bytes], Any]:
            fn = decoders.get(channel.id)
            if fn is None:
                schema = schemas.get(channel.schema_id)
                if channel.message_encoding == "json":
                    fn = _json
                elif channel.message_encoding == "protobuf" and schema is not None:
                    try:
                        parse = protobuf.decoder_for(channel.message_encoding, schema)
                    except Exception as e:  # a bad descriptor set fails in many ways; the data stays readable raw
                        self.problems.append(f"channel {channel.topic}: protobuf schema {schema.name!r}: {e}")
                        parse = None
                    fn = _protobuf_decoder(channel.topic, parse, plans) if parse is not None else _raw
                else:
                    fn = _raw
                decoders[channel.id] = fn
            return fn

        def handle(rec: Any) -> LogMessage | None:
            if isinstance(rec, Schema):
                schemas[rec.id] = rec
            elif isinstance(rec, Channel):
                channels[rec.id] = rec
            elif isinstance(rec, Message):
                ch = channels.get(rec.channel_id)
                if ch is None:
                    return None
                if wanted is not None and ch.topic not in wanted:
                    return None
                schema = schemas.get(ch.schema_id)
                return LogMessage(ch.topic, schema.name if schema else None, ch.message_encoding,
                                  rec.log_time, rec.data, decoder_for(ch))
            elif isinstance(rec, Metadata):
                self.metadata[rec.name] = dict(rec.metadata)
            return None

        with self.path.open("rb") as f:
            reader = StreamReader(f, emit_chunks=True, record_size_limit=max(self.size_bytes, 1024))
            records = reader.records
            while True:
                try:
                    rec = next(records)
                except StopIteration:
                    break
                except Exception as e:  # truncated or corrupt: keep what was read so far
                    self.problems.append(self._describe_stop(e, f.tell(), recovered))
                    break
                if isinstance(rec, Footer):
                    self.complete = True
                    continue
                if isinstance(rec, Chunk):
                    try:
                        inner = breakup_chunk(rec, validate_crc=True)
                    except Exception as e:
                        self.problems.append(
                            f"corrupt chunk (messages {rec.message_start_time}..{rec.message_end_time} ns) "
                            f"skipped: {e or type(e).__name__}"
                        )
                        continue
                    for r in inner:
                        msg = handle(r)
                        if msg is not None:
                            recovered += 1
                            yield msg
                    continue
                msg = handle(rec)
                if msg is not None:
                    recovered += 1
                    yield msg
        if not self.complete and not self.problems:
            self.problems.append(f"{self.path.name}: no footer (recording did not close cleanly)")

    def _describe_stop(self, e: Exception, pos: int, recovered: int) -> str:
        from mcap.exceptions import EndOfFile, RecordLengthLimitExceeded

        # The length limit is the file size: a record longer than the file was cut off too.
        if isinstance(e, EndOfFile | struct.error | RecordLengthLimitExceeded) or pos >= self.size_bytes:
            return (f"{self.path.name}: truncated at byte {self.size_bytes} (no footer); "
                    f"{recovered} messages recovered before the cut")
        return f"{self.path.name}: unreadable record near byte {pos}: {e}; {recovered} messages recovered before it"

    def read_all(self, topics: Iterable[str] | None = None) -> dict[str, list[LogMessage]]:
        """All messages of ``topics`` grouped by topic, each list sorted by log time."""
        out: dict[str, list[LogMessage]] = {}
        for m in self.iter_messages(topics):
            out.setdefault(m.topic, []).append(m)
        for msgs in out.values():
            msgs.sort(key=lambda m: m.log_time_ns)
        return out
