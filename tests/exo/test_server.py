"""The reference device server: every attack refused, the motor ramped to zero, still serving.

Each in-session attack runs on an armed, assisting session with torque flowing; the device
must reject the frame, drop the connection, reach exactly zero torque within 100 ms of the
fault (tolerance: one 10 ms telemetry tick), and then accept a fresh, honest host.
"""

from __future__ import annotations

import socket
import struct
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from prefex_cli.cli.app import app
from prefex_cli.clock import RealClock
from prefex_cli.errors import AuthenticationError, LinkLost
from prefex_cli.exo.device import LinkState
from prefex_cli.exo.link import auth
from prefex_cli.exo.link.auth import hello_key
from prefex_cli.exo.link.channel import Channel
from prefex_cli.exo.link.client import NetworkExo
from prefex_cli.exo.link.messages import (
    Assist,
    Auth,
    DeviceHello,
    Empty,
    Error,
    Heartbeat,
    Hello,
    SetProfile,
    StateReason,
    decode_payload,
    encode_message,
)
from prefex_cli.exo.link.wire import (
    ErrorCode,
    Frame,
    FrameDecoder,
    FrameEncoder,
    MessageType,
    ProtocolViolation,
    encode_frame,
)
from prefex_cli.session.device_spec import device_spec
from tests.support.link_harness import (
    DEMO,
    KEY,
    OTHER_KEY,
    PROFILE,
    LoggedServer,
    RawHost,
    running_server,
    settled_after_fault,
    torque_flowing,
    wait_for,
)

FAULT_BOUND_S = 0.100
TOLERANCE_S = 0.010


@pytest.fixture(scope="module")
def server() -> Iterator[LoggedServer]:
    with running_server() as running:
        yield running


def honest_host_connects(server: LoggedServer) -> None:
    wait_for(lambda: not server.connected, 10.0)
    exo = NetworkExo(server.address, KEY, device_spec(DEMO), RealClock())
    try:
        assert exo.link_state() is LinkState.OK
    finally:
        exo.close()
    wait_for(lambda: not server.connected, 10.0)  # the device has seen the close


def raw_host(server: LoggedServer) -> RawHost:
    wait_for(lambda: not server.connected, 10.0)
    return RawHost(server.port)


def flip_payload_bit(host: RawHost) -> bytes:
    frame = bytearray(host.encode(SetProfile(3, PROFILE.features)))
    frame[30] ^= 0x04
    return bytes(frame)


def reordered(host: RawHost) -> bytes:
    first = host.encode(Heartbeat(1.0))
    second = host.encode(Heartbeat(2.0))
    return second + first


def forged(host: RawHost) -> bytes:
    sequence = host.channel.encoder.next_sequence
    message_type, payload = encode_message(SetProfile(4, (8.0, 10, 10, 8.0, 60, 10)))
    return encode_frame(OTHER_KEY, message_type, sequence, payload)


def oversized(host: RawHost) -> bytes:
    sequence = host.channel.encoder.next_sequence
    return struct.pack("<4sBBHQII", b"PFEX", 1, int(MessageType.SET_PROFILE), 0, sequence, 70000, 0)


def replayed(host: RawHost) -> bytes:
    return host.sent[0]  # the REARM of this session, sent again


def garbage(host: RawHost) -> bytes:
    return bytes(np.random.default_rng(5).integers(0, 256, 200, dtype=np.uint8))


def skipped_sequence(host: RawHost) -> bytes:
    host.encode(Heartbeat(1.0))  # numbered, never sent: the next one is one ahead
    return host.encode(Heartbeat(2.0))


ATTACKS: dict[str, tuple[Callable[[RawHost], bytes], ErrorCode]] = {
    "replayed": (replayed, ErrorCode.BAD_SEQUENCE),
    "bit-flipped": (flip_payload_bit, ErrorCode.BAD_TAG),
    "reordered": (reordered, ErrorCode.BAD_SEQUENCE),
    "skipped sequence": (skipped_sequence, ErrorCode.BAD_SEQUENCE),
    "forged": (forged, ErrorCode.BAD_TAG),
    "oversized": (oversized, ErrorCode.OVERSIZE),
    "garbage": (garbage, ErrorCode.BAD_FRAME),
}


