"""Reading the records of an MCAP file: whole, cut short by a crash, or damaged.

One damaged chunk costs that chunk, never the file. Two ways in:

* **Through the summary** (a finished file whose footer and summary are intact: the summary's
  CRC is checked): the mcap library's indexed reader gives the chunk indexes, the channels
  and the statistics; every chunk is read, decompressed and checked against its CRC, and only
  the chunks holding a wanted topic are decoded (a look at the events and learning records
  does not decode the telemetry). A chunk that fails is skipped and recorded as a
  :class:`Damage`, with what its chunk index and message indexes say it held.
* **Linearly** (no footer, a damaged summary: a crash, or damage at the end): the records are
  read in file order, streaming (memory stays at about one chunk, whatever the file's size).
  A record that does not parse, decompress or match its CRC is a :class:`Damage`, and the
  scan resynchronises on the next chunk (see :func:`_next_chunk`). What runs past the end of
  the file, with no chunk after it, is the end a crash left (``stopped_by``).

Record bodies are parsed with the mcap library's record classes (``mcap.records``); the
record framing (opcode and length) and the messages inside a chunk are read here. The
library's StreamReader cannot go on after a bad record (it raises, and the position in the
stream is then undefined), so the small resynchronising scanner below is prefex's own; and
messages of unwanted topics are skipped without building a record for each (the per-sample
plot channels are most of the messages and analysis never reads them).
"""

from __future__ import annotations

import errno
import io
import os
import struct
import zlib
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, BinaryIO

import zstandard
from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import (
    Channel,
    Chunk,
    Footer,
    Header,
    MessageIndex,
    Metadata,
    MetadataIndex,
    Schema,
    SummaryOffset,
)

from ..errors import SessionFileError
from ..files import input_problem
from .channels import COPY_OF, COPY_TOPIC

#: The topics whose messages' sequence numbers are kept: the copied ones and their copies
_SEQUENCED = frozenset(COPY_OF) | frozenset(COPY_OF.values())

MAGIC = b"\x89MCAP0\r\n"
_RECORD = struct.Struct("<BQ")  # opcode, body length
_MESSAGE = struct.Struct("<HIQQ")  # channel id, sequence, log time, publish time
_FOOTER_SIZE = 1 + 8 + 20  # opcode, length, summary_start, summary_offset_start, summary_crc
#: How much of a file's start :func:`leading_metadata` reads: prefex writes its Metadata record
#: right after the header, within the first few hundred bytes.
LEADING_BYTES = 65536
#: No record prefex writes comes near this (a chunk is about 1 MB); a length beyond it is damage.
MAX_RECORD_BYTES = 256 * 1024 * 1024
#: A zstd chunk's compression field, 37 bytes into the record (opcode 1, length 8, start and
#: end time 8 + 8, uncompressed size 8, CRC 4, then the string's u32 size and "zstd").
_ZSTD_FIELD = b"\x04\x00\x00\x00zstd"
_ZSTD_AT = 37
#: A Data End record (opcode 0x0F, length 4): where a finished file's summary section begins.
#: Searched for by its first two bytes (a needle ending in zeros makes ``bytes.find`` slow over
#: zeros), then checked whole.
_DATA_END = b"\x0f\x04\x00\x00\x00\x00\x00\x00\x00"
_WINDOW = 4 * 1024 * 1024  # bytes searched at a time when resynchronising
_ZEROS = bytes(_WINDOW + 64)
_KNOWN = {int(op) for op in Opcode}
#: What reading damaged bytes raises (a size that overflows, a zstd frame that does not decode)
_DAMAGE = (ValueError, OverflowError, MemoryError, zstandard.ZstdError)


@dataclass(frozen=True)
class SchemaRecord:
    id: int
    name: str
    encoding: str
    data: bytes


@dataclass(frozen=True)
class ChannelRecord:
    id: int
    schema_id: int
    topic: str
    message_encoding: str
    metadata: dict[str, str]


