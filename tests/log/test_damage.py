"""One damaged chunk costs that chunk, never the session: a flipped bit in a chunk of a finished
file (read through its summary), in the footer (read linearly), and in a chunk in the middle of
a crashed file (read linearly, and salvaged as a resume does); every learning record and every
answer-bearing event survives (each is written twice, the copy on its own copy topic), in a
learning file and in a validation file, and one line says what was lost. A plain MCAP reader
sees each record once on its topic. Files written before the copies still read, and the line
then counts the answer lost. A valid start followed by zeros is read as a crash."""

from __future__ import annotations

import io
from dataclasses import replace
from pathlib import Path

import orjson
import pytest
from mcap.reader import make_reader
from mcap.records import Chunk, Message
from mcap.stream_reader import StreamReader, breakup_chunk
from typer.testing import CliRunner

from prefex_cli.answers import Answer
from prefex_cli.cli.app import app
from prefex_cli.log import writer as writer_module
from prefex_cli.log.channels import EVENTS_TOPIC, LEARNING_TOPIC, TELEMETRY_BLOCK_TOPIC
from prefex_cli.log.reader import read_records, read_session
from prefex_cli.log.salvage import salvage
from prefex_cli.log.writer import SessionWriter
from prefex_cli.records.events import SessionEnd, ValidationResult, ValidationTrial
from prefex_cli.records.session import SessionKind, ValidationSource
from tests.support.synthetic_log import ORIGIN_NS, synthetic_metadata

from .conftest import SMALL, Written, write_plan

runner = CliRunner()
TRUNCATED = (
    "truncated: the writer did not finish the file (a crash?); everything up to the last flush "
    "was read"
)


def _chunks(data: bytes) -> list[tuple[int, int, list[tuple[str, int]]]]:
    """(offset, length, [(topic, log time) of each message]) of every chunk of a finished file,
    in file order, as the mcap library reads them (its chunk indexes, its chunk parser)."""
    summary = make_reader(io.BytesIO(data)).get_summary()
    assert summary is not None
    topics = {i: c.topic for i, c in summary.channels.items()}
    found = []
    for entry in summary.chunk_indexes:
        start, length = entry.chunk_start_offset, entry.chunk_length
        piece = io.BytesIO(data[start : start + length])
        chunk = next(iter(StreamReader(piece, skip_magic=True, emit_chunks=True).records))
        assert isinstance(chunk, Chunk)
        messages = [
            (topics[m.channel_id], m.log_time)
            for m in breakup_chunk(chunk)
            if isinstance(m, Message)
        ]
        found.append((start, length, messages))
    return found


def _holding(data: bytes, comparison: int) -> int:
    """The index in _chunks of the chunk holding the original of learning record
    ``comparison`` (its copy, on /prefex/learning/copy, is alone in the chunk after it; the
    answer event's chunk and its copy's are the two before it)."""
    learning = [
        i
        for i, (_, _, messages) in enumerate(_chunks(data))
        if any(topic == LEARNING_TOPIC for topic, _ in messages)
    ]
    return learning[comparison - 1]


def _flip(data: bytes, offset: int, path: Path) -> Path:
    damaged = bytearray(data)
    damaged[offset] ^= 0x10
    path.write_bytes(bytes(damaged))
    return path


def _inspect(path: Path) -> list[str]:
    result = runner.invoke(app, ["inspect", str(path)])
    assert result.exit_code == 0, result.output
    return result.output.splitlines()


def _events(messages: list[tuple[str, int]]) -> int:
    return sum(topic == EVENTS_TOPIC for topic, _ in messages)


