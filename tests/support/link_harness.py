"""Test harness for the networked exoskeleton: servers (in-process and subprocess), a raw host.

Everything runs on 127.0.0.1 with real sockets. ``RawHost`` is a host that has the key and
speaks the protocol frame by frame, so a test can send exactly the bytes an attacker would.
"""

from __future__ import annotations

import contextlib
import re
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from prefex_cli.clock import Clock
from prefex_cli.errors import LinkLost
from prefex_cli.exo.link.channel import Channel, open_host_channel
from prefex_cli.exo.link.client import NetworkExo
from prefex_cli.exo.link.messages import Ack, Assist, Empty, Error, Heartbeat, Message, SetProfile
from prefex_cli.exo.link.wire import MessageType
from prefex_cli.exo.server.reference_device import FaultRecord
from prefex_cli.exo.server.server import DeviceServer, ServerConfig
from prefex_cli.profiles import TorqueProfile
from prefex_cli.protocol import ProtocolSpec, load_protocol
from prefex_cli.records.telemetry import TelemetryBlock
from prefex_cli.session.device_spec import device_spec

REPO = Path(__file__).resolve().parents[2]
KEY = bytes(range(32))
OTHER_KEY = bytes(reversed(range(32)))
DEMO = load_protocol(REPO / "protocols" / "demo.yaml")
PROFILE = TorqueProfile((7.0, 12.0, 15.0, 7.0, 58.0, 15.0), id=3)


def wait_for(
    predicate: Callable[[], bool],
    timeout_s: float,
    step_s: float = 0.005,
    what: Callable[[], object] | None = None,
) -> float:
    """Seconds until ``predicate()`` held; AssertionError after ``timeout_s`` (showing
    ``what()`` when given, to say what was seen instead)."""
    start = time.monotonic()
    while not predicate():
        if time.monotonic() - start > timeout_s:
            seen = f"; seen: {what()!r}" if what is not None else ""
            raise AssertionError(f"condition not met within {timeout_s} s{seen}")
        time.sleep(step_s)
    return time.monotonic() - start


def collect_telemetry(
    exo: NetworkExo, until: Callable[[TelemetryBlock], bool], timeout_s: float = 10.0
) -> TelemetryBlock:
    """Read ``exo``'s telemetry until ``until(everything read so far)`` holds."""
    blocks: list[TelemetryBlock] = []

    def done() -> bool:
        blocks.append(exo.read_telemetry())
        return until(TelemetryBlock.concat(blocks))

    wait_for(done, timeout_s, step_s=0.02)
    return TelemetryBlock.concat(blocks)


class LoggedServer(DeviceServer):
    """The reference server with the lines it logged kept in ``log_lines``."""

    log_lines: list[str]


@contextmanager
def running_server(
    protocol: ProtocolSpec = DEMO,
    key: bytes = KEY,
    config: ServerConfig = ServerConfig(),
    clock: Clock | None = None,
) -> Iterator[LoggedServer]:
    lines: list[str] = []
    server = LoggedServer(device_spec(protocol), key, config, clock=clock, log=lines.append)
    server.log_lines = lines
    server.start()
    try:
        yield server
    finally:
        server.stop()


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


class ServerProcess:
    """``prefex exo serve`` in a subprocess; ``port`` parsed from its first stdout line."""

    def __init__(self, key_file: Path, port: int = 0, protocol: Path | None = None) -> None:
        command = [
            sys.executable,
            "-c",
            "from prefex_cli.cli.main import main; main()",
            "exo",
            "serve",
            "--key-file",
            str(key_file),
            "--port",
            str(port),
        ]
        if protocol is not None:
            command += ["--protocol", str(protocol)]
        self.process = subprocess.Popen(
            command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
        )
        assert self.process.stdout is not None
        line = self.process.stdout.readline()
        match = re.fullmatch(r"listening on tcp://127\.0\.0\.1:(\d+)\n", line)
        if match is None:
            self.process.kill()
            raise AssertionError(
                f"unexpected first line {line!r}; stderr: "
                f"{self.process.stderr.read() if self.process.stderr else ''}"
            )
        self.port = int(match.group(1))
        self.address = f"tcp://127.0.0.1:{self.port}"

    def kill(self) -> None:
        self.process.kill()
        self.process.wait(timeout=5)

    def stderr(self) -> str:
        self.kill()
        assert self.process.stderr is not None
        return self.process.stderr.read()