@dataclass
class Damage:
    """Bytes that could not be read (a chunk that failed its CRC, a record that did not parse),
    and what is known of what they held."""

    offset: int
    length: int
    what: str  # the error, one line
    #: log times around the loss: the chunk index's span (summary), else the last message
    #: before the damage and the first after it (linear scan; None at the file's ends)
    start_ns: int | None = None
    end_ns: int | None = None
    #: channel id -> log times of its messages in the lost chunk (from the chunk's message
    #: indexes); None when they could not be read
    lost: dict[int, list[int]] | None = field(default=None, repr=False)
    #: the bytes held a chunk (False: an index or a record outside the chunks, whose loss
    #: costs nothing that is read)
    chunk: bool = True
    #: linear scan: channel id -> the log times of its last two messages before the damage,
    #: and of its first message after it
    before: dict[int, tuple[int, int | None]] = field(default_factory=dict, repr=False)
    after: dict[int, int] = field(default_factory=dict, repr=False)


@dataclass
class FileScan:
    """What a scan found: channels, the messages of the wanted topics, counts of all."""

    path: str
    size_bytes: int
    complete: bool = False  # the writer finished the file (its Data End or footer was found)
    library: str = ""
    profile: str = ""
    schemas: dict[int, SchemaRecord] = field(default_factory=dict)
    channels: dict[int, ChannelRecord] = field(default_factory=dict)
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    counts: dict[int, int] = field(default_factory=dict)  # channel id -> messages
    messages: dict[str, list[tuple[int, bytes]]] = field(default_factory=dict)  # topic ->
    first_log_time_ns: int | None = None
    last_log_time_ns: int | None = None
    stopped_by: str = ""  # why a linear scan ended before the file's end (a crash)
    damage: list[Damage] = field(default_factory=list)
    #: channel ids with messages but no Channel record (its chunk was damaged), named from
    #: prefex's channel layout
    undefined: set[int] = field(default_factory=set)
    #: original topic -> the log times of its messages taken from their copies (the
    #: original's chunk was lost; docs/session-format.md section 7)
    recovered: dict[str, list[int]] = field(default_factory=dict)
    #: the copied topics and their copies (_SEQUENCED): the sequence number of each message
    #: kept, in the order of ``messages`` (a copy carries its original's)
    sequences: dict[str, list[int]] = field(default_factory=dict, repr=False)

    def topic_counts(self) -> dict[str, int]:
        """Messages per topic, every channel listed (0 when none survived)."""
        return {
            channel.topic: self.counts.get(channel_id, 0)
            for channel_id, channel in sorted(self.channels.items())
        }


def scan_file(path: str | Path, topics: frozenset[str] | None = None) -> FileScan:
    """Read ``path``; keep the payloads of ``topics`` (all when None) in file order.

    A topic prefex writes copies of (the metadata, the learning records, the answer-bearing
    events: channels.COPY_OF) gets, in log-time order, the copy of each of its messages whose
    original was lost with its chunk (``recovered`` has their times); the copies themselves are
    kept under their own topic when it is wanted (by name, or all topics).
    Raises SessionFileError for a missing, unreadable, empty or non-MCAP file.
    """
    name = str(path)
    read = topics
    if topics is not None:  # the copies of the wanted originals are read too (they are small)
        read = topics | {COPY_TOPIC[t] for t in topics if t in COPY_TOPIC}
    with _open(name) as handle:
        size = handle.seek(0, io.SEEK_END)
        scan = FileScan(path=name, size_bytes=size)
        try:
            if not _scan_summary(handle, scan, read):
                scan = FileScan(path=name, size_bytes=size)
                _scan_linear(handle, scan, read)
        except OSError as exc:
            raise SessionFileError(name, f"cannot be read: {exc.strerror}") from None
    _take_copies(scan, topics)
    return scan


def _take_copies(scan: FileScan, topics: frozenset[str] | None) -> None:
    """Add to each copied topic the copies whose original is not there (its chunk was lost).
    A copy is identical to its original (the same log time and payload): an original that was
    read makes its copy redundant, whatever the order the chunks were read in."""
    for copy, original in COPY_OF.items():
        asked = topics is None or copy in topics
        copies = scan.messages.get(copy, []) if asked else scan.messages.pop(copy, [])
        if not copies or (topics is not None and original not in topics):
            continue
        kept = scan.messages.get(original, [])
        present = set(kept)
        numbers = scan.sequences.get(copy, [])
        missing = [
            (sequence, message)
            for sequence, message in zip(numbers, copies, strict=True)
            if message not in present
        ]
        if missing:
            # in the original channel's order: a copy has its original's sequence number
            # (several events can share a log time)
            merged = [*zip(scan.sequences.get(original, []), kept, strict=True), *missing]
            merged.sort(key=lambda numbered: numbered[0])
            scan.messages[original] = [message for _, message in merged]
            scan.sequences[original] = [sequence for sequence, _ in merged]
            scan.recovered[original] = [log_time for _, (log_time, _) in missing]


