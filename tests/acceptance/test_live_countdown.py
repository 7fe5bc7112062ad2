"""The live screen's countdowns in a real terminal, in real time: the real ``prefex session``
in a pseudo-terminal read through pyte, paused, answered late, the late answer changed in its
grace period. Whatever moment the screen is read at, the session's time left is the phase's
time left plus the later phases at their protocol lengths (whole seconds here, so the two
rounded-up countdowns differ by exactly that); paused or waiting for a late answer, both stand
still."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from prefex_cli.answers import Answer
from prefex_cli.log.reader import read_session
from prefex_cli.records.events import AnswerChanged, AnswerTaken, PhaseStart
from prefex_cli.session.comparison import LATE_ANSWER_GRACE_S, LATE_ANSWER_PROMPT
from tests.support.terminal import Terminal, _plain

pytestmark = [pytest.mark.slow, pytest.mark.timeout(300)]

#: 2 comparisons of 2 + 1 + 2 + 2 = 7 s
TINY = """
name: tiny
batch: {size: 4}
comparisons: 2
timing: {trial_s: 2.0, gap_s: 1.0, answer_s: 2.0}
learning: {prior_samples: 2000}
"""
#: what the session still takes after each phase of comparison 1 and of comparison 2
AFTER = {
    (1, "Trial A"): 12,
    (1, "Off"): 11,
    (1, "Trial B"): 9,
    (1, "Answer"): 7,
    (2, "Trial A"): 5,
    (2, "Off"): 4,
    (2, "Trial B"): 2,
    (2, "Answer"): 0,
}
_HEADER = re.compile(
    r"Comparison (\d) of 2 · (Trial A|Off|Trial B|Answer)( · PAUSED)? · (\d+):(\d\d) left · "
    r".* · session (\d+):(\d\d) left"
)


def _read(terminal: Terminal) -> tuple[int, str, bool, int, int] | None:
    """(comparison, phase, paused, phase left s, session left s) as the screen shows them."""
    match = _HEADER.search(terminal.line_with("session "))
    if match is None:
        return None
    number, phase, paused, pm, ps, sm, ss = match.groups()
    return int(number), phase, bool(paused), int(pm) * 60 + int(ps), int(sm) * 60 + int(ss)


def _consistent(terminal: Terminal) -> tuple[int, str, bool, int, int]:
    """The header now, its two countdowns checked against each other. A read can fall between
    the writes of one frame, so a torn header is read again (a wrong figure stays wrong for
    the whole phase: a few reads a twentieth of a second apart see it every time)."""
    for _ in range(5):
        shown = _read(terminal)
        if shown is not None:
            number, phase, _, phase_left, session_left = shown
            if session_left == phase_left + AFTER[(number, phase)]:
                return shown
        terminal.pump(0.05)
    raise AssertionError(
        f"{shown}: the session's time left is not the phase's plus the rest:\n{terminal.text()}"
    )


def test_the_countdowns_through_a_pause_a_late_answer_and_its_grace(tmp_path: Path) -> None:
    protocol = tmp_path / "tiny.yaml"
    protocol.write_text(TINY)
    out = tmp_path / "s.mcap"
    terminal = Terminal(["session", "-p", str(protocol), "--subject", "P1", "-o", str(out)])
    try:
        terminal.wait_for("Comparison 1 of 2 · Trial A")
        _consistent(terminal)
        terminal.press("p")
        terminal.wait_for("PAUSED")
        paused = _consistent(terminal)
        terminal.pump(1.5)
        assert _consistent(terminal) == paused  # both countdowns stand still
        terminal.press("p")
        # after the pause, each phase goes on from where the pause left it
        for phase in ("Off", "Trial B", "Answer"):  # (a busy machine may read a phase late)
            terminal.wait_for_drawn(f"Comparison 1 of 2 · {phase}")
            assert _consistent(terminal)[4] <= paused[4]
        # the answer window runs out: 0:00 left, the session's 0:07 stands still
        terminal.wait_for("Answer · 0:00 left")
        assert _consistent(terminal)[3:] == (0, 7)
        terminal.pump(1.5)
        assert _consistent(terminal)[3:] == (0, 7)
        late_from = len(terminal.raw)
        terminal.press("a")  # late: the window opens for the grace period
        terminal.wait_for("Answer for comparison 1: A")
        # the answer is drawn as the key is read, the grace's prompt with the frame after it
        terminal.wait_for("Answer taken after the window")
        inside = " ".join(terminal.text().replace("│", " ").split())  # the panel's lines
        assert " ".join(LATE_ANSWER_PROMPT.split()) in inside, terminal.text()
        number, phase, _, grace_left, _ = _consistent(terminal)
        assert (number, phase) == (1, "Answer") and 1 <= grace_left <= LATE_ANSWER_GRACE_S
        terminal.press("b")  # changed within the grace period
        terminal.wait_for_drawn("Answer for comparison 1: B (changed from A)")
        # every frame of the 2 s grace counted from its start: never 0:03
        assert "Answer · 0:03 left" not in _plain(terminal.raw[late_from:])
        terminal.wait_for_drawn("Comparison 2 of 2 · Trial A")
        _consistent(terminal)
        terminal.wait_for("Comparison 2 of 2 · Answer")
        _consistent(terminal)
        terminal.press("=")
        assert terminal.wait_exit() == 0, terminal.text()
    finally:
        terminal.kill()
    data = read_session(out)
    assert [r.answer for r in data.learning] == [Answer.B, Answer.EQUAL]
    assert [e.data.comparison for e in data.events if isinstance(e.data, AnswerChanged)] == [1]
    taken = next(e for e in data.events if isinstance(e.data, AnswerTaken))
    second = next(
        e for e in data.events if isinstance(e.data, PhaseStart) and e.data.comparison == 2
    )
    assert (second.time_ns - taken.time_ns) / 1e9 == pytest.approx(LATE_ANSWER_GRACE_S, abs=0.3)
