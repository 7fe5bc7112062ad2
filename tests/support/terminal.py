"""A real pseudo-terminal running the real ``prefex`` command, read through a terminal emulator.

The command's output goes through a pty into pyte (an in-memory VT100/xterm emulator), so a
test sees what the experimenter would see on screen: rich's live panel redrawn in place, not
the stream of escape codes that drew it. Keys are written to the pty as a person types them.
"""

from __future__ import annotations

import fcntl
import os
import pty
import re
import select
import signal
import struct
import sys
import termios
import time
from collections.abc import Sequence
from pathlib import Path

import pyte

PREFEX = [sys.executable, "-m", "prefex_cli"]
REPO = Path(__file__).resolve().parents[2]
#: a control sequence (CSI ... final byte, OSC ... BEL or ST) or a lone escape and its byte
_ESCAPES = re.compile(rb"\x1b\[[0-?]*[ -/]*[@-~]|\x1b\][^\x07\x1b]*(?:\x07|\x1b\\)|\x1b[@-_]")


def _plain(output: bytes) -> str:
    """What ``output`` writes, its escape sequences and carriage returns taken out."""
    return _ESCAPES.sub(b"", output).replace(b"\r", b"").decode("utf-8", "replace")


class Terminal:
    """``prefex ARGS`` (or ``program ARGS``) in a ``columns`` x ``rows`` terminal."""

    def __init__(
        self,
        args: Sequence[str],
        columns: int = 110,
        rows: int = 40,
        program: Sequence[str] = PREFEX,
    ) -> None:
        self.screen = pyte.Screen(columns, rows)
        self.stream = pyte.ByteStream(self.screen)
        self.raw = b""
        env = {**os.environ, "TERM": "xterm-256color", "COLUMNS": str(columns), "LINES": str(rows)}
        pid, fd = pty.fork()
        if pid == 0:  # the child: the real command on the terminal
            # as a shell starts a command: default signal dispositions (an ignored SIGINT is
            # inherited through exec, and Python then keeps it ignored; what a library did to
            # this test process in an earlier test must not decide what Ctrl-C does)
            for number in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP, signal.SIGQUIT):
                signal.signal(number, signal.SIG_DFL)
            os.chdir(REPO)
            os.execvpe(program[0], [*program, *args], env)
        fcntl.ioctl(fd, termios.TIOCSWINSZ, struct.pack("HHHH", rows, columns, 0, 0))
        self.pid, self.fd = pid, fd
        self.status: int | None = None
        self._drawn_from = 0  # wait_for_drawn searches the output from here

    def pump(self, seconds: float = 0.05) -> None:
        """Feed what the command wrote in the next ``seconds`` to the emulator."""
        end = time.monotonic() + seconds
        while True:
            left = end - time.monotonic()
            ready, _, _ = select.select([self.fd], [], [], max(0.0, min(left, 0.05)))
            if ready:
                try:
                    data = os.read(self.fd, 65536)
                except OSError:  # the command exited and the pty closed
                    data = b""
                if data:
                    self.raw += data
                    self.stream.feed(data)
            if left <= 0:
                return

    def text(self) -> str:
        return "\n".join(line.rstrip() for line in self.screen.display)

    def wait_for(self, text: str, timeout_s: float = 60.0) -> str:
        """Pump until ``text`` is on the screen; returns the screen then."""
        deadline = time.monotonic() + timeout_s
        while text not in self.text():
            if time.monotonic() > deadline or self._exited():
                raise AssertionError(f"{text!r} never appeared; the screen:\n{self.text()}")
            self.pump(0.05)
        return self.text()

    def wait_for_drawn(self, text: str, timeout_s: float = 60.0) -> None:
        """Pump until ``text`` has been drawn since the previous call, even if a later frame
        has already replaced it (a phase of a second can come and go between two reads on a
        busy machine). Searches what the command wrote, its escape sequences taken out, so a
        frame counts even when one read holds it and the next frame together."""
        deadline = time.monotonic() + timeout_s
        while text not in _plain(self.raw[self._drawn_from :]):
            if time.monotonic() > deadline or self._exited():
                raise AssertionError(f"{text!r} was never drawn; the screen:\n{self.text()}")
            self.pump(0.05)
        self._drawn_from = len(self.raw)

    def line_with(self, text: str) -> str:
        """The first screen line holding ``text`` ("" when none)."""
        return next((line for line in self.text().splitlines() if text in line), "")

    def press(self, keys: str) -> None:
        os.write(self.fd, keys.encode())

    def wait_exit(self, timeout_s: float = 60.0) -> int:
        deadline = time.monotonic() + timeout_s
        while not self._exited():
            if time.monotonic() > deadline:
                self.kill()
                raise AssertionError(f"the command did not finish; the screen:\n{self.text()}")
            self.pump(0.05)
        self.pump(0.1)
        assert self.status is not None
        return self.status

    def kill(self) -> None:
        if self.status is None:
            os.kill(self.pid, signal.SIGKILL)
            self._exited(block=True)

    def _exited(self, block: bool = False) -> bool:
        if self.status is not None:
            return True
        pid, status = os.waitpid(self.pid, 0 if block else os.WNOHANG)
        if pid:
            self.status = os.waitstatus_to_exitcode(status)
        return self.status is not None
