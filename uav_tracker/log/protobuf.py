"""A small schema-driven protobuf decoder for reading Foxglove messages back out of a log.

The Foxglove well-known schemas are stored in the MCAP file as a ``FileDescriptorSet``. Decoding
them needs no ``protobuf`` package (not installed here): this module parses the descriptor set's
wire format into message descriptions and decodes messages into plain dicts. Missing fields
get proto3 defaults (0, "", b"", [], ``None`` for sub-messages); enums decode to their number.
"""

from __future__ import annotations

import struct
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any

from uav_tracker.errors import LogError

_VARINT, _I64, _LEN, _I32 = 0, 1, 2, 5

# FieldDescriptorProto.Type
_DOUBLE, _FLOAT, _INT64, _UINT64, _INT32, _FIXED64, _FIXED32, _BOOL = 1, 2, 3, 4, 5, 6, 7, 8
_STRING, _GROUP, _MESSAGE, _BYTES, _UINT32, _ENUM = 9, 10, 11, 12, 13, 14
_SFIXED32, _SFIXED64, _SINT32, _SINT64 = 15, 16, 17, 18
_REPEATED = 3
_PACKABLE = {_DOUBLE, _FLOAT, _INT64, _UINT64, _INT32, _FIXED64, _FIXED32, _BOOL, _UINT32, _ENUM,
             _SFIXED32, _SFIXED64, _SINT32, _SINT64}


def _varint(buf: bytes, pos: int) -> tuple[int, int]:
    result = shift = 0
    while True:
        if pos >= len(buf):
            raise LogError("protobuf: truncated varint")
        b = buf[pos]
        pos += 1
        result |= (b & 0x7F) << shift
        if not b & 0x80:
            return result, pos
        shift += 7
        if shift > 70:
            raise LogError("protobuf: varint too long")


def _fields(buf: bytes) -> Iterator[tuple[int, int, Any]]:
    """Yield ``(field_number, wire_type, value)``; LEN values are bytes, I64/I32 raw bytes."""
    pos, n = 0, len(buf)
    while pos < n:
        key, pos = _varint(buf, pos)
        number, wire = key >> 3, key & 7
        if wire == _VARINT:
            value, pos = _varint(buf, pos)
        elif wire == _I64:
            value, pos = buf[pos : pos + 8], pos + 8
        elif wire == _LEN:
            length, pos = _varint(buf, pos)
            value, pos = buf[pos : pos + length], pos + length
        elif wire == _I32:
            value, pos = buf[pos : pos + 4], pos + 4
        else:
            raise LogError(f"protobuf: unsupported wire type {wire}")
        if pos > n:
            raise LogError("protobuf: truncated message")
        yield number, wire, value


@dataclass(frozen=True, slots=True)
class _Field:
    name: str
    number: int
    type: int
    repeated: bool
    type_name: str  # fully qualified, no leading dot


@dataclass(slots=True)
class _Message:
    name: str
    fields: dict[int, _Field] = field(default_factory=dict)


def _parse_field(buf: bytes) -> _Field:
    name, number, ftype, label, type_name = "", 0, 0, 1, ""
    for num, _w, v in _fields(buf):
        if num == 1:
            name = v.decode()
        elif num == 3:
            number = v
        elif num == 4:
            label = v
        elif num == 5:
            ftype = v
        elif num == 6:
            type_name = v.decode().lstrip(".")
    return _Field(name, number, ftype, label == _REPEATED, type_name)


def _parse_message(buf: bytes, scope: str, out: dict[str, _Message]) -> None:
    name = ""
    fields: list[_Field] = []
    nested: list[bytes] = []
    for num, _w, v in _fields(buf):
        if num == 1:
            name = v.decode()
        elif num == 2:
            fields.append(_parse_field(v))
        elif num == 3:
            nested.append(v)
    full = f"{scope}.{name}" if scope else name
    out[full] = _Message(full, {f.number: f for f in fields})
    for n in nested:
        _parse_message(n, full, out)


