"""The protocol's frozen dataclasses: every parameter of an experiment, with the paper's values
as defaults. ``ProtocolSpec.to_dict()`` is the resolved protocol as a protocol file writes it."""

from __future__ import annotations

import enum
from dataclasses import asdict, dataclass, field
from typing import Any

from ..learning.learner_settings import LearnerSettings
from ..profiles import PERTURBATION_GROUPS, FeatureSpace, LobeShape, SafetySpec, TorqueProfile
from ..records.features import FEATURE_NAMES

PROTOCOL_FORMAT_VERSION = 1

PAPER_RANGES: dict[str, tuple[float, float]] = {
    "extension_peak_torque": (5.0, 8.0),
    "extension_peak_time": (10.0, 20.0),
    "extension_rise_time": (10.0, 20.0),
    "flexion_peak_torque": (5.0, 8.0),
    "flexion_peak_time": (55.0, 65.0),
    "flexion_rise_time": (10.0, 20.0),
}
FAMILIARIZATION_PROFILE: dict[str, float] = {
    "extension_peak_torque": 7.0,
    "extension_peak_time": 10.0,
    "extension_rise_time": 15.0,
    "flexion_peak_torque": 7.0,
    "flexion_peak_time": 60.0,
    "flexion_rise_time": 15.0,
}


class SignRule(enum.StrEnum):
    RANDOM = "random"
    PLUS = "plus"
    MINUS = "minus"


@dataclass(frozen=True)
class TimingSpec:
    """One comparison: A for ``trial_s``, off for ``gap_s``, B for ``trial_s``, then the answer
    is taken while walking unassisted for at least ``answer_s``."""

    trial_s: float = 20.0
    gap_s: float = 5.0
    answer_s: float = 5.0

    @property
    def comparison_s(self) -> float:
        return 2 * self.trial_s + self.gap_s + self.answer_s


@dataclass(frozen=True)
class FamiliarizationSpec:
    duration_s: float = 600.0
    profile: TorqueProfile = field(
        default_factory=lambda: TorqueProfile.from_mapping(FAMILIARIZATION_PROFILE)
    )


@dataclass(frozen=True)
class ValidationSpec:
    """One comparison per group: preferred vs perturbed, sign by ``signs``, order randomized."""

    groups: tuple[str, ...] = tuple(PERTURBATION_GROUPS)
    torque_delta_nm: float = 2.0
    time_delta_pct: float = 7.0
    signs: SignRule = SignRule.RANDOM
    repeats: int = 1


@dataclass(frozen=True)
class ProtocolSpec:
    name: str = "unnamed"
    description: str = ""
    features: FeatureSpace = field(
        default_factory=lambda: FeatureSpace.from_mapping(PAPER_RANGES, 0.1)
    )
    shape: LobeShape = LobeShape()
    batch_size: int = 40
    comparisons: int = 12
    timing: TimingSpec = TimingSpec()
    familiarization: FamiliarizationSpec = FamiliarizationSpec()
    validation: ValidationSpec = ValidationSpec()
    treadmill_speed_m_s: float = 1.1
    stride_time_s: float = 1.1
    control_rate_hz: float = 500.0
    mocap_rate_hz: float = 100.0
    safety: SafetySpec = SafetySpec()
    learning: LearnerSettings = LearnerSettings()  # the learning core's own settings
    source: str = field(default="<built-in>", compare=False)
    #: top-level keys the file did not have (their defaults were taken), in file order
    defaults_taken: tuple[str, ...] = field(default=(), compare=False)

    def to_dict(self) -> dict[str, Any]:
        """The resolved protocol, defaults included, in the shape of a protocol file."""
        return {
            "format_version": PROTOCOL_FORMAT_VERSION,
            "name": self.name,
            "description": self.description,
            "features": {
                "grid_step": self.features.grid_step,
                "ranges": {
                    name: [r.low, r.high]
                    for name, r in zip(FEATURE_NAMES, self.features.ranges, strict=True)
                },
            },
            "shape": {**asdict(self.shape), "smoothing": str(self.shape.smoothing)},
            "batch": {"size": self.batch_size},
            "comparisons": self.comparisons,
            "timing": asdict(self.timing),
            "familiarization": {
                "duration_s": self.familiarization.duration_s,
                "profile": self.familiarization.profile.as_dict(),
            },
            "validation": {
                "groups": list(self.validation.groups),
                "torque_delta_nm": self.validation.torque_delta_nm,
                "time_delta_pct": self.validation.time_delta_pct,
                "signs": str(self.validation.signs),
                "repeats": self.validation.repeats,
            },
            "treadmill": {
                "speed_m_s": self.treadmill_speed_m_s,
                "stride_time_s": self.stride_time_s,
            },
            "rates": {"control_hz": self.control_rate_hz, "mocap_hz": self.mocap_rate_hz},
            "safety": asdict(self.safety),
            "learning": self.learning.to_document(),
        }


#: Every default of a protocol file, in one place: the dataclass defaults above.
_DEFAULT = ProtocolSpec()
#: The top-level keys of a protocol file, in file order.
TOP_LEVEL_KEYS: tuple[str, ...] = tuple(_DEFAULT.to_dict())
