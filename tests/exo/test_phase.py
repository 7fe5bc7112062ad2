"""Gait-phase estimation from the hip encoder against the walker's ground truth (issue 4 bounds).

Bounds: steady-state RMS phase error <= 3 %GC; converged within 3 strides of start-up and of a
10 % stride-time change, i.e. from the 3rd complete stride on, the RMS error over the next ten
strides is <= 3 %GC and no single stride's RMS error exceeds 5 %GC (an estimator still 10 % off
in stride time scores 5.8 on its stride; a single stride can exceed 3 by stride-to-stride
variability alone, the next stride being unknown); >= 99 % of heel strikes detected
within 30 ms, and no detection farther than 30 ms from a true heel strike. The encoder signal is
the simulator's (noise 0.05 deg, 14-bit quantization), assistance off.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from prefex_cli.clock import VirtualClock
from prefex_cli.errors import UsageError
from prefex_cli.exo.sim.phase import SATURATION_PCT, PhaseEstimator, PhaseEstimatorConfig
from prefex_cli.exo.sim.simulated import SimulatedExo
from prefex_cli.exo.sim.walker import Walker, WalkerParams
from prefex_cli.protocol import ProtocolSpec
from prefex_cli.records.telemetry import TelemetryBlock
from prefex_cli.session.device_spec import device_spec

TOLERANCE_S = 0.030


def walk(params: WalkerParams, seed: int, duration_s: float) -> tuple[TelemetryBlock, Walker]:
    clock = VirtualClock()
    exo = SimulatedExo(device_spec(ProtocolSpec()), clock, walker=params, seed=seed)
    clock.advance(duration_s)
    return exo.read_telemetry(), exo.walker


def phase_error(telemetry: TelemetryBlock, walker: Walker) -> np.ndarray:
    """(n, 2) circular error estimated - true, %GC in [-50, 50) (NaN while unknown)."""
    truth = walker.true_phase_pct(telemetry.time_s)
    return np.mod(telemetry.phase_pct - truth + 50.0, 100.0) - 50.0


def assert_converged(rms: np.ndarray) -> None:
    after = rms[3:13]
    assert np.sqrt(np.mean(after**2)) <= 3.0, rms[:13]
    assert np.all(rms[3:] <= 5.0), rms


def per_stride_rms(error: np.ndarray, times: np.ndarray, strikes: np.ndarray) -> np.ndarray:
    """RMS error over each complete true stride (NaN counts as not converged: inf)."""
    out = []
    for start, stop in itertools.pairwise(strikes):
        part = error[(times >= start) & (times < stop)]
        out.append(np.inf if np.isnan(part).any() else float(np.sqrt(np.mean(part**2))))
    return np.array(out)


def heel_strike_scores(
    telemetry: TelemetryBlock, walker: Walker, leg: int, end_s: float
) -> tuple[float, int]:
    """(recall within 30 ms over true strikes in [3 s, end - 1 s], false detections)."""
    detected = telemetry.time_s[telemetry.heel_strike[:, leg]]
    truth = walker.heel_strikes_s(leg, end_s + 2.0)
    scored = truth[(truth >= 3.0) & (truth <= end_s - 1.0)]
    recall = float(np.mean([np.abs(detected - t).min() <= TOLERANCE_S for t in scored]))
    false = int(sum(np.abs(truth - d).min() > TOLERANCE_S for d in detected))
    return recall, false


@pytest.mark.parametrize("ratio", [1.0, 1.3, 1.6, 1.9])
@pytest.mark.parametrize("seed", [11, 12])
def test_phase_and_heel_strikes_within_bounds(ratio: float, seed: int) -> None:
    rng = np.random.default_rng(seed)
    params = WalkerParams(
        stance_swing_ratio=ratio,
        rom_scale=float(rng.uniform(0.8, 1.2)),
        hip_offset_deg=float(rng.normal(0, 3)),
        stride_cv=0.02,
    )
    telemetry, walker = walk(params, seed, 90.0)
    error = phase_error(telemetry, walker)
    steady = telemetry.time_s >= 10.0
    assert np.sqrt(np.mean(error[steady] ** 2)) <= 3.0
    for leg in (0, 1):
        strikes = walker.heel_strikes_s(leg, 90.0)
        rms = per_stride_rms(error[:, leg], telemetry.time_s, strikes)
        assert_converged(rms)
        recall, false = heel_strike_scores(telemetry, walker, leg, 90.0)
        assert recall >= 0.99
        assert false == 0


@pytest.mark.parametrize("factor", [0.9, 1.1])
def test_converges_within_three_strides_of_a_ten_percent_stride_change(factor: float) -> None:
    change_s = 30.0
    params = WalkerParams(stride_time_s=1.1, stride_time_changes=((change_s, 1.1 * factor),))
    telemetry, walker = walk(params, 3, 60.0)
    error = phase_error(telemetry, walker)
    for leg in (0, 1):
        strikes = walker.heel_strikes_s(leg, 60.0)
        strikes = strikes[strikes >= change_s]
        rms = per_stride_rms(error[:, leg], telemetry.time_s, strikes)
        assert_converged(rms)
        assert heel_strike_scores(telemetry, walker, leg, 60.0) == (1.0, 0)


def test_unknown_until_the_first_heel_strike_then_saturates_below_100() -> None:
    telemetry, _ = walk(WalkerParams(), 4, 10.0)
    phase = telemetry.phase_pct
    first = np.argmax(telemetry.heel_strike, axis=0)
    for leg in (0, 1):
        assert np.isnan(phase[: first[leg], leg]).all()
        assert not np.isnan(phase[first[leg] :, leg]).any()
    assert np.nanmax(phase) <= SATURATION_PCT and np.nanmin(phase) >= 0.0


def test_same_output_sample_by_sample_or_in_blocks() -> None:
    walker = Walker(WalkerParams(stance_swing_ratio=1.2), np.random.default_rng(5))
    times = np.arange(0, 6.0, 0.002)
    noise = 0.05 * np.random.default_rng(6).standard_normal((times.size, 2))
    angles = np.round((walker.hip_flexion_deg(times) + noise) / 0.022) * 0.022
    whole = PhaseEstimator().step(times, angles)
    assert whole.heel_strike.sum() >= 8
    single = PhaseEstimator()
    outputs = [single.step(times[k : k + 1], angles[k : k + 1]) for k in range(times.size)]
    splits = np.cumsum(np.random.default_rng(7).integers(1, 400, size=60))
    splits = splits[splits < times.size]
    blocky = PhaseEstimator()
    pieces = [
        blocky.step(t, a)
        for t, a in zip(np.split(times, splits), np.split(angles, splits), strict=True)
    ]
    for parts in (outputs, pieces):
        np.testing.assert_array_equal(np.concatenate([p.phase_pct for p in parts]), whole.phase_pct)
        np.testing.assert_array_equal(
            np.concatenate([p.heel_strike for p in parts]), whole.heel_strike
        )


def test_config_is_validated() -> None:
    with pytest.raises(UsageError) as caught:
        PhaseEstimatorConfig(prior_stride_s=5.0)
    assert str(caught.value) == (
        "phase estimator: prior stride time must be in [0.4, 3.0] s, got 5.0"
    )
