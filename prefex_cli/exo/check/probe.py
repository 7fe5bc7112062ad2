"""The checker's end of the wire: a host that records everything the device sends, with times.

Unlike the session's client (link/client.py), a probe never reconnects, never hides a refusal
and can send what a session never would (a wrong proof, an invalid profile, silence): the check
needs to see exactly what the device does. One thread receives every frame and sends a
HEARTBEAT every 100 ms (``pause_heartbeats`` silences them); every TELEMETRY batch is kept with
its host receipt time, every STATE and heartbeat echo too. Host times are ``time.monotonic()``
seconds; device times are the device's own clock, and ``offset_s`` (device - host, from the
minimum-delay heartbeat round trip) maps one onto the other.
"""

from __future__ import annotations

import contextlib
import socket
import struct
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ...errors import AuthenticationError, DeviceError, LinkLost
from ..link import auth
from ..link.channel import Channel, new_channel, open_host_channel
from ..link.clock_sync import ClockOffsetFilter, round_trip
from ..link.endpoint import parse_address
from ..link.messages import (
    SAMPLE_DTYPE,
    Ack,
    Auth,
    DeviceHello,
    Error,
    Heartbeat,
    HeartbeatEcho,
    Hello,
    Message,
    State,
    Telemetry,
    decode_payload,
)
from ..link.wire import Frame, FrameDecoder, MessageType, ProtocolViolation

HEARTBEAT_PERIOD_S = 0.1
HOST_NAME = "prefex exo check"


def now_s() -> float:
    return time.monotonic()


@dataclass(frozen=True)
class Reply:
    """How the device answered one command: ``error`` None means acknowledged (ACK).
    ``state`` is the STATE that came before the ACK. Host times, s."""

    sent_s: float
    answered_s: float | None  # None: no answer within the timeout
    error: Error | None = None
    state: State | None = None

    @property
    def acked(self) -> bool:
        return self.answered_s is not None and self.error is None

    @property
    def latency_s(self) -> float | None:
        return None if self.answered_s is None else self.answered_s - self.sent_s


@dataclass
class _Pending:
    sent_s: float
    done: threading.Event = field(default_factory=threading.Event)
    answered_s: float | None = None
    error: Error | None = None
    state: State | None = None


