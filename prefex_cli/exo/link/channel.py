"""One authenticated, sequenced frame channel over a TCP socket, and the handshake opening it.

Both ends use the Channel; the host (client.py) opens it with ``open_host_channel``, the device
with device_handshake.py's state machine (its server runs many handshakes in one loop). The
handshake (docs/wire-protocol.md, section 5):

    host                                  device
    HELLO        seq 0, K_hello   ->
                                  <-      DEVICE_HELLO  seq 0, K_hello  (or ERROR and close)
    AUTH(P_host) seq 1, K_hd      ->
                                  <-      AUTH(P_dev)   seq 1, K_dh     (or ERROR and close)

after which every frame is tagged with the sender's directional key and numbered +1.
"""

from __future__ import annotations

import contextlib
import select
import socket
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import cast

from ...errors import AuthenticationError, DeviceError, LinkLost
from . import auth
from .messages import Auth, DeviceHello, Error, Hello, Message, decode_payload, encode_message
from .wire import (
    NO_SEQUENCE,
    ErrorCode,
    Frame,
    FrameDecoder,
    FrameEncoder,
    MessageType,
    ProtocolViolation,
)

SEND_TIMEOUT_S = 2.0
_RECEIVE_CHUNK = 65536


class Channel:
    """Frames in and out of one socket. ``send`` may be called from any thread."""

    def __init__(
        self, sock: socket.socket, encoder: FrameEncoder, decoder: FrameDecoder, peer: str
    ) -> None:
        self.sock = sock
        self.encoder = encoder
        self.decoder = decoder
        self.peer = peer
        self._send_lock = threading.Lock()
        self._closed = False

    def encode(self, message: Message, empty_type: MessageType | None = None) -> tuple[int, bytes]:
        """(sequence, frame bytes), numbered now: the caller must send frames in this order."""
        message_type, payload = encode_message(message, empty_type)
        sequence = self.encoder.next_sequence
        return sequence, self.encoder.encode(message_type, payload)

    def send(self, message: Message, empty_type: MessageType | None = None) -> int:
        """Send one frame; returns its sequence number. OSError if the socket fails."""
        with self._send_lock:
            sequence, frame = self.encode(message, empty_type)
            self.sock.sendall(frame)
        return sequence

    def send_encoded(self, build: Callable[[], bytes]) -> None:
        """Number and send under the lock (used by queued senders to keep order)."""
        with self._send_lock:
            self.sock.sendall(build())

    def receive(self, timeout_s: float) -> tuple[Frame, Message] | None:
        """The next verified frame and its message, or None if none arrives in ``timeout_s``.

        Raises LinkLost when the peer closes, ProtocolViolation or AuthenticationError for a
        bad frame (the caller must then drop the connection).
        """
        deadline = time.monotonic() + timeout_s
        while True:
            frame = self.decoder.next_frame()
            if frame is not None:
                return frame, decode_payload(frame.message_type, frame.payload)
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                return None
            try:
                readable, _, _ = select.select([self.sock], [], [], remaining)
                if not readable:
                    return None
                data = self.sock.recv(_RECEIVE_CHUNK)
            except (OSError, ValueError) as exc:  # ValueError: socket closed under us
                raise LinkLost(f"the connection to {self.peer} failed ({_reason(exc)})") from None
            if not data:
                self.decoder.finish()
                raise LinkLost(f"{self.peer} closed the connection")
            self.decoder.feed(data)

    def refuse(self, code: ErrorCode, text: str, frame: Frame | None = None) -> None:
        """Best effort: tell the peer why (an ERROR frame), then close."""
        if self._closed:
            return
        error = Error(
            frame.sequence if frame else NO_SEQUENCE,
            int(frame.message_type) if frame else 0,
            code,
            text,
        )
        with contextlib.suppress(OSError):
            self.sock.settimeout(0.2)
            self.send(error)
        self.close()

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        with contextlib.suppress(OSError):
            self.sock.shutdown(socket.SHUT_RDWR)
        self.sock.close()


def _reason(exc: BaseException) -> str:
    return getattr(exc, "strerror", None) or str(exc) or type(exc).__name__


