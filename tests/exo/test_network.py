"""NetworkExo against the reference server on 127.0.0.1: handshake, refusals, telemetry,
heartbeat loss (torque to zero in time), a killed and restarted server (LOST, reconnect, SAFE)."""

from __future__ import annotations

import contextlib
import socket
import struct
import threading
import time
from dataclasses import replace
from pathlib import Path
from typing import cast

import numpy as np
import pytest

from prefex_cli.clock import RealClock
from prefex_cli.errors import AuthenticationError, DeviceError, LinkLost, UsageError
from prefex_cli.exo.device import LinkState
from prefex_cli.exo.link import auth
from prefex_cli.exo.link.capabilities import device_hello
from prefex_cli.exo.link.channel import new_channel, open_host_channel
from prefex_cli.exo.link.client import NetworkExo, default_host_name, parse_address
from prefex_cli.exo.link.clock_sync import ClockOffsetFilter, round_trip
from prefex_cli.exo.link.messages import SAMPLE_DTYPE, Auth, Hello, StateReason
from prefex_cli.exo.link.telemetry_inbox import TelemetryInbox
from prefex_cli.exo.server.server import ServerConfig
from prefex_cli.protocol import ProtocolSpec, SafetySpec
from prefex_cli.session.device_spec import device_spec
from tests.support.link_harness import (
    DEMO,
    KEY,
    OTHER_KEY,
    PROFILE,
    CuttableLink,
    RawHost,
    ServerProcess,
    collect_telemetry,
    free_port,
    running_server,
    torque_flowing,
    wait_for,
)

HEARTBEAT_TIMEOUT_S = 0.300
FAULT_BOUND_S = 0.100
TOLERANCE_S = 0.030  # watchdog tick (10 ms) plus scheduling on a loaded 2-core machine


def test_connects_streams_every_sample_and_estimates_the_clock_offset() -> None:
    clock = RealClock()  # shared: the true offset is 0
    with running_server(clock=clock) as server:
        exo = NetworkExo(server.address, KEY, device_spec(DEMO), clock)
        try:
            assert exo.info.torque_limit_nm == 12.0 and exo.info.control_rate_hz == 500.0
            assert exo.link_state() is LinkState.OK
            exo.set_profile(PROFILE)
            exo.set_assistance(True)
            block = collect_telemetry(
                exo, lambda got: len(got) >= 650 and bool(got.assistance[-1] > 0.99)
            )
            assert np.allclose(np.diff(block.time_s), 0.002)
            assert exo.lost_samples == 0
            assert set(block.profile_id[-10:].tolist()) == {PROFILE.id}
            assert block.assistance[-1] > 0.99
            assert abs(exo.clock_offset_s) < 0.002
            kinds = [event.kind for event in exo.drain_events()]
            assert kinds[0] == "connected" and exo.drain_events() == []
        finally:
            exo.close()
        wait_for(lambda: bool(server.device.faults), 10.0)
        assert server.device.faults[-1].reason is StateReason.HOST_SAFE_STOP


def test_clock_offset_from_round_trips_takes_the_least_delayed() -> None:
    # device clock = host clock + 5 s; legs of 1 ms and 3 ms, device holds 0.5 ms
    sample = round_trip(t1=10.0, t2=15.001, t3=15.0015, t4=10.0045)
    assert sample.offset_s == pytest.approx(4.999) and sample.delay_s == pytest.approx(0.004)
    estimate = ClockOffsetFilter(window=3)
    estimate.add(sample)
    estimate.add(round_trip(10.0, 15.0002, 15.0003, 10.0005))  # symmetric 0.2 ms legs
    assert estimate.best.offset_s == pytest.approx(5.0)
    for _ in range(3):
        estimate.add(round_trip(10.0, 15.01, 15.01, 10.03))  # pushes the good one out
    assert estimate.best.offset_s == pytest.approx(4.995)