class SampleRecord:
    """What a probe has received of a device's telemetry, shared by the wire and in-process
    probes: every sample with its host receipt time, the newest sample, and why the device was
    lost (if it was). Subclasses append under ``_lock``."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self.chunks: list[tuple[float, NDArray[np.void]]] = []  # (host receipt s, samples)
        self.latest: NDArray[np.void] | None = None  # the newest sample
        self.lost: str | None = None  # why the link ended, if it did

    def record(self, received_s: float, samples: NDArray[np.void]) -> None:
        """Keep a batch of samples received at ``received_s`` (call with ``_lock`` held)."""
        self.chunks.append((received_s, samples))
        self.latest = samples[-1]

    def wait_until(self, condition: Callable[[NDArray[np.void]], bool], timeout_s: float) -> bool:
        """Wait for a newest sample meeting ``condition``; False after ``timeout_s``."""
        deadline = now_s() + timeout_s
        while now_s() < deadline and self.lost is None:
            with self._lock:
                latest = self.latest
            if latest is not None and condition(latest):
                return True
            time.sleep(0.002)
        return False

    def samples(self) -> tuple[NDArray[np.void], NDArray[np.float64]]:
        """Every sample so far (SAMPLE_DTYPE) and its host receipt time, s."""
        with self._lock:
            chunks = list(self.chunks)
        if not chunks:
            return np.zeros(0, dtype=SAMPLE_DTYPE), np.zeros(0)
        samples = np.concatenate([c for _, c in chunks])
        receipt = np.concatenate([np.full(len(c), t) for t, c in chunks])
        return samples, receipt


class WireProbe(SampleRecord):
    """One authenticated connection to a device (see module doc)."""

    def __init__(self, address: str, key: bytes, timeout_s: float = 3.0) -> None:
        super().__init__()
        self.address = address
        host, port = parse_address(address)
        started = now_s()
        try:
            sock = socket.create_connection((host, port), timeout=timeout_s)
        except OSError as exc:
            reason = (getattr(exc, "strerror", None) or str(exc) or type(exc).__name__).lower()
            raise DeviceError(f"cannot reach the exoskeleton at {address} ({reason})") from None
        try:
            handshake = open_host_channel(sock, key, address, HOST_NAME, now_s, timeout_s)
        except BaseException:
            sock.close()
            raise
        self.handshake_s = now_s() - started
        self.device: DeviceHello = handshake.device
        self.channel: Channel = handshake.channel
        self._offset = ClockOffsetFilter()
        self._offset.add(
            round_trip(
                handshake.hello_sent_s,
                self.device.device_time_s,
                self.device.device_time_s,
                handshake.hello_received_s,
            )
        )
        self.states: list[tuple[float, State]] = []
        self.errors: list[tuple[float, Error]] = []  # ERRORs answering no command
        self.heartbeats: list[float] = []  # host send times
        self.echoes: dict[float, HeartbeatEcho] = {}  # by the heartbeat's host time
        self._pending: dict[int, _Pending] = {}
        self._last_state: State | None = None
        self._paused = threading.Event()
        self._final = threading.Event()  # send one heartbeat now, then pause
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="prefex-check-probe", daemon=True)
        self._thread.start()

    # --- what the check asks ----------------------------------------------------------------

    @property
    def offset_s(self) -> float:
        """Device time - host time, s."""
        with self._lock:
            return self._offset.best.offset_s

    def to_device_s(self, host_s: float) -> float:
        return host_s + self.offset_s

    def command(
        self, message: Message, empty_type: MessageType | None = None, timeout_s: float = 1.0
    ) -> Reply:
        """Send one command and wait for its ACK or ERROR (up to ``timeout_s``)."""
        pending: _Pending | None = None

        def build() -> bytes:
            nonlocal pending
            sequence, frame = self.channel.encode(message, empty_type)
            pending = _Pending(now_s())
            with self._lock:
                self._pending[sequence] = pending
            return frame

        try:
            self.channel.send_encoded(build)
        except OSError as exc:
            self._end(f"sending failed ({exc})")
        assert pending is not None
        pending.done.wait(timeout_s)
        return Reply(pending.sent_s, pending.answered_s, pending.error, pending.state)

    def pause_heartbeats(self, paused: bool) -> None:
        if paused:
            self._paused.set()
        else:
            self._final.clear()
            self._paused.clear()

    def stop_heartbeats(self) -> float | None:
        """Send one last heartbeat now, then none: its host send time (None if the link is
        down), so that the device's silence starts at a known moment."""
        self._final.set()
        deadline = now_s() + 0.5
        while not self._paused.is_set() and now_s() < deadline and self.lost is None:
            time.sleep(0.001)
        with self._lock:
            return self.heartbeats[-1] if self.heartbeats and self._paused.is_set() else None

    def close(self, abort: bool = False) -> None:
        """Close the connection; ``abort`` resets it (a dropped link) instead of closing."""
        self._stop.set()
        self._end("closed by the check")
        if abort:
            with contextlib.suppress(OSError):
                self.channel.sock.setsockopt(
                    socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0)
                )
            with contextlib.suppress(OSError):
                self.channel.sock.close()
        if threading.current_thread() is not self._thread:
            self._thread.join(timeout=2.0)
        self.channel.close()

    # --- the thread -------------------------------------------------------------------------

    def _run(self) -> None:
        next_heartbeat_s = 0.0
        while not self._stop.is_set():
            now = now_s()
            try:
                final = self._final.is_set() and not self._paused.is_set()
                if now >= next_heartbeat_s or final:
                    next_heartbeat_s = now + HEARTBEAT_PERIOD_S
                    if not self._paused.is_set():
                        sent = now_s()
                        self.channel.send(Heartbeat(sent))
                        with self._lock:
                            self.heartbeats.append(sent)
                    if final:
                        self._paused.set()
                received = self.channel.receive(min(0.02, max(0.0, next_heartbeat_s - now)))
                if received is not None:
                    self._handle(received[1])
            except (LinkLost, ProtocolViolation, AuthenticationError, OSError) as exc:
                if not self._stop.is_set():
                    self._end(str(exc))
                return

    def _handle(self, message: Message) -> None:
        received = now_s()
        with self._lock:
            if isinstance(message, Telemetry):
                if len(message.samples):
                    self.record(received, message.samples)
            elif isinstance(message, HeartbeatEcho):
                self.echoes[message.host_time_s] = message
                self._offset.add(
                    round_trip(
                        message.host_time_s,
                        message.device_receive_s,
                        message.device_send_s,
                        received,
                    )
                )
            elif isinstance(message, State):
                self.states.append((received, message))
                self._last_state = message
            elif isinstance(message, Ack):
                self._answer(message.sequence, received, None)
            elif isinstance(message, Error) and not self._answer(
                message.sequence, received, message
            ):
                self.errors.append((received, message))

    def _answer(self, sequence: int, received: float, error: Error | None) -> bool:
        """Resolve a pending command; the caller holds the lock."""
        pending = self._pending.pop(sequence, None)
        if pending is None:
            return False
        pending.answered_s = received
        pending.error = error
        pending.state = self._last_state if error is None else None
        pending.done.set()
        return True

    def _end(self, reason: str) -> None:
        with self._lock:
            if self.lost is None:
                self.lost = reason
            pending, self._pending = self._pending, {}
        for item in pending.values():
            item.done.set()


