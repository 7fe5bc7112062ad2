"""A session file that cannot be written: one line, assistance off, what was flushed kept."""

from __future__ import annotations

import resource
import subprocess
from pathlib import Path

import pytest

from prefex_cli.log.chain import read_chain
from prefex_cli.log.reader import read_session
from tests.support.study_day import FAST_PROTOCOL, PREFEX, REPO, SEEDS, Run, prefex
from tests.support.write_faults import can_mount, on_full_disk, read_only, with_file_size_limit


def test_a_full_disk_is_one_line(tmp_path: Path) -> None:
    protocol = tmp_path / "p.yaml"
    protocol.write_text(FAST_PROTOCOL)
    run = prefex("session", "-p", protocol, *SEEDS, "--fast", "-o", "/dev/full", "--overwrite")
    assert run.returncode == 1
    assert run.stderr == (
        "Error: /dev/full: cannot be written (No space left on device); assistance is off and "
        "nothing was recorded: run the command again with --out on a disk with room\n"
    )


def test_a_file_size_limit_mid_session_is_one_line_and_the_session_resumes(tmp_path: Path) -> None:
    protocol = tmp_path / "p.yaml"
    protocol.write_text(FAST_PROTOCOL)
    out = tmp_path / "s.mcap"

    def limit() -> None:  # in the child: files may not grow past 1.5 MB
        resource.setrlimit(resource.RLIMIT_FSIZE, (1_500_000, 1_500_000))

    done = subprocess.run(
        [
            *PREFEX,
            "session",
            "-p",
            str(protocol),
            "--subject",
            "W1",
            *SEEDS,
            "--fast",
            "-o",
            str(out),
        ],
        capture_output=True,
        text=True,
        preexec_fn=limit,
        cwd=REPO,
        timeout=120,
    )
    assert done.returncode == 1
    learned = len(read_session(out, telemetry=False).learning)
    assert done.stderr == (
        f"Error: {out}: cannot be written (File too large); assistance is off and what was "
        f"answered is kept ({learned} of 4 comparisons). Once there is room, continue: prefex "
        f"session --resume {out} --out {tmp_path / 's-2.mcap'} (or --out on a disk with room)\n"
    )
    assert 0 < learned < 4
    second = tmp_path / "s-2.mcap"
    resumed = prefex("session", "--resume", out, "--out", second)
    assert resumed.returncode == 0, resumed.stderr
    chain = read_chain(second)
    assert chain.complete and chain.subject == "W1"
    assert [r.comparison for r in chain.learning] == [1, 2, 3, 4]


# -- every write failure in every writing command: one line, then the same answers ------------

LIMITS = (8_000, 200_000, 1_000_000)  # bytes: before the metadata, mid-comparison 1, later


@pytest.fixture(scope="module")
def reference(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[object]]:
    """(protocol, the answers) of the uninterrupted session every failed one must end with."""
    folder = tmp_path_factory.mktemp("reference")
    protocol = folder / "p.yaml"
    protocol.write_text(FAST_PROTOCOL)
    out = folder / "ref.mcap"
    done = prefex("session", "-p", protocol, "--subject", "W1", *SEEDS, "--fast", "-o", out)
    assert done.returncode == 0, done.stderr
    return protocol, _answers(out)


def _answers(path: Path) -> list[object]:
    chain = read_chain(path)
    assert chain.complete
    return [(a.comparison, a.pair, a.answer) for a in chain.answers()]


def _one_line(run: Run) -> str:
    assert run.returncode == 1, run.stderr
    assert "Traceback" not in run.stderr
    assert run.stderr.count("\n") == 1 and run.stderr.startswith("Error: "), run.stderr
    return run.stderr


def _finish(folder: Path, stem: str) -> Path:
    """Resume the session in ``folder`` (its segments STEM, STEM-2, ...) to its end; the last."""
    segments = sorted(folder.glob(f"{stem}*.mcap"), key=lambda p: len(p.name))
    if not segments:
        return folder / f"{stem}.mcap"
    last = segments[-1]
    out = folder / f"{stem}-{len(segments) + 1}.mcap"
    run = prefex("session", "--resume", last, "--out", out)
    assert run.returncode == 0 or "nothing to resume" in run.stderr, run.stderr
    return out if out.exists() else last


def _session(protocol: Path, out: Path) -> list[str | Path]:
    return ["session", "-p", protocol, "--subject", "W1", *SEEDS, "--fast", "-o", out]


@pytest.mark.parametrize("limit", LIMITS)
def test_a_session_under_a_file_size_limit_is_one_line_then_the_same_answers(
    limit: int, reference: tuple[Path, list[object]], tmp_path: Path
) -> None:
    protocol, answers = reference
    out = tmp_path / "s.mcap"
    message = _one_line(with_file_size_limit(limit, *_session(protocol, out)))
    if not out.exists():  # not even the metadata fitted: nothing recorded, run it again
        assert message.endswith("nothing was recorded: run the command again with --out on a "
                                "disk with room\n")  # fmt: skip
        assert prefex(*_session(protocol, out)).returncode == 0
        assert _answers(out) == answers
        return
    assert f"To continue: prefex session --resume {out} --out " not in message
    assert f"Once there is room, continue: prefex session --resume {out} --out " in message
    assert _answers(_finish(tmp_path, "s")) == answers


