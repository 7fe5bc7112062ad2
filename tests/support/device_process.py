"""The reference device in a process of its own, asked over a pipe what it saw.

A device and a host are different machines, so a test or bench that loads one of them (a
flood of connections, say) must not let that load take the other's interpreter lock.
``DeviceProcess`` starts a ``DeviceServer`` in a fresh interpreter (``spawn``: nothing of the
parent's threads or locks is copied) and answers ``connected``, ``session()`` and ``log()``.
"""

from __future__ import annotations

import socket
import time
from dataclasses import dataclass
from multiprocessing.connection import Connection
from types import TracebackType

import numpy as np

from prefex_cli.errors import DeviceError
from prefex_cli.exo.link.channel import open_host_channel
from prefex_cli.exo.server.server import DeviceServer, ServerConfig
from prefex_cli.protocol import ProtocolSpec
from prefex_cli.session.device_spec import device_spec
from tests.support.piped_process import PipedProcess


@dataclass(frozen=True)
class SessionReport:
    """What the device saw of the current host: the largest gap between its heartbeats, every
    fault so far (``StateReason`` names, oldest first), and the largest torque it commanded
    in its last 50 samples (N·m)."""

    heartbeat_gap_s: float
    faults: tuple[str, ...]
    recent_torque_nm: float


def _serve(protocol: ProtocolSpec, key: bytes, control: Connection) -> None:
    lines: list[str] = []
    server = DeviceServer(device_spec(protocol), key, ServerConfig(), log=lines.append).start()
    control.send(server.port)
    while True:
        command = control.recv()
        if command == "connected":
            control.send(server.connected)
        elif command == "session":
            device = server.device
            recent = device.recent_telemetry().torque_command_nm[-50:]
            control.send(
                SessionReport(
                    float(device.largest_heartbeat_gap_s),
                    tuple(f.reason.name for f in device.faults),
                    float(np.abs(recent).max()) if len(recent) else 0.0,
                )
            )
        elif command == "log":
            control.send(list(lines))
        else:
            server.stop()
            control.send(None)
            return


class DeviceProcess:
    """``with DeviceProcess(protocol, key) as device:`` then connect to ``device.address``."""

    def __init__(self, protocol: ProtocolSpec, key: bytes) -> None:
        self._child = PipedProcess(_serve, (protocol, key), "device process")
        self.key = key
        self.port = 0

    @property
    def address(self) -> str:
        return f"tcp://127.0.0.1:{self.port}"

    def __enter__(self) -> DeviceProcess:
        self._child.start()
        self.port = int(self._child.receive(30.0))
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        value: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        self._child.stop()

    @property
    def connected(self) -> bool:
        return bool(self._child.ask("connected"))

    def wait_free(self, timeout_s: float = 10.0) -> bool:
        """Wait until no host holds the device (a host that just closed may still); False if
        one still does after ``timeout_s``."""
        deadline = time.monotonic() + timeout_s
        while self.connected:
            if time.monotonic() > deadline:
                return False
            time.sleep(0.01)
        return True

    def session(self) -> SessionReport:
        report = self._child.ask("session")
        assert isinstance(report, SessionReport)
        return report

    def log(self) -> list[str]:
        return list(self._child.ask("log"))

    def handshake_s(self, timeout_s: float) -> float | None:
        """Seconds from connect() to the device's verified AUTH, None if refused, closed or
        slower than ``timeout_s``."""
        started = time.monotonic()
        try:
            sock = socket.create_connection(("127.0.0.1", self.port), timeout=timeout_s)
            handshake = open_host_channel(
                sock, self.key, self.address, "honest", time.monotonic, timeout_s
            )
        except (OSError, DeviceError):
            return None
        elapsed = time.monotonic() - started
        handshake.channel.close()
        return elapsed