# -- identifying a file in a few small reads --------------------------------------------------


def summary_metadata(path: str | Path, name: str) -> dict[str, str] | None:
    """The MCAP Metadata record ``name`` from a finished file's summary, without decompressing
    a chunk; None when the file has no usable summary (crashed, damaged, not MCAP).

    The footer's summary offsets point at the metadata index, which points at the record: a
    few small reads, so a folder of session files is identified in milliseconds."""
    try:
        with open(path, "rb") as handle:
            return _indexed_metadata(handle, name)
    except Exception:  # no footer, no summary offsets, or damage: the caller reads the file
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
    if start[: len(MAGIC)] != MAGIC and not _one_bit_from_magic(start[: len(MAGIC)]):
        return None
    position = len(MAGIC)
    try:
        while position + _RECORD.size <= len(start):
            opcode, length = _RECORD.unpack_from(start, position)
            body = position + _RECORD.size
            position = body + length
            if position > len(start):
                return None
            if opcode == Opcode.METADATA:
                record = _parse(Metadata, start[body:position])
                if record.name == name:
                    return dict(record.metadata)
            elif opcode not in (Opcode.HEADER, Opcode.SCHEMA, Opcode.CHANNEL):
                return None  # the data proper began without it
    except ValueError:
        return None
    return None


def _indexed_metadata(handle: BinaryIO, name: str) -> dict[str, str] | None:
    """Metadata record ``name`` through the footer, the summary offsets and the metadata index
    (MCAP specification: Footer, Summary Offset, Metadata Index, Metadata records)."""
    footer, footer_start = _footer(handle)
    if not footer.summary_offset_start:
        raise ValueError("no summary offsets")
    offsets = _records_between(handle, footer.summary_offset_start, footer_start)
    groups = [
        (r.group_start, r.group_length)
        for r in offsets
        if isinstance(r, SummaryOffset) and r.group_opcode == Opcode.METADATA_INDEX
    ]
    if not groups:
        return None  # the file has no metadata at all
    start, length = groups[0]
    for index in _records_between(handle, start, start + length):
        if isinstance(index, MetadataIndex) and index.name == name:
            record = _record_at(handle, index.offset, Metadata)
            return dict(record.metadata)
    return None


# -- the summary path -----------------------------------------------------------------------


def _footer(handle: BinaryIO) -> tuple[Footer, int]:
    """A finished file's footer and where it starts; ValueError when there is none."""
    size = handle.seek(0, io.SEEK_END)
    if size < 2 * len(MAGIC) + _FOOTER_SIZE:
        raise ValueError("too short for a footer")
    start = size - _FOOTER_SIZE - len(MAGIC)
    handle.seek(start)
    tail = handle.read(_FOOTER_SIZE + len(MAGIC))
    opcode, length = _RECORD.unpack_from(tail)
    if tail[_FOOTER_SIZE:] != MAGIC or opcode != Opcode.FOOTER or length != 20:
        raise ValueError("no footer")
    return _parse(Footer, tail[_RECORD.size : _FOOTER_SIZE]), start


def _summary(handle: BinaryIO) -> Any:
    """The mcap library's Summary of a finished file whose summary passes its CRC; None when
    the file has no summary. ValueError (or an mcap error) on any damage."""
    from mcap.reader import SeekingReader

    footer, footer_start = _footer(handle)
    if not 0 < footer.summary_start <= footer_start:
        return None
    if footer.summary_crc:
        handle.seek(footer.summary_start)
        section = handle.read(footer_start - footer.summary_start)
        handle.seek(footer_start)
        computed = zlib.crc32(handle.read(_FOOTER_SIZE - 4), zlib.crc32(section))
        if computed != footer.summary_crc:
            raise ValueError("summary CRC mismatch")
    handle.seek(0)
    return SeekingReader(handle).get_summary()