@pytest.mark.parametrize("attack", list(ATTACKS))
def test_attacks_in_a_session_are_refused_and_stop_the_motor(
    server: LoggedServer, attack: str
) -> None:
    make, code = ATTACKS[attack]
    host = raw_host(server)
    host.arm()
    wait_for(lambda: torque_flowing(server), 10.0)
    host.stop_heartbeats()  # nothing else may use up sequence numbers now
    faults_before = len(server.device.faults)
    host.send_bytes(make(host))
    errors = host.errors_until_closed()
    assert [e.code for e in errors] == [code]
    host.close()
    wait_for(lambda: len(server.device.faults) > faults_before, 10.0)
    fault = server.device.faults[-1]
    assert fault.reason is StateReason.PROTOCOL_VIOLATION
    assert settled_after_fault(server, fault) <= fault.device_time_s + FAULT_BOUND_S + TOLERANCE_S
    assert any(
        "rejected a frame from 127.0.0.1:" in line and code.name in line
        for line in server.log_lines
    )
    honest_host_connects(server)


def test_unexpected_message_type_is_refused(server: LoggedServer) -> None:
    host = raw_host(server)
    host.send_bytes(host.encode(Hello(b"\0" * 32, "again")))
    assert [e.code for e in host.errors_until_closed()] == [ErrorCode.UNEXPECTED_MESSAGE]
    host.close()
    honest_host_connects(server)


def test_truncated_frame_then_close(server: LoggedServer) -> None:
    host = raw_host(server)
    host.arm()
    wait_for(lambda: torque_flowing(server), 10.0)
    host.stop_heartbeats()
    faults_before = len(server.device.faults)
    host.send_bytes(host.encode(SetProfile(3, PROFILE.features))[:40])
    host.channel.sock.shutdown(socket.SHUT_WR)
    errors = host.errors_until_closed()
    assert [e.code for e in errors] == [ErrorCode.TRUNCATED]
    host.close()
    wait_for(lambda: len(server.device.faults) > faults_before, 10.0)
    fault = server.device.faults[-1]
    assert settled_after_fault(server, fault) <= fault.device_time_s + FAULT_BOUND_S + TOLERANCE_S
    honest_host_connects(server)


def raw_connection(server: LoggedServer) -> socket.socket:
    return socket.create_connection(("127.0.0.1", server.port), timeout=10.0)


def read_error(sock: socket.socket, key: bytes) -> Error | None:
    """The device's answer to a pre-authentication frame, decoded under ``key``'s K_hello."""
    channel = Channel(sock, FrameEncoder(hello_key(key)), FrameDecoder(hello_key(key)), "device")
    try:
        received = channel.receive(10.0)
    except (LinkLost, ProtocolViolation, AuthenticationError):
        return None
    finally:
        channel.close()
    return received[1] if received is not None and isinstance(received[1], Error) else None


def test_a_host_without_the_key_is_refused(server: LoggedServer) -> None:
    sock = raw_connection(server)
    message_type, payload = encode_message(Hello(b"\x01" * 32, "intruder"))
    sock.sendall(encode_frame(hello_key(OTHER_KEY), message_type, 0, payload))
    error = read_error(sock, KEY)
    assert error is not None and error.code is ErrorCode.BAD_TAG
    honest_host_connects(server)


def test_commands_without_a_handshake_are_refused(server: LoggedServer) -> None:
    sock = raw_connection(server)
    message_type, payload = encode_message(Assist(True))
    sock.sendall(encode_frame(hello_key(KEY), message_type, 0, payload))  # even with K_hello
    error = read_error(sock, KEY)
    assert error is not None and error.code is ErrorCode.UNEXPECTED_MESSAGE
    assert server.device.state.name == "SAFE"
    honest_host_connects(server)


def send_hello(
    server: LoggedServer, nonce: bytes, hello: bytes | None = None
) -> tuple[Channel, bytes, Frame]:
    """Open a connection and send a HELLO (``hello`` as recorded, else a fresh one with
    ``nonce``); the channel (keys switched to this connection's), the HELLO sent, and the
    device's answer."""
    wait_for(lambda: not server.connected, 10.0)
    sock = raw_connection(server)
    encoder, decoder = FrameEncoder(hello_key(KEY)), FrameDecoder(hello_key(KEY))
    channel = Channel(sock, encoder, decoder, "device")
    if hello is None:
        _, hello = channel.encode(Hello(nonce, "recorded"))
    else:
        encoder.next_sequence = 1
    sock.sendall(hello)
    received = channel.receive(10.0)
    assert received is not None
    if isinstance(received[1], DeviceHello):
        keys = auth.session_keys(KEY, nonce, received[1].nonce)
        encoder.key, decoder.key = keys.host_to_device, keys.device_to_host
    return channel, hello, received[0]


