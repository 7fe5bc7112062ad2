"""Crash safety: a file cut at any byte, or a writer killed with SIGKILL, reads as truncated,
keeps every answer that was flushed, and salvages into a valid finished MCAP file."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader

from prefex_cli.errors import SessionFileError
from prefex_cli.log.inspect import inspect_file, inspection_lines
from prefex_cli.log.reader import read_session
from prefex_cli.log.salvage import salvage

from .conftest import Written

NOTHING = "the file ends ({size} bytes) before its session metadata: nothing can be recovered"
NOT_MCAP = "not an MCAP file (it does not start with the MCAP magic bytes)"


def _offsets(written: Written) -> list[int]:
    """About 150 offsets spread over the file (a stride prime to the chunk layout), the first
    bytes, and a few bytes around each answer's flush."""
    size = len(written.data)
    around = {end + d for end in written.learning_ends for d in (-2, -1, 0, 1, 2)}
    return sorted({*range(0, size, size // 150 | 1), *range(0, 80, 7), *around} & set(range(size)))


def test_a_file_cut_at_any_byte_reads_as_truncated_and_keeps_flushed_answers(
    tmp_path: Path, small_session: Written
) -> None:
    full = read_session(_save(tmp_path / "full.mcap", small_session.data))
    path = tmp_path / "cut.mcap"
    readable = 0
    for offset in _offsets(small_session):
        path.write_bytes(small_session.data[:offset])
        try:
            session = read_session(path)
        except SessionFileError as error:
            expected = (
                "the file is empty (0 bytes)"
                if offset == 0
                else NOT_MCAP
                if offset < 8
                else NOTHING.format(size=offset)
            )
            assert str(error) == f"{path}: {expected}", offset
            continue
        readable += 1
        assert session.truncated, offset
        flushed = sum(end <= offset for end in small_session.learning_ends)
        assert len(session.learning) >= flushed, offset
        assert list(session.learning) == list(full.learning[: len(session.learning)])
        count = len(session.telemetry)
        np.testing.assert_array_equal(session.telemetry.time_s, full.telemetry.time_s[:count])
        assert [e.kind for e in session.events] == [e.kind for e in full.events][
            : len(session.events)
        ]
    assert readable > 0.9 * len(_offsets(small_session))


def test_salvage_rewrites_a_cut_file_into_a_finished_one(
    tmp_path: Path, small_session: Written
) -> None:
    cut_at = small_session.learning_ends[1] + 500
    cut = _save(tmp_path / "cut.mcap", small_session.data[:cut_at])
    out = tmp_path / "salvaged.mcap"
    report = salvage(cut, out)
    assert report.end_lost and report.comparisons == 2 and report.stopped_by
    before, after = read_session(cut), read_session(out)
    assert after.truncated and before.truncated
    assert after.salvaged_from == str(cut) and before.salvaged_from is None
    assert after.learning == before.learning and after.events == before.events
    np.testing.assert_array_equal(after.telemetry.hip_angle_deg, before.telemetry.hip_angle_deg)
    with open(out, "rb") as stream:  # a finished file: the summary is there
        summary = make_reader(stream).get_summary()
    assert summary is not None and summary.statistics is not None
    assert report.messages == {topic: count for topic, count in inspect_file(out).channels if count}
    # every message is rewritten, the copies on their topics (/prefex/learning/copy ...) too
    once = summary.statistics.message_count
    assert sum(report.messages.values()) == once
    assert report.messages["/prefex/learning/copy"] == report.messages["/prefex/learning"] == 2
    assert report.summary() == (
        f"Recovered {once} messages ({report.duration_s:.1f} s, "
        f"2 answered comparisons) from {cut} into {out}; its end was lost (the writer did "
        "not finish)"
    )
    state = [line for line in inspection_lines(inspect_file(out)) if line.startswith("State")]
    assert state == [f"State:       salvaged from {cut} (its end was lost)"]
    one = salvage(
        _save(tmp_path / "one.mcap", small_session.data[: small_session.learning_ends[0] + 500]),
        tmp_path / "one-salvaged.mcap",
    )
    assert one.comparisons == 1 and "s, 1 answered comparison) from" in one.summary()
    again = salvage(out, tmp_path / "again.mcap")  # a salvage of a salvage stays "end lost"
    assert again.end_lost and read_session(tmp_path / "again.mcap").truncated


def test_salvage_of_a_complete_file_loses_nothing(tmp_path: Path, small_file: Path) -> None:
    report = salvage(small_file, tmp_path / "copy.mcap")
    assert not report.end_lost and report.stopped_by == ""
    copy = read_session(tmp_path / "copy.mcap")
    assert not copy.truncated and len(copy.learning) == 3


def test_salvage_refuses_to_overwrite(tmp_path: Path, small_file: Path) -> None:
    with pytest.raises(SessionFileError) as error:
        salvage(small_file, small_file)
    assert str(error.value) == (
        f"{small_file}: salvage would overwrite the file it reads; choose another output file"
    )
    other = _save(tmp_path / "other.mcap", b"x")
    with pytest.raises(SessionFileError) as error:
        salvage(small_file, other)
    assert str(error.value) == f"{other}: already exists; choose another file or remove it first"


def test_salvage_of_a_file_with_nothing_in_it_says_so(
    tmp_path: Path, small_session: Written
) -> None:
    cut = _save(tmp_path / "header.mcap", small_session.data[:60])
    with pytest.raises(SessionFileError) as error:
        salvage(cut, tmp_path / "out.mcap")
    assert str(error.value) == f"{cut}: {NOTHING.format(size=60)}"
    assert not (tmp_path / "out.mcap").exists()


REPO = Path(__file__).resolve().parents[2]

_CHILD = textwrap.dedent("""
    import sys, time
    from tests.support.synthetic_log import (SessionTime, SyntheticPlan, synthetic_metadata,
                                            synthetic_operations)
    from prefex_cli.log.writer import SessionWriter
    plan = SyntheticPlan(comparisons=8, trial_s=2.0, gap_s=1.0, answer_s=1.0, batch_size=16)
    operations = synthetic_operations(plan)
    writer = SessionWriter.create(sys.argv[1], synthetic_metadata(plan), flush_interval_s=0.05)
    for now_s, method, arguments in operations:
        getattr(writer, method)(*arguments)
        if method == "learning":
            print("answered", arguments[0].comparison, flush=True)
        elif method == "telemetry":
            time.sleep(0.0005)
    writer.close()
    print("closed", flush=True)
""")


@pytest.mark.parametrize("answers_before_kill", [1, 3])
def test_kill_9_mid_write_then_read_and_salvage(tmp_path: Path, answers_before_kill: int) -> None:
    path = tmp_path / "killed.mcap"
    child = subprocess.Popen(
        [sys.executable, "-c", _CHILD, str(path)],
        stdout=subprocess.PIPE,
        text=True,
        env={**os.environ, "PYTHONHASHSEED": "0"},
        cwd=REPO,  # the child imports tests.support
    )
    assert child.stdout is not None
    seen = 0
    for line in child.stdout:
        if line.startswith("answered"):
            seen = int(line.split()[1])
            if seen >= answers_before_kill:
                break
    child.send_signal(signal.SIGKILL)
    child.wait(timeout=30)
    assert child.returncode == -signal.SIGKILL
    session = read_session(path)
    assert session.truncated
    assert [r.comparison for r in session.learning][:seen] == list(range(1, seen + 1))
    assert len(session.telemetry) > 0
    report = salvage(path, tmp_path / "salvaged.mcap")
    assert report.end_lost and report.comparisons >= seen
    salvaged = read_session(tmp_path / "salvaged.mcap")
    assert salvaged.learning == session.learning
    assert len(salvaged.telemetry) == len(session.telemetry)


def _save(path: Path, data: bytes) -> Path:
    path.write_bytes(data)
    return path