class RawHost:
    """A keyed host driving the protocol by hand (heartbeats on a thread, optional)."""

    def __init__(
        self, port: int, key: bytes = KEY, heartbeats: bool = True, name: str = "raw host"
    ) -> None:
        sock = socket.create_connection(("127.0.0.1", port), timeout=10.0)
        self.handshake = open_host_channel(
            sock, key, f"tcp://127.0.0.1:{port}", name, time.monotonic, 10.0
        )
        self.channel: Channel = self.handshake.channel
        self.sent: list[bytes] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._beat, daemon=True)
        if heartbeats:
            self._thread.start()

    def _beat(self) -> None:
        while not self._stop.wait(0.05):
            try:
                self.send(Heartbeat(time.monotonic()))
            except OSError:
                return

    def stop_heartbeats(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join()

    def encode(self, message: Message, empty_type: MessageType | None = None) -> bytes:
        """A frame numbered now but not sent (the channel's next sequence is used up)."""
        frame: list[bytes] = []

        def build() -> bytes:
            frame.append(self.channel.encode(message, empty_type)[1])
            return b""

        self.channel.send_encoded(build)
        return frame[0]

    def send(self, message: Message, empty_type: MessageType | None = None) -> bytes:
        frame: list[bytes] = []

        def build() -> bytes:
            frame.append(self.channel.encode(message, empty_type)[1])
            return frame[0]

        self.channel.send_encoded(build)
        self.sent.append(frame[0])
        return frame[0]

    def send_bytes(self, data: bytes) -> None:
        self.channel.send_encoded(lambda: data)

    @property
    def local_address(self) -> str:
        host, port = self.channel.sock.getsockname()[:2]
        return f"{host}:{port}"

    def reply_to(self, frame: bytes, timeout_s: float = 10.0) -> Ack | Error:
        """The ACK or ERROR answering the frame whose bytes are ``frame``."""
        sequence = int.from_bytes(frame[8:16], "little")
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            received = self.channel.receive(0.1)
            if (
                received is not None
                and isinstance(received[1], Ack | Error)
                and received[1].sequence == sequence
            ):
                return received[1]
        raise AssertionError("no reply")

    def arm(self, profile: TorqueProfile = PROFILE) -> None:
        for message, kind in (
            (Empty(), MessageType.REARM),
            (SetProfile(profile.id, profile.features), None),
            (Assist(True), None),
        ):
            reply = self.reply_to(self.send(message, kind))
            assert isinstance(reply, Ack), reply

    def errors_until_closed(self, timeout_s: float = 10.0) -> list[Error]:
        """Read until the device closes; the ERROR frames it sent on the way."""
        errors: list[Error] = []
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            try:
                received = self.channel.receive(0.1)
            except (LinkLost, OSError):
                return errors
            if received is not None and isinstance(received[1], Error):
                errors.append(received[1])
        raise AssertionError("the device did not close the connection")

    def close(self) -> None:
        self.stop_heartbeats()
        self.channel.close()


def torque_flowing(server: DeviceServer, threshold_nm: float = 1.0) -> bool:
    recent = server.device.recent_telemetry()
    return bool(len(recent)) and bool(np.abs(recent.torque_command_nm[-50:]).max() > threshold_nm)


def zero_torque_since_s(server: DeviceServer) -> float:
    """Device time from which the commanded torque has been exactly zero on both legs."""
    recent = server.device.recent_telemetry()
    moving = np.flatnonzero(np.any(recent.torque_command_nm != 0.0, axis=1))
    if not len(moving):
        return float(recent.time_s[0]) if len(recent) else 0.0
    last = int(moving[-1])
    if last + 1 >= len(recent):
        return float("inf")
    return float(recent.time_s[last + 1])


def settled_after_fault(server: DeviceServer, fault: FaultRecord, margin_s: float = 0.15) -> float:
    """Wait until the device has run ``margin_s`` past the fault; the zero-torque onset."""
    wait_for(lambda: server.clock.now_s() > fault.device_time_s + margin_s, 10.0)
    return zero_torque_since_s(server)


class CuttableLink:
    """A TCP relay on 127.0.0.1 in front of a device: ``cut()`` closes every connection through
    it and refuses new ones (a dropped network) until ``restore()``."""

    def __init__(self, target_port: int) -> None:
        self._target = target_port
        self._listener = socket.create_server(("127.0.0.1", 0))
        self._listener.settimeout(0.05)
        self.port = int(self._listener.getsockname()[1])
        self.address = f"tcp://127.0.0.1:{self.port}"
        self._pairs: list[tuple[socket.socket, socket.socket]] = []
        self._lock = threading.Lock()
        self._cut = threading.Event()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._accept, daemon=True, name="link-relay")
        self._thread.start()

    def cut(self) -> None:
        self._cut.set()
        with self._lock:
            pairs, self._pairs = self._pairs, []
        for pair in pairs:
            for sock in pair:
                with contextlib.suppress(OSError):
                    sock.shutdown(socket.SHUT_RDWR)
                sock.close()

    def restore(self) -> None:
        self._cut.clear()

    def close(self) -> None:
        self._stop.set()
        self.cut()
        self._thread.join(timeout=10.0)
        self._listener.close()

    def _accept(self) -> None:
        while not self._stop.is_set():
            try:
                client, _ = self._listener.accept()
            except TimeoutError:
                continue
            if self._cut.is_set():
                client.close()
                continue
            device = socket.create_connection(("127.0.0.1", self._target), timeout=10.0)
            with self._lock:
                self._pairs.append((client, device))
            for source, sink in ((client, device), (device, client)):
                threading.Thread(target=_pump, args=(source, sink), daemon=True).start()


def _pump(source: socket.socket, sink: socket.socket) -> None:
    source.settimeout(None)
    try:
        while data := source.recv(65536):
            sink.sendall(data)
    except OSError:
        pass
    for sock in (source, sink):
        with contextlib.suppress(OSError):
            sock.shutdown(socket.SHUT_RDWR)
