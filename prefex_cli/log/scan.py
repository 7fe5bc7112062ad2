"""Reading the records of an MCAP file, whole or cut short by a crash.

A cleanly closed file is read through its summary (mcap_summary.py: the footer, the chunk
indexes, the statistics): only the chunks holding a wanted topic are read and decompressed (a
chunk index lists the channels in its chunk), so a look at the events and learning records
skips the telemetry chunks, and the message counts and times come from the summary's
statistics. A file whose writer died has no usable summary (the footer is garbage or missing);
it is scanned linearly with ``mcap``'s StreamReader, and the scan stops at the first record that
fails to parse, decompress or match its CRC. Every chunk that was completely written before the
crash is recovered; nothing after the first damage is trusted.

Chunks are decoded here rather than with ``mcap.stream_reader.breakup_chunk``: messages of
unwanted topics are skipped without building a record for each (per-sample plot channels are
most of the messages but analysis does not need them). The mcap package is imported only for a
file without a usable summary.
"""

from __future__ import annotations

import io
import struct
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, BinaryIO

import zstandard

from ..errors import SessionFileError
from ..files import input_problem
from .mcap_summary import (
    MAGIC,
    RECORD,
    ChannelRecord,
    Op,
    SchemaRecord,
    Summary,
    channel_record,
    chunk_record,
    footer,
    header_record,
    metadata_record,
    read_summary,
    records,
    schema_record,
    string,
)

_MESSAGE = struct.Struct("<HIQQ")  # channel id, sequence, log time, publish time
_SUMMARY_OFFSET = struct.Struct("<BQBQQ")  # opcode, length, group opcode, start, length
#: How much of a file's start :func:`leading_metadata` reads: prefex writes its Metadata record
#: right after the header, within the first few hundred bytes.
LEADING_BYTES = 65536


@dataclass
class FileScan:
    """What a scan found: channels, the messages of the wanted topics, counts of all."""

    path: str
    size_bytes: int
    complete: bool = False  # the footer was reached: the writer finished the file
    library: str = ""
    profile: str = ""
    schemas: dict[int, SchemaRecord] = field(default_factory=dict)
    channels: dict[int, ChannelRecord] = field(default_factory=dict)
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    counts: dict[int, int] = field(default_factory=dict)  # channel id -> messages
    messages: dict[str, list[tuple[int, bytes]]] = field(default_factory=dict)  # topic ->
    first_log_time_ns: int | None = None
    last_log_time_ns: int | None = None
    stopped_by: str = ""  # why a linear scan stopped early (empty when it did not)

    def topic_counts(self) -> dict[str, int]:
        """Messages per topic, every channel listed (0 when none survived)."""
        return {
            channel.topic: self.counts.get(channel_id, 0)
            for channel_id, channel in sorted(self.channels.items())
        }


def scan_file(path: str | Path, topics: frozenset[str] | None = None) -> FileScan:
    """Read ``path``; keep the payloads of ``topics`` (all when None) in file order.

    Raises SessionFileError for a missing, unreadable, empty or non-MCAP file.
    """
    name = str(path)
    with _open(name) as handle:
        size = handle.seek(0, io.SEEK_END)
        scan = FileScan(path=name, size_bytes=size)
        if _scan_summary(handle, scan, topics):
            return scan
        handle.seek(0)
        data = _read(name, handle)
    scan = FileScan(path=name, size_bytes=len(data))
    _scan_linear(data, scan, topics)
    return scan


def summary_metadata(path: str | Path, name: str) -> dict[str, str] | None:
    """The MCAP Metadata record ``name`` from a finished file's summary, without decompressing
    a chunk; None when the file has no usable summary (crashed, damaged, not MCAP).

    Fast path: the footer's summary offset section points at the metadata index, which points
    at the record (a few small reads: a folder of session files is identified in milliseconds,
    where parsing each file's whole summary, a chunk index per half second, takes about 20 ms
    a file). Any surprise falls back to the mcap reader."""
    try:
        with open(path, "rb") as handle:
            return _indexed_metadata(handle, name)
    except Exception:  # no summary offsets, or damage: the mcap reader decides
        pass
    try:
        from mcap.reader import make_reader

        with open(path, "rb") as handle:
            for record in make_reader(handle).iter_metadata():
                if record.name == name:
                    return dict(record.metadata)
    except Exception:  # no usable summary: the caller reads the file instead
        return None
    return None


