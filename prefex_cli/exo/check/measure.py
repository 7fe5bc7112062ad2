"""The check's measurements: plain functions of recorded telemetry (numpy only, no device).

Arrays are per sample, oldest first: ``device_s`` the sample's device time, ``receipt_s`` the
host time its TELEMETRY batch arrived, ``index`` the sample index, ``torque`` (n, 2) the
commanded torque (Nm), ``phase`` (n, 2) the estimated gait phase (%GC, NaN while unknown),
``heel`` (n, 2) the heel-strike flags. Every function is exact on its inputs (tests compare
them with hand-computed values).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

#: |torque| at or below this is zero (the contract says exactly 0; f32 telemetry is exact at 0)
ZERO_NM = 1e-3

Floats = NDArray[np.floating[Any]]


def batch_rate_hz(receipt_s: Floats) -> float:
    """Samples per second of host time: the samples after the first batch over the time from
    the first batch's arrival to the last one's (NaN with fewer than two batches)."""
    if len(receipt_s) == 0:
        return math.nan
    first, last = receipt_s[0], receipt_s[-1]
    if last <= first:
        return math.nan
    return float(np.count_nonzero(receipt_s > first) / (last - first))


def missing_samples(index: NDArray[np.int64]) -> int:
    """Samples the indices skip (a gap of k between neighbours is k - 1 missing)."""
    if len(index) < 2:
        return 0
    steps = np.mod(np.diff(np.asarray(index, dtype=np.int64)), 2**32)
    return int(np.sum(np.where(steps > 0, steps - 1, 0)))


@dataclass(frozen=True)
class Spread:
    """How late samples arrive, beyond the earliest: p99 and max of (receipt - device time)
    minus its minimum, s. A steady device delivers every sample within one batch period."""

    p99_s: float
    max_s: float


def arrival_spread(receipt_s: Floats, device_s: Floats) -> Spread:
    if len(receipt_s) == 0:
        return Spread(math.nan, math.nan)
    age = receipt_s - device_s
    late = age - age.min()
    return Spread(float(np.percentile(late, 99)), float(late.max()))


@dataclass(frozen=True)
class Slope:
    """The largest |dtau/dt| (Nm/s) between consecutive samples, where and on which leg."""

    nm_per_s: float
    device_s: float
    leg: int


def largest_slope(
    device_s: Floats, index: NDArray[np.int64], torque: Floats, start_s: float, end_s: float
) -> Slope:
    """Over consecutive samples (index + 1) with both device times in [start_s, end_s]."""
    inside = (device_s >= start_s) & (device_s <= end_s)
    steps = np.mod(np.diff(np.asarray(index, dtype=np.int64)), 2**32)
    pairs = inside[1:] & inside[:-1] & (steps == 1)
    dt = np.diff(device_s)
    pairs &= dt > 0
    if not pairs.any():
        return Slope(0.0, math.nan, 0)
    rate = np.abs(np.diff(torque, axis=0)) / np.where(dt > 0, dt, 1.0)[:, None]
    rate[~pairs] = 0.0
    k, leg = np.unravel_index(int(np.argmax(rate)), rate.shape)
    return Slope(float(rate[k, leg]), float(device_s[k + 1]), int(leg))


@dataclass(frozen=True)
class ToZero:
    """Torque before ``anchor`` (largest |tau| of the last sample at or before it, Nm) and the
    time from the anchor to the first sample from which every sample up to ``end`` is zero
    (None: not zero by the end of the window)."""

    torque_before_nm: float
    after_s: float | None
    still_nm: float  # |tau| of the last sample in the window


def time_to_zero(device_s: Floats, torque: Floats, anchor_s: float, end_s: float) -> ToZero:
    before = np.flatnonzero(device_s <= anchor_s)
    torque_before = float(np.abs(torque[before[-1]]).max()) if len(before) else math.nan
    window = np.flatnonzero((device_s > anchor_s) & (device_s <= end_s))
    if not len(window):
        return ToZero(torque_before, None, math.nan)
    magnitude = np.abs(torque[window]).max(axis=1)
    still = float(magnitude[-1])
    nonzero = np.flatnonzero(magnitude > ZERO_NM)
    if not len(nonzero):
        return ToZero(torque_before, float(device_s[window[0]] - anchor_s), still)
    last = int(nonzero[-1])
    if last == len(window) - 1:
        return ToZero(torque_before, None, still)
    return ToZero(torque_before, float(device_s[window[last + 1]] - anchor_s), still)


@dataclass(frozen=True)
class PhaseQuality:
    """The gait phase against the device's own heel strikes (0 %GC at each, by definition):
    heel strikes per leg, the largest distance of the phase at a heel strike from 0 %GC, the
    median phase difference between the legs (right - left, about 50 %GC in walking), and the
    fraction of samples with the phase unknown (NaN)."""

    strikes: tuple[int, int]
    worst_at_strike_pct: float
    legs_apart_pct: float
    unknown_fraction: float


def phase_quality(phase: Floats, heel: NDArray[np.bool_]) -> PhaseQuality:
    strikes = (int(heel[:, 0].sum()), int(heel[:, 1].sum()))
    at_strike = phase[heel]
    if len(at_strike):
        distance = np.abs((at_strike + 50.0) % 100.0 - 50.0)  # circular distance to 0
        worst = float(np.nanmax(distance)) if np.isfinite(distance).any() else math.inf
    else:
        worst = math.nan
    both = np.isfinite(phase).all(axis=1)
    apart = float(np.median((phase[both, 0] - phase[both, 1]) % 100.0)) if both.any() else math.nan
    unknown = float(np.mean(~np.isfinite(phase))) if phase.size else 1.0
    return PhaseQuality(strikes, worst, apart, unknown)


def largest_between(device_s: Floats, torque: Floats, start_s: float, end_s: float) -> float:
    """The largest |tau| (Nm, either leg) of the samples in (start_s, end_s]; NaN if none."""
    inside = (device_s > start_s) & (device_s <= end_s)
    return float(np.abs(torque[inside]).max()) if inside.any() else math.nan
