"""SimulatedExo: determinism, block independence, sensors, power sign, the interface, real time."""

from __future__ import annotations

from dataclasses import fields

import numpy as np
import pytest

from prefex_cli.clock import RealClock, VirtualClock
from prefex_cli.errors import DeviceError, UsageError
from prefex_cli.exo.device import LinkState
from prefex_cli.exo.sim.simulated import RealTimeDriver, SimulatedExo
from prefex_cli.exo.sim.walker import WalkerParams
from prefex_cli.power import joint_power_w
from prefex_cli.profiles import TorqueProfile
from prefex_cli.protocol import ProtocolSpec, SafetySpec
from prefex_cli.records.telemetry import MocapBlock, TelemetryBlock
from prefex_cli.session.device_spec import device_spec
from tests.support.link_harness import wait_for

PROTOCOL = ProtocolSpec()
PROFILE = PROTOCOL.familiarization.profile
OTHER = TorqueProfile((8.0, 20.0, 10.0, 5.0, 55.0, 20.0), id=2)


def session(
    seed: int = 0,
    max_block_s: float = 1.0,
    read_every_s: float = 0.25,
    sensor_block_s: float | None = None,
) -> tuple[TelemetryBlock, MocapBlock]:
    """A short comparison: A 4 s, off 1 s, B 4 s, safe stop, read at a fixed cadence."""
    clock = VirtualClock()
    exo = SimulatedExo(
        device_spec(PROTOCOL),
        clock,
        seed=seed,
        max_block_s=max_block_s,
        sensor_block_s=sensor_block_s,
    )
    script = {
        1.0: lambda: exo.set_profile(PROFILE),
        1.5: lambda: exo.set_assistance(True),
        5.5: lambda: exo.set_assistance(False),
        6.0: lambda: exo.set_profile(OTHER),
        6.5: lambda: exo.set_assistance(True),
        8.5: lambda: exo.set_profile(PROFILE),
        10.5: exo.safe_stop,
    }
    telemetry, frames = [], []
    for step in range(round(11.5 / read_every_s) + 1):
        now = round(step * read_every_s, 6)
        clock.sleep_until(now)
        for at_s, action in script.items():
            if now - read_every_s < at_s <= now:
                action()
        telemetry.append(exo.read_telemetry())
        frames.append(exo.read_mocap())
    return TelemetryBlock.concat(telemetry), MocapBlock.concat(frames)


def assert_same(a: TelemetryBlock | MocapBlock, b: TelemetryBlock | MocapBlock) -> None:
    for field in fields(a):
        assert np.array_equal(getattr(a, field.name), getattr(b, field.name), equal_nan=True), (
            field.name
        )


@pytest.fixture(scope="module")
def reference() -> tuple[TelemetryBlock, MocapBlock]:
    return session()


def test_same_seed_same_telemetry_bit_for_bit(reference: tuple[TelemetryBlock, MocapBlock]) -> None:
    telemetry, frames = session()
    assert_same(telemetry, reference[0])
    assert_same(frames, reference[1])
    other, _ = session(seed=1)
    assert not np.array_equal(other.hip_angle_deg, telemetry.hip_angle_deg)


@pytest.mark.parametrize(
    ("max_block_s", "read_every_s", "sensor_block_s"),
    [(0.01, 0.25, None), (0.1, 0.5, 0.01), (5.0, 0.25, 3.0), (0.05, 0.05, 0.07)],
)
def test_any_block_size_gives_identical_telemetry(
    reference: tuple[TelemetryBlock, MocapBlock],
    max_block_s: float,
    read_every_s: float,
    sensor_block_s: float | None,
) -> None:
    telemetry, frames = session(
        max_block_s=max_block_s, read_every_s=read_every_s, sensor_block_s=sensor_block_s
    )
    assert_same(telemetry, reference[0])
    assert_same(frames, reference[1])


def test_every_tick_once_in_order_and_every_frame_once(
    reference: tuple[TelemetryBlock, MocapBlock],
) -> None:
    telemetry, frames = reference
    np.testing.assert_allclose(np.diff(telemetry.time_s), 1 / 500)
    assert len(telemetry) == 500 * 11.5 + 1  # every tick up to 11.5 s
    np.testing.assert_allclose(frames.time_s, np.arange(len(frames)) / 100.0)


def test_torque_is_limited_smooth_and_stops_safely(
    reference: tuple[TelemetryBlock, MocapBlock],
) -> None:
    telemetry, _ = reference
    command = telemetry.torque_command_nm
    assert np.abs(command).max() <= PROTOCOL.safety.torque_limit_nm
    assert np.abs(np.diff(command, axis=0)).max() <= 200.0 / 500 + 1e-12
    assert np.abs(command).max() > 5.0
    after = telemetry.time_s >= 10.5 + 0.1
    assert not command[after].any() and not telemetry.assistance[after].any()
    assert set(np.unique(telemetry.profile_id)) == {-1, 2}