def leading_metadata(path: str | Path, name: str) -> dict[str, str] | None:
    """The Metadata record ``name`` among the records at the start of the file (the first
    LEADING_BYTES), for a file without a usable summary: prefex's writer puts its ``prefex``
    record right after the header and flushes it before any message, so a crashed file still
    says what it is in one small read. None when it is not there (or the start is damaged)."""
    try:
        with open(path, "rb") as handle:
            start = handle.read(LEADING_BYTES)
    except OSError:
        return None
    if not start.startswith(MAGIC):
        return None
    try:
        for opcode, body, end in records(start, len(MAGIC), len(start)):
            if opcode == Op.METADATA:
                found, values = metadata_record(memoryview(start)[:end], body)
                if found == name:
                    return values
            elif opcode not in (Op.HEADER, Op.SCHEMA, Op.CHANNEL):
                return None  # the data proper began without it
    except (ValueError, struct.error, UnicodeDecodeError):
        return None
    return None


def _indexed_metadata(handle: BinaryIO, name: str) -> dict[str, str] | None:
    """Metadata record ``name`` through the footer, the summary offsets and the metadata index
    (MCAP specification: Footer, Summary Offset, Metadata Index, Metadata records)."""
    _, offsets_start, _, footer_start = footer(handle)
    if not offsets_start:
        raise ValueError("no summary offsets")
    handle.seek(offsets_start)
    offsets = handle.read(footer_start - offsets_start)
    group: tuple[int, int] | None = None
    for position in range(0, len(offsets), _SUMMARY_OFFSET.size):
        record, _, group_opcode, start, size = _SUMMARY_OFFSET.unpack_from(offsets, position)
        if record != Op.SUMMARY_OFFSET:
            raise ValueError("not a summary offset")
        if group_opcode == Op.METADATA_INDEX:
            group = (start, size)
    if group is None:
        return None  # the file has no metadata at all
    handle.seek(group[0])
    index = handle.read(group[1])
    for opcode, body, _ in records(index, 0, len(index)):
        if opcode != Op.METADATA_INDEX:
            raise ValueError("not a metadata index")
        (offset,) = struct.unpack_from("<Q", index, body)
        label, _ = string(index, body + 16)
        if label == name:
            return _metadata_at(handle, offset)[1]
    return None


def _metadata_at(handle: BinaryIO, offset: int) -> tuple[str, dict[str, str]]:
    handle.seek(offset)
    opcode, size = RECORD.unpack(handle.read(RECORD.size))
    if opcode != Op.METADATA:
        raise ValueError("not a metadata record")
    return metadata_record(handle.read(size), 0)


def _open(path: str) -> BinaryIO:
    """The file, checked to be an MCAP file (SessionFileError naming it, if not); checked to
    be a regular file before it is opened (a named pipe would wait for a writer)."""
    problem = input_problem(path)
    if problem is not None and problem != "no such file" and not problem.startswith("is a dir"):
        raise SessionFileError(path, problem)
    try:
        handle = open(path, "rb")  # noqa: SIM115 - the caller closes it
        start = handle.read(len(MAGIC))
    except FileNotFoundError:
        raise SessionFileError(path, "no such file") from None
    except IsADirectoryError:
        raise SessionFileError(path, "is a directory, not a session file") from None
    except OSError as exc:
        raise SessionFileError(path, f"cannot be read: {exc.strerror}") from None
    if not start:
        handle.close()
        raise SessionFileError(path, "the file is empty (0 bytes)")
    if start != MAGIC:
        handle.close()
        raise SessionFileError(
            path, "not an MCAP file (it does not start with the MCAP magic bytes)"
        )
    return handle