@dataclass(frozen=True)
class Refusal:
    """How a device answered a handshake it should refuse: ``accepted`` True if it went on."""

    accepted: bool
    answer: str  # e.g. "ERROR BAD_TAG", "closed the connection", "AUTH (accepted)"


def try_wrong_key(address: str, key: bytes, timeout_s: float = 2.0) -> Refusal:
    """A HELLO tagged with a key the device does not hold: it must refuse (ERROR, close)."""
    wrong = bytes(b ^ 0x5A for b in key)
    with _raw_connection(address, timeout_s) as sock:
        channel = new_channel(sock, wrong, address)
        sock.sendall(channel.encode(Hello(auth.new_nonce(), HOST_NAME))[1])
        # the device tags its answer with the real key: read it with that one
        return _answer(sock, FrameDecoder(auth.hello_key(key)), timeout_s, MessageType.DEVICE_HELLO)


def try_wrong_proof(address: str, key: bytes, timeout_s: float = 2.0) -> Refusal:
    """A correct HELLO, then an AUTH whose proof is wrong: the device must refuse it."""
    with _raw_connection(address, timeout_s) as sock:
        channel = new_channel(sock, key, address)
        nonce = auth.new_nonce()
        _, hello = channel.encode(Hello(nonce, HOST_NAME))
        sock.sendall(hello)
        decoder = FrameDecoder(auth.hello_key(key))
        try:
            frame = _next_frame(sock, decoder, timeout_s)
        except (ProtocolViolation, AuthenticationError) as exc:  # e.g. not our key at all
            return Refusal(False, _unverifiable(exc))
        if frame is None or frame.message_type is not MessageType.DEVICE_HELLO:
            return Refusal(False, "did not answer a correct HELLO with DEVICE_HELLO")
        device_hello = decode_payload(frame.message_type, frame.payload)
        assert isinstance(device_hello, DeviceHello)
        keys = auth.session_keys(key, nonce, device_hello.nonce)
        channel.encoder.key = keys.host_to_device
        decoder.key = keys.device_to_host
        sock.sendall(channel.encode(Auth(bytes(32)))[1])
        return _answer(sock, decoder, timeout_s, MessageType.AUTH)


@contextlib.contextmanager
def _raw_connection(address: str, timeout_s: float) -> Iterator[socket.socket]:
    host, port = parse_address(address)
    try:
        sock = socket.create_connection((host, port), timeout=timeout_s)
    except OSError as exc:
        reason = (getattr(exc, "strerror", None) or str(exc) or type(exc).__name__).lower()
        raise DeviceError(f"cannot reach the exoskeleton at {address} ({reason})") from None
    try:
        yield sock
    finally:
        with contextlib.suppress(OSError):
            sock.close()


def _answer(
    sock: socket.socket, decoder: FrameDecoder, timeout_s: float, accepted: MessageType
) -> Refusal:
    try:
        frame = _next_frame(sock, decoder, timeout_s)
    except (ProtocolViolation, AuthenticationError) as exc:
        return Refusal(False, _unverifiable(exc))
    if frame is None:
        return Refusal(False, "closed the connection")
    if frame.message_type is accepted:
        return Refusal(True, f"{accepted.name} (accepted)")
    if frame.message_type is MessageType.ERROR:
        error = decode_payload(frame.message_type, frame.payload)
        if isinstance(error, Error):
            return Refusal(False, f"ERROR {error.code.name}")
    return Refusal(False, f"{frame.message_type.name}")


def _next_frame(sock: socket.socket, decoder: FrameDecoder, timeout_s: float) -> Frame | None:
    """The next verified frame, None if the device closed or said nothing in ``timeout_s``."""
    deadline = now_s() + timeout_s
    while True:
        frame = decoder.next_frame()
        if frame is not None:
            return frame
        remaining = deadline - now_s()
        if remaining <= 0:
            return None
        sock.settimeout(remaining)
        try:
            data = sock.recv(65536)
        except (TimeoutError, OSError):
            return None
        if not data:
            return None
        decoder.feed(data)


def _unverifiable(exc: Exception) -> str:
    if isinstance(exc, AuthenticationError):
        return "an answer this key cannot verify"
    return f"a broken frame ({exc})"