def new_channel(sock: socket.socket, key: bytes, peer: str) -> Channel:
    """A channel whose first frames are tagged with K_hello (before any handshake)."""
    sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
    sock.settimeout(SEND_TIMEOUT_S)
    hello = auth.hello_key(key)
    return Channel(sock, FrameEncoder(hello), FrameDecoder(hello), peer)


@dataclass(frozen=True)
class HostHandshake:
    """What the host learns while connecting: the device's HELLO and its timing (host s)."""

    channel: Channel
    device: DeviceHello
    hello_sent_s: float
    hello_received_s: float


def open_host_channel(
    sock: socket.socket,
    key: bytes,
    peer: str,
    host_name: str,
    now_s: Callable[[], float],
    timeout_s: float,
) -> HostHandshake:
    """Run the host side of the handshake; AuthenticationError if the device lacks the key,
    DeviceError for anything else, a connection the device resets among them."""
    try:
        channel = new_channel(sock, key, peer)
        nonce = auth.new_nonce()
        _, hello_frame = channel.encode(Hello(nonce, host_name))
        sent_s = now_s()
        channel.sock.sendall(hello_frame)
        frame, device = _host_expect(channel, MessageType.DEVICE_HELLO, timeout_s)
        received_s = now_s()
        device = cast(DeviceHello, device)
        keys = auth.session_keys(key, nonce, device.nonce)
        digest = auth.transcript(hello_frame, frame.raw)
        channel.encoder.key = keys.host_to_device
        channel.decoder.key = keys.device_to_host
        channel.send(Auth(auth.host_proof(key, digest)))
        _, answer = _host_expect(channel, MessageType.AUTH, timeout_s)
        answer = cast(Auth, answer)
        if not auth.proofs_match(auth.device_proof(key, digest), answer.proof):
            raise AuthenticationError(
                f"the exoskeleton at {peer} could not prove it holds the key "
                "(check --key-file on both sides)"
            )
        return HostHandshake(channel, device, sent_s, received_s)
    except OSError as exc:  # the device went away mid-handshake (a restart, a reset)
        reason = (exc.strerror or str(exc) or type(exc).__name__).lower()
        raise DeviceError(
            f"the connection to the exoskeleton at {peer} failed while connecting ({reason})"
        ) from None


def _host_expect(channel: Channel, wanted: MessageType, timeout_s: float) -> tuple[Frame, Message]:
    peer = channel.peer
    try:
        received = channel.receive(timeout_s)
    except AuthenticationError:
        raise AuthenticationError(
            f"the exoskeleton at {peer} does not share this key (its "
            "reply failed the HMAC check; check --key-file on both "
            "sides)"
        ) from None
    except ProtocolViolation as exc:
        raise DeviceError(
            f"the exoskeleton at {peer} broke the wire protocol while connecting: {exc}"
        ) from None
    except LinkLost:
        raise DeviceError(
            f"the exoskeleton at {peer} closed the connection while connecting"
        ) from None
    if received is None:
        raise DeviceError(
            f"the exoskeleton at {peer} did not answer the handshake within {timeout_s:g} s"
        )
    frame, message = received
    if isinstance(message, Error):
        raise _refusal(peer, message)
    if frame.message_type is not wanted:
        raise DeviceError(
            f"the exoskeleton at {peer} sent {frame.message_type.name} while "
            f"connecting, expected {wanted.name}"
        )
    return frame, message


class DeviceBusy(DeviceError):
    """The device is held by another host; ``holder`` is that host as the device names it."""

    def __init__(self, peer: str, holder: str) -> None:
        self.holder = holder
        super().__init__(f"the exoskeleton at {peer} is busy: another host is connected ({holder})")


def busy_holder(text: str) -> str:
    """The other host in an ERROR BUSY's text: what follows the first ": " (section 7)."""
    _, colon, holder = text.partition(": ")
    return (holder if colon else text).strip() or "not named by the device"


def _refusal(peer: str, error: Error) -> DeviceError:
    if error.code is ErrorCode.BUSY:
        return DeviceBusy(peer, busy_holder(error.text))
    if error.code in (ErrorCode.BAD_TAG, ErrorCode.AUTH_FAILED):
        return AuthenticationError(f"the exoskeleton at {peer} refused this key ({error.text})")
    return DeviceError(
        f"the exoskeleton at {peer} refused the connection: {error.code.name} ({error.text})"
    )