def _scan_summary(handle: BinaryIO, scan: FileScan, topics: frozenset[str] | None) -> bool:
    """The indexed path; False when the file has no usable summary (then scan linearly)."""
    try:
        summary = _summary(handle)
    except Exception:  # no footer, a damaged summary: the linear scan reads it
        return False
    if summary is None or summary.statistics is None or not summary.chunk_indexes:
        return False
    try:
        header = _record_at(handle, len(MAGIC), Header)
        scan.profile, scan.library = header.profile, header.library
    except ValueError:
        pass  # a damaged header costs its library string only
    scan.schemas.update({i: _schema(s) for i, s in summary.schemas.items()})
    scan.channels.update({i: _channel(c) for i, c in summary.channels.items()})
    for index in summary.metadata_indexes:
        try:
            record = _record_at(handle, index.offset, Metadata)
        except ValueError as exc:
            scan.damage.append(
                Damage(index.offset, index.length, f"metadata record: {exc}", chunk=False)
            )
            continue
        scan.metadata[record.name] = dict(record.metadata)
    decoded = {i: c.topic for i, c in scan.channels.items() if topics is None or c.topic in topics}
    kept: dict[str, list[tuple[int, bytes]]] = {}
    decompressor = zstandard.ZstdDecompressor()
    counts = dict(summary.statistics.channel_message_counts)
    for index in summary.chunk_indexes:
        try:
            handle.seek(index.chunk_start_offset)
            records = _chunk_data(handle.read(index.chunk_length), decompressor)
            if index.message_index_offsets and not index.message_index_offsets.keys() & decoded:
                continue  # checked, but none of the wanted topics in it: not decoded
            content = _chunk_records(records, decoded.keys())
        except _DAMAGE as exc:
            lost = _message_indexes(handle, index.message_index_offsets)
            for channel_id, times in (lost or {}).items():
                counts[channel_id] = counts.get(channel_id, 0) - len(times)
            scan.damage.append(
                Damage(
                    index.chunk_start_offset,
                    index.chunk_length,
                    f"chunk: {exc}",
                    index.message_start_time,
                    index.message_end_time,
                    lost,
                )
            )
            continue
        for channel_id, log_time, payload, sequence, _ in content.messages:
            topic = decoded[channel_id]
            kept.setdefault(topic, []).append((log_time, payload))
            if topic in _SEQUENCED:
                scan.sequences.setdefault(topic, []).append(sequence)
    for channel_id, topic in decoded.items():  # what was read, damage not
        counts[channel_id] = len(kept.get(topic, ()))
    scan.messages = kept
    scan.counts = counts
    if any(counts.values()):
        scan.first_log_time_ns = summary.statistics.message_start_time
        scan.last_log_time_ns = summary.statistics.message_end_time
    scan.complete = True
    return True


def _message_indexes(handle: BinaryIO, offsets: dict[int, int]) -> dict[int, list[int]] | None:
    """The log times of each channel's messages in a chunk, from its Message Index records
    (they follow the chunk and carry no CRC: they say what was lost, nothing is read from
    them); None when they do not parse."""
    lost: dict[int, list[int]] = {}
    try:
        for channel_id, offset in offsets.items():
            index = _record_at(handle, offset, MessageIndex)
            if index.channel_id != channel_id:
                return None
            lost[channel_id] = [time for time, _ in index.records]
    except ValueError:
        return None
    return lost


# -- the linear path ------------------------------------------------------------------------


def _scan_linear(handle: BinaryIO, scan: FileScan, topics: frozenset[str] | None) -> None:
    """Every record in file order; damage skipped to the next chunk, the end a crash left."""
    decompressor = zstandard.ZstdDecompressor()
    found_end = False
    for item in _linear_records(handle, scan.size_bytes, decompressor, scan):
        if isinstance(item, _ChunkContent):
            _merge(item, scan, topics)
        elif isinstance(item, Header):
            scan.library, scan.profile = item.library, item.profile
        elif isinstance(item, Schema):
            scan.schemas.setdefault(item.id, _schema(item))
        elif isinstance(item, Channel):
            scan.channels.setdefault(item.id, _channel(item))
        elif isinstance(item, Metadata):
            scan.metadata.setdefault(item.name, dict(item.metadata))
        elif item is _END:
            found_end = True
    _name_undefined(scan, topics)
    scan.complete = found_end and not scan.stopped_by and _ends_with_magic(handle, scan.size_bytes)


_END = object()  # the Data End or the Footer: the writer finished the file


