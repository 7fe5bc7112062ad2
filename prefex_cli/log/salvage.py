"""Salvage: rewrite what a crashed session file holds into a valid, finished MCAP file.

The records are read in file order by scan.py's linear scan (CRCs checked; a damaged chunk is
skipped and the scan goes on at the next chunk; it ends where a crash left the file), then
written unchanged with a new Writer, with the same header, channels, metadata and message
times, plus a Metadata record ``prefex.salvage`` saying where the file came from, whether its
end was lost (the reader then reports it truncated) and what damage cost (``damage``, the
line log/damage.py makes; empty when there was none).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import orjson
from mcap.records import Channel, Header, Message, Metadata, Schema
from mcap.writer import CompressionType, Writer

from .. import __version__
from ..errors import SessionFileError
from .channels import CHANNELS, COPY_OF, LEARNING_TOPIC, SALVAGE_RECORD
from .reader import read_records
from .scan import FileScan, layout_channel, linear_records


@dataclass(frozen=True)
class SalvageReport:
    """What a salvage recovered from ``source`` into ``out_path``."""

    source: str
    out_path: str
    messages: dict[str, int]  # topic -> messages recovered
    comparisons: int  # distinct comparisons with a learning record
    first_log_time_ns: int | None
    last_log_time_ns: int | None
    end_lost: bool  # the writer had not finished the file
    stopped_by: str  # what ended the scan early ("" when the file was complete)
    damage: str | None = None  # what damage cost (log/damage.py), None when there was none

    @property
    def duration_s(self) -> float:
        if self.first_log_time_ns is None or self.last_log_time_ns is None:
            return 0.0
        return (self.last_log_time_ns - self.first_log_time_ns) / 1e9

    def summary(self) -> str:
        """One line for the user."""
        total = sum(self.messages.values())
        state = (
            "its end was lost (the writer did not finish)"
            if self.end_lost
            else "the file was complete"
        )
        damage = f"; {self.damage}" if self.damage else ""
        return (
            f"Recovered {total} messages ({self.duration_s:.1f} s, {self.comparisons} "
            f"answered comparison{'' if self.comparisons == 1 else 's'}) from {self.source} "
            f"into {self.out_path}; {state}{damage}"
        )


@dataclass
class _Recovered:
    header: Header | None = None
    records: list[Any] = field(default_factory=list)
    complete: bool = False
    stopped_by: str = ""
    earlier_loss: bool = False  # the source is itself a salvage whose end was lost
    earlier_damage: str = ""  # the source is a salvage of a damaged file: what that cost
    damage: str | None = None
    #: the channels whose Channel record was lost with its chunk, named from prefex's layout
    channels: dict[int, Any] = field(default_factory=dict)


def salvage(path: str | Path, out_path: str | Path, *, overwrite: bool = False) -> SalvageReport:
    """Rewrite the readable records of ``path`` into a finished MCAP file at ``out_path``.

    Raises SessionFileError when ``path`` is not a prefex session file, holds nothing usable
    (not even its metadata), or ``out_path`` exists (unless ``overwrite``) or is ``path``.
    """
    source, target = str(path), str(out_path)
    if Path(target).exists() and Path(target).resolve() == Path(source).resolve():
        raise SessionFileError(
            target, "salvage would overwrite the file it reads; choose another output file"
        )
    if Path(target).exists() and not overwrite:
        raise SessionFileError(target, "already exists; choose another file or remove it first")
    damage = read_records(source).damage  # a prefex session this prefex reads; its damage
    recovered = _recover(source)
    recovered.damage = damage
    return _rewrite(source, target, recovered)


def _recover(source: str) -> _Recovered:
    recovered = _Recovered()
    for item in linear_records(source):
        if isinstance(item, FileScan):
            recovered.complete = item.complete
            recovered.stopped_by = item.stopped_by
        elif isinstance(item, Header):
            recovered.header = item
        elif isinstance(item, Metadata) and item.name == SALVAGE_RECORD:
            recovered.earlier_loss = item.metadata.get("end_lost") == "true"
            recovered.earlier_damage = item.metadata.get("damage", "")
        elif isinstance(item, Schema | Channel | Metadata):
            recovered.records.append(item)
        else:  # a chunk: its schemas and channels, then its messages
            recovered.records.extend(item.schemas)
            recovered.records.extend(item.channels)
            recovered.records.extend(
                Message(
                    channel_id=channel,
                    log_time=log_time,
                    data=payload,
                    publish_time=publish_time,
                    sequence=sequence,
                )
                for channel, log_time, payload, sequence, publish_time in item.messages
            )
    defined = {r.id for r in recovered.records if isinstance(r, Channel)}
    used = {r.channel_id for r in recovered.records if isinstance(r, Message)}
    for channel_id in used - defined:  # its Channel record was lost with its chunk
        channel = layout_channel(channel_id)
        if channel is not None:
            recovered.channels[channel_id] = channel
    return recovered


def _rewrite(source: str, target: str, recovered: _Recovered) -> SalvageReport:
    partial = f"{target}.partial"
    counts: dict[str, int] = {}
    comparisons: set[int] = set()
    times: list[int] = []
    with open(partial, "wb") as stream:
        writer = Writer(stream, compression=CompressionType.ZSTD)
        header = recovered.header or Header(profile="", library="")
        writer.start(profile=header.profile, library=header.library)
        channels = _register(writer, recovered)  # old id -> (new id, topic)
        for record in recovered.records:
            if isinstance(record, Message) and record.channel_id in channels:
                new_id, topic = channels[record.channel_id]
                writer.add_message(
                    new_id, record.log_time, record.data, record.publish_time, record.sequence
                )
                counts[topic] = counts.get(topic, 0) + 1
                times.append(record.log_time)
                if COPY_OF.get(topic, topic) == LEARNING_TOPIC:  # an original or its copy
                    comparisons.add(_comparison(record.data))
            elif isinstance(record, Metadata):
                writer.add_metadata(record.name, dict(record.metadata))
        report = SalvageReport(
            source=source,
            out_path=target,
            messages=counts,
            comparisons=len(comparisons - {-1}),
            first_log_time_ns=min(times, default=None),
            last_log_time_ns=max(times, default=None),
            end_lost=not recovered.complete or recovered.earlier_loss,
            stopped_by=recovered.stopped_by,
            damage=recovered.damage or recovered.earlier_damage or None,
        )
        writer.add_metadata(
            SALVAGE_RECORD,
            {
                "source": source,
                "end_lost": "true" if report.end_lost else "false",
                "last_log_time_ns": str(report.last_log_time_ns or 0),
                "stopped_by": report.stopped_by,
                "damage": report.damage or "",
                "software": f"prefex {__version__}",
            },
        )
        writer.finish()
        stream.flush()
        os.fsync(stream.fileno())
    os.replace(partial, target)
    return report


def _register(writer: Writer, recovered: _Recovered) -> dict[int, tuple[int, str]]:
    """Every schema and channel, in the order of their ids (the writer numbers them again from
    1, so prefex's layout is kept), before any message: those whose records were lost with
    their chunk as the scan named them from prefex's layout, with CHANNELS' schemas."""
    schemas = {r.id: r for r in recovered.records if isinstance(r, Schema)}
    found = {r.id: r for r in recovered.records if isinstance(r, Channel)}
    schema_ids = {
        old: writer.register_schema(r.name, r.encoding, r.data)
        for old, r in sorted(schemas.items())
    }
    channels: dict[int, tuple[int, str]] = {}
    for old in sorted(found.keys() | recovered.channels.keys()):
        if old in found:
            channel = found[old]
            schema_id = schema_ids.get(channel.schema_id, 0)
            new_id = writer.register_channel(
                channel.topic, channel.message_encoding, schema_id, dict(channel.metadata)
            )
            channels[old] = (new_id, channel.topic)
            continue
        topic = recovered.channels[old].topic
        spec = next(c for c in CHANNELS if c.topic == topic)
        schema_id = writer.register_schema(
            spec.schema_name, "jsonschema", orjson.dumps(spec.schema)
        )
        channels[old] = (writer.register_channel(topic, "json", schema_id), topic)
    return channels


def _comparison(payload: bytes) -> int:
    try:
        value = orjson.loads(payload).get("comparison")
    except (orjson.JSONDecodeError, AttributeError):
        return -1
    return value if isinstance(value, int) else -1
