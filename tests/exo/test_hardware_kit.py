"""The device kit (exo/hardware/kit.py) over a backend: limits, a failing backend, the clock
rule, and `prefex exo serve --hardware` end to end (watchdog to zero over a real socket)."""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from bench.performance.hardware_loop import run as run_hardware_loop
from prefex_cli.clock import RealClock, VirtualClock
from prefex_cli.errors import DeviceError, UsageError
from prefex_cli.exo.device import LinkState
from prefex_cli.exo.hardware.backend import HardwareContext, HipReading
from prefex_cli.exo.hardware.kit import HardwareExo
from prefex_cli.exo.hardware.walker_backend import WalkerBackend
from prefex_cli.exo.link.auth import write_key_file
from prefex_cli.exo.link.messages import DeviceState, State, StateReason
from prefex_cli.exo.server.server import DeviceServer
from prefex_cli.profiles import TorqueProfile
from prefex_cli.protocol import ProtocolSpec
from prefex_cli.session.device_spec import device_spec
from tests.support.device_examples import (
    HARDWARE_BACKEND,
    example_environment,
    registered,
)
from tests.support.link_harness import KEY, RawHost

SPEC = device_spec(ProtocolSpec())
STRONG = TorqueProfile((12.0, 12.0, 15.0, 12.0, 58.0, 15.0), id=4)


class Recording(WalkerBackend):
    def __init__(self, context: HardwareContext, fail_after_s: float = np.inf) -> None:
        super().__init__(context, name="recording motors")
        self.commands: list[np.ndarray] = []
        self.fail_after_s = fail_after_s

    def read(self, time_s: float) -> HipReading:
        if time_s >= self.fail_after_s:
            raise OSError("bus gone")
        return super().read(time_s)

    def command(self, torque_nm: np.ndarray) -> None:
        super().command(torque_nm)
        self.commands.append(self.torque_nm.copy())


def kit(fail_after_s: float = np.inf) -> tuple[HardwareExo, Recording, VirtualClock]:
    clock = VirtualClock()
    backend = Recording(HardwareContext(SPEC, clock, 2), fail_after_s)
    return HardwareExo(SPEC, clock, backend), backend, clock


def test_the_backend_gets_the_controllers_torque_within_limit_and_rate() -> None:
    exo, backend, clock = kit()
    assert backend.started
    exo.set_profile(STRONG)
    exo.set_assistance(True)
    clock.advance(6.0)
    exo.set_profile(TorqueProfile((3.0, 20.0, 25.0, 8.0, 62.0, 20.0), id=5))
    clock.advance(3.0)
    telemetry = exo.read_telemetry()
    commands = np.array(backend.commands)
    assert len(telemetry) == len(commands) == 4501  # every tick from t = 0 to 9 s
    np.testing.assert_array_equal(commands, telemetry.torque_command_nm)
    assert 11.9 < np.abs(commands).max() <= 12.0  # near the limit, never past it
    assert np.abs(np.diff(commands, axis=0)).max() <= 200.0 / 500 + 1e-12
    assert np.isfinite(telemetry.phase_pct[1500:]).all()
    assert telemetry.heel_strike[:, 0].sum() >= 6  # heel strikes from the hip encoders
    assert set(telemetry.profile_id[-10:]) == {5}
    np.testing.assert_array_equal(np.isnan(telemetry.torque_measured_nm), False)
    exo.close()
    assert backend.stopped and backend.closed
    assert np.all(backend.torque_nm == 0.0)


def test_a_failing_backend_stops_the_motors_and_stays_safe() -> None:
    exo, backend, clock = kit(fail_after_s=3.0)
    exo.set_profile(STRONG)
    exo.set_assistance(True)
    clock.advance(5.0)
    telemetry = exo.read_telemetry()
    assert telemetry.time_s[-1] < 3.0
    assert exo.failure == "OSError: bus gone"
    assert backend.stopped and np.all(backend.torque_nm == 0.0)
    assert exo.link_state() is LinkState.SAFE
    with pytest.raises(DeviceError) as refused:
        exo.rearm()
    assert str(refused.value) == (
        "the hardware backend 'recording motors' failed (OSError: bus gone): not re-armed; "
        "restart the device"
    )
    with pytest.raises(DeviceError):
        exo.set_assistance(True)


