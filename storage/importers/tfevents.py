"""Reading TensorBoard event files (`events.out.tfevents.*`) without TensorFlow or TensorBoard.

A file is a sequence of TFRecords — uint64 length, uint32 CRC of the length, the bytes, uint32
CRC of the bytes (little-endian) — each holding one `tensorboard.Event` protocol buffer. Only
what an import needs is decoded, straight from the protobuf wire format:

    Event        1 wall_time (double), 2 step (int64), 5 summary
    Summary      1 value (repeated)
    Value        1 tag, 2 simple_value (float), 8 tensor, 9 metadata
    Metadata     1 plugin_data {1 plugin_name, 2 content}
    Tensor       1 dtype, 4 tensor_content, 5 float_val, 6 double_val, 7 int_val, 10 int64_val
    hparams      plugin content: HParamsPluginData {3 session_start_info {1 hparams map<string,
                 google.protobuf.Value {2 number, 3 string, 4 bool}>}}

Scalars come as `simple_value` (PyTorch's SummaryWriter, TF1) or as a one-element tensor of the
"scalars" plugin (TF2's tf.summary.scalar). A truncated last record (a file still being written)
ends the file quietly; CRCs are not checked (crc32c is not in the standard library).
"""

from __future__ import annotations

import os
import struct
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

EVENT_FILE_MARK = "tfevents"
HPARAMS_START_TAG = "_hparams_/session_start_info"

# TensorProto dtypes that a scalar can have, and the (wire field, struct format) of their values
_DT_FLOAT, _DT_DOUBLE, _DT_INT32, _DT_INT64, _DT_HALF = 1, 2, 3, 9, 19
_CONTENT_FORMAT = {_DT_FLOAT: "<f", _DT_DOUBLE: "<d", _DT_INT32: "<i", _DT_INT64: "<q",
                   _DT_HALF: "<e"}  # fmt: skip


class EventFileError(ValueError):
    """An event file that is not one (its first record does not decode)."""


@dataclass
class EventLog:
    """What one run directory's event files hold."""

    scalars: dict[str, list[tuple[int, float, float]]] = field(default_factory=dict)
    """tag → [(step, value, wall_time)] in file order"""
    hparams: dict[str, Any] = field(default_factory=dict)
    first_wall_time: float | None = None
    last_wall_time: float | None = None


# ---- the protobuf wire format ------------------------------------------------------------------


def _varint(buf: bytes, i: int) -> tuple[int, int]:
    shift = result = 0
    while True:
        if i >= len(buf):
            raise EventFileError("truncated varint")
        b = buf[i]
        i += 1
        result |= (b & 0x7F) << shift
        if not b & 0x80:
            return result, i
        shift += 7
        if shift > 70:
            raise EventFileError("varint too long")


def fields(buf: bytes) -> Iterator[tuple[int, int, Any]]:
    """(field number, wire type, value) of a message: ints for varints, bytes for the rest."""
    i = 0
    while i < len(buf):
        key, i = _varint(buf, i)
        num, wire = key >> 3, key & 7
        v: int | bytes
        if wire == 0:
            v, i = _varint(buf, i)
        elif wire == 1:
            v, i = buf[i : i + 8], i + 8
        elif wire == 2:
            n, i = _varint(buf, i)
            v, i = buf[i : i + n], i + n
        elif wire == 5:
            v, i = buf[i : i + 4], i + 4
        else:  # groups (3, 4) are not used by these messages
            raise EventFileError(f"unsupported wire type {wire}")
        if i > len(buf):
            raise EventFileError("truncated field")
        yield num, wire, v


def shortest_f32(x: float) -> float:
    """A float32 value as its shortest decimal (0.8999999761581421 → 0.9): what TensorBoard shows
    and what the writer was given, where that was a short decimal."""
    packed = struct.pack("<f", x)
    for digits in range(6, 10):
        y = float(f"{x:.{digits}g}")
        if struct.pack("<f", y) == packed:
            return y
    return x


def _signed64(v: int) -> int:
    return v - (1 << 64) if v >= 1 << 63 else v


def _packed(v: bytes | int, wire: int, fmt: str) -> list[float]:
    """A repeated numeric field: packed (one length-delimited blob) or one element."""
    if wire == 2:
        assert isinstance(v, bytes)
        if fmt in ("<i", "<q"):  # varints
            out, i = [], 0
            while i < len(v):
                x, i = _varint(v, i)
                out.append(float(_signed64(x)))
            return out
        size = struct.calcsize(fmt)
        return [struct.unpack_from(fmt, v, j)[0] for j in range(0, len(v) - size + 1, size)]
    if isinstance(v, int):
        return [float(_signed64(v))]
    return [struct.unpack(fmt, v)[0]]


def _halves(v: bytes | int, wire: int) -> list[float]:
    bits = _packed(v, wire, "<i")
    return [struct.unpack("<e", struct.pack("<H", int(b) & 0xFFFF))[0] for b in bits]


