"""Interrupted study days in real time: over TCP to ``prefex exo serve``, on the real clock with
protocols/demo.yaml, and stopped with Q in every phase of one session, each continued with
nothing but ``--resume`` and ``--out`` and compared with an uninterrupted run of the same seeds.

The three days run side by side (they mostly wait on the clock), in one module fixture.
"""

from __future__ import annotations

import os
import signal
import subprocess
import time
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import pytest

from prefex_cli.exo.link.auth import write_key_file
from prefex_cli.log.chain import SessionChain, read_chain
from prefex_cli.log.reader import read_session
from prefex_cli.records.session import ClockKind, ExoKind
from tests.support.link_harness import ServerProcess
from tests.support.study_day import PREFEX, REPO, SEEDS, Run, prefex
from tests.support.terminal import Terminal

pytestmark = [pytest.mark.slow, pytest.mark.timeout(900)]

TINY = """
name: tiny
batch: {size: 6}
comparisons: 2
timing: {trial_s: 2.0, gap_s: 1.0, answer_s: 1.0}
familiarization: {duration_s: 2.0}
learning: {prior_samples: 4000}
"""
DEMO = REPO / "protocols" / "demo.yaml"


@dataclass
class Day:
    runs: list[Run] = field(default_factory=list)
    segments: list[Path] = field(default_factory=list)
    screens: list[str] = field(default_factory=list)

    def chain(self) -> SessionChain:
        return read_chain(self.segments[-1])


def _reference(protocol: Path, out: Path, *extra: str) -> SessionChain:
    run = prefex("session", "-p", protocol, "--subject", "REF", *SEEDS, "--fast", "-o", out, *extra)
    assert run.returncode == 0, run.stderr
    return read_chain(out)


def _tcp_day(folder: Path, protocol: Path, failpoint: str) -> Day:
    key = folder / "lab.key"
    write_key_file(key)
    server = ServerProcess(key, protocol=protocol)
    day = Day()
    first = folder / "t.mcap"
    try:
        args: list[str | Path] = ["session", "-p", protocol, "--subject", "T1", *SEEDS]
        args += ["--exo", server.address]
        day.runs.append(prefex(*args, "--key-file", key, "-o", first, failpoint=failpoint))
        day.segments.append(first)
        second = folder / "t-2.mcap"
        day.runs.append(prefex("session", "--resume", first, "--out", second))
        day.segments.append(second)
    finally:
        server.kill()
    return day


