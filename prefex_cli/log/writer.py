"""SessionWriter: writes one session (or validation) file as it happens, crash-safe.

Crash safety: the MCAP writer keeps the current chunk in memory, so everything is flushed
(chunk closed and written, stream flushed) right after the metadata, after every learning
record and every answer-bearing event (then fsync'ed, after its copy: an answer survives a
power cut), and whenever ``flush_interval_s`` of wall time (``monotonic``) has passed since the
last flush, checked on every write. A kill -9 loses at most the last interval of telemetry;
the reader and salvage recover every completed chunk.

Damage: the metadata message, every learning record and every answer-bearing event (``answer``,
``answer_changed``, ``validation_result``, ``session_end``: ANSWER_EVENTS) are written twice:
the copy alone in the chunk right after the original's, on the original's copy topic
(``/prefex/learning/copy`` and so on; docs/session-format.md section 7). Any one chunk can be
lost to a flipped bit and every answer survives, in a learning file and in a validation file;
the readers skip a damaged chunk and go on, and take a copy only when its original was lost.
The copies are on topics of their own so that a plain MCAP reader (the Foxglove app, the mcap
CLI, a lab's script) sees each record once on the original topics. Why copies rather than
"each record carries the answers so far": a copy is the whole record (the belief, the stop
decision a resume reads), needs no new field, older prefex reads such files unchanged (it
ignores topics it does not read), and the last answer is protected as well as the others. It
costs about 1 % of a session file (12 records of a few KB compressed).

Write failures: the first OSError (a full disk, a file-size limit, an I/O error) raises one
:class:`~prefex_cli.errors.SessionWriteError` naming the file; from then on the writer is
*failed*: every further write is dropped silently (so the session's way out, which turns
assistance off and tries to log why, never raises a second error) and ``close`` only closes the
file. What was flushed before the failure stays readable; salvage recovers it.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager, suppress
from dataclasses import replace
from pathlib import Path
from typing import Any, BinaryIO

import orjson
from mcap.writer import CompressionType, Writer

from .. import __version__
from ..errors import SessionFileError, SessionWriteError, UsageError
from ..failpoints import failpoint
from ..records.events import KIND_OF, EventData, event_message
from ..records.session import SESSION_FORMAT_VERSION, LearningRecord, SessionMetadata
from ..records.telemetry import MocapBlock, TelemetryBlock
from .blocks import BlockEncoder, Message, mocap_columns, telemetry_columns
from .channels import (
    ANSWER_EVENTS,
    BLOCK_SAMPLES,
    CHANNELS,
    COPY_TOPIC,
    EVENTS_TOPIC,
    LEARNING_TOPIC,
    METADATA_RECORD,
    METADATA_TOPIC,
    MOCAP_BLOCK_TOPIC,
    MOCAP_TOPIC,
    PLOT_RATE_HZ,
    TELEMETRY_BLOCK_TOPIC,
    TELEMETRY_TOPIC,
    library_string,
)
from .sink import LiveSink

_OPTIONS = orjson.OPT_SERIALIZE_NUMPY | orjson.OPT_NON_STR_KEYS


def _json_default(value: Any) -> Any:
    if isinstance(value, Path):
        return str(value)
    if isinstance(value, tuple | set | frozenset):
        return list(value)
    raise TypeError(type(value).__name__)  # orjson reports "Type is not JSON serializable: X"


def encode_json(value: Any, what: str) -> bytes:
    """``value`` as JSON (NaN and infinities become null); UsageError naming ``what``."""
    try:
        return orjson.dumps(value, default=_json_default, option=_OPTIONS)
    except (TypeError, orjson.JSONEncodeError) as exc:
        raise UsageError(f"session file: {what} cannot be written as JSON: {exc}") from None


class SessionWriter:
    """Writes metadata, events, learning records, telemetry and mocap to an MCAP stream.

    ``metadata`` is the file's SessionMetadata (docs/session-format.md section 3); ``software``
    is filled in when empty. Times: event and learning ``time_ns`` is host time (ns since the
    Unix epoch); telemetry sample log time is ``round(time_s * 1e9) + clock_offset_ns``.
    ``sink`` (log/sink.py) hears every message as it is written: a live viewer.
    """

    def __init__(
        self,
        stream: BinaryIO,
        metadata: SessionMetadata,
        *,
        flush_interval_s: float = 1.0,
        monotonic: Callable[[], float] = time.monotonic,
        plot_rate_hz: float = PLOT_RATE_HZ,
        chunk_size: int = 1024 * 1024,
        name: str = "session file",
        sink: LiveSink | None = None,
    ) -> None:
        self.metadata = _complete_metadata(metadata)
        self.name = name
        self._stream = stream
        self._owns_stream = False
        self._flush_interval_s = flush_interval_s
        self._monotonic = monotonic
        self._closed = False
        self.failure: SessionWriteError | None = None
        self.learning_records = 0  # how many learning records were written (and synced)
        self._sequence: dict[int, int] = {}
        self._last_flush_s = monotonic()
        self._sink = sink
        # a live viewer gets full blocks as they complete and samples as they come (sink.py)
        live: dict[str, Any] = (
            {"buffer_samples": BLOCK_SAMPLES, "prompt_samples": True} if sink else {}
        )
        self._telemetry = BlockEncoder(
            telemetry_columns, "heel_strike", ("assistance", "profile_id"), plot_rate_hz, **live
        )
        self._mocap = BlockEncoder(mocap_columns, "foot_contact", (), plot_rate_hz, **live)
        self._channel_ids: dict[str, int] = {}
        with self._writing():
            self._writer = Writer(stream, chunk_size=chunk_size, compression=CompressionType.ZSTD)
            self._writer.start(profile="", library=library_string(self.metadata.software))
            for spec in CHANNELS:
                schema_id = self._writer.register_schema(
                    spec.schema_name, "jsonschema", orjson.dumps(spec.schema)
                )
                self._channel_ids[spec.topic] = self._writer.register_channel(
                    spec.topic, "json", schema_id
                )
            payload = encode_json(self.metadata.to_json(), "the metadata")
            first = [(self.metadata.origin_ns or time.time_ns(), payload)]
            self._add(METADATA_TOPIC, first)
            self._writer.add_metadata(METADATA_RECORD, metadata_record(self.metadata))
        self.flush()
        self._add_copy(METADATA_TOPIC, first)

    @classmethod
    def create(
        cls, path: str | Path, metadata: SessionMetadata, *, overwrite: bool = False, **options: Any
    ) -> SessionWriter:
        """Open ``path`` for writing (refusing to replace a file unless ``overwrite``)."""
        try:
            stream = open(path, "wb" if overwrite else "xb")  # noqa: SIM115 (closed in close())
        except FileExistsError:
            raise SessionFileError(
                str(path), "already exists; choose another file or remove it first"
            ) from None
        except OSError as exc:
            raise SessionFileError(str(path), f"cannot be created: {exc.strerror}") from None
        try:
            writer = cls(stream, metadata, name=str(path), **options)
        except BaseException:
            with suppress(OSError):  # a full disk fails the close's flush too: said already
                stream.close()
            if not overwrite:  # the file is ours and holds nothing usable: a retry may reuse it
                with suppress(OSError):
                    os.unlink(path)
            raise
        writer._owns_stream = True
        return writer

    def __enter__(self) -> SessionWriter:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()

    # -- what the session writes ---------------------------------------------------------

    def event(self, data: EventData, time_ns: int, device_time_s: float | None = None) -> None:
        """One event (docs/session-format.md lists the kinds and their data). An answer-bearing
        event (ANSWER_EVENTS) is flushed, copied alone into the next chunk, and fsync'ed."""
        payload = encode_json(event_message(data, device_time_s), f"the {type(data).__name__}")
        message = [(int(time_ns), payload)]
        self._add_checked(EVENTS_TOPIC, message)
        if KIND_OF.get(type(data)) in ANSWER_EVENTS:
            self.flush()
            self._add_copy(EVENTS_TOPIC, message, sync=True)
        else:
            self._maybe_flush()

    def learning(self, record: LearningRecord, time_ns: int) -> None:
        """The belief after an answer; flushed and fsync'ed before returning."""
        what = f"the learning record of comparison {record.comparison}"
        message = [(int(time_ns), encode_json(record.to_json(), what))]
        self._add_checked(LEARNING_TOPIC, message)
        self.flush()
        self._add_copy(LEARNING_TOPIC, message, sync=True)
        if not self._failed():
            self.learning_records += 1

    def telemetry(self, block: TelemetryBlock, clock_offset_ns: int) -> None:
        """Samples of any count, cut or joined into blocks of BLOCK_SAMPLES."""
        self._check_open()
        encoded = self._telemetry.add(block, int(clock_offset_ns))
        self._write_encoded(TELEMETRY_BLOCK_TOPIC, TELEMETRY_TOPIC, encoded)
        self._maybe_flush()

    def mocap(self, block: MocapBlock, clock_offset_ns: int) -> None:
        """Motion-capture frames of any count, cut or joined into blocks of BLOCK_SAMPLES."""
        self._check_open()
        self._write_encoded(
            MOCAP_BLOCK_TOPIC, MOCAP_TOPIC, self._mocap.add(block, int(clock_offset_ns))
        )
        self._maybe_flush()

    def flush(self, sync: bool = False) -> None:
        """Write pending partial blocks, close the chunk, flush the stream (and fsync)."""
        self._check_open()
        self._write_encoded(TELEMETRY_BLOCK_TOPIC, TELEMETRY_TOPIC, self._telemetry.drain())
        self._write_encoded(MOCAP_BLOCK_TOPIC, MOCAP_TOPIC, self._mocap.drain())
        if self._failed():
            return
        with self._writing():
            self._writer.flush()
            if sync:
                _fsync(self._stream)
        self._last_flush_s = self._monotonic()

    def close(self) -> None:
        """Finish the file (summary and index) and close it if this writer opened it; after a
        write failure, only close it (what was flushed stays readable).

        A failure while finishing (the summary does not fit) raises its SessionWriteError once,
        after the file is closed: every record flushed before it stays readable."""
        if self._closed:
            return
        failed_now: SessionWriteError | None = None
        if self.failure is None:
            failpoint("close")
            try:
                self.flush()
                with self._writing():
                    self._writer.finish()
                    self._stream.flush()
                    _fsync(self._stream)
            except SessionWriteError as exc:
                failed_now = exc
        self._closed = True
        if self._owns_stream:
            # the failure was reported; closing a full disk's file may fail again
            with suppress(OSError):
                self._stream.close()
        if failed_now is not None:
            raise failed_now

    @property
    def closed(self) -> bool:
        return self._closed

    # -- internals --------------------------------------------------------------------------

    @contextmanager
    def _writing(self) -> Iterator[None]:
        """Turn the first OSError of the body into one SessionWriteError (the caller skips the
        body once failed: :meth:`_failed`). A contextmanager must yield, so it always does."""
        try:
            failpoint("write")
            yield
        except OSError as exc:
            if self.failure is None:
                self.failure = SessionWriteError(self.name, exc.strerror or str(exc))
                raise self.failure from None
            # a write after the failure (the caller did not check): dropped, said already

    def _failed(self) -> bool:
        return self.failure is not None

    def _check_open(self) -> None:
        if self._closed:
            raise UsageError("session file: already closed")

    def _maybe_flush(self) -> None:
        if (
            self.failure is None
            and self._monotonic() - self._last_flush_s >= self._flush_interval_s
        ):
            self.flush()

    def _add_copy(self, topic: str, messages: list[Message], sync: bool = False) -> None:
        """The same messages again on ``topic``'s copy topic, alone in the next chunk (flushed):
        one damaged chunk never costs the metadata or an answer. The copy has the original's
        log time, payload and sequence number (the original channel's, just written), so the
        reader knows which original it stands for and where it goes among the others."""
        self._check_open()
        if self._failed():
            return
        original = self._sequence.get(self._channel_ids[topic], 0) - len(messages)
        with self._writing():
            channel_id = self._channel_ids[COPY_TOPIC[topic]]
            for sequence, (log_time, payload) in enumerate(messages, start=original):
                self._writer.add_message(channel_id, log_time, payload, log_time, sequence)
                if self._sink is not None:  # a live viewer gets every channel the file records
                    self._sink.message(COPY_TOPIC[topic], log_time, payload)
        if self._failed():
            return
        with self._writing():
            self._writer.flush()
            if sync:
                _fsync(self._stream)

    def _add_checked(self, topic: str, messages: Iterable[Message]) -> None:
        self._check_open()
        if self._failed():
            return
        with self._writing():
            self._add(topic, messages)

    def _add(self, topic: str, messages: Iterable[Message]) -> None:
        channel_id = self._channel_ids[topic]
        sink = self._sink
        for log_time, payload in messages:
            sequence = self._sequence.get(channel_id, 0)
            self._sequence[channel_id] = sequence + 1
            self._writer.add_message(channel_id, log_time, payload, log_time, sequence)
            if sink is not None:
                sink.message(topic, log_time, payload)

    def _write_encoded(
        self, block_topic: str, sample_topic: str, encoded: tuple[list[Message], list[Message]]
    ) -> None:
        blocks, samples = encoded
        if self._failed():
            return
        with self._writing():
            self._add(block_topic, blocks)
            self._add(sample_topic, samples)


