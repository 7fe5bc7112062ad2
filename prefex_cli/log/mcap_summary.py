"""The records of an MCAP file that prefex looks up without reading the file: parsed with struct.

MCAP specification (mcap.dev/spec, version 0x30): a record is an opcode (u8), a length (u64)
and a body; strings are a u32 byte count and UTF-8, byte arrays a u32 count (u64 for a chunk's
records), maps a u32 byte count and their entries. A finished file ends with a Footer (opcode
0x02: summary_start u64, summary_offset_start u64, summary_crc u32) and the magic; the summary
section between ``summary_start`` and the footer holds the Schema, Channel, Statistics, Chunk
Index and Metadata Index records, then one Summary Offset per group. ``summary_crc`` is the
CRC32 of the summary section, the summary offsets and the footer up to the CRC (0: not
computed).

The mcap package parses a summary field by field through a stream (about 10 ms for the 600
chunk indexes of a ten-minute session); here each record is one ``unpack_from``, and importing
this module loads nothing of the mcap package, so ``prefex inspect`` of a finished file never
does. The names of the record fields are the specification's.
"""

from __future__ import annotations

import io
import struct
import zlib
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import BinaryIO

from ..records.base import frozen

MAGIC = b"\x89MCAP0\r\n"


class Op:
    """The record opcodes prefex reads."""

    HEADER = 0x01
    FOOTER = 0x02
    SCHEMA = 0x03
    CHANNEL = 0x04
    MESSAGE = 0x05
    CHUNK = 0x06
    CHUNK_INDEX = 0x08
    STATISTICS = 0x0B
    METADATA = 0x0C
    METADATA_INDEX = 0x0D
    SUMMARY_OFFSET = 0x0E
    DATA_END = 0x0F


RECORD = struct.Struct("<BQ")  # opcode, body length
_FOOTER = struct.Struct("<BQQQI")  # opcode, length, summary_start, summary_offset_start, crc
_U16, _U32, _U64 = struct.Struct("<H"), struct.Struct("<I"), struct.Struct("<Q")
_CHUNK_INDEX = struct.Struct("<QQQQI")  # start and end time, chunk start, chunk length, map size
_CHUNK_INDEX_TAIL = struct.Struct("<QI")  # message_index_length, compression's byte count
_STATISTICS = struct.Struct("<QHIIIIQQI")  # counts, start and end time, channel counts' size
_CHUNK_HEAD = struct.Struct("<QQQII")  # start and end time, uncompressed size and crc, name
_COUNT = struct.Struct("<HQ")  # a channel id and a u64 (message index offset, message count)


@frozen
class SchemaRecord:
    id: int
    name: str
    encoding: str
    data: bytes


@frozen
class ChannelRecord:
    id: int
    schema_id: int
    topic: str
    message_encoding: str
    metadata: dict[str, str]


@frozen
class ChunkEntry:
    """A Chunk Index: where the chunk is and which channels have messages in it."""

    chunk_start_offset: int
    chunk_length: int
    channels: frozenset[int]  # empty when the writer wrote no message indexes


@frozen
class Statistics:
    message_start_time: int
    message_end_time: int
    channel_message_counts: dict[int, int]


@dataclass
class Summary:
    """A finished file's summary section."""

    schemas: dict[int, SchemaRecord] = field(default_factory=dict)
    channels: dict[int, ChannelRecord] = field(default_factory=dict)
    statistics: Statistics | None = None
    chunks: list[ChunkEntry] = field(default_factory=list)
    metadata_offsets: list[tuple[str, int]] = field(default_factory=list)  # (name, offset)


def footer(handle: BinaryIO) -> tuple[int, int, int, int]:
    """(summary_start, summary_offset_start, summary_crc, footer_start) of a finished file;
    ValueError when the file does not end with a footer and the magic."""
    size = handle.seek(0, io.SEEK_END)
    if size < 2 * len(MAGIC) + _FOOTER.size:
        raise ValueError("too short for a footer")
    handle.seek(size - _FOOTER.size - len(MAGIC))
    tail = handle.read(_FOOTER.size + len(MAGIC))
    opcode, length, summary_start, offsets_start, crc = _FOOTER.unpack_from(tail)
    if tail[_FOOTER.size :] != MAGIC or opcode != Op.FOOTER or length != 20:
        raise ValueError("no footer")
    return summary_start, offsets_start, crc, size - _FOOTER.size - len(MAGIC)