def test_real_hardware_refuses_the_virtual_clock() -> None:
    class Real(WalkerBackend):
        simulated = False

    clock = VirtualClock()
    with pytest.raises(UsageError) as refused:
        HardwareExo(SPEC, clock, Real(HardwareContext(SPEC, clock)))
    assert str(refused.value) == (
        "the hardware backend 'prefex walker motors' drives real hardware, which runs on the "
        "wall clock only: drop --fast"
    )


def test_serve_hardware_keeps_the_limit_and_zeroes_torque_after_silence() -> None:
    figures = run_hardware_loop(2.0)
    assert figures["torque_max_nm"] <= 12.0
    assert figures["torque_step_max_nm"] <= figures["rate_limit_step_nm"] + 1e-9
    assert figures["ticks"] > 1000
    # 300 ms watchdog + 100 ms ramp, and one 10 ms server tick of slack on a busy machine
    assert figures["silence_to_zero_ms"] <= 400.0 + 10.0


def test_exo_serve_hardware_runs_a_plugin_backend_and_reports_lateness(tmp_path: Path) -> None:
    site = tmp_path / "site"
    registered(site, HARDWARE_BACKEND)
    key = write_key_file(tmp_path / "lab.key")
    process = subprocess.Popen(
        [sys.executable, "-m", "prefex_cli", "exo", "serve", "--key-file", str(key),
         "--hardware", "example-motors:/dev/can7"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path,
        env=example_environment(site),
    )  # fmt: skip
    assert process.stdout is not None
    assert process.stderr is not None
    first = process.stdout.readline()
    assert first.startswith("listening on tcp://127.0.0.1:")
    startup = process.stderr.readline()  # its line ends "Ctrl-C stops": the loop is running
    assert startup.rstrip().endswith("Ctrl-C stops"), startup
    process.send_signal(signal.SIGINT)
    _, stderr = process.communicate(timeout=30)
    assert process.returncode == 0, stderr
    assert "device 'Example motors on /dev/can7'" in startup
    assert "hardware example-motors:/dev/can7" in startup
    summary = stderr.strip().splitlines()[-1]
    assert summary.startswith("control loop at 500 Hz: "), stderr
    assert "lateness p50 " in summary and "; 0 stalls" in summary


def test_a_failing_backend_behind_the_server_tells_the_host() -> None:
    clock = RealClock()
    backend = Recording(HardwareContext(SPEC, clock, 2), fail_after_s=clock.now_s() + 1.0)
    hardware = HardwareExo(SPEC, clock, backend).start()
    lines: list[str] = []
    server = DeviceServer(
        device_spec(ProtocolSpec()), KEY, hardware=hardware, log=lines.append
    ).start()
    host = RawHost(server.port)
    try:
        host.arm(STRONG)
        deadline = time.monotonic() + 20.0
        state = None
        while time.monotonic() < deadline:
            received = host.channel.receive(0.1)
            message = received[1] if received is not None else None
            if isinstance(message, State) and message.state is DeviceState.SAFE:
                state = message
                break
        assert state is not None and state.reason is StateReason.DEVICE_FAULT
        fault = server.device.faults[-1]
        assert fault.detail == "hardware backend 'recording motors' failed (OSError: bus gone)"
        assert any(
            line.endswith(
                "fault: hardware backend 'recording motors' failed (OSError: bus gone); "
                "torque ramped to zero, safe state"
            )
            for line in lines
        )
        assert backend.stopped
    finally:
        host.close()
        server.stop()
