"""Reading one session file back into typed records.

``read_session`` returns :class:`~prefex_cli.records.session.SessionData`: the metadata, the
events in log-time order, the learning records (the latest per comparison, by comparison
number), all telemetry and motion capture as single blocks in time order, and ``truncated``
when the writer did not finish the file (a crash; every completed chunk is still read). A
metadata message, learning record or answer-bearing event whose chunk was damaged is taken
from its copy (scan.py; docs/session-format.md section 7).
``read_records`` returns the same without the telemetry
(:class:`~prefex_cli.records.session.SessionRecords`): no telemetry chunk is read and numpy is
not imported (``prefex inspect``, a chain's segments). A resumed session's segments are
chained by log/chain.py and joined by log/join.py.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import fields
from pathlib import Path
from typing import TYPE_CHECKING, Any

import orjson

from ..errors import RecordError, SessionFileError
from ..records.events import Event, ValidationResult, event_from_message
from ..records.session import (
    SESSION_FORMAT_VERSION,
    LearningRecord,
    SessionData,
    SessionMetadata,
    SessionRecords,
)
from .channels import (
    EVENTS_TOPIC,
    LEARNING_TOPIC,
    METADATA_RECORD,
    METADATA_TOPIC,
    MOCAP_BLOCK_TOPIC,
    SALVAGE_RECORD,
    TELEMETRY_BLOCK_TOPIC,
)
from .damage import damage_line
from .scan import FileScan, scan_file

if TYPE_CHECKING:
    from .blocks import MocapColumns, TelemetryColumns

ANALYSIS_TOPICS = frozenset(
    {METADATA_TOPIC, EVENTS_TOPIC, LEARNING_TOPIC, TELEMETRY_BLOCK_TOPIC, MOCAP_BLOCK_TOPIC}
)
SUMMARY_TOPICS = frozenset({METADATA_TOPIC, EVENTS_TOPIC, LEARNING_TOPIC})


def read_session(path: str | Path, *, telemetry: bool = True) -> SessionData:
    """Everything in one session or validation file.

    ``telemetry=False`` skips the telemetry and mocap blocks (empty blocks are returned), for a
    quick look (``read_records`` is that read without the blocks, and without numpy). Raises
    SessionFileError (one line, naming the file) for a missing, empty, non-MCAP or
    newer-format file, an MCAP file that is not a prefex session, or a record that is corrupt
    (not JSON, or not of the shape its type says).
    """
    scan = scan_file(path, ANALYSIS_TOPICS if telemetry else SUMMARY_TOPICS)
    return session_from_scan(scan)


def read_records(path: str | Path) -> SessionRecords:
    """The metadata, events and learning records of one file, without its telemetry (a finished
    file: its summary and the chunks holding those records). Raises as ``read_session``."""
    return records_from_scan(scan_file(path, SUMMARY_TOPICS))


def read_metadata(path: str | Path) -> SessionMetadata:
    """Only the metadata of a file (a summary lookup on a finished file)."""
    return session_metadata(scan_file(path, frozenset({METADATA_TOPIC})))


def records_from_scan(scan: FileScan) -> SessionRecords:
    """Decode the metadata, events and learning records a scan kept."""
    metadata = session_metadata(scan)
    salvage = scan.metadata.get(SALVAGE_RECORD, {})
    end_lost = not scan.complete or salvage.get("end_lost") == "true"
    learning = latest_per_comparison(_learning(scan))
    events = _events(scan)
    results = (e.data.index for e in events if isinstance(e.data, ValidationResult))
    damage = (
        damage_line(scan, (r.comparison for r in learning), results)
        or salvage.get("damage")
        or None
    )
    return SessionRecords(
        path=scan.path,
        metadata=metadata,
        events=events,
        learning=learning,
        damage=damage,
        truncated=end_lost,
        segments=(scan.path,),
        salvaged_from=salvage.get("source"),
        lost_ends=(scan.path,) if end_lost else (),
        last_log_time_ns=scan.last_log_time_ns,
    )


def session_from_scan(scan: FileScan) -> SessionData:
    """Decode the messages a scan kept into SessionData (empty blocks for topics it left out)."""
    # Telemetry decoding builds numpy arrays: imported here, so a read of the records alone
    # (read_records, prefex inspect) loads no numpy.
    from .blocks import MocapColumns, TelemetryColumns

    records = records_from_scan(scan)
    telemetry_columns, mocap_columns = TelemetryColumns(), MocapColumns()
    _decode_blocks(scan, TELEMETRY_BLOCK_TOPIC, telemetry_columns)
    _decode_blocks(scan, MOCAP_BLOCK_TOPIC, mocap_columns)
    telemetry, telemetry_ns = telemetry_columns.finish()
    mocap, mocap_ns = mocap_columns.finish()
    return SessionData(
        **{f.name: getattr(records, f.name) for f in fields(records)},
        telemetry=telemetry,
        mocap=mocap,
        telemetry_log_time_ns=telemetry_ns,
        mocap_log_time_ns=mocap_ns,
    )


def session_metadata(scan: FileScan) -> SessionMetadata:
    """The metadata message, after checking that this prefex can read the file's format: by the
    message's format_version (its chunk passed its CRC), else by the MCAP Metadata record's
    (which has no CRC: one flipped bit there must not refuse a readable file)."""
    record = scan.metadata.get(METADATA_RECORD)
    messages = scan.messages.get(METADATA_TOPIC, [])
    if record is not None and not messages:
        _check_version(scan.path, record.get("format_version"))
    if not messages:
        if not scan.complete and not scan.channels:
            raise SessionFileError(
                scan.path,
                f"the file ends ({scan.size_bytes} bytes) before its session metadata: nothing "
                "can be recovered",
            )
        raise SessionFileError(
            scan.path,
            f"an MCAP file without prefex session metadata (no {METADATA_TOPIC} message): not a "
            "prefex session file",
        )
    document = _json(scan.path, METADATA_TOPIC, messages[0][1])
    if isinstance(document, dict):
        _check_version(scan.path, document.get("format_version"))
    return _typed(scan.path, lambda: SessionMetadata.from_json(document))


def _typed(path: str, build: Any) -> Any:
    try:
        return build()
    except RecordError as exc:
        raise SessionFileError(path, f"corrupt record: {exc}") from None


def _check_version(path: str, version: object) -> None:
    try:
        number = int(str(version))
    except ValueError:
        raise SessionFileError(
            path, f"the session metadata has no valid format_version (got {version!r})"
        ) from None
    if number > SESSION_FORMAT_VERSION:
        raise SessionFileError(
            path,
            f"written by a newer prefex (format {number}); this prefex reads format "
            f"{SESSION_FORMAT_VERSION}",
        )
    if number < 1:
        raise SessionFileError(path, f"unknown session format {number}")


def _json(path: str, topic: str, payload: bytes) -> Any:
    try:
        return orjson.loads(payload)
    except orjson.JSONDecodeError:
        raise SessionFileError(
            path, f"corrupt record: a {topic} message is not valid JSON"
        ) from None


def _events(scan: FileScan) -> tuple[Event, ...]:
    events = []
    for number, (log_time, payload) in enumerate(scan.messages.get(EVENTS_TOPIC, [])):
        message = _json(scan.path, EVENTS_TOPIC, payload)
        where = f"event {number + 1}"
        events.append(_typed(scan.path, lambda: event_from_message(log_time, message, where)))  # noqa: B023
    events.sort(key=lambda event: event.time_ns)  # stable: equal times keep file order
    return tuple(events)


def _learning(scan: FileScan) -> list[LearningRecord]:
    records = []
    for number, (_, payload) in enumerate(scan.messages.get(LEARNING_TOPIC, [])):
        document = _json(scan.path, LEARNING_TOPIC, payload)
        where = f"learning record {number + 1}"
        records.append(_typed(scan.path, lambda: LearningRecord.from_json(document, where)))  # noqa: B023
    return records


def latest_per_comparison(records: Iterable[LearningRecord]) -> tuple[LearningRecord, ...]:
    """The last learning record of each comparison (an answer changed before the next
    comparison supersedes the first), sorted by comparison number."""
    latest: dict[int, LearningRecord] = {}
    for record in records:
        latest[record.comparison] = record
    return tuple(latest[k] for k in sorted(latest))


def _decode_blocks(scan: FileScan, topic: str, columns: TelemetryColumns | MocapColumns) -> None:
    loads = orjson.loads
    try:
        for _, payload in scan.messages.get(topic, []):
            columns.add(loads(payload))
    except (orjson.JSONDecodeError, KeyError, TypeError, ValueError) as exc:
        raise SessionFileError(scan.path, f"corrupt record: a {topic} message ({exc})") from None