def _linear_records(
    handle: BinaryIO, size: int, decompressor: zstandard.ZstdDecompressor, scan: FileScan
) -> Iterator[Any]:
    """The records of the file in order (a chunk as its _ChunkContent, every message kept),
    recording damage in ``scan.damage`` and the end a crash left in ``scan.stopped_by``."""
    position = len(MAGIC)
    last_time: int | None = None
    open_damage: Damage | None = None
    recent: dict[int, tuple[int, int | None]] = {}  # channel -> (last time, the one before)
    pending: list[Damage] = []  # damage some channel has not been seen after yet
    after_end = False  # in the summary section: damage there costs nothing that is read
    while position < size:
        handle.seek(position)
        head = handle.read(_RECORD.size)
        error = ""
        if len(head) < _RECORD.size:
            scan.stopped_by = f"the file ends inside a record header at byte {position}"
            break
        opcode, length = _RECORD.unpack(head)
        end = position + _RECORD.size + length
        item: Any = None
        body = b""
        if length > MAX_RECORD_BYTES:
            error = f"no record at byte {position} (opcode 0x{opcode:02x}, length {length})"
        elif end > size:
            error = f"the file ends inside a record at byte {position}"
        else:
            body = handle.read(length)
            if _frames_a_chunk(body):
                opcode = Opcode.CHUNK  # whatever its opcode byte says: its CRC will tell
            elif opcode == Opcode.FOOTER and (length != 20 or end != size - len(MAGIC)):
                opcode = -1  # a footer anywhere but at the end is damage
            try:
                if opcode not in _KNOWN:
                    raise ValueError(f"no record (opcode 0x{opcode & 0xFF:02x})")
                item = _linear_item(opcode, body, decompressor)
            except _DAMAGE as exc:
                error = f"record at byte {position}: {exc}"
        if error and after_end:
            break  # the summary's copies of the channels were read as far as they go
        if error:
            following = _next_chunk(handle, position + 1, size)
            if following is None:  # nothing readable after it: the end a crash left
                scan.stopped_by = error
                break
            chunk = _holds_chunk(handle, position, following) or (
                opcode == Opcode.CHUNK and not _frames_a_message_index(body)
            )
            if open_damage is None:
                open_damage = Damage(position, following - position, error, last_time)
                open_damage.before = dict(recent)
                open_damage.chunk = chunk
                scan.damage.append(open_damage)
            else:  # no message read since the last damage: one stretch
                open_damage.length = following - open_damage.offset
                open_damage.chunk = open_damage.chunk or chunk
            position = following
            continue
        position = end
        if isinstance(item, _ChunkContent) and item.messages:
            times = [m[1] for m in item.messages]
            if open_damage is not None:
                open_damage.end_ns = min(times)
                pending.append(open_damage)
                open_damage = None
            for damage in pending:  # each channel's first message after the damage
                for channel_id, log_time, *_ in item.messages:
                    damage.after.setdefault(channel_id, log_time)
            pending = [d for d in pending if d.before.keys() - d.after.keys()]
            for channel_id, log_time, *_ in item.messages:
                previous = recent.get(channel_id)
                recent[channel_id] = (log_time, previous[0] if previous else None)
            last_time = max(times) if last_time is None else max(last_time, max(times))
        if item is _END:
            yield item
            if opcode == Opcode.FOOTER:
                return
            after_end = True
            continue
        if item is not None:
            yield item


def _frames_a_chunk(body: bytes) -> bool:
    """The body is laid out as a zstd chunk's: its compression field, then a records length
    that fills the rest (prefex writes zstd chunks only)."""
    if len(body) < 44 or body[28:36] != _ZSTD_FIELD:
        return False
    (records_length,) = struct.unpack_from("<Q", body, 36)
    return 44 + records_length == len(body)


def _frames_a_message_index(body: bytes) -> bool:
    """The body is laid out as a Message Index's (a channel id, then entries that fill it): a
    chunk opcode there is a flipped bit in an index, which costs nothing."""
    if len(body) < 6:
        return False
    (entries,) = struct.unpack_from("<I", body, 2)
    return 6 + entries == len(body) and entries % 16 == 0


def _ends_with_magic(handle: BinaryIO, size: int) -> bool:
    """Whether the writer finished the file: its Data End or footer was read (the caller) and
    it ends with the magic, one flipped bit allowed (a file cut short ends otherwise)."""
    if size < 2 * len(MAGIC):
        return False
    handle.seek(size - len(MAGIC))
    tail = handle.read(len(MAGIC))
    return tail == MAGIC or _one_bit_from_magic(tail)


def _one_bit_from_magic(data: bytes) -> bool:
    """The MCAP magic with one bit flipped (damage, not another kind of file)."""
    if len(data) != len(MAGIC):
        return False
    return bin(int.from_bytes(data, "big") ^ int.from_bytes(MAGIC, "big")).count("1") == 1


