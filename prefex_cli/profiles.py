"""Torque profiles: the six features, their grid, the smooth trapezoidal lobes, perturbation.

A profile assists one leg over its gait cycle (0-100 %GC, 0 at that leg's heel strike) with
two lobes (Ramella et al., Table I and Fig. 2):

- extension (negative torque): rises from 0 at ``extension_peak_time - extension_rise_time``
  (which may be negative, i.e. in the previous cycle) to ``-extension_peak_torque`` at
  ``extension_peak_time``, holds for ``plateau_pct``, falls back to 0 over ``extension_fall_pct``;
- flexion (positive torque): the same with the flexion features and ``flexion_fall_pct``.

The paper leaves the fall time, the plateau and the smoothing curve open; prefex makes them
protocol parameters (:class:`LobeShape`) with defaults of 20 / 15 / 0 %GC and a C1 smoothstep
``s(x) = 3x^2 - 2x^3`` (``c2``: ``6x^5 - 15x^4 + 10x^3``), so torque and its rate are continuous.
Phase arithmetic wraps modulo 100 %GC. Flexion is positive, extension negative.
"""

from __future__ import annotations

import enum
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import UsageError
from .records.features import FEATURE_NAMES

if TYPE_CHECKING:  # the session records load with a session file, not with a protocol
    from .records.session import ProfileRecord

#: Feature groups perturbed together in validation (one sign per group).
PERTURBATION_GROUPS: dict[str, tuple[str, ...]] = {
    "peak_torques": ("extension_peak_torque", "flexion_peak_torque"),
    "peak_times": ("extension_peak_time", "flexion_peak_time"),
    "rise_times": ("extension_rise_time", "flexion_rise_time"),
}

#: The eWalk motors' maximum torque; no protocol may set a limit above it.
DEVICE_MAX_TORQUE_NM = 32.0
CYCLE_PCT = 100.0


class Smoothing(enum.StrEnum):
    """The curve between the knots of a lobe."""

    C1 = "c1"
    C2 = "c2"


def smoothstep(x: NDArray[np.float64], smoothing: Smoothing) -> NDArray[np.float64]:
    """s(x) on [0, 1] with s(0) = 0, s(1) = 1, s'(0) = s'(1) = 0 (and s'' too for C2)."""
    if smoothing is Smoothing.C2:
        return x * x * x * (x * (6.0 * x - 15.0) + 10.0)
    return x * x * (3.0 - 2.0 * x)


@dataclass(frozen=True)
class FeatureRange:
    """The closed interval ``[low, high]`` a feature is drawn from."""

    low: float
    high: float

    def __post_init__(self) -> None:
        if not self.low <= self.high:
            raise UsageError(f"feature range: min {self.low} is above max {self.high}")

    @property
    def width(self) -> float:
        return self.high - self.low


@dataclass(frozen=True)
class FeatureSpace:
    """The six feature ranges and the grid step profiles are drawn on."""

    ranges: tuple[FeatureRange, ...]
    grid_step: float = 0.1

    def __post_init__(self) -> None:
        if len(self.ranges) != len(FEATURE_NAMES):
            raise UsageError(f"a feature space needs {len(FEATURE_NAMES)} ranges")
        if not self.grid_step > 0:
            raise UsageError("grid step must be positive")

    @classmethod
    def from_mapping(cls, ranges: Mapping[str, Sequence[float]], grid_step: float) -> FeatureSpace:
        return cls(
            tuple(FeatureRange(*map(float, ranges[name])) for name in FEATURE_NAMES), grid_step
        )

    @property
    def low(self) -> NDArray[np.float64]:
        return np.array([r.low for r in self.ranges])

    @property
    def high(self) -> NDArray[np.float64]:
        return np.array([r.high for r in self.ranges])

    def grid_counts(self) -> NDArray[np.int64]:
        """Number of grid values per feature, low and high included."""
        return np.floor(np.round((self.high - self.low) / self.grid_step, 9)).astype(np.int64) + 1

    def grid_size(self) -> int:
        """Number of distinct profiles on the grid (a Python int: it exceeds 2**63 easily)."""
        total = 1
        for count in self.grid_counts():
            total *= int(count)
        return total

    def from_indices(self, indices: NDArray[np.int64]) -> NDArray[np.float64]:
        """Grid indices ``(..., 6)`` -> feature values, rounded to the grid's decimals."""
        decimals = max(0, int(np.ceil(-np.log10(self.grid_step) - 1e-9)))
        values: NDArray[np.float64] = np.asarray(
            np.round(self.low + indices * self.grid_step, decimals), dtype=np.float64
        )
        return values

    def scale(self, features: ArrayLike) -> NDArray[np.float64]:
        """Features ``(..., 6)`` -> [0, 1] per feature with the range bounds (min-max scaling)."""
        width = np.where(self.high > self.low, self.high - self.low, 1.0)
        return (np.asarray(features, dtype=float) - self.low) / width

    def unscale(self, scaled: ArrayLike) -> NDArray[np.float64]:
        width = np.where(self.high > self.low, self.high - self.low, 1.0)
        return self.low + np.asarray(scaled, dtype=float) * width

    def on_grid(self, features: ArrayLike) -> bool:
        f = np.asarray(features, dtype=float)
        steps = (f - self.low) / self.grid_step
        return bool(
            np.all(np.abs(steps - np.round(steps)) < 1e-6)
            and np.all(f >= self.low - 1e-9)
            and np.all(f <= self.high + 1e-9)
        )


