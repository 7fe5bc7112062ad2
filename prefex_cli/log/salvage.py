"""Salvage: rewrite what a crashed session file holds into a valid, finished MCAP file.

The records are read in file order with ``mcap``'s StreamReader (CRCs checked) until the first
one that fails (the end a crash left), then written unchanged with a new Writer, with the same
header, channels, metadata and message times, plus a Metadata record ``prefex.salvage`` saying
where the file came from and whether its end was lost (the reader then reports it truncated).
"""

from __future__ import annotations

import io
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import orjson
from mcap.records import Channel, Footer, Header, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer

from .. import __version__
from ..errors import SessionFileError
from .channels import LEARNING_TOPIC, SALVAGE_RECORD
from .reader import SUMMARY_TOPICS, session_metadata
from .scan import scan_file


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
        return (
            f"Recovered {total} messages ({self.duration_s:.1f} s, {self.comparisons} "
            f"answered comparison{'' if self.comparisons == 1 else 's'}) from {self.source} "
            f"into {self.out_path}; {state}"
        )


@dataclass
class _Recovered:
    header: Header | None = None
    records: list[Any] = field(default_factory=list)
    complete: bool = False
    stopped_by: str = ""
    earlier_loss: bool = False  # the source is itself a salvage whose end was lost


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
    session_metadata(scan_file(source, SUMMARY_TOPICS))  # a prefex session this prefex reads
    recovered = _recover(Path(source).read_bytes())
    return _rewrite(source, target, recovered)


def _recover(data: bytes) -> _Recovered:
    recovered = _Recovered()
    try:
        for record in StreamReader(
            io.BytesIO(data), validate_crcs=True, record_size_limit=len(data)
        ).records:
            if isinstance(record, Header):
                recovered.header = record
            elif isinstance(record, Metadata) and record.name == SALVAGE_RECORD:
                recovered.earlier_loss = record.metadata.get("end_lost") == "true"
            elif isinstance(record, Schema | Channel | Message | Metadata):
                recovered.records.append(record)
            elif isinstance(record, Footer):
                recovered.complete = True
    except Exception as exc:  # the end a crash left: keep everything read before it
        recovered.stopped_by = f"{type(exc).__name__}: {exc}"[:200]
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
        schema_ids: dict[int, int] = {}
        channels: dict[int, tuple[int, str]] = {}  # old id -> (new id, topic)
        for record in recovered.records:
            if isinstance(record, Schema) and record.id not in schema_ids:
                schema_ids[record.id] = writer.register_schema(
                    record.name, record.encoding, record.data
                )
            elif isinstance(record, Channel) and record.id not in channels:
                new_id = writer.register_channel(
                    record.topic,
                    record.message_encoding,
                    schema_ids.get(record.schema_id, 0),
                    dict(record.metadata),
                )
                channels[record.id] = (new_id, record.topic)
            elif isinstance(record, Message) and record.channel_id in channels:
                new_id, topic = channels[record.channel_id]
                writer.add_message(
                    new_id, record.log_time, record.data, record.publish_time, record.sequence
                )
                counts[topic] = counts.get(topic, 0) + 1
                times.append(record.log_time)
                if topic == LEARNING_TOPIC:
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
        )
        writer.add_metadata(
            SALVAGE_RECORD,
            {
                "source": source,
                "end_lost": "true" if report.end_lost else "false",
                "last_log_time_ns": str(report.last_log_time_ns or 0),
                "stopped_by": report.stopped_by,
                "software": f"prefex {__version__}",
            },
        )
        writer.finish()
        stream.flush()
        os.fsync(stream.fileno())
    os.replace(partial, target)
    return report


def _comparison(payload: bytes) -> int:
    try:
        value = orjson.loads(payload).get("comparison")
    except (orjson.JSONDecodeError, AttributeError):
        return -1
    return value if isinstance(value, int) else -1
