"""One writer per session: a second --resume is refused in one line naming the process that
holds the session's lock; a lock left by a killed prefex is taken over; a validation file is
refused before anything touches it; analyze of a forked chain analyzes the branch that goes on.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest

from prefex_cli.errors import SessionFileError
from prefex_cli.log.chain import read_chain
from prefex_cli.log.lock import lock_path, lock_session
from tests.support.study_day import FAST_PROTOCOL, PREFEX, REPO, SEEDS, prefex

HELD = re.compile(
    r"Error: (?P<file>\S+): this session is being written by prefex process (?P<pid>\d+), "
    r"since \d{4}-\d\d-\d\d \d\d:\d\d:\d\d UTC; one writer per session: let it finish or stop "
    r"it, then run the command again\n"
)


def _crashed_session(folder: Path, subject: str = "L1", point: str = "learned:1") -> Path:
    protocol = folder / "p.yaml"
    protocol.write_text(FAST_PROTOCOL)
    first = folder / "l.mcap"
    run = prefex(
        "session", "-p", protocol, "--subject", subject, *SEEDS, "--fast", "-o", first,
        failpoint=point,
    )  # fmt: skip
    assert run.killed, run.stderr
    return first


def _start(*args: str | Path) -> subprocess.Popen[str]:
    env = {k: v for k, v in os.environ.items() if k != "PREFEX_FAILPOINT"}
    return subprocess.Popen(
        [*PREFEX, *(str(a) for a in args)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        cwd=REPO,
    )


@pytest.mark.slow
def test_a_second_resume_of_one_session_is_refused_in_ten_of_ten_races(tmp_path: Path) -> None:
    crashed = _crashed_session(tmp_path)
    refused = 0
    for race in range(10):
        folder = tmp_path / f"race{race}"
        folder.mkdir()
        first = folder / "l.mcap"
        shutil.copyfile(crashed, first)
        both = [_start("session", "--resume", first, "--out", folder / f"l-{n}.mcap") for n in "ab"]
        done = [(p, *p.communicate(timeout=120)) for p in both]
        winners = [p for p, _, _ in done if p.returncode == 0]
        losers = [(p, err) for p, _, err in done if p.returncode != 0]
        assert len(winners) == 1 and len(losers) == 1, [err for _, _, err in done]
        (_, message), winner = losers[0], winners[0]
        held = HELD.fullmatch(message)
        assert held is not None, message
        assert held["file"] == str(first) and int(held["pid"]) == winner.pid
        refused += 1
        chain = read_chain(first)  # one chain, not a fork
        assert len(chain.segments) == 2 and chain.complete
        assert not lock_path(first).exists()  # the winner removed its lock when done
    assert refused == 10


def test_a_resume_while_the_lock_is_held_is_refused_and_touches_nothing(tmp_path: Path) -> None:
    first = _crashed_session(tmp_path)
    before = first.read_bytes()
    with lock_session(first):  # this test process holds the session, as a running resume would
        run = prefex("session", "--resume", first, "--out", tmp_path / "l-2.mcap")
    held = HELD.fullmatch(run.stderr)
    assert run.returncode == 1 and held is not None, run.stderr
    assert int(held["pid"]) == os.getpid()
    assert first.read_bytes() == before  # not salvaged: the holder owns the files
    assert sorted(p.name for p in tmp_path.iterdir()) == ["l.mcap", "p.yaml"]


def test_a_stale_lock_of_a_killed_prefex_is_taken_over(tmp_path: Path) -> None:
    first = _crashed_session(tmp_path)  # killed with SIGKILL: its lock file is left behind
    stale = lock_path(first).read_text().split("\n")[0]
    assert stale.isdigit()
    second = tmp_path / "l-2.mcap"
    run = prefex("session", "--resume", first, "--out", second, failpoint="learned:3")
    assert run.killed  # a kill -9 while resuming: its lock is stale in turn
    assert f"Took over the session's lock from prefex process {stale}, which is no longer " in (
        run.stdout
    )
    again = prefex("session", "--resume", second, "--out", tmp_path / "l-3.mcap")
    assert again.returncode == 0, again.stderr
    assert "Took over the session's lock from prefex process" in again.stdout
    chain = read_chain(first)
    assert chain.complete and [r.comparison for r in chain.learning] == [1, 2, 3, 4]
    assert not lock_path(first).exists()


def test_the_lock_is_exclusive_within_one_process_too(tmp_path: Path) -> None:
    first = tmp_path / "x.mcap"
    with lock_session(first), pytest.raises(SessionFileError) as caught:
        lock_session(first)
    assert str(caught.value) == (
        f"{first}: this session is being written by prefex process {os.getpid()}, since "
        f"{caught.value.message.split('since ')[1].split(';')[0]}; one writer per session: let "
        "it finish or stop it, then run the command again"
    )
    with lock_session(first):  # released: free again
        pass


def test_resuming_a_crashed_validation_file_is_refused_before_touching_it(tmp_path: Path) -> None:
    protocol = tmp_path / "p.yaml"
    protocol.write_text(FAST_PROTOCOL)
    session = tmp_path / "s.mcap"
    assert prefex("session", "-p", protocol, *SEEDS, "--fast", "-o", session).returncode == 0
    validation = tmp_path / "v.mcap"
    run = prefex("validate", session, "--out", validation, failpoint="mid:trial_a:2")
    assert run.killed
    before = validation.read_bytes()
    resumed = prefex("session", "--resume", validation, "--out", tmp_path / "v-2.mcap")
    assert resumed.stderr == (
        f"Error: {validation}: is a validation file; only a learning session can be resumed\n"
    )
    assert validation.read_bytes() == before
    assert not (tmp_path / "v.mcap.crashed").exists()


def test_analyze_of_a_forked_chain_reports_the_fork_and_analyzes_the_branch_that_goes_on(
    tmp_path: Path,
) -> None:
    folder = tmp_path / "day"
    folder.mkdir()
    first = _crashed_session(folder, "F1")
    # the fork two resumes at once made before the lock: two segment-1 files continuing l.mcap
    assert prefex("session", "--resume", first, "--out", folder / "l-a.mcap",
                  failpoint="learned:2").killed  # fmt: skip
    (folder / "l-a.mcap").rename(tmp_path / "l-a.mcap")
    done = prefex("session", "--resume", first, "--out", folder / "l-b.mcap")
    assert done.returncode == 0, done.stderr
    (tmp_path / "l-a.mcap").rename(folder / "l-a.mcap")
    run = prefex("analyze", folder, "--out", tmp_path / "report")
    assert run.returncode == 0, run.stderr
    a, b, f = folder / "l-a.mcap", folder / "l-b.mcap", folder / "l.mcap"
    assert (
        f"Warning: subject F1: the session forked: {f} is continued by {a} and {b} (two "
        f"resumes at once); analyzed the branch that continues ({f}, {b}), left out {a}\n"
    ) in run.stderr + run.stdout
    assert "Analyzed 1 subject(s) from 2 file(s): F1" in run.stdout
