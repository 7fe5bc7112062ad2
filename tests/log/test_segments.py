"""A resumed session's segment files: found from any one of them, checked, joined as one."""

from __future__ import annotations

import io
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from prefex_cli.answers import Answer
from prefex_cli.errors import SessionFileError
from prefex_cli.log import inspect as inspect_module
from prefex_cli.log import reader as reader_module
from prefex_cli.log.chain import SegmentIdentity, find_segments, read_chain
from prefex_cli.log.join import read_joined
from prefex_cli.log.reader import read_metadata, read_session
from prefex_cli.log.scan import scan_file
from prefex_cli.log.writer import SessionWriter
from prefex_cli.records.events import AnswerTaken, Phase, PhaseStart, SessionEnd
from prefex_cli.records.session import SegmentRecord
from tests.support.synthetic_log import (
    SessionTime,
    learning_record,
    synthetic_metadata,
    synthetic_telemetry,
)

from .conftest import SMALL

SECOND_NS = 10**9


def _segment(
    path: Path,
    index: int,
    comparisons: range,
    subject: str = "S1",
    resumed_from: Path | None = None,
    session_id: str = "chain-one",
    start_ns: int | None = None,
    ended: bool = False,
) -> Path:
    """A segment learning ``comparisons``, continuing ``resumed_from``; ``ended``: it ends
    the session with a completed SessionEnd."""
    metadata = synthetic_metadata(SMALL, segment_index=index)
    previous = None if resumed_from is None else str(resumed_from)
    segment = SegmentRecord(index, previous, comparisons.start - 1, session_id)
    time_ns = (start_ns if start_ns is not None else 1_000 + index * 10**12) + 0
    metadata = replace(metadata, subject=subject, segment=segment, origin_ns=time_ns)
    rng = np.random.default_rng(index)
    stream = io.BytesIO()
    with SessionWriter(stream, metadata, monotonic=SessionTime()) as writer:
        for k in comparisons:
            time_ns += SECOND_NS
            writer.event(PhaseStart(Phase.TRIAL_A, k, k, 0), time_ns)
            block = synthetic_telemetry(k, 100, 500.0, k, 1.0, rng)
            writer.telemetry(block, time_ns - round(k * 1e9))
            writer.event(AnswerTaken(k, (k, k + 1), Answer.A, k), time_ns + 1)
            writer.learning(learning_record(k, (k, k + 1), Answer.A, SMALL, rng), time_ns + 2)
        if ended:
            writer.event(SessionEnd(completed=True, preferred_id=1), time_ns + 3)
    path.write_bytes(stream.getvalue())
    return path


def _three(tmp_path: Path) -> tuple[Path, Path, Path]:
    first = _segment(tmp_path / "s.mcap", 0, range(1, 3))
    second = _segment(tmp_path / "s-2.mcap", 1, range(3, 4), resumed_from=first)
    third = _segment(tmp_path / "s-3.mcap", 2, range(4, 5), resumed_from=second)
    return first, second, third


@pytest.mark.parametrize("given", [0, 1, 2])
def test_any_segment_finds_the_whole_chain_in_order(tmp_path: Path, given: int) -> None:
    paths = _three(tmp_path)
    found = [s.path for s in find_segments(paths[given])]
    assert found == [str(p) for p in paths]
    chain = read_chain(paths[given])
    assert chain.paths == tuple(str(p) for p in paths)
    assert [r.comparison for r in chain.learning] == [1, 2, 3, 4]
    assert [a.comparison for a in chain.answers()] == [1, 2, 3, 4]
    assert chain.planned == 3 and chain.complete  # SMALL plans 3: 4 learned is complete
    assert chain.final is not None and chain.final.comparison == 4


def test_a_moved_folder_is_followed_by_file_name(tmp_path: Path) -> None:
    first, second, third = _three(tmp_path)
    moved = tmp_path / "moved"
    moved.mkdir()
    for path in (first, second, third):
        path.rename(moved / path.name)
    assert read_chain(moved / third.name).paths == tuple(
        str(moved / p.name) for p in (first, second, third)
    )


def test_a_missing_earlier_segment_is_named(tmp_path: Path) -> None:
    first, second, _ = _three(tmp_path)
    first.unlink()
    with pytest.raises(SessionFileError) as error:
        read_chain(second)
    assert str(error.value) == (
        f"{second}: continues {first}, which is missing; every earlier segment is needed (put "
        "it beside this file, or pass all the segments)"
    )


