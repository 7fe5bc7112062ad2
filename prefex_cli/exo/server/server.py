"""The reference device server: the simulated exoskeleton behind the real wire protocol.

Threads: the gatekeeper (gatekeeper.py) accepts connections and runs every handshake in one
selector loop, under a pre-authentication budget a flood cannot exhaust; one thread ticks the
device every ``telemetry_period_s`` (simulate to now, send a TELEMETRY batch, run the heartbeat
watchdog); each authenticated session has a reader (commands in) and a sender (a queue of
encoded frames out, so a slow host never blocks the device's tick). One host at a time: a
second one is refused with ERROR BUSY naming the host that holds the device, unless the first
has gone silent for longer than the heartbeat timeout; then the newcomer, once authenticated,
takes over, and the silent host is sent ERROR BUSY "taken over by another host: ..." and
closed. A session is registered before the device's AUTH goes out, so a host that has seen the
AUTH is one the device counts as connected.

Every bad frame (forged, replayed, reordered, truncated, oversized, garbage) is logged, answered
with an ERROR where possible, the connection dropped and the motor ramped to zero; the server
goes on serving. ``log`` receives one line per session, refusal, takeover and fault.
"""

from __future__ import annotations

import contextlib
import queue
import socket
import threading
from collections.abc import Callable
from dataclasses import dataclass

from ...clock import Clock, RealClock
from ...errors import AuthenticationError, LinkLost
from ..device import DeviceSpec
from ..hardware.kit import HardwareExo
from ..link.channel import Channel
from ..link.device_handshake import DeviceHandshake
from ..link.messages import (
    MAX_BATCH_SAMPLES,
    Auth,
    Error,
    Heartbeat,
    Message,
    State,
    StateReason,
    Telemetry,
)
from ..link.wire import NO_SEQUENCE, ErrorCode, Frame, MessageType, ProtocolViolation
from .gatekeeper import Gatekeeper, PreauthPolicy
from .reference_device import ReferenceDevice

Log = Callable[[str], None]


@dataclass(frozen=True)
class ServerConfig:
    host: str = "127.0.0.1"
    port: int = 0  # 0: the system picks a free port (see DeviceServer.port)
    device_name: str = "prefex reference eWalk"
    heartbeat_timeout_s: float = 0.3
    telemetry_period_s: float = 0.01
    max_queued_frames: int = 500  # 5 s of telemetry: a host this far behind is dropped
    preauth: PreauthPolicy = PreauthPolicy()


class _Session:
    """One authenticated host: a queued sender thread and a reader thread."""

    def __init__(self, channel: Channel, host_name: str, max_queued: int) -> None:
        self.channel = channel
        self.peer = channel.peer
        self.host_name = host_name
        self._queue: queue.Queue[bytes | None] = queue.Queue()
        self._max_queued = max_queued
        self._lock = threading.Lock()
        self.closing = False
        self._sender = threading.Thread(
            target=self._send_loop, daemon=True, name=f"exo-send-{self.peer}"
        )
        self._sender.start()

    def send(self, message: Message, empty_type: MessageType | None = None) -> bool:
        with self._lock:
            if self.closing:
                return False
            if self._queue.qsize() > self._max_queued:
                self.closing = True
                self._queue.put(None)
                return False
            self._queue.put(self.channel.encode(message, empty_type)[1])
            return True

    def refuse(self, code: ErrorCode, text: str, frame: Frame | None = None) -> None:
        """Send ERROR (after everything queued), then close."""
        error = Error(
            frame.sequence if frame else NO_SEQUENCE,
            int(frame.message_type) if frame else 0,
            code,
            text,
        )
        self.send(error)
        self.close()

    def close(self) -> None:
        with self._lock:
            if not self.closing:
                self.closing = True
                self._queue.put(None)

    @property
    def described(self) -> str:
        """How the device names this host to others: its address and the name it gave."""
        return f"{self.peer} {self.host_name!r}"

    def finish(self) -> None:
        """Close for good once the sender is done (called by the reader as it exits)."""
        self.close()
        self._sender.join(timeout=1.0)
        self.channel.close()

    def _send_loop(self) -> None:
        # Only shut the socket down here: the reader thread may be waiting on it, and it
        # closes the descriptor itself (finish) once it has seen the end of the stream.
        while True:
            frame = self._queue.get()
            if frame is None:
                break
            try:
                self.channel.sock.sendall(frame)
            except OSError:
                break
        self.closing = True
        with contextlib.suppress(OSError):
            self.channel.sock.shutdown(socket.SHUT_RDWR)