def _linear_item(opcode: int, body: bytes, decompressor: zstandard.ZstdDecompressor) -> Any:
    """One record's parsed body; None for the kinds prefex does not read (indexes,
    statistics, attachments); ValueError when it is damaged."""
    if opcode == Opcode.CHUNK:
        return _chunk_records(_chunk_data(_RECORD.pack(opcode, len(body)) + body, decompressor))
    kinds: dict[int, Any] = {
        Opcode.HEADER: Header,
        Opcode.SCHEMA: Schema,
        Opcode.CHANNEL: Channel,
        Opcode.METADATA: Metadata,
    }
    if opcode in kinds:
        return _parse(kinds[opcode], body)
    if opcode in (Opcode.DATA_END, Opcode.FOOTER):
        return _END
    return None


def _next_chunk(handle: BinaryIO, start: int, size: int) -> int | None:
    """The offset of the next record after ``start`` that frames a zstd chunk (opcode, length
    and records length agree: prefex writes zstd chunks only), or of the Data End record; None
    when there is none. A candidate is then read like any record: one whose CRC fails is
    damage too, and the search goes on after it. Streams through the file a window at a
    time, so megabytes of zeros cost a read, not memory."""
    position = start
    overlap = _ZSTD_AT + len(_ZSTD_FIELD) + 12
    while position < size:
        handle.seek(position)
        window = handle.read(_WINDOW + overlap)
        if not window:
            return None
        if window == _ZEROS[: len(window)]:  # what a crash or a bad disk leaves: no search
            position = _next_data(handle, position + _WINDOW)
            continue
        found = _candidate(window, position, size)
        if found is not None:
            return found
        position += _WINDOW
    return None


def _holds_chunk(handle: BinaryIO, start: int, end: int) -> bool:
    """Whether damaged bytes held (part of) a zstd chunk: its compression field is in them.
    A record outside the chunks whose length was damaged (a message index) holds none."""
    position = start
    while position < end:
        handle.seek(position)
        if _ZSTD_FIELD in handle.read(min(end - position, _WINDOW + len(_ZSTD_FIELD))):
            return True
        position += _WINDOW
    return False


def _next_data(handle: BinaryIO, position: int) -> int:
    """The next offset at or after ``position`` that is not in a hole of a sparse file (a file
    extended by truncate reads as zeros without any being stored: they are skipped, not
    read); ``position`` itself where the system cannot tell, and the end when only holes
    follow."""
    try:
        return os.lseek(handle.fileno(), position, os.SEEK_DATA)
    except OSError as exc:  # ENXIO: only a hole up to the end
        return handle.seek(0, io.SEEK_END) if exc.errno == errno.ENXIO else position
    except (AttributeError, ValueError, io.UnsupportedOperation):  # not a file (BytesIO)
        return position


def _candidate(window: bytes, base: int, size: int) -> int | None:
    best: int | None = None
    at = window.find(_DATA_END[:2])
    while at >= 0 and best is None:
        follows = at + len(_DATA_END) + 4  # its data section CRC, then a summary record
        framed = window[at : at + len(_DATA_END)] == _DATA_END
        if framed and follows < len(window) and window[follows] in _KNOWN:
            best = base + at
        at = window.find(_DATA_END[:2], at + 1)
    at = window.find(_ZSTD_FIELD, _ZSTD_AT)
    while at >= 0:
        record = at - _ZSTD_AT
        if best is not None and base + record > best:
            break
        if record + _ZSTD_AT + len(_ZSTD_FIELD) + 8 <= len(window):
            opcode, length = _RECORD.unpack_from(window, record)
            (records_length,) = struct.unpack_from("<Q", window, at + len(_ZSTD_FIELD))
            end = base + record + _RECORD.size + length
            if opcode == Opcode.CHUNK and length == 44 + records_length and end <= size:
                return base + record
        at = window.find(_ZSTD_FIELD, at + 1)
    return best


# -- records and chunks ---------------------------------------------------------------------


def _parse(kind: Any, body: bytes) -> Any:
    """A record body parsed by the mcap library's record class; ValueError when the body is not
    exactly one such record (a damaged length inside it, a string that is not UTF-8)."""
    stream = ReadDataStream(io.BytesIO(body))
    try:
        record = kind.read(stream)
    except Exception as exc:  # EndOfFile, struct.error, UnicodeDecodeError: damage
        raise ValueError(f"does not parse ({type(exc).__name__})") from None
    if stream.count != len(body):
        raise ValueError("its fields do not fill its length")
    return record


