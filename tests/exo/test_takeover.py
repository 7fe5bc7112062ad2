"""End to end over loopback: a real `prefex session` is frozen, another host takes the device.

The session runs in a subprocess on a pseudo-terminal (so its screen is drawn as the
experimenter sees it); the device is the reference server in this process. SIGSTOP freezes
the session for longer than the heartbeat timeout, a second host with the key takes the device
over and assists, SIGCONT wakes the session: its screen must name the other host in one line,
it must not fight it, and after the other host lets go, P reconnects and the session completes.
"""

from __future__ import annotations

import os
import pty
import re
import signal
import struct
import subprocess
import sys
import termios
import threading
from fcntl import ioctl
from pathlib import Path

import pytest

from prefex_cli.exo.link.auth import load_key, write_key_file
from prefex_cli.log.reader import read_session
from prefex_cli.protocol import load_protocol
from prefex_cli.records.events import LinkTakenOver
from tests.support.link_harness import RawHost, running_server, torque_flowing, wait_for

ONE_COMPARISON = """
name: one
batch: {size: 4}
comparisons: 1
timing: {trial_s: 2.0, gap_s: 0.5, answer_s: 0.5}
learning: {prior_samples: 2000}
"""
_ANSI = re.compile(r"\x1b\[[0-9;?]*[A-Za-z]")


class Screen:
    """What a process writes to the terminal it runs on, as plain text."""

    def __init__(self) -> None:
        self.master, self.slave = pty.openpty()
        ioctl(self.slave, termios.TIOCSWINSZ, struct.pack("HHHH", 40, 250, 0, 0))
        self._chunks: list[bytes] = []
        self._thread = threading.Thread(target=self._read, daemon=True)
        self._thread.start()

    def _read(self) -> None:
        while True:
            try:
                data = os.read(self.master, 65536)
            except OSError:  # EIO: the process on the terminal has exited
                return
            if not data:
                return
            self._chunks.append(data)

    @property
    def text(self) -> str:
        return _ANSI.sub("", b"".join(self._chunks).decode("utf-8", errors="replace"))

    @property
    def flat(self) -> str:
        """The text without the panel's side borders, every run of white space one space."""
        return " ".join(self.text.replace("│", " ").split())


@pytest.mark.slow
def test_a_frozen_session_sees_the_takeover_and_resumes_when_told(tmp_path: Path) -> None:
    protocol_path = tmp_path / "one.yaml"
    protocol_path.write_text(ONE_COMPARISON)
    key_file = write_key_file(tmp_path / "lab.key")
    out = tmp_path / "s.mcap"
    key = load_key(key_file)
    screen = Screen()
    with running_server(load_protocol(protocol_path), key) as server:
        session = subprocess.Popen(
            [
                *(sys.executable, "-m", "prefex_cli", "session", "-p", str(protocol_path)),
                *("--exo", server.address, "--key-file", str(key_file)),
                *("--participant", "sim:power", "--seed", "3", "--out", str(out)),
            ],
            stdin=subprocess.PIPE,
            stdout=screen.slave,
            stderr=subprocess.PIPE,
            env={**os.environ, "TERM": "xterm", "COLUMNS": "250"},
        )
        assert session.stdin is not None
        second: RawHost | None = None
        try:
            wait_for(lambda: torque_flowing(server), 60.0)  # trial A of comparison 1
            session.send_signal(signal.SIGSTOP)  # the host freezes
            wait_for(lambda: server.device.heartbeat_stale(), 10.0)
            second = RawHost(server.port, key, name="second")
            second.arm()  # the other host assists the person now
            holder = f"{second.local_address} 'second'"
            session.send_signal(signal.SIGCONT)
            line = (
                f"Another host ({holder}) took over the exoskeleton: session paused. "
                "Stop that host, then press P to reconnect, or Q to quit."
            )  # a notice wraps at the panel's width: read the panel's lines as one text
            wait_for(lambda: line in screen.flat, 20.0, what=lambda: screen.text[-2000:])
            assert any(
                f"takeover: {holder} replaced the silent host 127.0.0.1:" in entry
                for entry in server.log_lines
            )
            # the frozen host did not fight the new one: it still assists, armed, and no
            # other host has authenticated since
            wait_for(lambda: torque_flowing(server), 10.0)
            assert server.device.state.name == "ARMED"
            authenticated = [entry for entry in server.log_lines if "] authenticated " in entry]
            assert authenticated[-1].endswith(f"authenticated {holder}")
            second.close()
            second = None
            wait_for(lambda: not server.connected, 10.0)
            session.stdin.write(b"p")  # the experimenter: reconnect
            session.stdin.flush()
            assert session.wait(timeout=120) == 0, session.stderr.read() if session.stderr else ""
        finally:
            if second is not None:
                second.close()
            if session.poll() is None:
                session.send_signal(signal.SIGCONT)
                session.kill()
            os.close(screen.slave)
    data = read_session(out)
    kinds = [event.kind for event in data.events]
    taken = [event.data for event in data.events if event.kind == "link_taken_over"]
    assert taken == [LinkTakenOver(holder)]
    assert kinds.index("link_lost") < kinds.index("link_taken_over") < kinds.index("link_restored")
    assert [record.comparison for record in data.learning] == [1]
    assert f"Session written to {out}" in screen.text