@dataclass(frozen=True)
class LobeShape:
    """The lobe parameters the paper leaves open, in %GC (docs/devices.md: the whole formula)."""

    extension_fall_pct: float = 20.0
    flexion_fall_pct: float = 15.0
    plateau_pct: float = 0.0
    smoothing: Smoothing = Smoothing.C1

    def __post_init__(self) -> None:
        if self.extension_fall_pct <= 0 or self.flexion_fall_pct <= 0 or self.plateau_pct < 0:
            raise UsageError("lobe fall times must be positive and the plateau not negative")


@dataclass(frozen=True)
class TorqueLimit:
    """The one hard torque limit, applied to every command: |tau| <= limit_nm <= 32 Nm."""

    limit_nm: float

    def __post_init__(self) -> None:
        if not 0 < self.limit_nm <= DEVICE_MAX_TORQUE_NM:
            raise UsageError(
                f"torque limit must be in (0, {DEVICE_MAX_TORQUE_NM:g}] Nm, got {self.limit_nm}"
            )

    def apply(self, torque_nm: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.clip(torque_nm, -self.limit_nm, self.limit_nm)


@dataclass(frozen=True)
class SafetySpec:
    """The limits every torque command obeys (a protocol's ``safety:``, a device's own):
    ``torque_limit_nm`` (Nm, at most 32), ``rate_limit_nm_per_s`` the largest change per second
    (Nm/s), ``ramp_s`` the crossfade when assistance switches or the profile changes (s)."""

    torque_limit_nm: float = 12.0
    rate_limit_nm_per_s: float = 200.0
    ramp_s: float = 0.5

    @property
    def limit(self) -> TorqueLimit:
        return TorqueLimit(self.torque_limit_nm)


@dataclass(frozen=True)
class TorqueProfile:
    """One assistance profile: six feature values and an id within its batch.

    ``id`` is -1 for profiles outside a batch (familiarization, perturbed versions).
    """

    features: tuple[float, ...]
    id: int = -1
    label: str = field(default="", compare=False)

    def __post_init__(self) -> None:
        if len(self.features) != len(FEATURE_NAMES):
            raise UsageError(
                f"a torque profile has {len(FEATURE_NAMES)} features, got {len(self.features)}"
            )
        if not all(np.isfinite(self.features)):
            raise UsageError("torque profile features must be finite numbers")
        if self.features[0] < 0 or self.features[3] < 0:
            raise UsageError("peak torques are magnitudes and must not be negative")
        if self.features[2] <= 0 or self.features[5] <= 0:
            raise UsageError("rise times must be positive")

    @classmethod
    def from_mapping(cls, values: Mapping[str, float], id: int = -1) -> TorqueProfile:
        return cls(tuple(float(values[name]) for name in FEATURE_NAMES), id)

    def as_dict(self) -> dict[str, float]:
        return dict(zip(FEATURE_NAMES, self.features, strict=True))

    @classmethod
    def from_record(cls, record: ProfileRecord) -> TorqueProfile:
        """A profile as a session file recorded it."""
        return cls(record.features, record.id, record.label)

    def to_record(self) -> ProfileRecord:
        """The profile as session files record it."""
        from .records.session import ProfileRecord

        return ProfileRecord(**self.as_dict(), id=self.id, label=self.label)

    def __getitem__(self, name: str) -> float:
        return self.features[FEATURE_NAMES.index(name)]

    def vector(self) -> NDArray[np.float64]:
        return np.array(self.features, dtype=float)

    def torque_nm(
        self, phase_pct: ArrayLike, shape: LobeShape = LobeShape(), limit: TorqueLimit | None = None
    ) -> NDArray[np.float64]:
        """Torque at each phase (any shape, %GC, wrapped modulo 100), limited if ``limit``."""
        phase = np.asarray(phase_pct, dtype=float)
        ext_torque, ext_peak, ext_rise, flex_torque, flex_peak, flex_rise = self.features
        torque = flex_torque * _lobe(
            phase, flex_peak, flex_rise, shape.plateau_pct, shape.flexion_fall_pct, shape.smoothing
        ) - ext_torque * _lobe(
            phase, ext_peak, ext_rise, shape.plateau_pct, shape.extension_fall_pct, shape.smoothing
        )
        return limit.apply(torque) if limit is not None else torque

    def perturbed(
        self, group: str, sign: int, torque_delta_nm: float, time_delta_pct: float
    ) -> TorqueProfile:
        """This profile with one feature group moved by ``sign`` times its delta.

        Peak torques move by ``torque_delta_nm``; peak and rise times by ``time_delta_pct``.
        The result may leave the batch ranges; peak torques stay >= 0 and rise times >= 1 %GC
        so the profile stays valid (the torque limit is enforced on the device side anyway).
        """
        if group not in PERTURBATION_GROUPS:
            raise UsageError(
                f"unknown perturbation group {group!r}; valid: " + ", ".join(PERTURBATION_GROUPS)
            )
        if sign not in (-1, 1):
            raise UsageError(f"perturbation sign must be -1 or +1, got {sign}")
        values = self.as_dict()
        delta = torque_delta_nm if group == "peak_torques" else time_delta_pct
        for name in PERTURBATION_GROUPS[group]:
            moved = values[name] + sign * delta
            floor = 1.0 if name.endswith("rise_time") else 0.0
            values[name] = round(max(floor, moved), 6)
        unit = "Nm" if group == "peak_torques" else "%GC"
        label = f"{group} {'+' if sign > 0 else '-'}{delta:g} {unit}"
        return replace(TorqueProfile.from_mapping(values), label=label)


def _lobe(
    phase: NDArray[np.float64],
    peak_pct: float,
    rise_pct: float,
    plateau_pct: float,
    fall_pct: float,
    smoothing: Smoothing,
) -> NDArray[np.float64]:
    """Unit lobe in [0, 1]: smooth rise over ``rise_pct`` to the peak, plateau, smooth fall.

    ``d`` is the phase since onset, wrapped into [0, 100), so an onset in the previous cycle
    (negative) or a fall past 100 %GC both work.
    """
    onset = peak_pct - rise_pct
    d = np.mod(phase - onset, CYCLE_PCT)
    rising = d < rise_pct
    fall_start = rise_pct + plateau_pct
    falling = (d >= fall_start) & (d < fall_start + fall_pct)
    out = np.where(d < fall_start, 1.0, 0.0)
    out = np.where(rising, smoothstep(np.clip(d / rise_pct, 0.0, 1.0), smoothing), out)
    fall_x = np.clip(1.0 - (d - fall_start) / fall_pct, 0.0, 1.0)
    return np.where(falling, smoothstep(fall_x, smoothing), out)


def lobe_bounds_pct(profile: TorqueProfile, shape: LobeShape) -> dict[str, tuple[float, float]]:
    """(onset, end) of each lobe in %GC, unwrapped (onset may be < 0, end may be > 100)."""
    _, ext_peak, ext_rise, _, flex_peak, flex_rise = profile.features
    return {
        "extension": (ext_peak - ext_rise, ext_peak + shape.plateau_pct + shape.extension_fall_pct),
        "flexion": (flex_peak - flex_rise, flex_peak + shape.plateau_pct + shape.flexion_fall_pct),
    }
