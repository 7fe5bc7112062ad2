"""The pre-authentication budget: a client without the key can waste a slot, never the study.

Real sockets on loopback. Connections from different addresses come from 127.0.0.2,
127.0.0.3, ... (all of 127.0.0.0/8 is loopback), so the per-address rules can be seen.
"""

from __future__ import annotations

import select
import socket
import time
from collections.abc import Iterator
from contextlib import contextmanager

import pytest

from prefex_cli.clock import RealClock
from prefex_cli.exo.device import LinkState
from prefex_cli.exo.link import auth
from prefex_cli.exo.link.auth import hello_key
from prefex_cli.exo.link.channel import Channel
from prefex_cli.exo.link.client import NetworkExo
from prefex_cli.exo.link.messages import Auth, DeviceHello, Error, Hello, StateReason
from prefex_cli.exo.link.wire import ErrorCode, FrameDecoder, FrameEncoder
from prefex_cli.exo.server.gatekeeper import PreauthPolicy
from prefex_cli.exo.server.server import ServerConfig
from prefex_cli.session.device_spec import device_spec
from tests.support.device_process import DeviceProcess
from tests.support.flood import FloodProcess
from tests.support.link_harness import (
    DEMO,
    KEY,
    PROFILE,
    LoggedServer,
    running_server,
    wait_for,
)


@contextmanager
def server_with(policy: PreauthPolicy) -> Iterator[LoggedServer]:
    with running_server(config=ServerConfig(preauth=policy)) as server:
        yield server


def silent(server: LoggedServer, source: str = "127.0.0.1") -> socket.socket:
    return socket.create_connection(
        ("127.0.0.1", server.port), timeout=10.0, source_address=(source, 0)
    )


def answer(sock: socket.socket, timeout_s: float = 10.0) -> Error | None:
    """The ERROR the device sent before closing ``sock`` (None if it closed without one)."""
    channel = Channel(sock, FrameEncoder(hello_key(KEY)), FrameDecoder(hello_key(KEY)), "device")
    received = channel.receive(timeout_s)
    assert received is not None, "the device neither answered nor closed"
    assert isinstance(received[1], Error)
    return received[1]


def still_waiting(sock: socket.socket) -> bool:
    """True while the device has neither answered nor closed ``sock``."""
    readable, _, _ = select.select([sock], [], [], 0.0)
    return not readable


def displaced(sock: socket.socket) -> bool:
    error = answer(sock)
    return (
        error is not None
        and error.code is ErrorCode.TIMEOUT
        and error.text == "displaced by a newer connection"
    )


def test_a_full_house_of_silent_connections_displaces_the_oldest() -> None:
    with server_with(PreauthPolicy(hello_timeout_s=60.0, max_pending=3)) as server:
        first, second, third = (silent(server) for _ in range(3))
        fourth = silent(server)  # waits in the kernel's queue until a slot is unprotected
        assert displaced(first)
        assert still_waiting(second) and still_waiting(third) and still_waiting(fourth)
        for sock in (first, second, third, fourth):
            sock.close()


def test_an_address_over_its_share_gives_up_its_own_oldest() -> None:
    policy = PreauthPolicy(hello_timeout_s=60.0, max_pending=8, max_per_address=2, grace_s=0.0)
    with server_with(policy) as server:
        other = silent(server, "127.0.0.3")  # the oldest connection of all
        flood = [silent(server, "127.0.0.2") for _ in range(3)]
        assert displaced(flood[0])
        assert still_waiting(other) and still_waiting(flood[1]) and still_waiting(flood[2])
        for sock in (other, *flood):
            sock.close()


def test_when_the_slots_are_full_the_address_holding_most_pays() -> None:
    with server_with(PreauthPolicy(hello_timeout_s=60.0, max_pending=3, grace_s=0.0)) as server:
        other = silent(server, "127.0.0.3")  # the oldest connection of all
        flood = [silent(server, "127.0.0.2") for _ in range(3)]
        assert displaced(flood[0])
        assert still_waiting(other)
        for sock in (other, *flood):
            sock.close()


