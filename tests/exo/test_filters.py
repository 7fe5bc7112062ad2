"""The recursive filters against scipy.signal.lfilter called on the whole signal, and split
invariance (the same bits however the signal is cut into calls).

Tolerance against a whole-signal lfilter: 1e-11 of the signal's magnitude (the filters run
lfilter themselves; the bound leaves room for another scipy build's rounding).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import signal

from prefex_cli.clock import VirtualClock
from prefex_cli.errors import UsageError
from prefex_cli.exo.sim.filters import (
    RecursiveFilter,
    butterworth_lowpass,
    first_order_lag,
)
from prefex_cli.exo.sim.simulated import SensorSpec, SimulatedExo
from prefex_cli.exo.sim.walker import Walker, WalkerParams
from prefex_cli.protocol import ProtocolSpec
from prefex_cli.session.device_spec import device_spec

RATE_HZ = 500.0
RELATIVE = 1e-11


def encoder_angles(seconds: float = 30.0, seed: int = 5) -> np.ndarray:
    """(n, 2) hip encoder angles as the simulator makes them (noise, 14-bit quantization)."""
    walker = Walker(WalkerParams(stance_swing_ratio=1.3), np.random.default_rng(seed))
    times = np.arange(0.0, seconds, 1.0 / RATE_HZ)
    noise = 0.05 * np.random.default_rng(seed + 1).standard_normal((times.size, 2))
    resolution = 360.0 / 2**14
    return np.round((walker.hip_flexion_deg(times) + noise) / resolution) * resolution


def assert_close(ours: np.ndarray, reference: np.ndarray) -> None:
    scale = float(np.abs(reference).max())
    assert scale > 0
    assert float(np.abs(ours - reference).max()) <= RELATIVE * scale


@pytest.mark.parametrize("cutoff_hz", [0.5, 8.0, 20.0, 100.0, 240.0])
def test_butterworth_coefficients_match_scipy(cutoff_hz: float) -> None:
    b, a = butterworth_lowpass(cutoff_hz, RATE_HZ)
    b_ref, a_ref = signal.butter(2, cutoff_hz, fs=RATE_HZ)
    np.testing.assert_allclose(b, b_ref, rtol=1e-12, atol=1e-17)
    np.testing.assert_allclose(a, a_ref, rtol=1e-12, atol=1e-15)
    # DC gain 1 (to the coefficients' own rounding: 4e-12 at 0.5 Hz, 2e-14 at 8 Hz)
    assert sum(b) / sum(a) == pytest.approx(1.0, abs=1e-11)


def test_phase_filter_matches_lfilter_started_at_rest() -> None:
    angles = encoder_angles()
    b, a = butterworth_lowpass(8.0, RATE_HZ)
    ours = RecursiveFilter(b, a, channels=(2,), start_at_rest=True).step(angles)
    zi = signal.lfilter_zi(b, a)[:, None] * angles[0]
    reference, _ = signal.lfilter(b, a, angles, axis=0, zi=zi)
    assert_close(ours, reference)


def test_velocity_filter_matches_lfilter() -> None:
    angles = encoder_angles()
    difference = np.diff(angles, axis=0, prepend=angles[:1]) * RATE_HZ
    b, a = butterworth_lowpass(20.0, RATE_HZ)
    assert_close(
        RecursiveFilter(b, a, channels=(2,)).step(difference),
        signal.lfilter(b, a, difference, axis=0),
    )


def test_actuator_lag_matches_lfilter_and_its_step_response() -> None:
    b, a = first_order_lag(0.008, RATE_HZ)
    torque = np.repeat(np.random.default_rng(3).uniform(-20, 20, size=(40, 2)), 137, axis=0)
    assert_close(
        RecursiveFilter(b, a, channels=(2,)).step(torque), signal.lfilter(b, a, torque, axis=0)
    )
    step = RecursiveFilter(b, a).step(np.ones(50))
    ticks = np.arange(50)
    np.testing.assert_allclose(step, 1.0 - np.exp(-(ticks + 1) / (RATE_HZ * 0.008)), rtol=1e-13)


def test_the_simulator_filters_match_lfilter_on_its_own_telemetry() -> None:
    protocol = ProtocolSpec()
    clock = VirtualClock()
    exo = SimulatedExo(
        device_spec(protocol), clock, seed=4, sensors=SensorSpec(torque_noise_nm=0.0)
    )
    exo.set_profile(protocol.familiarization.profile)
    exo.set_assistance(True)
    clock.advance(12.0)
    telemetry = exo.read_telemetry()
    angle = telemetry.hip_angle_deg
    difference = np.diff(angle, axis=0, prepend=angle[:1]) * RATE_HZ
    b, a = signal.butter(2, SensorSpec().velocity_cutoff_hz, fs=RATE_HZ)
    assert_close(telemetry.hip_velocity_deg_s, signal.lfilter(b, a, difference, axis=0))
    lag = np.exp(-1.0 / (RATE_HZ * SensorSpec().actuator_time_constant_s))
    command = telemetry.torque_command_nm
    assert np.abs(command).max() > 5.0
    assert_close(
        telemetry.torque_measured_nm, signal.lfilter([1.0 - lag], [1.0, -lag], command, axis=0)
    )


@settings(max_examples=40, deadline=None)
@given(
    st.lists(st.integers(0, 1500), min_size=1, max_size=30),
    st.sampled_from(["butterworth", "lag"]),
    st.booleans(),
)
def test_any_split_gives_bit_identical_output(sizes: list[int], kind: str, at_rest: bool) -> None:
    b, a = (
        butterworth_lowpass(8.0, RATE_HZ)
        if kind == "butterworth"
        else first_order_lag(0.008, RATE_HZ)
    )
    x = np.random.default_rng(len(sizes)).standard_normal((sum(sizes), 2)) * 30.0 + 5.0
    whole = RecursiveFilter(b, a, channels=(2,), start_at_rest=at_rest).step(x)
    pieces = RecursiveFilter(b, a, channels=(2,), start_at_rest=at_rest)
    splits = np.cumsum(sizes)[:-1]
    parts = [pieces.step(part) for part in np.split(x, splits)]
    assert np.array_equal(np.concatenate(parts), whole)


def test_sample_by_sample_gives_the_bits_of_one_call() -> None:
    b, a = butterworth_lowpass(20.0, RATE_HZ)
    x = encoder_angles(seconds=5.0)[:, 0]
    single = RecursiveFilter(b, a)
    whole = RecursiveFilter(b, a).step(x)
    assert np.array_equal(np.concatenate([single.step(x[k : k + 1]) for k in range(x.size)]), whole)


def test_invalid_designs_and_inputs() -> None:
    with pytest.raises(UsageError) as caught:
        butterworth_lowpass(300.0, RATE_HZ)
    assert str(caught.value) == (
        "Butterworth filter: need 0 < cutoff (300.0 Hz) < half the sample rate (500.0 Hz)"
    )
    with pytest.raises(UsageError) as caught:
        first_order_lag(0.0, RATE_HZ)
    assert str(caught.value) == ("first-order lag: time constant and sample rate must be positive")
    with pytest.raises(UsageError) as caught:
        RecursiveFilter(*butterworth_lowpass(8.0, RATE_HZ), channels=(2,)).step(np.zeros((4, 3)))
    assert str(caught.value) == "recursive filter: input shape (4, 3) does not match (n, 2)"
    with pytest.raises(UsageError) as caught:
        RecursiveFilter([1.0], [1.0, -1.5])
    assert str(caught.value) == "recursive filter: the poles must lie inside the unit circle"