def _read(path: str, handle: BinaryIO) -> bytes:
    try:
        return handle.read()
    except OSError as exc:
        raise SessionFileError(path, f"cannot be read: {exc.strerror}") from None


def _scan_summary(handle: BinaryIO, scan: FileScan, topics: frozenset[str] | None) -> bool:
    """The fast path; False when the file has no usable summary (then scan linearly)."""
    try:
        summary = read_summary(handle)
        if summary is None or summary.statistics is None or not summary.chunks:
            return False
        scan.profile, scan.library = _header(handle)
        scan.schemas.update(summary.schemas)
        scan.channels.update(summary.channels)
        for _, offset in summary.metadata_offsets:
            name, values = _metadata_at(handle, offset)
            scan.metadata[name] = values
        _read_chunks(handle, summary, scan, topics)
    except Exception:  # any damage: fall back to the linear scan, which trusts nothing
        return False
    scan.complete = True
    return True


def _header(handle: BinaryIO) -> tuple[str, str]:
    handle.seek(len(MAGIC))
    opcode, size = RECORD.unpack(handle.read(RECORD.size))
    if opcode != Op.HEADER:
        raise ValueError("the file does not start with a header")
    return header_record(handle.read(size), 0)


def _read_chunks(
    handle: BinaryIO, summary: Summary, scan: FileScan, topics: frozenset[str] | None
) -> None:
    """The wanted topics' messages from the chunks that hold them; the counts and times of
    every channel from the summary's statistics."""
    wanted = {
        channel_id: channel.topic
        for channel_id, channel in summary.channels.items()
        if topics is None or channel.topic in topics
    }
    decompressor = zstandard.ZstdDecompressor()
    for index in summary.chunks:
        if topics is not None and index.channels and not index.channels & wanted.keys():
            continue  # none of the wanted topics in it: not read
        handle.seek(index.chunk_start_offset)
        data = handle.read(index.chunk_length)
        opcode, length = RECORD.unpack_from(data)
        if opcode != Op.CHUNK or RECORD.size + length != len(data):
            raise ValueError("a chunk index points at no chunk")
        chunk = chunk_record(data, RECORD.size, len(data))
        content = _decompressed(
            chunk.compression,
            chunk.records,
            chunk.uncompressed_size,
            chunk.uncompressed_crc,
            decompressor,
        )
        for channel_id, log_time, payload in _chunk_records(content, wanted.keys()).messages:
            scan.messages.setdefault(wanted[channel_id], []).append((log_time, payload))
    statistics = summary.statistics
    assert statistics is not None  # checked by the caller
    scan.counts = dict(statistics.channel_message_counts)
    if scan.counts:
        scan.first_log_time_ns = statistics.message_start_time
        scan.last_log_time_ns = statistics.message_end_time


def _scan_linear(data: bytes, scan: FileScan, topics: frozenset[str] | None) -> None:
    """Every record in order until the footer, or until the first that fails."""
    from mcap.records import Channel, Chunk, Footer, Header, Metadata, Schema
    from mcap.stream_reader import StreamReader

    reader = StreamReader(
        io.BytesIO(data), emit_chunks=True, validate_crcs=True, record_size_limit=len(data)
    )
    found_footer = False
    decompressor = zstandard.ZstdDecompressor()
    try:
        for record in reader.records:
            if isinstance(record, Chunk):
                content = _decompressed(
                    record.compression,
                    record.data,
                    record.uncompressed_size,
                    record.uncompressed_crc,
                    decompressor,
                )
                _merge(_chunk_records(content, None), scan, topics)
            elif isinstance(record, Header):
                scan.library, scan.profile = record.library, record.profile
            elif isinstance(record, Schema):
                scan.schemas[record.id] = _schema(record)
            elif isinstance(record, Channel):
                scan.channels[record.id] = _channel(record)
            elif isinstance(record, Metadata):
                scan.metadata[record.name] = dict(record.metadata)
            elif isinstance(record, Footer):
                found_footer = True
    except Exception as exc:  # the end of what a crash left: stop, keep what came before
        scan.stopped_by = f"{type(exc).__name__}: {exc}"[:200]
    # complete means what the writer finished: the footer and the closing magic both present
    scan.complete = found_footer and data.endswith(MAGIC) and not scan.stopped_by


