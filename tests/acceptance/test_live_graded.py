"""Graded answers on the real screen: the real ``prefex session`` of a graded protocol in a
pseudo-terminal read through pyte, answered with the keys 1 to 5 as an experimenter types them.
The keys line and the prompt list the grades, a binary key is refused naming the graded ones, a
change of grade says what it changed from, and the file keeps the grades."""

from __future__ import annotations

from pathlib import Path

import pytest

from prefex_cli.answers import Answer
from prefex_cli.log.reader import read_session
from prefex_cli.session.comparison import GRADED_ANSWER_PROMPT
from tests.support.terminal import Terminal

pytestmark = [pytest.mark.slow, pytest.mark.timeout(300)]

#: 2 comparisons of 1 + 1 + 1 + 4 s (the answer window long enough to type in on a busy
#: machine), graded answers
TINY_GRADED = """
name: tiny-graded
batch: {size: 4}
comparisons: 2
timing: {trial_s: 1.0, gap_s: 1.0, answer_s: 4.0}
learning: {prior_samples: 2000, answers: graded}
"""
KEYS_LINE = (
    "Keys: 1 A clearly, 2 A slightly, 3 about equal, 4 B slightly, 5 B clearly, "
    "R repeat, P pause, Q stop"
)


def _panel(terminal: Terminal) -> str:
    """The panel's lines as one line of words (a long line wraps at the panel's border)."""
    return " ".join(terminal.text().replace("│", " ").split())


def test_graded_keys_on_the_real_screen(tmp_path: Path) -> None:
    protocol = tmp_path / "tiny.yaml"
    protocol.write_text(TINY_GRADED)
    out = tmp_path / "s.mcap"
    terminal = Terminal(["session", "-p", str(protocol), "--subject", "P1", "-o", str(out)])
    try:
        terminal.wait_for("Comparison 1 of 2 · Answer")
        terminal.wait_for(KEYS_LINE)
        assert " ".join(GRADED_ANSWER_PROMPT.split()) in _panel(terminal), terminal.text()
        terminal.press("a")
        terminal.wait_for("Key A: this session takes graded answers")
        assert (
            "Key A: this session takes graded answers, keys 1 A clearly, 2 A slightly, "
            "3 about equal, 4 B slightly, 5 B clearly" in _panel(terminal)
        ), terminal.text()
        terminal.press("1")
        terminal.wait_for("Answer for comparison 1: A (clearly)")
        terminal.press("2")
        terminal.wait_for("Answer for comparison 1: A (slightly) (changed from A (clearly))")
        terminal.wait_for_drawn("Comparison 2 of 2 · Answer")
        terminal.wait_for(KEYS_LINE)
        terminal.press("5")
        terminal.wait_for("Answer for comparison 2: B (clearly)")
        assert terminal.wait_exit() == 0, terminal.text()
    finally:
        terminal.kill()
    data = read_session(out, telemetry=False)
    assert [(r.answer, r.grade) for r in data.learning] == [(Answer.A, 1), (Answer.B, -2)]