class DeviceServer:
    """``prefex exo serve``: listen, authenticate one host at a time, drive the device."""

    def __init__(
        self,
        device: DeviceSpec,
        key: bytes,
        config: ServerConfig = ServerConfig(),
        walker_seed: int = 0,
        clock: Clock | None = None,
        log: Log | None = None,
        hardware: HardwareExo | None = None,
    ) -> None:
        self.config = config
        self.clock = hardware.clock if hardware is not None else clock or RealClock()
        self._key = key
        self._log_sink = log
        self.hardware = hardware
        self.device = ReferenceDevice(
            device,
            self.clock,
            walker_seed,
            hardware.backend.name if hardware is not None else config.device_name,
            config.heartbeat_timeout_s,
            hardware=hardware,
        )
        self._lock = threading.Lock()
        self._session: _Session | None = None
        self._stop = threading.Event()
        self._listener: socket.socket | None = None
        self._threads: list[threading.Thread] = []

    # --- lifecycle --------------------------------------------------------------------------

    def start(self) -> DeviceServer:
        listener = socket.create_server(
            (self.config.host, self.config.port), backlog=self.config.preauth.backlog
        )
        self._listener = listener
        gatekeeper = Gatekeeper(
            listener,
            self._key,
            self.device.hello,
            self._busy_with,
            self._take_host,
            self._log,
            self.config.preauth,
        )
        for target, name in (
            (lambda: gatekeeper.run(self._stop), "exo-gatekeeper"),
            (self._tick_loop, "exo-tick"),
        ):
            thread = threading.Thread(target=target, name=name, daemon=True)
            thread.start()
            self._threads.append(thread)
        return self

    @property
    def port(self) -> int:
        if self._listener is None:
            raise RuntimeError("the server is not started")
        return int(self._listener.getsockname()[1])

    @property
    def address(self) -> str:
        return f"tcp://{self.config.host}:{self.port}"

    def wait(self, timeout_s: float | None = None) -> bool:
        """Block until ``stop()`` (True) or ``timeout_s`` passes (False)."""
        return self._stop.wait(timeout_s)

    def stop(self) -> None:
        self._stop.set()
        with self._lock:
            session, self._session = self._session, None
        if session is not None:
            session.close()
        self.device.fault(StateReason.LINK_CLOSED, "server stopped")
        for thread in self._threads:
            thread.join(timeout=2.0)
        if self._listener is not None:
            self._listener.close()
        if self.hardware is not None:
            self.hardware.close()

    def __enter__(self) -> DeviceServer:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    @property
    def connected(self) -> bool:
        with self._lock:
            return self._session is not None and not self._session.closing

    # --- connections ------------------------------------------------------------------------

    def _log(self, text: str) -> None:
        if self._log_sink is not None:
            self._log_sink(f"[{self.clock.now_s():9.3f} s] {text}")

    def _busy_with(self) -> str | None:
        """The live host holding the device (as the device names it), or None if free."""
        with self._lock:
            current = self._session
            if current is None or current.closing or self.device.heartbeat_stale():
                return None
            return current.described

    def _take_host(
        self, sock: socket.socket, peer: str, handshake: DeviceHandshake, device_auth: Auth
    ) -> str | None:
        """An authenticated host: make it the session (None), or the BUSY text refusing it."""
        channel = handshake.channel(sock, peer)
        name = handshake.host_hello.host_name if handshake.host_hello else ""
        with self._lock:
            old = self._session
            if old is not None and not old.closing and not self.device.heartbeat_stale():
                return f"another host is connected: {old.described}"
            if old is not None:  # gone or silent, and its reader may not have stopped the motor
                self.device.fault(
                    StateReason.LINK_CLOSED if old.closing else StateReason.HEARTBEAT_TIMEOUT,
                    f"{old.described} left before {peer} authenticated",
                )
            session = _Session(channel, name, self.config.max_queued_frames)
            self._session = session
            session.send(device_auth)  # the host's next frame can only follow this
            session.send(self.device.session_started())
            took_over = old is not None and not old.closing  # a silent host, still connected
        if old is not None and took_over:
            self._log(f"takeover: {session.described} replaced the silent host {old.described}")
            old.refuse(ErrorCode.BUSY, f"taken over by another host: {session.described}")
        self._log(f"authenticated {session.described}")
        threading.Thread(
            target=self._read_loop, args=(session,), daemon=True, name=f"exo-read-{peer}"
        ).start()
        return None

    def _read_loop(self, session: _Session) -> None:
        while not self._stop.is_set() and not session.closing:
            try:
                received = session.channel.receive(0.1)
                if received is not None:
                    self._handle(session, *received)
            except LinkLost as exc:
                self._end(session, StateReason.LINK_CLOSED, f"{exc}")
                return
            except (ProtocolViolation, AuthenticationError) as exc:
                code = exc.code if isinstance(exc, ProtocolViolation) else ErrorCode.BAD_TAG
                session.refuse(code, str(exc))
                self._end(
                    session,
                    StateReason.PROTOCOL_VIOLATION,
                    f"rejected a frame from {session.peer} ({code.name}: {exc}); "
                    "connection dropped",
                )
                return
            except Exception as exc:  # a bug must stop the motor, never the server
                session.refuse(ErrorCode.BAD_PAYLOAD, "internal error")
                self._end(
                    session,
                    StateReason.DEVICE_FAULT,
                    f"internal error handling a "
                    f"frame from {session.peer}: {exc!r}; connection dropped",
                )
                return
        self._end(session, StateReason.LINK_CLOSED, f"session with {session.peer} ended")

    def _handle(self, session: _Session, frame: Frame, message: Message) -> None:
        if frame.message_type is MessageType.HEARTBEAT and isinstance(message, Heartbeat):
            session.send(self.device.heartbeat(message, self.clock.now_s()))
            return
        for reply in self.device.apply(frame, message):
            session.send(reply)
            if isinstance(reply, State) and reply.reason is StateReason.HOST_SAFE_STOP:
                self._log(f"safe stop asked by {session.peer}")

    def _end(self, session: _Session, reason: StateReason, detail: str) -> None:
        session.finish()
        with self._lock:
            replaced = self._session is not session and self._session is not None
            if self._session is session:
                self._session = None
        if replaced:  # a newer host holds the device now: its state is not ours to change
            self._log(f"{detail} (a newer host holds the device)")
            return
        armed = self.device.fault(reason, detail)
        self._log(f"{detail}" + ("; torque ramped to zero, safe state" if armed else ""))

    # --- the device tick --------------------------------------------------------------------

    def _tick_loop(self) -> None:
        period_s = self.config.telemetry_period_s
        next_s = self.clock.now_s()
        while not self._stop.is_set():
            next_s = max(next_s + period_s, self.clock.now_s() - period_s)
            self.clock.sleep_until(next_s)
            try:
                self._tick()
            except Exception as exc:  # the watchdog must outlive any bug: fault and go on
                if self.device.fault(StateReason.DEVICE_FAULT, repr(exc)):
                    self._log(
                        f"fault: internal error in the device tick ({exc!r}); torque "
                        "ramped to zero, safe state"
                    )

    def _tick(self) -> None:
        """One telemetry period: watchdog (dated at its expiry, as a 500 Hz loop checking
        it every tick would see it), simulate to now, send the batch."""
        with self._lock:
            session = self._session
        if (
            session is not None
            and self.device.heartbeat_stale()
            and self.device.fault(
                StateReason.HEARTBEAT_TIMEOUT,
                f"no heartbeat from {session.peer}",
                self.device.heartbeat_expired_at(),
            )
        ):
            self._log(
                f"fault: no heartbeat from {session.peer} for "
                f"{self.config.heartbeat_timeout_s * 1000:.0f} ms; torque ramped to "
                "zero, safe state"
            )
            session.send(self.device.state_report())
        samples = self.device.telemetry()
        fault = self.device.hardware_fault()
        if fault is not None:
            self._log(f"fault: {fault.detail}; torque ramped to zero, safe state")
            if session is not None:
                session.send(self.device.state_report())
        if session is None or not len(samples):
            return
        for start in range(0, len(samples), MAX_BATCH_SAMPLES):
            session.send(Telemetry(samples[start : start + MAX_BATCH_SAMPLES]))


def serve_until_interrupted(server: DeviceServer) -> None:
    """Run until Ctrl-C (or ``server.stop()`` from elsewhere)."""
    try:
        while not server.wait(0.5):
            pass
    except KeyboardInterrupt:
        pass
    finally:
        with contextlib.suppress(Exception):
            server.stop()