def _real_clock_day(folder: Path) -> Day:
    """demo.yaml in real time, killed from outside (SIGKILL) during its second comparison."""
    first = folder / "d.mcap"
    args = [*PREFEX, "session", "-p", str(DEMO), "--subject", "D1", *SEEDS, "-o", str(first)]
    process = subprocess.Popen(args, cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:  # until the first answer is learned and synced
        if first.exists() and _learned(first) >= 1:
            break
        time.sleep(0.2)
    time.sleep(4.0)  # into comparison 2 (14 s each): trial A or the gap
    os.kill(process.pid, signal.SIGKILL)
    process.wait(timeout=30)
    day = Day([Run(tuple(args), process.returncode, "", "")], [first])
    second = folder / "d-2.mcap"
    day.runs.append(prefex("session", "--resume", first, "--out", second))
    day.segments.append(second)
    return day


def _learned(path: Path) -> int:
    try:
        return len(read_session(path, telemetry=False).learning)
    except Exception:  # the first flush may not be out yet
        return 0


def _q_in_every_phase(folder: Path, protocol: Path) -> Day:
    """One session stopped with Q in the familiarization walk, then in trial A, off, trial B
    and the answer of comparison 1, each time resumed in a real terminal with --resume/--out."""
    day = Day()
    first = folder / "q.mcap"
    waits = [
        "Familiarization ·",
        "Comparison 1 of 2 · Trial A",
        "Comparison 1 of 2 · Off",
        "Comparison 1 of 2 · Trial B",
        "Comparison 1 of 2 · Answer",
    ]
    args = [
        "session",
        "-p",
        str(protocol),
        "--subject",
        "Q1",
        *SEEDS,
        "--familiarize",
        "-o",
        str(first),
    ]
    for number, text in enumerate([*waits, None]):
        out = first if number == 0 else folder / f"q-{number + 1}.mcap"
        if number:
            args = ["session", "--resume", str(day.segments[-1]), "--out", str(out)]
        terminal = Terminal(args, columns=300)
        try:
            if text is not None:
                # drawn, not still on screen: under load the 1 s answer phase can pass between
                # two reads, and then Q lands in the next phase, which this day also allows
                terminal.wait_for_drawn(text)
                terminal.press("q")
            code = terminal.wait_exit(timeout_s=120)
        finally:
            terminal.kill()
        day.screens.append(terminal.text())
        day.runs.append(Run(tuple(args), code, terminal.text(), ""))
        day.segments.append(out)
    return day


@dataclass(frozen=True)
class RealTimeStudy:
    tiny: SessionChain
    demo: SessionChain
    days: dict[str, Day]


@pytest.fixture(scope="module")
def study(tmp_path_factory: pytest.TempPathFactory) -> Iterator[RealTimeStudy]:
    root = tmp_path_factory.mktemp("real-time")
    protocol = root / "tiny.yaml"
    protocol.write_text(TINY)
    tiny = _reference(protocol, root / "ref-tiny.mcap")
    demo = _reference(DEMO, root / "ref-demo.mcap")
    for name in ("tcp-trial-b", "tcp-learned", "real-clock", "q"):
        (root / name).mkdir()
    with ThreadPoolExecutor(max_workers=4) as pool:
        jobs = {
            "tcp-trial-b": pool.submit(_tcp_day, root / "tcp-trial-b", protocol, "mid:trial_b:1"),
            "tcp-learned": pool.submit(_tcp_day, root / "tcp-learned", protocol, "learned:1"),
            "real-clock": pool.submit(_real_clock_day, root / "real-clock"),
            "q": pool.submit(_q_in_every_phase, root / "q", protocol),
        }
        days = {name: job.result() for name, job in jobs.items()}
    yield RealTimeStudy(tiny, demo, days)


def _same_session(chain: SessionChain, reference: SessionChain, subject: str) -> None:
    assert {s.subject for s in chain.segments} == {subject}
    assert chain.complete
    assert chain.answers() == reference.answers()
    final, expected = chain.final, reference.final
    assert final is not None and expected is not None
    assert (final.weights_mean, final.p_best, final.preferred_id) == (
        expected.weights_mean,
        expected.p_best,
        expected.preferred_id,
    )


@pytest.mark.parametrize("name", ["tcp-trial-b", "tcp-learned"])
def test_a_host_killed_over_tcp_resumes_on_the_same_device(study: RealTimeStudy, name: str) -> None:
    day = study.days[name]
    assert day.runs[0].killed and day.runs[1].returncode == 0, day.runs[1].stderr
    chain = day.chain()
    _same_session(chain, study.tiny, "T1")
    recorded = [s.metadata.exo for s in chain.segments]
    assert {e.kind for e in recorded} == {ExoKind.TCP}
    assert len({e.address for e in recorded}) == 1  # the same device, inherited
    assert {s.metadata.clock for s in chain.segments} == {ClockKind.REAL}
    assert (
        read_session(day.segments[0], telemetry=False).salvaged_from
        == str(day.segments[0]) + ".crashed"
    )


def test_a_real_clock_session_on_the_demo_protocol_killed_and_resumed(
    study: RealTimeStudy,
) -> None:
    day = study.days["real-clock"]
    assert day.runs[0].killed and day.runs[1].returncode == 0, day.runs[1].stderr
    chain = day.chain()
    _same_session(chain, study.demo, "D1")
    assert len(chain.segments) == 2 and chain.lost_ends == (str(day.segments[0]),)
    first, second = chain.segments
    assert second.metadata.origin_ns > first.metadata.origin_ns  # wall time, in order
    validation = prefex(
        "validate", day.segments[0], "-o", day.segments[0].with_name("v.mcap"), "--fast"
    )
    assert validation.returncode == 0, validation.stderr
    source = read_session(day.segments[0].with_name("v.mcap")).metadata.validation
    final = study.demo.final
    assert source is not None and final is not None and source.preferred_id == final.preferred_id


def test_q_in_every_phase_then_resume_is_one_session(study: RealTimeStudy) -> None:
    day = study.days["q"]
    assert [run.returncode for run in day.runs] == [1, 1, 1, 1, 1, 0]
    for screen in day.screens[:-1]:
        flat = " ".join(screen.split())
        assert "Stopped: aborted by the experimenter (Q). Assistance is off" in flat
        assert "To continue: prefex session --resume" in flat and "Error" not in flat
    chain = day.chain()
    assert len(chain.segments) == 6
    _same_session(chain, study.tiny, "Q1")
    assert chain.lost_ends == ()  # Q closes every file cleanly
