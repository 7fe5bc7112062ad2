"""The terminal harness itself, on a real pseudo-terminal: what a test may ask of the screen."""

from __future__ import annotations

import sys
import time

import pytest

from tests.support.terminal import Terminal

#: a phase drawn, then at once drawn over (as a short phase passes between two reads)
FLEETING = (
    "import sys, time\n"
    "sys.stdout.write('\\x1b[1mComparison 1\\x1b[0m \\u00b7 \\x1b[36mAnswer\\x1b[0m')\n"
    "sys.stdout.write('\\r\\x1b[2KComparison 2 \\u00b7 Trial A\\n')\n"
    "sys.stdout.flush()\n"
    "time.sleep(30)\n"
)


def test_a_frame_already_drawn_over_still_counts_as_drawn() -> None:
    terminal = Terminal(["-c", FLEETING], program=[sys.executable])
    try:
        terminal.wait_for("Comparison 2 · Trial A")
        time.sleep(0.2)
        assert "Answer" not in terminal.text()  # the screen no longer shows it...
        with pytest.raises(AssertionError, match="never appeared"):
            terminal.wait_for("Comparison 1 · Answer", timeout_s=0.3)
        terminal.wait_for_drawn("Comparison 1 · Answer")  # ...but it was drawn
        with pytest.raises(AssertionError, match="was never drawn"):  # once: not again
            terminal.wait_for_drawn("Comparison 1 · Answer", timeout_s=0.3)
    finally:
        terminal.kill()