def test_a_bad_chunk_of_a_finished_file_costs_that_chunk(
    tmp_path: Path, small_session: Written
) -> None:
    data = small_session.data
    whole = read_session(_save(tmp_path / "whole.mcap", data))
    chunks = _chunks(data)
    learning = _holding(data, 2)
    assert [topic for topic, _ in chunks[learning - 1][2]] == ["/prefex/events/copy"]
    assert [topic for topic, _ in chunks[learning + 1][2]] == ["/prefex/learning/copy"]
    for index, line, events in (
        (learning - 3, "1 chunk damaged: 1.0 s of telemetry and 2 events, no answer lost", 2),
        # the answer event (taken from its copy) and the phase's end (lost)
        (learning - 2, "1 chunk damaged: no telemetry and 1 event, no answer lost", 1),
        (learning - 1, "1 chunk damaged: no telemetry, no answer lost", 0),  # the answer's copy
        (learning, "1 chunk damaged: no telemetry, no answer lost", 0),
        (learning + 1, "1 chunk damaged: no telemetry, no answer lost", 0),  # the copy
        (0, "1 chunk damaged: no telemetry, no answer lost", 0),  # the metadata and channels
        (1, "1 chunk damaged: no telemetry, no answer lost", 0),  # the metadata's copy
    ):
        offset, length, messages = chunks[index]
        path = _flip(data, offset + length // 2, tmp_path / f"s1-{index}.mcap")
        lines = _inspect(path)
        assert "State:       complete" in lines, index
        assert f"Damage:      {line}" in lines, index
        assert "Comparisons: 3 of 3 answered in this file" in lines, index
        damaged = read_session(path)
        assert damaged.learning == whole.learning and not damaged.truncated
        blocks = sum(topic == TELEMETRY_BLOCK_TOPIC for topic, _ in messages)
        assert len(whole.telemetry) - len(damaged.telemetry) == 50 * blocks  # 50 a block
        assert len(whole.events) - len(damaged.events) == events
        assert all(event in whole.events for event in damaged.events)
        assert damaged.metadata == whole.metadata
    seconds = (max(t for _, t in chunks[learning - 3][2]) - chunks[learning - 3][2][0][1]) / 1e9
    assert round(seconds, 1) == 1.0  # a second of session time per chunk, as the line says


def test_a_damaged_footer_reads_every_chunk_linearly(
    tmp_path: Path, small_session: Written
) -> None:
    data = small_session.data
    whole = read_records(_save(tmp_path / "whole.mcap", data))
    footer = len(data) - 8 - 29  # the footer record: opcode, length, its three fields
    # the footer's summary start, summary offsets start and CRC; the closing and opening magic
    for offset in (footer + 9, footer + 17, footer + 25, len(data) - 3, 3):
        path = _flip(data, offset, tmp_path / f"footer-{offset}.mcap")
        lines = _inspect(path)
        assert "State:       complete" in lines, offset
        assert not any(line.startswith("Damage:") for line in lines), offset
        assert read_records(path).learning == whole.learning


def test_a_bad_chunk_in_the_middle_of_a_crashed_file(
    tmp_path: Path, small_session: Written
) -> None:
    chunks = _chunks(small_session.data)  # the same chunks, before the cut
    third = chunks[_holding(small_session.data, 3)][0]
    data = small_session.data[: third + 1000]  # killed while writing learning record 3
    crashed = read_records(_save(tmp_path / "crashed.mcap", data))
    learning = _holding(small_session.data, 1)
    for index, line in (
        (learning - 3, "1 chunk damaged: 1.0 s of telemetry, no answer lost"),
        (learning, "1 chunk damaged: no telemetry, no answer lost"),
    ):
        offset, length, _ = chunks[index]
        before = max(time for _, time in chunks[index - 1][2])
        after = min(time for _, time in chunks[index + 1][2])
        assert f"{(after - before) / 1e9:.1f}" == ("1.0" if index < learning else "0.0")
        path = _flip(data, offset + length // 2, tmp_path / f"s1-{index}.mcap")
        lines = _inspect(path)
        assert f"State:       {TRUNCATED}" in lines
        assert f"Damage:      {line}" in lines
        assert "Comparisons: 2 of 3 answered in this file" in lines
        assert read_records(path).learning == crashed.learning
        out = tmp_path / f"salvaged-{index}.mcap"
        report = salvage(path, out)  # what a resume does first
        assert report.summary().endswith(f"; its end was lost (the writer did not finish); {line}")
        salvaged = read_records(out)
        assert salvaged.learning == crashed.learning and salvaged.damage == line


def test_a_file_without_the_copies_still_reads_and_counts_the_answer_lost(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(writer_module.SessionWriter, "_add_copy", lambda *_, **__: None)
    monkeypatch.setattr(writer_module, "ANSWER_EVENTS", frozenset())  # no flush before them
    old = write_plan(SMALL)  # as prefex wrote before the copies
    offset, length, _ = _chunks(old.data)[_holding_old(old.data, 2)]
    path = _flip(old.data, offset + length // 2, tmp_path / "old.mcap")
    lines = _inspect(path)
    assert "Damage:      1 chunk damaged: no telemetry and 2 events, 1 answer lost" in lines
    assert "Comparisons: 2 of 3 answered in this file" in lines
    assert [r.comparison for r in read_records(path).learning] == [1, 3]


def test_a_valid_start_then_zeros_reads_as_a_crash(tmp_path: Path, small_session: Written) -> None:
    path = tmp_path / "zeros.mcap"
    kept = small_session.learning_ends[1] + 10
    with open(path, "wb") as handle:
        handle.write(small_session.data[:kept])
        handle.truncate(kept + 64 * 1024 * 1024)  # sparse: 64 MB of zeros after it
    lines = _inspect(path)
    assert f"State:       {TRUNCATED}" in lines
    assert "Comparisons: 2 of 3 answered in this file" in lines
    assert not any(line.startswith("Damage:") for line in lines)


def _holding_old(data: bytes, comparison: int) -> int:
    learning = [
        i
        for i, (_, _, messages) in enumerate(_chunks(data))
        if any(topic == LEARNING_TOPIC for topic, _ in messages)
    ]
    return learning[comparison - 1]


def _save(path: Path, data: bytes) -> Path:
    path.write_bytes(data)
    return path


def _validation_file(path: Path) -> Path:
    """A validation file as prefex's validation writes one: a trial, its result, a second
    trial and result, the session's end (each answer-bearing event copied)."""
    metadata = synthetic_metadata(SMALL, kind=SessionKind.VALIDATION)
    preferred = metadata.batch[3].feature_map()
    metadata = replace(metadata, validation=ValidationSource("s1.mcap", 3, preferred))
    at = ORIGIN_NS
    with SessionWriter.create(path, metadata) as writer:
        writer.event(ValidationTrial(0, "peak_torques", 1, 3, 2000, "preferred_first"), at + 10**9)
        writer.event(ValidationResult(0, "peak_torques", 1, Answer.A, True), at + 50 * 10**9)
        writer.event(
            ValidationTrial(1, "rise_times", -1, 3, 2001, "perturbed_first"), at + 51 * 10**9
        )
        writer.event(ValidationResult(1, "rise_times", -1, Answer.EQUAL, None), at + 99 * 10**9)
        writer.event(SessionEnd(True, 3, validation={"peak_torques": [True]}), at + 100 * 10**9)
    return path


VALIDATION = [
    "Validation:",
    "  peak_torques +: A, preferred chosen",
    "  rise_times -: equal, about equal",
]


def test_a_bad_chunk_holding_a_validation_answer_loses_no_answer(tmp_path: Path) -> None:
    data = _validation_file(tmp_path / "val.mcap").read_bytes()
    whole = read_records(tmp_path / "val.mcap")
    chunks = _chunks(data)
    first = next(
        i for i, (_, _, m) in enumerate(chunks) if ("/prefex/events", ORIGIN_NS + 50 * 10**9) in m
    )
    assert chunks[first][2] == [("/prefex/events", ORIGIN_NS + t * 10**9) for t in (1, 50)]
    assert chunks[first + 1][2] == [("/prefex/events/copy", ORIGIN_NS + 50 * 10**9)]
    end = len(chunks) - 2  # the session's end, then its copy
    assert chunks[end][2] == [("/prefex/events", ORIGIN_NS + 100 * 10**9)]
    for index, line, finished in (
        (first, "1 chunk damaged: no telemetry and 1 event, no answer lost", True),  # the trial
        (first + 1, "1 chunk damaged: no telemetry, no answer lost", True),  # the result's copy
        (end, "1 chunk damaged: no telemetry, no answer lost", True),
        # a crashed file (its summary cut off) is read linearly: the same answers
        (first, "1 chunk damaged: no telemetry, no answer lost", False),
    ):
        offset, length, _ = chunks[index]
        damaged = _flip(data, offset + length // 2, tmp_path / f"val-{index}-{finished}.mcap")
        if not finished:
            damaged.write_bytes(damaged.read_bytes()[: chunks[-1][0] + chunks[-1][1]])
        lines = _inspect(damaged)
        assert f"Damage:      {line}" in lines, index
        assert lines[-3:] == VALIDATION, index
        records = read_records(damaged)
        kinds = ("validation_result", "session_end")
        assert [e for e in records.events if e.kind in kinds] == [
            e for e in whole.events if e.kind in kinds
        ]


def test_a_validation_file_without_the_copies_counts_the_answer_lost(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(writer_module.SessionWriter, "_add_copy", lambda *_, **__: None)
    data = _validation_file(tmp_path / "old.mcap").read_bytes()  # no copies
    chunks = _chunks(data)
    first = next(
        i for i, (_, _, m) in enumerate(chunks) if ("/prefex/events", ORIGIN_NS + 50 * 10**9) in m
    )
    offset, length, _ = chunks[first]
    lines = _inspect(_flip(data, offset + length // 2, tmp_path / "old-damaged.mcap"))
    assert "Damage:      1 chunk damaged: no telemetry and 2 events, 1 answer lost" in lines
    assert lines[-2:] == ["Validation:", "  rise_times -: equal, about equal"]


def test_a_plain_mcap_reader_sees_each_record_once(small_session: Written) -> None:
    """What the Foxglove app, the mcap CLI or a lab's script counts: the mcap library's reader
    of the original topics sees each learning record, event and the metadata once; the copies
    are on their own topics."""
    reader = make_reader(io.BytesIO(small_session.data))
    seen: dict[str, list[tuple[int, bytes]]] = {}
    for _, channel, message in reader.iter_messages():
        seen.setdefault(channel.topic, []).append((message.log_time, message.data))
    learning = seen[LEARNING_TOPIC]
    comparisons = [orjson.loads(payload)["comparison"] for _, payload in learning]
    assert comparisons == [1, 2, 3]
    assert len(seen["/prefex/metadata"]) == 1
    events = seen[EVENTS_TOPIC]
    assert len(set(events)) == len(events) == 29
    assert seen["/prefex/learning/copy"] == learning  # the same records, in the same order
    assert seen["/prefex/metadata/copy"] == seen["/prefex/metadata"]
    answers = [
        message
        for message in events
        if orjson.loads(message[1])["kind"] in ("answer", "answer_changed", "session_end")
    ]
    assert seen["/prefex/events/copy"] == answers and len(answers) == 4


def test_a_copy_takes_its_originals_place_among_events_of_the_same_time(
    tmp_path: Path, small_session: Written
) -> None:
    """The last answer and the session's end have the same log time, in different chunks: the
    answer taken from its copy goes before the end (a copy carries its original's sequence
    number), as in the undamaged file; read through the summary and linearly."""
    data = small_session.data
    whole = read_records(_save(tmp_path / "whole.mcap", data))
    chunks = _chunks(data)
    index = _holding(data, 3) - 2  # the chunk holding the answer event of comparison 3
    answer, end = [e for e in whole.events if e.kind in ("answer", "session_end")][-2:]
    assert (answer.kind, end.kind) == ("answer", "session_end")
    assert answer.time_ns == end.time_ns
    assert ("/prefex/events", answer.time_ns) in chunks[index][2]
    assert chunks[-2][2] == [("/prefex/events", end.time_ns)]  # then its copy, alone
    offset, length, _ = chunks[index]
    damaged = _flip(data, offset + length // 2, tmp_path / "answer3.mcap")
    cut = _save(tmp_path / "cut.mcap", damaged.read_bytes()[:-40])  # no footer: linearly
    kinds = ("answer", "answer_changed", "session_end")
    for path, line in (
        (damaged, "1 chunk damaged: no telemetry and 1 event, no answer lost"),
        # no telemetry block after it to measure by (the linear estimate; it held none)
        (cut, "1 chunk damaged: the telemetry from there to the end of the file, no answer lost"),
    ):
        records = read_records(path)
        assert records.damage == line
        assert [e for e in records.events if e.kind in kinds] == [
            e for e in whole.events if e.kind in kinds
        ]
