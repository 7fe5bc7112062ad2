"""The reference device in a process of its own, asked over a pipe what it saw.

A device and a host are different machines, so a test or bench that loads one of them (a
flood of connections, say) must not let that load take the other's interpreter lock.
``DeviceProcess`` starts a ``DeviceServer`` in a fresh interpreter (``spawn``: nothing of the
parent's threads or locks is copied) and answers ``connected``, ``session()`` and ``log()``.
"""

from __future__ import annotations

import multiprocessing
from dataclasses import dataclass
from multiprocessing.connection import Connection
from types import TracebackType
from typing import Any

import numpy as np

from prefex_cli.exo.server.server import DeviceServer, ServerConfig
from prefex_cli.protocol import ProtocolSpec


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
    server = DeviceServer(protocol, key, ServerConfig(), log=lines.append).start()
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
        context = multiprocessing.get_context("spawn")
        self._control, child = context.Pipe()
        self._process = context.Process(target=_serve, args=(protocol, key, child), daemon=True)
        self.port = 0

    @property
    def address(self) -> str:
        return f"tcp://127.0.0.1:{self.port}"

    def __enter__(self) -> DeviceProcess:
        self._process.start()
        self.port = int(self._receive(30.0))
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        value: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        if self._process.is_alive():
            self._control.send("stop")
            if self._control.poll(10.0):
                self._control.recv()
        self._process.join(timeout=10.0)
        if self._process.is_alive():
            self._process.kill()

    @property
    def connected(self) -> bool:
        return bool(self._ask("connected"))

    def session(self) -> SessionReport:
        report = self._ask("session")
        assert isinstance(report, SessionReport)
        return report

    def log(self) -> list[str]:
        return list(self._ask("log"))

    def _ask(self, command: str) -> Any:
        self._control.send(command)
        return self._receive(10.0)

    def _receive(self, timeout_s: float) -> Any:
        if not self._control.poll(timeout_s):
            raise AssertionError(f"the device process did not answer within {timeout_s:g} s")
        return self._control.recv()