def record_honest_handshake(server: LoggedServer) -> tuple[bytes, bytes]:
    """The HELLO and AUTH frames of an honest host's handshake, as sent."""
    nonce = b"\x07" * 32
    channel, hello, device_hello = send_hello(server, nonce)
    digest = auth.transcript(hello, device_hello.raw)
    _, proof = channel.encode(Auth(auth.host_proof(KEY, digest)))
    channel.sock.sendall(proof)
    answer = channel.receive(10.0)
    assert answer is not None and isinstance(answer[1], Auth)
    assert server.connected  # registered before the device's AUTH went out
    channel.close()
    return hello, proof


def test_a_replayed_hello_is_refused() -> None:
    """A recorded HELLO carries a valid K_hello tag, but the device remembers its nonce."""
    with running_server() as server:
        hello, _ = record_honest_handshake(server)
        mark = len(server.log_lines)
        channel, _, answer = send_hello(server, b"\x07" * 32, hello)
        message = decode_payload(answer.message_type, answer.payload)
        assert isinstance(message, Error) and message.code is ErrorCode.AUTH_FAILED
        assert message.text == "a HELLO nonce seen before (a replayed HELLO)"
        channel.close()
        assert any("a replayed HELLO" in line for line in server.log_lines[mark:])
        honest_host_connects(server)


def test_a_recorded_auth_fails_on_a_new_handshake() -> None:
    """The device's fresh nonce gives every connection new session keys, so an AUTH recorded
    on one connection fails its tag on the next, even after a HELLO made with the key."""
    with running_server() as server:
        _, proof = record_honest_handshake(server)
        mark = len(server.log_lines)
        channel, _, answer = send_hello(server, b"\x08" * 32)
        assert answer.message_type is MessageType.DEVICE_HELLO
        channel.sock.sendall(proof)
        wait_for(
            lambda: any("failed its HMAC check" in line for line in server.log_lines[mark:]),
            10.0,
            what=lambda: server.log_lines[mark:],
        )
        assert not server.connected
        channel.close()
        honest_host_connects(server)


def test_garbage_and_oversize_before_authentication(server: LoggedServer) -> None:
    for data in (
        b"\x16\x03\x01\x02\x00" + b"\x00" * 100,
        struct.pack("<4sBBHQII", b"PFEX", 1, 1, 0, 0, 1 << 20, 0),
    ):
        sock = raw_connection(server)
        sock.sendall(data)
        error = read_error(sock, KEY)
        assert error is not None and error.code in (ErrorCode.BAD_FRAME, ErrorCode.OVERSIZE)
    honest_host_connects(server)


def test_a_silent_connection_times_out(server: LoggedServer) -> None:
    sock = raw_connection(server)
    error = read_error(sock, KEY)  # the HELLO is due within 1 s
    assert error is not None and error.code is ErrorCode.TIMEOUT
    honest_host_connects(server)


def test_invalid_profiles_leave_the_motor_unchanged(server: LoggedServer) -> None:
    host = raw_host(server)
    host.arm()
    wait_for(lambda: torque_flowing(server), 10.0)
    for features in (
        (float("nan"), 12, 15, 7, 58, 15),
        (7, 12, 15, 13.0, 58, 15),
        (7, 12, -1.0, 7, 58, 15),
        (7, 120.0, 15, 7, 58, 15),
    ):
        reply = host.reply_to(host.send(SetProfile(9, features)))
        assert isinstance(reply, Error) and reply.code is ErrorCode.INVALID_PROFILE, reply
    recent = server.device.recent_telemetry()
    assert set(recent.profile_id[-20:].tolist()) == {PROFILE.id}
    assert server.device.state.name == "ARMED"
    off = host.reply_to(host.send(Empty(), MessageType.SAFE_STOP))
    assert not isinstance(off, Error)
    host.close()
    honest_host_connects(server)


def test_a_silent_host_can_be_replaced() -> None:
    with running_server() as server:
        first = NetworkExo(server.address, KEY, device_spec(DEMO), RealClock())
        try:
            first.pause_heartbeats(True)
            wait_for(lambda: server.device.heartbeat_stale(), 10.0)
            second = NetworkExo(server.address, KEY, device_spec(DEMO), RealClock())
            assert second.link_state() is LinkState.OK
            wait_for(lambda: first.link_state() is not LinkState.OK, 10.0)
            second.close()
        finally:
            first.close()
        assert any("replaced the silent host" in line for line in server.log_lines)


def test_serve_refuses_a_missing_key_file(tmp_path: Path) -> None:
    result = CliRunner().invoke(app, ["exo", "serve", "--key-file", str(tmp_path / "no.key")])
    assert result.exit_code == 1
    assert result.output.replace("\n", " ").strip() == (
        f"Error: {tmp_path / 'no.key'}: no such key file (make one with `prefex exo keygen "
        f"--out {tmp_path / 'no.key'}`)"
    )