def wire(indices: list[int], start_s: float = 0.0) -> np.ndarray:
    samples = np.zeros(len(indices), dtype=SAMPLE_DTYPE)
    samples["sample_index"] = indices
    samples["device_time_s"] = start_s + np.arange(len(indices)) * 0.002
    samples["flags"] = [1 if i % 2 else 0 for i in range(len(indices))]
    return samples


def test_the_inbox_counts_gaps_and_spots_a_restarted_device() -> None:
    inbox = TelemetryInbox()
    assert inbox.add(wire([0, 1, 2], 0.0)) == []
    assert inbox.add(wire([5, 6], 0.01)) == [
        ("telemetry_gap", "2 samples missing before sample index 5")
    ]
    assert inbox.lost_samples == 2
    assert inbox.reconnected(device_time_s=0.5) == []  # clock went on: a gap, not a restart
    kinds = [kind for kind, _ in inbox.reconnected(device_time_s=0.001)]
    assert kinds == ["device_restarted"]
    assert inbox.add(wire([0, 1], 0.002)) == [] and inbox.lost_samples == 2
    block = inbox.take()
    assert len(block) == 7 and block.heel_strike[:, 0].tolist() == [
        False,
        True,
        False,
        False,
        True,
        False,
        True,
    ]
    assert len(inbox.take()) == 0


def test_an_unreachable_device() -> None:
    port = free_port()
    with pytest.raises(DeviceError) as caught:
        NetworkExo(f"tcp://127.0.0.1:{port}", KEY, device_spec(DEMO), RealClock())
    assert str(caught.value) == (
        f"cannot reach the exoskeleton at tcp://127.0.0.1:{port} (connection refused)"
    )


def test_a_device_that_resets_the_connection_while_connecting_is_one_device_error() -> None:
    """A device restarting as the host reconnects resets the half-open connection: the
    handshake's first write fails, and that is a DeviceError the reconnect loop retries, not
    an OSError that ends the link thread (seen once in CI: the session then hung)."""
    with socket.create_server(("127.0.0.1", 0)) as listener:
        host_end = socket.create_connection(listener.getsockname())
        device_end, _ = listener.accept()
        device_end.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
        device_end.close()  # linger 0: a reset, not a clean close
        time.sleep(0.1)
        with host_end, pytest.raises(DeviceError) as caught:
            open_host_channel(host_end, KEY, "tcp://127.0.0.1:9", "lab", time.monotonic, 1.0)
    assert str(caught.value) == (
        "the connection to the exoskeleton at tcp://127.0.0.1:9 failed while connecting "
        "(connection reset by peer)"
    )


@pytest.mark.parametrize(
    "address",
    [
        "127.0.0.1:5000",
        "udp://127.0.0.1:5000",
        "tcp://127.0.0.1",
        "tcp://127.0.0.1:notaport",
        "tcp://:5000",
        "tcp://127.0.0.1:5000/x",
    ],
)
def test_bad_addresses(address: str) -> None:
    with pytest.raises(UsageError) as caught:
        parse_address(address)
    assert str(caught.value) == f"--exo: expected tcp://HOST:PORT, got {address!r}"


def test_the_virtual_clock_is_refused() -> None:
    from prefex_cli.clock import VirtualClock

    with pytest.raises(UsageError, match="needs the real clock"):
        NetworkExo("tcp://127.0.0.1:1", KEY, device_spec(DEMO), VirtualClock())


def test_a_wrong_key_is_refused_and_the_server_keeps_serving() -> None:
    with running_server() as server:
        with pytest.raises(AuthenticationError) as caught:
            NetworkExo(server.address, OTHER_KEY, device_spec(DEMO), RealClock())
        assert str(caught.value) == (
            f"the exoskeleton at {server.address} does not share this "
            "key (its reply failed the HMAC check; check --key-file on "
            "both sides)"
        )
        good = NetworkExo(server.address, KEY, device_spec(DEMO), RealClock())
        assert good.link_state() is LinkState.OK
        good.close()