def _tensor_scalar(buf: bytes) -> float | None:
    dtype, content, values = None, b"", []
    for num, wire, v in fields(buf):
        if num == 1:
            dtype = v
        elif num == 4:
            content = v
        elif num in (5, 13):  # float_val; half_val is float16 bits in int32 varints
            values += _packed(v, wire, "<f") if num == 5 else _halves(v, wire)
        elif num == 6:
            values += _packed(v, wire, "<d")
        elif num in (7, 10):
            values += _packed(v, wire, "<q")
    if not values and content and dtype in _CONTENT_FORMAT:
        fmt = _CONTENT_FORMAT[dtype]
        if len(content) == struct.calcsize(fmt):
            values = [struct.unpack(fmt, content)[0]]
    if len(values) != 1:
        return None
    return shortest_f32(values[0]) if dtype in (_DT_FLOAT, _DT_HALF) else float(values[0])


def _plugin(metadata: bytes) -> tuple[str, bytes]:
    for num, _, v in fields(metadata):
        if num == 1:
            name, content = "", b""
            for n2, _, v2 in fields(v):
                if n2 == 1:
                    name = v2.decode("utf-8", "replace")
                elif n2 == 2:
                    content = v2
            return name, content
    return "", b""


def _protobuf_value(buf: bytes) -> Any:
    """google.protobuf.Value: the number, text or bool it holds (None for the rest)."""
    for num, wire, v in fields(buf):
        if num == 2 and wire == 1:
            return struct.unpack("<d", v)[0]
        if num == 3:
            return v.decode("utf-8", "replace")
        if num == 4:
            return bool(v)
    return None


def _hparams(content: bytes) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for num, _, v in fields(content):
        if num != 3:  # session_start_info
            continue
        for n2, _, entry in fields(v):
            if n2 != 1:
                continue
            key, value = None, None
            for n3, _, v3 in fields(entry):
                if n3 == 1:
                    key = v3.decode("utf-8", "replace")
                elif n3 == 2:
                    value = _protobuf_value(v3)
            if key is not None:
                out[key] = value
    return out


# ---- records and events ------------------------------------------------------------------------


def records(path: Path) -> Iterator[bytes]:
    """Each record's payload, read one record at a time (an event file of a long run can be
    gigabytes: the import holds one record, not the file). Framing: length u64, its CRC u32,
    the payload, its CRC u32."""
    with path.open("rb") as f:
        size = os.fstat(f.fileno()).st_size
        while len(head := f.read(12)) == 12:
            (n,) = struct.unpack_from("<Q", head)
            if n + 4 > size - f.tell():  # cut short, or a garbled length: never allocate it
                return  # the writer is still at this record
            body = f.read(n + 4)
            if len(body) < n + 4:
                return  # the writer is still at this record
            yield body[:n]


def read_event_file(path: Path, into: EventLog) -> None:
    """Add the scalars and hparams of one event file to `into`."""
    for k, rec in enumerate(records(path)):
        try:
            _add_event(rec, into)
        # a field of an unexpected wire type reaches the decoders as an int, not bytes
        except (EventFileError, struct.error, UnicodeDecodeError, AttributeError, TypeError) as e:
            if k == 0:
                raise EventFileError(f"{path}: not a TensorBoard event file ({e})") from None
            raise EventFileError(f"{path}: record {k} does not decode ({e})") from None


def _add_event(rec: bytes, into: EventLog) -> None:
    wall, step, summary = 0.0, 0, None
    for num, wire, v in fields(rec):
        if num == 1 and wire == 1:
            wall = struct.unpack("<d", v)[0]
        elif num == 2 and wire == 0:
            step = _signed64(v)
        elif num == 5 and wire == 2:
            summary = v
    if wall:
        into.first_wall_time = min(into.first_wall_time or wall, wall)
        into.last_wall_time = max(into.last_wall_time or wall, wall)
    if summary is None:
        return
    for num, _, value in fields(summary):
        if num != 1:
            continue
        tag, scalar, plugin, content = "", None, "", b""
        for n2, w2, v2 in fields(value):
            if n2 == 1:
                tag = v2.decode("utf-8", "replace")
            elif n2 == 2 and w2 == 5:
                scalar = shortest_f32(struct.unpack("<f", v2)[0])
            elif n2 == 8:
                tensor = v2
                scalar = _tensor_scalar(tensor) if scalar is None else scalar
            elif n2 == 9:
                plugin, content = _plugin(v2)
        if plugin == "hparams":
            if tag == HPARAMS_START_TAG:
                into.hparams.update(_hparams(content))
            continue
        if scalar is not None and tag and plugin in ("", "scalars"):
            into.scalars.setdefault(tag, []).append((max(step, 0), float(scalar), wall))


def read_run_dir(directory: Path) -> EventLog:
    """Everything the event files directly in `directory` hold, in file-name (= time) order."""
    log = EventLog()
    for f in sorted(p for p in directory.iterdir() if p.is_file() and EVENT_FILE_MARK in p.name):
        read_event_file(f, log)
    return log
