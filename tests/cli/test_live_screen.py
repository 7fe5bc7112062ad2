"""The live screen, as the experimenter sees it: the real command in a real pseudo-terminal,
read through a terminal emulator. Real time, so each test walks a short protocol."""

from __future__ import annotations

import re
import time
from pathlib import Path

import pytest

from prefex_cli.answers import Answer
from prefex_cli.log.reader import read_session
from tests.support.terminal import Terminal

TINY = """
name: tiny
batch: {size: 4}
comparisons: 2
timing: {trial_s: 3.0, gap_s: 1.0, answer_s: 2.0}
learning: {prior_samples: 2000}
"""

pytestmark = pytest.mark.slow


def _protocol(tmp_path: Path) -> Path:
    path = tmp_path / "tiny.yaml"
    path.write_text(TINY)
    return path


def _header(terminal: Terminal) -> str:
    return terminal.line_with(" left")


def _left(header: str) -> str:
    match = re.search(r"· (\d+:\d\d) left", header)
    assert match, header
    return match.group(1)


def test_the_screen_says_what_is_on_and_drops_what_is_stale(tmp_path: Path) -> None:
    out = tmp_path / "live.mcap"
    terminal = Terminal(
        ["session", "-p", str(_protocol(tmp_path)), "--subject", "P1", "-o", str(out)]
    )
    try:
        terminal.wait_for("Comparison 1 of 2 · Trial A")
        header = _header(terminal)
        assert re.search(
            r"Comparison 1 of 2 · Trial A · 0:0\d left · profile #\d on · "
            r"session 0:\d\d left",
            header,
        ), header
        terminal.press("a")
        terminal.wait_for(
            "Key A: answers are taken in the Answer phase, after trial B (now: Trial A)"
        )
        # pause: the header says so, assistance is off, the countdowns stand still
        terminal.press("p")
        terminal.wait_for("PAUSED")
        paused = _header(terminal)
        assert "· PAUSED ·" in paused and "assistance off" in paused
        assert "Keys: P continue, Q stop" in terminal.text()
        terminal.pump(1.5)
        assert _left(_header(terminal)) == _left(paused)
        terminal.press("r")
        terminal.wait_for("Paused: key R not acted on; P continues, Q quits")
        terminal.press("p")
        terminal.pump(0.5)
        assert "PAUSED" not in _header(terminal)
        # the answer phase: its prompt, the answer and a change of it
        terminal.wait_for("Comparison 1 of 2 · Answer")
        assert "Ask the participant: A or B?" in terminal.text()
        assert "Key A: answers are taken" not in terminal.text()  # went with trial A
        terminal.press("a")
        terminal.wait_for("Answer for comparison 1: A")
        terminal.press("b")
        terminal.wait_for("Answer for comparison 1: B (changed from A)")
        # the next comparison: the last phase's prompt and answer are gone
        terminal.wait_for("Comparison 2 of 2 · Trial A")
        text = terminal.text()
        assert "Ask the participant" not in text and "Answer for comparison 1" not in text
        assert "preferred #" in text and "most likely best:" in text
        # R then P at once in the answer phase: the repeat starts paused, nothing lost
        terminal.wait_for("Comparison 2 of 2 · Answer")
        terminal.press("rp")
        terminal.wait_for("repeat 1")
        terminal.wait_for("PAUSED")
        assert "Trial A" in _header(terminal) and "assistance off" in _header(terminal)
        terminal.press("p")
        terminal.wait_for("Comparison 2 of 2 · Answer")
        terminal.press("=")
        assert terminal.wait_exit() == 0, terminal.text()
    finally:
        terminal.kill()
    assert f"Session written to {out}" in terminal.text()
    assert [r.answer for r in read_session(out).learning] == [Answer.B, Answer.EQUAL]


def test_q_stops_with_the_exact_resume_command_and_resume_continues(tmp_path: Path) -> None:
    protocol = _protocol(tmp_path)
    out = tmp_path / "s.mcap"
    args = ["session", "-p", str(protocol), "--subject", "P2", "-o", str(out), "--seed", "3"]
    first = Terminal(args, columns=400)  # wide: the resume command is one line
    try:
        first.wait_for("Comparison 1 of 2 · Answer")
        first.press("b")
        first.wait_for("Comparison 2 of 2 · Trial A")
        first.press("q")
        assert first.wait_exit() == 1
    finally:
        first.kill()
    flat = " ".join(first.text().split())
    command = f"prefex session --resume {out} --out {tmp_path / 's-2.mcap'}"
    assert (
        f"Stopped: aborted by the experimenter (Q). Assistance is off and {out} is closed (1 of "
        f"2 comparisons answered). To continue: {command}" in flat
    )
    assert "Error" not in flat
    second = Terminal(["session", "--resume", str(out), "--out", str(tmp_path / "s-2.mcap")])
    try:
        second.wait_for("Resuming P2's session: 1 answer replayed, continuing at comparison 2")
        second.wait_for("Comparison 2 of 2 · Answer")
        second.press("a")
        assert second.wait_exit() == 0, second.text()
    finally:
        second.kill()
    segment = read_session(tmp_path / "s-2.mcap")
    assert segment.subject == "P2" and segment.metadata.segment.index == 1
    assert [r.comparison for r in segment.learning] == [2]


def test_ctrl_c_stops_the_demo_within_a_second(tmp_path: Path) -> None:
    # 30 subjects: the day still has many seconds to go when the first is done, even when this
    # test's worker reads the terminal late on a busy machine (with 6 it could be over)
    terminal = Terminal(["demo", "--subjects", "30", "--out", str(tmp_path / "day")])
    try:
        terminal.wait_for("S1 (")  # the first subject done, the others under way
        pressed = time.monotonic()
        terminal.press("\x03")
        assert terminal.wait_exit(timeout_s=30) == 130
        assert time.monotonic() - pressed < 1.0
    finally:
        terminal.kill()
    assert "Stopped: interrupted (Ctrl-C)." in terminal.text()