def rogue_device(proof_key: bytes, tag_key: bytes) -> tuple[int, threading.Thread]:
    """A device that answers HELLO without checking it, then proves ``proof_key``."""
    listener = socket.create_server(("127.0.0.1", 0))

    def serve() -> None:
        sock, _ = listener.accept()
        channel = new_channel(sock, tag_key, "host")
        try:
            received = channel.receive(10.0)
        except AuthenticationError:  # a rogue without the key cannot check the HELLO
            received = None
        nonce = b"\x09" * 32
        _, hello = channel.encode(device_hello(device_spec(DEMO), "rogue", nonce, 0.0))
        sock.sendall(hello)
        if received is not None:
            host_nonce = cast(Hello, received[1]).nonce
            keys = auth.session_keys(tag_key, host_nonce, nonce)
            channel.encoder.key = keys.device_to_host
            channel.send(Auth(auth.device_proof(proof_key, b"\0" * 32)))
        sock.settimeout(10.0)
        with contextlib.suppress(OSError):
            while sock.recv(4096):  # until the host, having refused us, closes
                pass
        channel.close()
        listener.close()

    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    return int(listener.getsockname()[1]), thread


def test_the_host_refuses_a_device_that_cannot_prove_the_key() -> None:
    port, thread = rogue_device(OTHER_KEY, OTHER_KEY)  # no key at all
    with pytest.raises(AuthenticationError, match="does not share this key"):
        NetworkExo(f"tcp://127.0.0.1:{port}", KEY, device_spec(DEMO), RealClock())
    thread.join()
    port, thread = rogue_device(OTHER_KEY, KEY)  # tags right, proof wrong
    with pytest.raises(AuthenticationError) as caught:
        NetworkExo(f"tcp://127.0.0.1:{port}", KEY, device_spec(DEMO), RealClock())
    assert str(caught.value) == (
        f"the exoskeleton at tcp://127.0.0.1:{port} could not prove it "
        "holds the key (check --key-file on both sides)"
    )
    thread.join()


@pytest.mark.parametrize(
    ("protocol", "problem"),
    [
        (
            replace(DEMO, safety=SafetySpec(torque_limit_nm=15.0)),
            "its torque limit is 12 Nm, below the protocol's safety.torque_limit_nm of 15 Nm",
        ),
        (
            replace(DEMO, control_rate_hz=1000.0),
            "its controller runs at 500 Hz, the protocol's rates.control_hz is 1000 Hz",
        ),
    ],
)
def test_a_device_that_does_not_fit_the_protocol_is_refused(
    protocol: ProtocolSpec, problem: str
) -> None:
    with running_server() as server:
        with pytest.raises(DeviceError) as caught:
            NetworkExo(server.address, KEY, device_spec(protocol), RealClock())
        assert str(caught.value) == (
            f"the exoskeleton at {server.address} cannot run protocol 'demo': {problem}"
        )


def test_a_second_host_is_refused_while_the_first_is_alive() -> None:
    with running_server() as server:
        first = NetworkExo(server.address, KEY, device_spec(DEMO), RealClock())
        try:
            with pytest.raises(DeviceError) as caught:
                NetworkExo(server.address, KEY, device_spec(DEMO), RealClock())
            assert str(caught.value) == (
                f"the exoskeleton at {server.address} is busy: another host is connected "
                f"({first.local_address} '{default_host_name()}')"
            )
            assert first.link_state() is LinkState.OK
        finally:
            first.close()