def read_summary(handle: BinaryIO) -> Summary | None:
    """The summary of a finished file; None when it has none. ValueError on any damage (no
    footer, a CRC mismatch, a record that runs past its section)."""
    summary_start, offsets_start, crc, footer_start = footer(handle)
    if not summary_start:
        return None
    if not 0 < summary_start <= footer_start:
        raise ValueError("the summary starts outside the file")
    handle.seek(summary_start)
    section = handle.read(footer_start - summary_start)
    if crc:
        computed = zlib.crc32(section)
        computed = zlib.crc32(
            _FOOTER.pack(Op.FOOTER, 20, summary_start, offsets_start, 0)[:-4], computed
        )
        if computed != crc:
            raise ValueError("summary CRC mismatch")
    end = offsets_start - summary_start if offsets_start else len(section)
    summary = Summary()
    view = memoryview(section)
    for opcode, start, stop in records(section, 0, end):
        record = view[:stop]  # a field running past its record is damage
        if opcode == Op.CHUNK_INDEX:
            summary.chunks.append(_chunk_entry(record, start))
        elif opcode == Op.SCHEMA:
            schema = schema_record(record, start)
            summary.schemas[schema.id] = schema
        elif opcode == Op.CHANNEL:
            channel = channel_record(record, start)
            summary.channels[channel.id] = channel
        elif opcode == Op.STATISTICS:
            summary.statistics = _statistics(record, start)
        elif opcode == Op.METADATA_INDEX:
            (offset,) = _U64.unpack_from(record, start)
            name, _ = string(record, start + 16)
            summary.metadata_offsets.append((name, offset))
    return summary


def records(data: bytes | memoryview, start: int, end: int) -> Iterator[tuple[int, int, int]]:
    """(opcode, body start, body end) of each record in ``data[start:end]``; ValueError when
    one runs past ``end``."""
    unpack = RECORD.unpack_from
    position = start
    while position < end:
        if position + RECORD.size > end:
            raise ValueError("a record header runs past its section")
        opcode, length = unpack(data, position)
        body = position + RECORD.size
        position = body + length
        if position > end:
            raise ValueError("a record runs past its section")
        yield opcode, body, position


def string(data: bytes | memoryview, position: int) -> tuple[str, int]:
    """A string at ``position`` and the position after it."""
    (size,) = _U32.unpack_from(data, position)
    start = position + 4
    if start + size > len(data):
        raise ValueError("a string runs past its record")
    return bytes(data[start : start + size]).decode("utf-8"), start + size


def string_map(data: bytes | memoryview, position: int) -> tuple[dict[str, str], int]:
    """A Map<string, string> at ``position`` and the position after it."""
    (size,) = _U32.unpack_from(data, position)
    position += 4
    end = position + size
    values: dict[str, str] = {}
    while position < end:
        key, position = string(data, position)
        values[key], position = string(data, position)
    return values, end


def schema_record(data: bytes | memoryview, body: int) -> SchemaRecord:
    (schema_id,) = _U16.unpack_from(data, body)
    name, position = string(data, body + 2)
    encoding, position = string(data, position)
    (size,) = _U32.unpack_from(data, position)
    return SchemaRecord(schema_id, name, encoding, bytes(data[position + 4 : position + 4 + size]))


def channel_record(data: bytes | memoryview, body: int) -> ChannelRecord:
    channel_id, schema_id = struct.unpack_from("<HH", data, body)
    topic, position = string(data, body + 4)
    encoding, position = string(data, position)
    metadata, _ = string_map(data, position)
    return ChannelRecord(channel_id, schema_id, topic, encoding, metadata)


def metadata_record(data: bytes | memoryview, body: int) -> tuple[str, dict[str, str]]:
    """A Metadata record's name and values."""
    name, position = string(data, body)
    values, _ = string_map(data, position)
    return name, values


def header_record(data: bytes | memoryview, body: int) -> tuple[str, str]:
    """A Header record's (profile, library)."""
    profile, position = string(data, body)
    library, _ = string(data, position)
    return profile, library


@frozen
class ChunkRecord:
    """A Chunk's fields; ``records`` still compressed with ``compression``."""

    uncompressed_size: int
    uncompressed_crc: int
    compression: str
    records: bytes | memoryview


def chunk_record(data: bytes | memoryview, body: int, end: int) -> ChunkRecord:
    _, _, uncompressed_size, crc, name_size = _CHUNK_HEAD.unpack_from(data, body)
    position = body + _CHUNK_HEAD.size
    compression = bytes(data[position : position + name_size]).decode("utf-8")
    position += name_size
    (size,) = _U64.unpack_from(data, position)
    position += 8
    if position + size > end:
        raise ValueError("a chunk's records run past the chunk")
    return ChunkRecord(uncompressed_size, crc, compression, data[position : position + size])


def _chunk_entry(data: memoryview, body: int) -> ChunkEntry:
    _, _, start, length, map_size = _CHUNK_INDEX.unpack_from(data, body)
    position = body + _CHUNK_INDEX.size
    channels = frozenset(
        _COUNT.unpack_from(data, entry)[0]
        for entry in range(position, position + map_size, _COUNT.size)
    )
    _CHUNK_INDEX_TAIL.unpack_from(data, position + map_size)  # present, or damage
    return ChunkEntry(start, length, channels)


def _statistics(data: memoryview, body: int) -> Statistics:
    *_, start_time, end_time, map_size = _STATISTICS.unpack_from(data, body)
    position = body + _STATISTICS.size
    counts = dict(
        _COUNT.unpack_from(data, entry)
        for entry in range(position, position + map_size, _COUNT.size)
    )
    return Statistics(start_time, end_time, counts)