def _record_at(handle: BinaryIO, offset: int, kind: Any) -> Any:
    """The record of ``kind`` at ``offset``; ValueError when another is there, or damage."""
    handle.seek(offset)
    head = handle.read(_RECORD.size)
    if len(head) < _RECORD.size:
        raise ValueError("past the end of the file")
    opcode, length = _RECORD.unpack(head)
    expected = {
        Header: Opcode.HEADER,
        Metadata: Opcode.METADATA,
        MessageIndex: Opcode.MESSAGE_INDEX,
    }[kind]
    if opcode != expected or length > MAX_RECORD_BYTES:
        raise ValueError(f"not a {kind.__name__} record")
    return _parse(kind, handle.read(length))


def _records_between(handle: BinaryIO, start: int, end: int) -> list[Any]:
    """The Summary Offset and Metadata Index records of ``[start, end)`` of a summary, parsed
    by the mcap library; ValueError when one runs past ``end``."""
    kinds = {Opcode.SUMMARY_OFFSET: SummaryOffset, Opcode.METADATA_INDEX: MetadataIndex}
    handle.seek(start)
    section = handle.read(end - start)
    found, position = [], 0
    while position < len(section):
        if position + _RECORD.size > len(section):
            raise ValueError("a record header runs past its section")
        opcode, length = _RECORD.unpack_from(section, position)
        body = position + _RECORD.size
        position = body + length
        if position > len(section):
            raise ValueError("a record runs past its section")
        if opcode in kinds:
            found.append(_parse(kinds[opcode], section[body:position]))
    return found


def _chunk_data(record: bytes, decompressor: zstandard.ZstdDecompressor) -> bytes:
    """A Chunk record's records, decompressed and checked; ValueError on any damage."""
    opcode, length = _RECORD.unpack_from(record)
    if opcode != Opcode.CHUNK or _RECORD.size + length != len(record):
        raise ValueError("no chunk there")
    chunk = _parse(Chunk, record[_RECORD.size :])
    if not 0 <= chunk.uncompressed_size <= MAX_RECORD_BYTES:
        raise ValueError(f"implausible size {chunk.uncompressed_size}")
    if chunk.compression == "zstd":
        records = decompressor.decompress(chunk.data, max_output_size=chunk.uncompressed_size)
    elif chunk.compression == "":
        records = chunk.data
    else:
        raise ValueError(f"unsupported chunk compression {chunk.compression!r}")
    if len(records) != chunk.uncompressed_size:
        raise ValueError("its size does not match its header")
    if chunk.uncompressed_crc and zlib.crc32(records) != chunk.uncompressed_crc:
        raise ValueError("CRC mismatch")
    return bytes(records)


@dataclass
class _ChunkContent:
    schemas: list[Schema] = field(default_factory=list)
    channels: list[Channel] = field(default_factory=list)
    #: (channel, log time, payload, sequence, publish time)
    messages: list[tuple[int, int, bytes, int, int]] = field(default_factory=list)


def _chunk_records(records: bytes, keep: Any = None) -> _ChunkContent:
    """The schema, channel and message records inside a chunk's decompressed bytes; only the
    messages of the channel ids in ``keep`` (a set, or None for all)."""
    content = _ChunkContent()
    position, end = 0, len(records)
    unpack_record, unpack_message = _RECORD.unpack_from, _MESSAGE.unpack_from
    append = content.messages.append
    while position < end:
        if position + _RECORD.size > end:
            raise ValueError("a record header runs past the end of its chunk")
        opcode, length = unpack_record(records, position)
        body = position + 9
        position = body + length
        if position > end:
            raise ValueError("a record runs past the end of its chunk")
        if opcode == Opcode.MESSAGE:
            channel_id, sequence, log_time, publish_time = unpack_message(records, body)
            if keep is None or channel_id in keep:
                append(
                    (channel_id, log_time, records[body + 22 : position], sequence, publish_time)
                )
        elif opcode == Opcode.SCHEMA:
            content.schemas.append(_parse(Schema, records[body:position]))
        elif opcode == Opcode.CHANNEL:
            content.channels.append(_parse(Channel, records[body:position]))
    return content