def test_a_host_taken_over_says_by_whom_and_does_not_fight() -> None:
    """The first host freezes (no heartbeats); a second one takes the device over. The first
    learns it from the device (TAKEN_OVER, the second's address and name), stops trying to
    reconnect, and connects again only when told to, once the second has let go."""
    with running_server() as server:
        first = NetworkExo(server.address, KEY, device_spec(DEMO), RealClock(), host_name="first")
        try:
            first_address = first.local_address
            first.pause_heartbeats(True)
            wait_for(lambda: server.device.heartbeat_stale(), 10.0)
            second = NetworkExo(
                server.address, KEY, device_spec(DEMO), RealClock(), host_name="second"
            )
            second_address = second.local_address
            wait_for(lambda: first.link_state() is LinkState.TAKEN_OVER, 10.0)
            assert first.taken_over_by == f"{second_address} 'second'"
            kinds = [event.kind for event in first.drain_events()]
            assert kinds.count("taken_over") == 1
            takeover = (
                f"takeover: {second_address} 'second' replaced the silent host "
                f"{first_address} 'first'"
            )
            assert any(line.endswith(takeover) for line in server.log_lines)
            with pytest.raises(LinkLost) as caught:
                first.rearm()
            assert str(caught.value) == (
                f"cannot re-arm the exoskeleton at {server.address}: another host "
                f"({second_address} 'second') holds it"
            )
            refusals = sum("another host is connected" in line for line in server.log_lines)
            second.set_profile(PROFILE)
            second.set_assistance(True)
            wait_for(lambda: torque_flowing(server), 10.0)
            assert second.link_state() is LinkState.OK  # never disturbed by the first
            assert first.link_state() is LinkState.TAKEN_OVER
            assert sum("another host is connected" in line for line in server.log_lines) == (
                refusals  # no reconnection attempt while taken over
            )
            second.close()
            wait_for(lambda: not server.connected, 10.0)
            first.pause_heartbeats(False)
            first.reconnect()
            wait_for(lambda: first.link_state() is LinkState.SAFE, 10.0)
            first.rearm()
            assert first.link_state() is LinkState.OK and first.taken_over_by is None
        finally:
            first.close()


def test_a_host_back_from_a_dropped_link_finds_the_device_taken_and_waits() -> None:
    """The first host's network drops; a second host connects meanwhile. When the network is
    back, the device answers the first host's reconnection with BUSY naming the second: the
    first says TAKEN_OVER and tries no more."""
    with running_server() as server:
        link = CuttableLink(server.port)
        first = NetworkExo(link.address, KEY, device_spec(DEMO), RealClock(), host_name="first")
        second: RawHost | None = None
        try:
            link.cut()
            wait_for(lambda: first.link_state() is LinkState.LOST, 10.0)
            wait_for(lambda: not server.connected, 10.0)
            second = RawHost(server.port, name="second")
            second.arm()
            link.restore()
            wait_for(lambda: first.link_state() is LinkState.TAKEN_OVER, 10.0)
            holder = f"{second.local_address} 'second'"
            assert first.taken_over_by == holder
            taken = [e.message for e in first.drain_events() if e.kind == "taken_over"]
            assert taken == [f"another host took over the exoskeleton at {link.address}: {holder}"]
            refused = [line for line in server.log_lines if "another host is connected" in line]
            assert len(refused) == 1 and refused[0].endswith(
                f"another host is connected: {holder}; connection dropped"
            )
            wait_for(lambda: torque_flowing(server), 10.0)  # the second host assists, undisturbed
        finally:
            first.close()
            if second is not None:
                second.close()
            link.close()


def test_a_profile_the_device_refuses_raises_and_changes_nothing() -> None:
    with running_server() as server:
        exo = NetworkExo(server.address, KEY, device_spec(DEMO), RealClock())
        try:
            exo.set_profile(PROFILE)
            too_strong = replace(PROFILE, features=(7.0, 12.0, 15.0, 20.0, 58.0, 15.0), id=9)
            with pytest.raises(DeviceError) as caught:
                exo.set_profile(too_strong)
            assert str(caught.value) == (
                f"the exoskeleton at {server.address} refused profile 9: profile 9 refused: "
                "flexion peak torque 20 Nm is outside [0, 12] Nm (the device's torque limit)"
            )
            refused_s = server.clock.now_s()
            block = collect_telemetry(
                exo, lambda got: len(got) > 0 and bool(got.time_s[-1] > refused_s + 0.05)
            )
            assert set(block.between(refused_s, np.inf).profile_id.tolist()) == {PROFILE.id}
        finally:
            exo.close()