def _schema(record: Any) -> SchemaRecord:
    return SchemaRecord(record.id, record.name, record.encoding, bytes(record.data))


def _channel(record: Any) -> ChannelRecord:
    return ChannelRecord(
        record.id, record.schema_id, record.topic, record.message_encoding, dict(record.metadata)
    )


def _decompressed(
    compression: str,
    data: bytes | memoryview,
    uncompressed_size: int,
    crc: int,
    decompressor: zstandard.ZstdDecompressor,
) -> bytes:
    """A chunk's records; raises on damage before anything is taken from it."""
    if compression == "zstd":
        records = decompressor.decompress(data, max_output_size=uncompressed_size)
    elif compression == "":
        records = bytes(data)
    else:
        raise ValueError(f"unsupported chunk compression {compression!r}")
    if len(records) != uncompressed_size:
        raise ValueError("chunk size does not match its header")
    if crc and zlib.crc32(records) != crc:
        raise ValueError("chunk CRC mismatch")
    return records


@dataclass
class _ChunkContent:
    schemas: list[SchemaRecord] = field(default_factory=list)
    channels: list[ChannelRecord] = field(default_factory=list)
    messages: list[tuple[int, int, bytes]] = field(default_factory=list)  # (channel, time, data)


def _chunk_records(records: bytes, keep: Any) -> _ChunkContent:
    """The schema, channel and message records inside a chunk's decompressed bytes; only the
    messages of the channel ids in ``keep`` (a set, or None for all)."""
    content = _ChunkContent()
    view = memoryview(records)  # schema and channel records parsed within their bounds
    position, end = 0, len(records)
    unpack_record, unpack_message = RECORD.unpack_from, _MESSAGE.unpack_from
    append = content.messages.append
    while position < end:
        opcode, length = unpack_record(records, position)
        body = position + 9
        position = body + length
        if position > end:
            raise ValueError("a record runs past the end of its chunk")
        if opcode == Op.MESSAGE:
            channel_id, _, log_time, _ = unpack_message(records, body)
            if keep is None or channel_id in keep:
                append((channel_id, log_time, records[body + 22 : position]))
        elif opcode == Op.SCHEMA:
            content.schemas.append(schema_record(view[:position], body))
        elif opcode == Op.CHANNEL:
            content.channels.append(channel_record(view[:position], body))
    return content


def _merge(content: _ChunkContent, scan: FileScan, topics: frozenset[str] | None) -> None:
    for schema in content.schemas:
        scan.schemas[schema.id] = schema
    for channel in content.channels:
        scan.channels[channel.id] = channel
    wanted = {
        channel_id: channel.topic
        for channel_id, channel in scan.channels.items()
        if topics is None or channel.topic in topics
    }
    unknown = {channel_id for channel_id, _, _ in content.messages} - scan.channels.keys()
    if unknown:
        raise ValueError(f"messages on channel {min(unknown)}, which was never defined")
    counts, messages = scan.counts, scan.messages
    for channel_id, log_time, payload in content.messages:
        counts[channel_id] = counts.get(channel_id, 0) + 1
        topic = wanted.get(channel_id)
        if topic is not None:
            messages.setdefault(topic, []).append((log_time, payload))
    if content.messages:
        times = [log_time for _, log_time, _ in content.messages]
        low, high = min(times), max(times)
        first, last = scan.first_log_time_ns, scan.last_log_time_ns
        scan.first_log_time_ns = low if first is None else min(first, low)
        scan.last_log_time_ns = high if last is None else max(last, high)