class ProtobufDecoder:
    """Decodes messages of one schema (a ``FileDescriptorSet``) into dicts."""

    def __init__(self, schema_name: str, descriptor_set: bytes) -> None:
        self._messages: dict[str, _Message] = {}
        for num, _w, file_proto in _fields(descriptor_set):
            if num != 1:
                continue
            package = ""
            bodies: list[bytes] = []
            for fnum, _fw, v in _fields(file_proto):
                if fnum == 2:
                    package = v.decode()
                elif fnum == 4:
                    bodies.append(v)
            for body in bodies:
                _parse_message(body, package, self._messages)
        if schema_name not in self._messages:
            raise LogError(f"protobuf schema {schema_name!r} is not in its descriptor set")
        self._root = schema_name

    def decode(self, data: bytes) -> dict[str, Any]:
        """Decode one message of the root type."""
        return self._decode(self._root, data)

    def _decode(self, type_name: str, data: bytes) -> dict[str, Any]:
        desc = self._messages.get(type_name)
        if desc is None:
            raise LogError(f"protobuf: unknown message type {type_name!r}")
        out: dict[str, Any] = {}
        for f in desc.fields.values():
            out[f.name] = [] if f.repeated else self._default(f)
        for num, wire, value in _fields(data):
            f = desc.fields.get(num)
            if f is None:
                continue  # unknown field: skip like protobuf does
            if f.repeated and wire == _LEN and f.type in _PACKABLE:
                out[f.name].extend(self._unpack(f.type, value))
                continue
            v = self._scalar(f, wire, value)
            if f.repeated:
                out[f.name].append(v)
            else:
                out[f.name] = v
        return out

    def _default(self, f: _Field) -> Any:
        if f.type in (_DOUBLE, _FLOAT):
            return 0.0
        if f.type == _STRING:
            return ""
        if f.type == _BYTES:
            return b""
        if f.type == _BOOL:
            return False
        if f.type in (_MESSAGE, _GROUP):
            return None
        return 0

    def _scalar(self, f: _Field, wire: int, value: Any) -> Any:
        t = f.type
        if t == _DOUBLE:
            return struct.unpack("<d", value)[0]
        if t == _FLOAT:
            return struct.unpack("<f", value)[0]
        if t == _FIXED64:
            return struct.unpack("<Q", value)[0]
        if t == _SFIXED64:
            return struct.unpack("<q", value)[0]
        if t == _FIXED32:
            return struct.unpack("<I", value)[0]
        if t == _SFIXED32:
            return struct.unpack("<i", value)[0]
        if t == _STRING:
            return bytes(value).decode("utf-8", errors="replace")
        if t == _BYTES:
            return bytes(value)
        if t == _MESSAGE:
            return self._decode(f.type_name, value)
        if wire != _VARINT:
            raise LogError(f"protobuf: field {f.name} has wire type {wire}, expected varint")
        return _varint_value(t, value)

    def _unpack(self, t: int, buf: bytes) -> list[Any]:
        if t in (_DOUBLE, _FIXED64, _SFIXED64):
            fmt = {_DOUBLE: "d", _FIXED64: "Q", _SFIXED64: "q"}[t]
            return list(struct.unpack(f"<{len(buf) // 8}{fmt}", buf))
        if t in (_FLOAT, _FIXED32, _SFIXED32):
            fmt = {_FLOAT: "f", _FIXED32: "I", _SFIXED32: "i"}[t]
            return list(struct.unpack(f"<{len(buf) // 4}{fmt}", buf))
        values: list[Any] = []
        pos = 0
        while pos < len(buf):
            raw, pos = _varint(buf, pos)
            values.append(_varint_value(t, raw))
        return values


def _varint_value(t: int, raw: int) -> Any:
    if t == _BOOL:
        return bool(raw)
    if t in (_INT64, _INT32, _ENUM):
        raw &= (1 << 64) - 1
        return raw - (1 << 64) if raw >= 1 << 63 else raw
    if t in (_SINT32, _SINT64):
        return (raw >> 1) ^ -(raw & 1)
    return raw