def test_two_files_continuing_one_segment_are_refused(tmp_path: Path) -> None:
    first = _segment(tmp_path / "s.mcap", 0, range(1, 2))
    a = _segment(tmp_path / "a.mcap", 1, range(2, 3), resumed_from=first)
    b = _segment(tmp_path / "b.mcap", 1, range(2, 3), resumed_from=first)
    with pytest.raises(SessionFileError) as error:
        read_chain(first)
    assert str(error.value) == (
        f"{first}: is continued by two files ({a} and {b}); pass the segments of one session "
        "explicitly"
    )
    assert read_chain([first, a]).paths == (str(first), str(a))


def test_a_skipped_or_repeated_comparison_is_refused(tmp_path: Path) -> None:
    first = _segment(tmp_path / "s.mcap", 0, range(1, 3))
    gap = _segment(tmp_path / "gap.mcap", 1, range(4, 5), resumed_from=first)
    twice = _segment(tmp_path / "twice.mcap", 1, range(2, 4), resumed_from=first)
    with pytest.raises(SessionFileError) as error:
        read_chain([first, gap])
    assert str(error.value) == (f"{gap}: the segments skip comparison 3 (segments: {first}, {gap})")
    with pytest.raises(SessionFileError) as error:
        read_chain([first, twice])
    assert str(error.value) == (
        f"{twice}: learns comparison 2 again (also in {first}): not one session"
    )


def test_segments_of_different_subjects_or_the_same_index_are_refused(tmp_path: Path) -> None:
    first = _segment(tmp_path / "s.mcap", 0, range(1, 2))
    other = _segment(tmp_path / "t.mcap", 1, range(2, 3), subject="S2")
    again = _segment(tmp_path / "u.mcap", 0, range(2, 3))
    with pytest.raises(SessionFileError) as error:
        read_chain([first, other])
    assert str(error.value) == (
        f"{other}: a session of subject S2, not a segment of {first} (session of S1)"
    )
    with pytest.raises(SessionFileError) as error:
        read_chain([first, again])
    assert str(error.value) == f"{again}: segment 1 again (also {first})"


def test_joined_segments_share_one_time_axis(tmp_path: Path) -> None:
    first, second, third = _three(tmp_path)
    session, warnings = read_joined(third)
    assert warnings == ()
    assert session.segments == (str(first), str(second), str(third))
    assert len(session.telemetry) == 400 == len(session.telemetry_log_time_ns)
    assert np.all(np.diff(session.telemetry_log_time_ns) > 0)
    np.testing.assert_array_equal(session.telemetry.profile_id[::100], [1, 2, 3, 4])
    assert [r.comparison for r in session.learning] == [1, 2, 3, 4]


def test_overlapping_segments_are_shifted_apart_with_a_warning(tmp_path: Path) -> None:
    """An older --fast chain put every segment's origin near wall time: they overlap."""
    first = _segment(tmp_path / "s.mcap", 0, range(1, 3), start_ns=0)
    second = _segment(tmp_path / "s-2.mcap", 1, range(3, 4), resumed_from=first, start_ns=0)
    session, warnings = read_joined(second)
    assert len(warnings) == 1 and warnings[0].startswith(f"{second}: overlaps the previous")
    assert np.all(np.diff(session.telemetry_log_time_ns) > 0)
    times = [e.time_ns for e in session.events]
    assert times == sorted(times)


def test_a_crashed_segment_is_found_from_its_first_records(tmp_path: Path) -> None:
    """A resumed chain whose middle segment crashed: found from either end, and the crashed
    file identified by its leading Metadata record as a full read identifies it."""
    first, second, third = _three(tmp_path)
    data = second.read_bytes()
    second.write_bytes(data[: len(data) - 200])  # the summary and the footer lost
    assert SegmentIdentity.of(second) == SegmentIdentity.from_metadata(
        str(second), read_metadata(second)
    )
    for given in (first, second, third):
        assert [s.path for s in find_segments(given)] == [str(first), str(second), str(third)]
    assert read_chain(third).lost_ends == (str(second),)


def test_a_segment_already_read_is_used_as_it_is(tmp_path: Path) -> None:
    first, second, third = _three(tmp_path)
    own = read_session(second, telemetry=False)
    chain = read_chain(second, read=own)
    assert chain.paths == (str(first), str(second), str(third))
    assert chain.segments[1] is own
    assert read_chain(first, read=own).segments[1] is own  # any segment of the chain