def _merge(content: _ChunkContent, scan: FileScan, topics: frozenset[str] | None) -> None:
    for schema in content.schemas:
        scan.schemas.setdefault(schema.id, _schema(schema))
    for channel in content.channels:
        scan.channels.setdefault(channel.id, _channel(channel))
    counts, messages, sequences = scan.counts, scan.messages, scan.sequences
    for channel_id, log_time, payload, sequence, _ in content.messages:
        counts[channel_id] = counts.get(channel_id, 0) + 1
        known = scan.channels.get(channel_id)
        if known is None:  # its Channel record was lost: kept by id, for the reader to name
            messages.setdefault(f"#{channel_id}", []).append((log_time, payload))
            sequences.setdefault(f"#{channel_id}", []).append(sequence)
        elif topics is None or known.topic in topics:
            messages.setdefault(known.topic, []).append((log_time, payload))
            if known.topic in _SEQUENCED:
                sequences.setdefault(known.topic, []).append(sequence)
    if content.messages:
        times = [m[1] for m in content.messages]
        low, high = min(times), max(times)
        first, last = scan.first_log_time_ns, scan.last_log_time_ns
        scan.first_log_time_ns = low if first is None else min(first, low)
        scan.last_log_time_ns = high if last is None else max(last, high)


def _name_undefined(scan: FileScan, topics: frozenset[str] | None) -> None:
    """Name the channels whose Channel record was lost with its chunk (a crashed file has them
    only in its first chunk): prefex registers CHANNELS in order, and the mcap writer numbers
    schemas and channels from 1, so channel ``k`` is ``CHANNELS[k - 1]`` (format 1)."""
    scan.undefined = {c for c in scan.counts if c not in scan.channels}
    for channel_id in sorted(scan.undefined):
        channel = layout_channel(channel_id)
        if channel is not None:
            scan.channels[channel_id] = channel
    for key in [k for k in scan.messages if k.startswith("#")]:
        kept = scan.messages.pop(key)
        numbers = scan.sequences.pop(key, [])
        channel = scan.channels.get(int(key[1:]))
        if channel is not None and (topics is None or channel.topic in topics):
            topic = channel.topic
            merged = kept + scan.messages.get(topic, [])
            if topic in _SEQUENCED:  # in the channel's order (log times can be equal)
                numbered = sorted(
                    zip(numbers + scan.sequences.get(topic, []), merged, strict=True),
                    key=lambda pair: pair[0],
                )
                scan.sequences[topic] = [sequence for sequence, _ in numbered]
                merged = [message for _, message in numbered]
            else:
                merged.sort(key=lambda message: message[0])  # stable: file order at equal times
            scan.messages[topic] = merged


def layout_channel(channel_id: int) -> ChannelRecord | None:
    """Channel ``channel_id`` as prefex's writer registers it (format 1: CHANNELS in order,
    numbered from 1, each with the schema of the same number); None for another id."""
    from .channels import CHANNELS

    if not 1 <= channel_id <= len(CHANNELS):
        return None
    return ChannelRecord(channel_id, channel_id, CHANNELS[channel_id - 1].topic, "json", {})


def _schema(record: Any) -> SchemaRecord:
    return SchemaRecord(record.id, record.name, record.encoding, bytes(record.data))


def _channel(record: Any) -> ChannelRecord:
    return ChannelRecord(
        record.id, record.schema_id, record.topic, record.message_encoding, dict(record.metadata)
    )


def linear_records(path: str | Path) -> Iterator[Any]:
    """Salvage's view: the mcap Header, Schema, Channel and Metadata records and each chunk's
    messages (as ``(channel, log time, payload, sequence, publish time)`` tuples in a
    ``_ChunkContent``) in file order, damaged records skipped; the last item is the FileScan
    that tells what was damaged and where the file ended."""
    name = str(path)
    decompressor = zstandard.ZstdDecompressor()
    with _open(name) as handle:
        size = handle.seek(0, io.SEEK_END)
        scan = FileScan(path=name, size_bytes=size)
        found_end = False
        for item in _linear_records(handle, size, decompressor, scan):
            if item is _END:
                found_end = True
            else:
                yield item
        scan.complete = found_end and not scan.stopped_by and _ends_with_magic(handle, size)
        yield scan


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
    if start != MAGIC and not _one_bit_from_magic(start):
        handle.close()
        raise SessionFileError(
            path, "not an MCAP file (it does not start with the MCAP magic bytes)"
        )
    return handle