def test_a_host_with_the_key_gets_in_past_a_full_house() -> None:
    with server_with(PreauthPolicy(hello_timeout_s=60.0, max_pending=4)) as server:
        crowd = [silent(server) for _ in range(4)]
        exo = NetworkExo(server.address, KEY, device_spec(DEMO), RealClock())
        try:
            assert exo.link_state() is LinkState.OK
        finally:
            exo.close()
        assert displaced(crowd[0])
        for sock in crowd:
            sock.close()


def test_a_flood_cannot_displace_a_host_awaiting_its_auth() -> None:
    """Once its HELLO passed the key check, a connection is out of the slots a flood fills."""
    policy = PreauthPolicy(hello_timeout_s=60.0, auth_timeout_s=60.0, max_pending=2, grace_s=0.0)
    with server_with(policy) as server:
        sock = silent(server)
        encoder, decoder = FrameEncoder(hello_key(KEY)), FrameDecoder(hello_key(KEY))
        channel = Channel(sock, encoder, decoder, "device")
        nonce = b"\x05" * 32
        _, hello = channel.encode(Hello(nonce, "patient"))
        sock.sendall(hello)
        received = channel.receive(10.0)
        assert received is not None and isinstance(received[1], DeviceHello)
        crowd = [silent(server) for _ in range(6)]  # displaces its own, never the host
        assert displaced(crowd[0]) and displaced(crowd[1])
        keys = auth.session_keys(KEY, nonce, received[1].nonce)
        encoder.key, decoder.key = keys.host_to_device, keys.device_to_host
        channel.send(Auth(auth.host_proof(KEY, auth.transcript(hello, received[0].raw))))
        answer = channel.receive(10.0)
        assert answer is not None and isinstance(answer[1], Auth)
        assert server.connected
        channel.close()
        for other in crowd:
            other.close()


def test_the_hello_is_due_within_its_deadline() -> None:
    with server_with(PreauthPolicy(hello_timeout_s=0.3)) as server:
        sock = silent(server)
        started = time.monotonic()
        error = answer(sock)
        assert error is not None and error.code is ErrorCode.TIMEOUT
        assert error.text == "the handshake did not complete in time"
        assert time.monotonic() - started >= 0.25
        sock.close()


@pytest.mark.slow
def test_a_flood_jams_neither_a_new_host_nor_a_live_session() -> None:
    """200 silent and 20 slowloris connections, each reopened as soon as the device sheds it.
    Before the budget (4 handshakes at a time, 2 s each) at most 2 of 20 honest handshakes got
    in; now at least 19 must, within the host's 5 s here (bench/performance/flood.py measures the 1
    s figure), and a live session's heartbeats never let the watchdog fire.

    Device, flood and host each run in a process of their own, as they are three machines:
    in one process the flood's thread took the interpreter lock from the host's link thread,
    and on a loaded machine the host once heard nothing for its 300 ms and dropped the link."""
    with DeviceProcess(DEMO, KEY) as device, FloodProcess(device.port) as flood:
        wait_for(lambda: flood.counts()[1] > 200, 30.0)  # the device is shedding the flood
        tries = []
        for _ in range(20):
            assert device.wait_free(10.0)
            tries.append(device.handshake_s(5.0))
        assert sum(t is not None for t in tries) >= 19, tries
        assert device.wait_free(10.0)
        exo = NetworkExo(device.address, KEY, device_spec(DEMO), RealClock())
        try:
            exo.set_profile(PROFILE)
            exo.set_assistance(True)
            wait_for(lambda: device.session().recent_torque_nm > 1.0, 10.0)
            faults = len(device.session().faults)
            time.sleep(3.0)
            assert exo.link_state() is LinkState.OK, exo.drain_events()
            report = device.session()
            assert report.faults[faults:] == ()
            assert report.heartbeat_gap_s < ServerConfig().heartbeat_timeout_s
        finally:
            exo.close()
        assert device.session().faults[-1] == StateReason.HOST_SAFE_STOP.name
        assert any("displaced by newer connections" in line for line in device.log())