def test_inspect_reads_each_segment_of_its_chain_once(tmp_path: Path, monkeypatch) -> None:
    """The inspected file is scanned once (its chain reuses that read), the others once each;
    the files beside them are only identified."""
    paths = _three(tmp_path)
    _segment(tmp_path / "other.mcap", 0, range(1, 2), session_id="another")
    scanned: list[str] = []

    def counted(path, topics=None):
        scanned.append(str(path))
        return scan_file(path, topics)

    monkeypatch.setattr(inspect_module, "scan_file", counted)
    monkeypatch.setattr(reader_module, "scan_file", counted)
    inspection = inspect_module.inspect_file(paths[1])
    assert inspection.chain is not None and len(inspection.chain.segments) == 3
    assert sorted(scanned) == sorted(str(p) for p in paths)


def test_a_segment_that_ended_its_session_is_its_last(tmp_path: Path, monkeypatch) -> None:
    """Resume refuses a finished session, so nothing continues a segment whose SessionEnd says
    completed: read_chain with that segment already read (as inspect has it) does not open the
    files beside it, while one not yet ended is searched for what continues it."""
    first = _segment(tmp_path / "s.mcap", 0, range(1, 3))
    ended = _segment(tmp_path / "s-2.mcap", 1, range(3, 4), resumed_from=first, ended=True)
    _segment(tmp_path / "other.mcap", 0, range(1, 2), session_id="another")
    identified: list[str] = []
    original = SegmentIdentity.of

    def counted(path: str | Path) -> SegmentIdentity:
        identified.append(Path(path).name)
        return original(path)

    monkeypatch.setattr(SegmentIdentity, "of", staticmethod(counted))
    chain = read_chain(ended, read=read_session(ended, telemetry=False))
    assert chain.paths == (str(first), str(ended)) and chain.complete
    assert identified == ["s.mcap"]  # the segment it continues, by its recorded link
    identified.clear()
    assert read_chain(first, read=read_session(first, telemetry=False)).paths == chain.paths
    assert sorted(identified) == ["other.mcap", "s-2.mcap", "s.mcap"]  # the folder, searched


@pytest.mark.parametrize("given", [0, 1, 2])
def test_inspect_names_the_segments_as_the_file_was_named(
    tmp_path: Path, monkeypatch, given: int
) -> None:
    """Found by its recorded link or by searching the folder, a segment beside the inspected
    file is named as the user named that file (here relative to the current folder)."""
    paths = _three(tmp_path)
    monkeypatch.chdir(tmp_path)
    lines = inspect_module.inspection_lines(inspect_module.inspect_file(paths[given].name))
    assert [line for line in lines if line.startswith("Session:")] == [
        "Session:     3 segments (s.mcap, s-2.mcap, s-3.mcap); 4 of 3 comparisons answered; "
        "complete"
    ]


def test_inspect_numbers_segments_from_1_and_says_how_to_resume(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The second file is segment 2 (the file records index 1); an unfinished session's
    segments each give the exact command that continues it after its last segment."""
    paths = _three(tmp_path)
    monkeypatch.chdir(tmp_path)
    formats = [
        next(line for line in lines if line.startswith("Format:"))
        for lines in (
            inspect_module.inspection_lines(inspect_module.inspect_file(p.name)) for p in paths
        )
    ]
    assert [f.rpartition("prefex 0.1.0")[2] for f in formats] == ["", ", segment 2", ", segment 3"]
    assert not any(
        line.startswith("Resume:")
        for line in inspect_module.inspection_lines(inspect_module.inspect_file(paths[0].name))
    )  # 4 of 3 answered: complete
    first = _segment(tmp_path / "u.mcap", 0, range(1, 2))
    _segment(tmp_path / "u-2.mcap", 1, range(2, 3), resumed_from=first)  # 2 of 3: unfinished
    for name in ("u.mcap", "u-2.mcap"):
        lines = inspect_module.inspection_lines(inspect_module.inspect_file(name))
        assert [line for line in lines if line.startswith("Resume:")] == [
            "Resume:      prefex session --resume u-2.mcap --out u-3.mcap"
        ]


def test_nothing_to_resume_names_the_segments_as_the_file_was_named(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from prefex_cli.session.options import SessionOptions
    from prefex_cli.session.resume import prepare_resume

    first = _segment(tmp_path / "s.mcap", 0, range(1, 3))
    _segment(tmp_path / "s-2.mcap", 1, range(3, 4), resumed_from=first, ended=True)
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SessionFileError) as error:
        prepare_resume(Path("s.mcap"), Path("s-3.mcap"), SessionOptions())
    assert str(error.value) == (
        "s.mcap: is complete (3 of 3 comparisons answered in 2 segments: s.mcap, s-2.mcap); "
        "nothing to resume"
    )
