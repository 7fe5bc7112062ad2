"""The documented range of every protocol value, and the checks of values against each other.

``RANGES`` bounds each number of a protocol file outside its ``learning`` section (that section
is the learning core's, learning/learner_settings.py), ``FEATURE_BOUNDS`` what a feature may be in
``features.ranges`` and in every profile of the file. docs/reference/protocol-keys.md lists the
same ranges (generated from them). Then the values against each other: the lobes of every
grid profile must not overlap, a trial must hold the assistance ramps, a study day must hold
familiarization and every comparison, a fixed profile must be one the learner could draw, and a
validation perturbation must stay within 0-100 %GC. Each check raises a ProtocolError naming
the file and key.
"""

from __future__ import annotations

from collections.abc import Mapping

from ..errors import ProtocolError
from ..profiles import DEVICE_MAX_TORQUE_NM, PERTURBATION_GROUPS, FeatureSpace, LobeShape
from ..records.features import FEATURE_NAMES
from ..yaml_section import Bound, Section
from .spec import ProtocolSpec, SafetySpec, TimingSpec, ValidationSpec

#: Every number of a protocol file outside the ``learning`` section, by key path, and the range
#: it must lie in: what a study on a treadmill can use, not what the code could survive.
RANGES: dict[str, Bound] = {
    "features.grid_step": Bound(0.01, 5.0, "(Nm or %GC)"),
    "shape.extension_fall_pct": Bound(0.0, 50.0, "%GC", low_open=True),
    "shape.flexion_fall_pct": Bound(0.0, 50.0, "%GC", low_open=True),
    "shape.plateau_pct": Bound(0.0, 30.0, "%GC"),
    "batch.size": Bound(2, 1000, "profiles"),
    "comparisons": Bound(1, 100),
    "timing.trial_s": Bound(1.0, 600.0, "s"),
    "timing.gap_s": Bound(0.5, 600.0, "s"),
    "timing.answer_s": Bound(0.5, 600.0, "s"),
    "familiarization.duration_s": Bound(1.0, 3600.0, "s"),
    "validation.torque_delta_nm": Bound(0.0, 10.0, "Nm", low_open=True),
    "validation.time_delta_pct": Bound(0.0, 30.0, "%GC", low_open=True),
    "validation.repeats": Bound(1, 10),
    "treadmill.speed_m_s": Bound(0.1, 5.0, "m/s"),
    "treadmill.stride_time_s": Bound(0.5, 3.0, "s"),
    "rates.control_hz": Bound(50.0, 2000.0, "Hz"),
    "rates.mocap_hz": Bound(10.0, 1000.0, "Hz"),
    "safety.torque_limit_nm": Bound(0.0, DEVICE_MAX_TORQUE_NM, "Nm", low_open=True),
    "safety.rate_limit_nm_per_s": Bound(10.0, 1000.0, "Nm/s"),
    "safety.ramp_s": Bound(0.1, 5.0, "s"),
}
#: What any value of a feature may be, in features.ranges and in every profile of the file.
FEATURE_BOUNDS: dict[str, Bound] = {
    "peak_torque": Bound(0.0, DEVICE_MAX_TORQUE_NM, "Nm"),
    "peak_time": Bound(0.0, 100.0, "%GC"),
    "rise_time": Bound(0.0, 100.0, "%GC", low_open=True),
}
#: The longest study day a protocol may plan: familiarization, the learning comparisons and
#: the validation comparisons, back to back.
STUDY_DAY_H = 8.0


def feature_bound(name: str) -> Bound:
    """The values feature ``name`` may take at all (``extension_peak_time`` -> 0-100 %GC)."""
    return FEATURE_BOUNDS[name.split("_", 1)[1]]


def check_perturbed_times(section: Section, spec: ValidationSpec, features: FeatureSpace) -> None:
    """A perturbed peak or rise time must stay within 100 %GC (the device refuses more)."""
    for group in spec.groups:
        for name in PERTURBATION_GROUPS[group]:
            if name.endswith("peak_torque"):
                continue  # clamped to the torque limit
            high = features.ranges[FEATURE_NAMES.index(name)].high
            if high + spec.time_delta_pct > 100.0:
                raise section.error(
                    "time_delta_pct",
                    f"expected at most {100.0 - high:g} %GC (features.ranges.{name} reaches "
                    f"{high:g} %GC, and a perturbed {group} must stay within 100 %GC)",
                    spec.time_delta_pct,
                )


def check_trial(top: Section, timing: TimingSpec, safety: SafetySpec) -> None:
    """Assistance ramps on and off within a trial: a shorter one never reaches its profile."""
    if timing.trial_s < 2 * safety.ramp_s:
        raise top.error(
            "timing.trial_s",
            f"expected at least {2 * safety.ramp_s:g} s (twice safety.ramp_s: assistance ramps "
            "on and off within a trial)",
            timing.trial_s,
        )


def check_study_day(top: Section, spec: ProtocolSpec) -> None:
    """Familiarization, learning and validation comparisons must fit in one study day."""
    validations = len(spec.validation.groups) * spec.validation.repeats
    total_s = (
        spec.familiarization.duration_s
        + (spec.comparisons + validations) * spec.timing.comparison_s
    )
    if total_s > STUDY_DAY_H * 3600.0:
        raise ProtocolError(
            top.source,
            "timing",
            f"expected a study day of at most {STUDY_DAY_H:g} h: familiarization "
            f"{spec.familiarization.duration_s:g} s + {spec.comparisons} + {validations} "
            f"comparisons of {spec.timing.comparison_s:g} s is {total_s / 3600.0:.1f} h",
            show_got=False,
        )


def check_lobes(top: Section, features: FeatureSpace, shape: LobeShape) -> None:
    """The two lobes must not overlap at their peaks for any profile on the grid."""
    low, high = features.low, features.high
    extension_end = high[1] + shape.plateau_pct + shape.extension_fall_pct
    flexion_onset = low[4] - high[5]
    if extension_end > low[4] or flexion_onset < high[1]:
        raise ProtocolError(
            top.source,
            "shape",
            "expected lobes that cannot overlap at their "
            f"peaks (extension ends by {extension_end:g} %GC, flexion peaks from "
            f"{low[4]:g} %GC)",
            show_got=False,
        )
    flexion_end = high[4] + shape.plateau_pct + shape.flexion_fall_pct
    extension_onset = 100.0 + low[1] - high[2]
    if flexion_end > extension_onset:
        raise ProtocolError(
            top.source,
            "shape",
            "expected the flexion lobe to end (by "
            f"{flexion_end:g} %GC) before the next extension onset "
            f"({extension_onset:g} %GC)",
            show_got=False,
        )


def check_within_ranges(
    section: Section, key: str, values: Mapping[str, float], given: set[str], features: FeatureSpace
) -> None:
    """Each feature of a fixed profile within its ``features.ranges`` interval (so within the
    torque limit and the lobe rules too); ``given``: the features the file set itself."""
    for name, interval in zip(FEATURE_NAMES, features.ranges, strict=True):
        bound = Bound(interval.low, interval.high, feature_bound(name).unit)
        if values[name] not in bound:
            default = "" if name in given else " (the default; the file sets none)"
            raise section.error(
                f"{key}.{name}",
                f"expected a number within features.ranges.{name} {bound}{default}",
                values[name],
            )