def test_heartbeat_loss_ramps_the_torque_to_zero_in_time_and_needs_a_rearm() -> None:
    with running_server(config=ServerConfig()) as server:
        exo = NetworkExo(server.address, KEY, device_spec(DEMO), RealClock())
        try:
            exo.set_profile(PROFILE)
            exo.set_assistance(True)
            wait_for(lambda: torque_flowing(server, 2.0), 10.0)
            exo.pause_heartbeats(True)  # the host freezes
            wait_for(lambda: exo.link_state() is LinkState.SAFE, 10.0)
            last_heartbeat_s = server.device.last_heartbeat_s
            fault = server.device.faults[-1]
            assert fault.reason is StateReason.HEARTBEAT_TIMEOUT
            assert fault.device_time_s - last_heartbeat_s <= HEARTBEAT_TIMEOUT_S + TOLERANCE_S
            zero_by_s = last_heartbeat_s + HEARTBEAT_TIMEOUT_S + FAULT_BOUND_S + TOLERANCE_S
            block = collect_telemetry(
                exo, lambda got: len(got) > 0 and bool(got.time_s[-1] > zero_by_s + 0.1)
            )
            after = block.between(zero_by_s, np.inf)
            assert len(after) > 10 and not np.any(after.torque_command_nm)
            before = block.between(fault.device_time_s - 1.2, fault.device_time_s)
            assert np.abs(before.torque_command_nm).max() > 2.0  # it was assisting
            with pytest.raises(
                DeviceError, match="is in its safe state: rearm it before assistance on"
            ):
                exo.set_assistance(True)
            with pytest.raises(DeviceError, match="no heartbeat in the last 300 ms"):
                exo.rearm()
            exo.pause_heartbeats(False)
            wait_for(lambda: not server.device.heartbeat_stale(), 10.0)
            exo.rearm()
            assert exo.link_state() is LinkState.OK
            exo.set_assistance(True)
        finally:
            exo.close()


def test_server_killed_then_restarted(tmp_path: Path) -> None:
    """LOST within 500 ms of the kill; after the restart the host reconnects on its own, the
    device is SAFE until rearm(); the sample index restart is reported."""
    key_file = auth.write_key_file(tmp_path / "lab.key")
    device = ServerProcess(key_file)
    exo = NetworkExo(device.address, auth.load_key(key_file), device_spec(DEMO), RealClock())
    try:
        exo.set_profile(PROFILE)
        exo.set_assistance(True)
        collect_telemetry(exo, lambda got: len(got) > 100)
        device.kill()
        killed = time.monotonic()
        wait_for(lambda: exo.link_state() is LinkState.LOST, 10.0, step_s=0.001)
        assert time.monotonic() - killed <= 0.5  # the specified bound, not a wait
        with pytest.raises(LinkLost):
            exo.rearm()
        exo.set_assistance(False)  # what the runner does on LOST: must not raise
        restarted = ServerProcess(key_file, port=device.port)
        try:
            wait_for(lambda: exo.link_state() is not LinkState.LOST, 20.0)
            assert exo.link_state() is LinkState.SAFE
            exo.rearm()
            assert exo.link_state() is LinkState.OK
            exo.set_assistance(True)
            # the restart shows in the hello (the device clock went back) or, when the new
            # device's clock has passed the old one's by then, in its first telemetry (which
            # may come after samples of the dead device still buffered on a busy machine)
            kinds: list[str] = []

            def restart_reported() -> bool:
                kinds.extend(event.kind for event in exo.drain_events())
                return "device_restarted" in kinds or "telemetry_gap" in kinds

            wait_for(restart_reported, 10.0, what=lambda: kinds)
            assert {"lost", "reconnected"} <= set(kinds)
            assert kinds.index("lost") < kinds.index("reconnected")
        finally:
            exo.close()
            log = restarted.stderr()
        assert "authenticated 127.0.0.1:" in log and "safe stop asked by" in log
    finally:
        exo.close()
        device.kill()