def test_a_resume_under_a_file_size_limit_is_one_line_and_changes_nothing_it_cannot_finish(
    reference: tuple[Path, list[object]], tmp_path: Path
) -> None:
    protocol, answers = reference
    first = tmp_path / "s.mcap"
    assert prefex(*_session(protocol, first), failpoint="learned:1").killed
    before = first.read_bytes()  # one comparison of four
    second = tmp_path / "s-2.mcap"
    # the salvage in place needs a copy of the whole file: refused, the file as it was
    message = _one_line(with_file_size_limit(len(before) // 2, "session", "--resume", first,
                                             "--out", second))  # fmt: skip
    assert message == (
        f"Error: {first}: crashed, and cannot be salvaged in place (File too large); nothing "
        "was changed: make room (the salvage needs about twice the file's size) and run it "
        "again\n"
    )
    assert first.read_bytes() == before
    # the stale lock the kill left was taken over, and removed when the resume gave up
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.mcap"]
    # room for the salvage, not for the new segment (three comparisons): its write failure
    message = _one_line(with_file_size_limit(len(before) + 100_000, "session", "--resume",
                                             first, "--out", second))  # fmt: skip
    assert f"Error: {second}: cannot be written (File too large); assistance is off" in message
    assert _answers(_finish(tmp_path, "s")) == answers


def test_validate_and_analyze_under_a_file_size_limit_are_one_line(
    reference: tuple[Path, list[object]], tmp_path: Path
) -> None:
    protocol, _ = reference
    session = tmp_path / "s.mcap"
    assert prefex(*_session(protocol, session)).returncode == 0
    validation = tmp_path / "v.mcap"
    message = _one_line(with_file_size_limit(200_000, "validate", session, "--out", validation))
    assert message == (
        f"Error: {validation}: cannot be written (File too large); assistance is off and the "
        f"validation stopped. Once there is room, validate again: prefex validate {session} "
        f"--out {tmp_path / 'v-2.mcap'} (or --out on a disk with room)\n"
    )
    assert prefex("validate", session, "--out", tmp_path / "v-2.mcap").returncode == 0
    report = tmp_path / "report"
    message = _one_line(with_file_size_limit(20_000, "analyze", session, "--out", report))
    assert message.endswith(
        f"the report in {report} is incomplete and the session files are untouched (they are "
        "only read): run the same command again with --out on a disk with room\n"
    )
    again = prefex("analyze", session, "--out", report)
    assert again.returncode == 0, again.stderr


@pytest.mark.parametrize("size", [64_000, 1_000_000])
def test_a_session_on_a_full_disk_is_one_line_then_the_same_answers(
    size: int, reference: tuple[Path, list[object]], tmp_path: Path
) -> None:
    protocol, answers = reference
    disk, moved = tmp_path / "disk", tmp_path / "moved"
    run = on_full_disk(size, disk, moved, *_session(protocol, disk / "s.mcap"))
    message = _one_line(run)
    assert "(No space left on device); assistance is off and " in message
    assert _answers(_finish(moved, "s")) == answers  # the files moved to a disk with room


def test_analyze_on_a_full_disk_is_one_line(
    reference: tuple[Path, list[object]], tmp_path: Path
) -> None:
    protocol, _ = reference
    session = tmp_path / "s.mcap"
    assert prefex(*_session(protocol, session)).returncode == 0
    run = on_full_disk(200_000, tmp_path / "disk", tmp_path / "moved", "analyze", session,
                       "--out", tmp_path / "disk" / "report")  # fmt: skip
    if not can_mount():
        pytest.skip("no mount namespace here: analyze's writes have no failpoint")
    assert "cannot be written (No space left on device); the report in " in _one_line(run)


@pytest.mark.skipif(not can_mount(), reason="a read-only mount needs a mount namespace")
def test_read_only_destinations_are_one_line_and_change_nothing(
    reference: tuple[Path, list[object]], tmp_path: Path
) -> None:
    protocol, answers = reference
    folder = tmp_path / "ro"
    folder.mkdir()
    new = read_only(folder, *_session(protocol, folder / "n.mcap"))
    assert (
        _one_line(new) == f"Error: {folder / 'n.mcap'}: cannot be created: Read-only file system\n"
    )
    first = folder / "s.mcap"
    assert prefex(*_session(protocol, first), failpoint="learned:1").killed
    (folder / "s.mcap.lock").unlink()  # a lock a killed prefex left: harmless, not needed here
    before = first.read_bytes()
    resumed = read_only(folder, "session", "--resume", first, "--out", tmp_path / "s-2.mcap")
    assert _one_line(resumed) == (
        f"Error: {first}: crashed, and cannot be salvaged in place (Read-only file system); "
        "nothing was changed: copy the session's files to a folder you can write and resume "
        "there\n"
    )
    assert first.read_bytes() == before and not (tmp_path / "s-2.mcap").exists()
    report = read_only(folder, "analyze", first, "--out", folder / "report")
    assert f"Error: {folder / 'report'}: cannot be written (Read-only file system)" in (
        _one_line(report)
    )
    assert _answers(_finish(folder, "s")) == answers


@pytest.mark.parametrize("errno_name", ["enospc", "efbig"])
def test_the_write_failpoint_gives_the_same_line_where_no_file_system_can_be_mounted(
    errno_name: str, reference: tuple[Path, list[object]], tmp_path: Path
) -> None:
    protocol, answers = reference
    out = tmp_path / "s.mcap"
    run = prefex(*_session(protocol, out), failpoint=f"write@300={errno_name}")
    reason = {"enospc": "No space left on device", "efbig": "File too large"}[errno_name]
    assert _one_line(run).startswith(f"Error: {out}: cannot be written ({reason}); assistance")
    assert _answers(_finish(tmp_path, "s")) == answers
