"""One damaged chunk costs that chunk, never the session: a flipped bit in a chunk of a finished
file (read through its summary), in the footer (read linearly), and in a chunk in the middle of
a crashed file (read linearly, and salvaged as a resume does); every learning record survives
(each is written twice), and one line says what was lost. Files written before the copies
still read, and the line then counts the answer lost. A valid start followed by zeros is read
as a crash."""

from __future__ import annotations

import io
from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap.records import Chunk, Message
from mcap.stream_reader import StreamReader, breakup_chunk
from typer.testing import CliRunner

from prefex_cli.cli.app import app
from prefex_cli.log import writer as writer_module
from prefex_cli.log.channels import EVENTS_TOPIC, LEARNING_TOPIC, TELEMETRY_BLOCK_TOPIC
from prefex_cli.log.reader import read_records, read_session
from prefex_cli.log.salvage import salvage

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
    ``comparison`` (the copy is alone in the chunk after it)."""
    learning = [
        i
        for i, (_, _, messages) in enumerate(_chunks(data))
        if any(topic == LEARNING_TOPIC for topic, _ in messages) and len(messages) > 1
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
    for index, line in (
        (learning - 1, "1 chunk damaged: 1.0 s of telemetry and 2 events, no answer lost"),
        (learning, "1 chunk damaged: no telemetry and 2 events, no answer lost"),
        (learning + 1, "1 chunk damaged: no telemetry, no answer lost"),  # the copy
        (0, "1 chunk damaged: no telemetry, no answer lost"),  # the metadata and channels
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
        assert len(whole.events) - len(damaged.events) == _events(messages)
    seconds = (max(t for _, t in chunks[learning - 1][2]) - chunks[learning - 1][2][0][1]) / 1e9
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