def _complete_metadata(metadata: SessionMetadata) -> SessionMetadata:
    if not isinstance(metadata, SessionMetadata):
        raise UsageError("session file: metadata must be a SessionMetadata record")
    if metadata.format_version != SESSION_FORMAT_VERSION:
        raise UsageError(
            f"session file: this prefex writes format {SESSION_FORMAT_VERSION}, "
            f"not {metadata.format_version!r}"
        )
    if not metadata.subject.strip():
        raise UsageError("session file: metadata 'subject' must be a non-empty string")
    if metadata.software:
        return metadata
    return replace(metadata, software=f"prefex {__version__}")


def metadata_record(metadata: SessionMetadata) -> dict[str, str]:
    """The MCAP Metadata record: a few string values any MCAP tool shows, and that prefex reads
    to identify a file without decompressing it."""
    return {
        "format_version": str(SESSION_FORMAT_VERSION),
        "kind": metadata.kind.value,
        "subject": metadata.subject,
        "software": metadata.software,
        "created_utc": metadata.created_utc,
        "segment_index": str(metadata.segment.index),
        "session_id": metadata.segment.session_id,
        "resumed_from": metadata.segment.resumed_from or "",
    }


def _fsync(stream: BinaryIO) -> None:
    """fsync when the stream is a real file (a BytesIO in tests has nothing to sync)."""
    try:
        descriptor = stream.fileno()
    except (AttributeError, OSError, ValueError):
        return
    os.fsync(descriptor)