def test_measured_torque_is_the_command_through_a_first_order_lag(
    reference: tuple[TelemetryBlock, MocapBlock],
) -> None:
    telemetry, _ = reference
    command, measured = telemetry.torque_command_nm[:, 0], telemetry.torque_measured_nm[:, 0]
    lags = range(0, 15)
    errors = [np.mean((measured[20 + k :] - command[20 : len(command) - k]) ** 2) for k in lags]
    assert 2 <= int(np.argmin(errors)) <= 6  # 8 ms time constant: about 4 ticks behind
    assert np.std(measured - command) < 0.3


def test_encoder_and_velocity_match_the_true_motion() -> None:
    clock = VirtualClock()
    exo = SimulatedExo(device_spec(PROTOCOL), clock, seed=3)
    clock.advance(20.0)
    telemetry = exo.read_telemetry()
    truth = exo.walker.hip_flexion_deg(telemetry.time_s)
    error = telemetry.hip_angle_deg - truth
    assert np.std(error) == pytest.approx(0.05, rel=0.2)
    resolution = 360 / 2**14
    steps = telemetry.hip_angle_deg / resolution
    np.testing.assert_allclose(steps, np.round(steps), atol=1e-6)
    true_velocity = np.gradient(truth, 1 / 500, axis=0)
    delay = 6  # ticks: the 20 Hz filter and the backward difference
    velocity_error = telemetry.hip_velocity_deg_s[500 + delay :] - true_velocity[500:-delay]
    assert np.sqrt(np.mean(velocity_error**2)) < 10.0
    assert np.abs(true_velocity).max() > 100.0


def test_extension_torque_while_the_hip_extends_gives_positive_power(
    reference: tuple[TelemetryBlock, MocapBlock],
) -> None:
    telemetry, _ = reference
    power = joint_power_w(telemetry.hip_velocity_deg_s, telemetry.torque_measured_nm)
    extending = (telemetry.torque_measured_nm < -1.0) & (telemetry.hip_velocity_deg_s < -20.0)
    assert extending.sum() > 500
    assert np.all(power[extending] > 0)
    assert np.all(
        power[(telemetry.torque_measured_nm < -1.0) & (telemetry.hip_velocity_deg_s > 20.0)] < 0
    )


def test_safe_state_refuses_assistance_until_rearmed() -> None:
    clock = VirtualClock()
    exo = SimulatedExo(device_spec(PROTOCOL), clock)
    exo.set_profile(PROFILE)
    exo.set_assistance(True)
    clock.advance(3.0)
    exo.safe_stop()
    assert exo.link_state() is LinkState.SAFE
    with pytest.raises(DeviceError) as caught:
        exo.set_assistance(True)
    assert str(caught.value) == (
        "the exoskeleton is in its safe state: rearm it before switching assistance on"
    )
    exo.rearm()
    assert exo.link_state() is LinkState.OK
    exo.set_assistance(True)
    clock.advance(3.0)
    assert np.abs(exo.read_telemetry().torque_command_nm[-500:]).max() > 3.0
    exo.close()
    with pytest.raises(DeviceError):
        exo.read_telemetry()


def test_refused_profile_raises_and_keeps_the_old_one() -> None:
    clock = VirtualClock()
    exo = SimulatedExo(device_spec(ProtocolSpec(safety=SafetySpec(torque_limit_nm=9.0))), clock)
    exo.set_profile(PROFILE)
    with pytest.raises(DeviceError):
        exo.set_profile(TorqueProfile((10.0, 10.0, 15.0, 7.0, 60.0, 15.0)))
    assert exo.controller.profile is PROFILE
    assert exo.info.torque_limit_nm == 9.0 and exo.info.control_rate_hz == 500.0


def test_ground_truth_and_mocap_acquisition() -> None:
    clock = VirtualClock()
    exo = SimulatedExo(
        device_spec(PROTOCOL), clock, walker=WalkerParams(stance_swing_ratio=1.2), seed=5
    )
    clock.advance(30.0)
    truth = exo.ground_truth()
    assert truth.until_s == pytest.approx(30.0)
    assert 25 <= truth.heel_strike_s[0].size <= 29
    frames = exo.mocap.read_frames()
    assert len(frames) == 3001 and exo.mocap.read_frames().time_s.size == 0
    stance = frames.foot_contact.mean()
    assert stance / (1 - stance) == pytest.approx(1.2, rel=0.05)


def test_real_time_driver_keeps_the_device_ticking() -> None:
    exo = SimulatedExo(device_spec(PROTOCOL), RealClock())
    with RealTimeDriver(exo) as driver:
        exo.set_profile(PROFILE)
        exo.set_assistance(True)
        wait_for(lambda: driver.ticks >= 300, 10.0)
    telemetry = exo.read_telemetry()
    assert driver.ticks >= 250
    lateness = driver.lateness_s()
    assert lateness.size == driver.ticks and np.all(lateness >= 0)
    assert np.median(lateness) < 0.005  # loose: the benchmark measures p99 on a quiet machine
    np.testing.assert_allclose(np.diff(telemetry.time_s), 1 / 500)
    with pytest.raises(UsageError):
        RealTimeDriver(SimulatedExo(device_spec(PROTOCOL), VirtualClock()))
