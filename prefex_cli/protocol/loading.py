"""Loading a protocol file: YAML to a ProtocolSpec (spec.py), validated once.

A protocol file (see ``protocols/ramella2024.yaml`` for every key, commented) becomes a tree of
frozen dataclasses. Loading rejects unknown keys, wrong types, min > max, and every number
outside its documented range (``RANGES``, ``FEATURE_BOUNDS``: docs/reference/protocol-keys.md
lists them); then the values against each other: a grid with fewer distinct profiles than the
batch, a torque limit below the largest peak, lobes that overlap, a trial shorter than the
assistance ramps, a study day longer than ``STUDY_DAY_H``, a familiarization profile outside
the feature ranges, a validation perturbation that leaves 0-100 %GC. Each error names the file,
the key path and what was expected. Top-level keys missing from the file are listed in
``ProtocolSpec.defaults_taken`` (``prefex protocol check`` prints them, ``--strict`` refuses).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..errors import SessionFileError
from ..learning.learner_settings import parse_learning
from ..profiles import PERTURBATION_GROUPS, FeatureSpace, LobeShape, Smoothing, TorqueProfile
from ..records.features import FEATURE_NAMES
from ..yaml_section import Section, check_number, load_yaml_mapping, mapping_items
from .ranges import (
    RANGES,
    check_lobes,
    check_perturbed_times,
    check_study_day,
    check_trial,
    check_within_ranges,
    feature_bound,
)
from .spec import (
    _DEFAULT,
    FAMILIARIZATION_PROFILE,
    PAPER_RANGES,
    PROTOCOL_FORMAT_VERSION,
    TOP_LEVEL_KEYS,
    FamiliarizationSpec,
    ProtocolSpec,
    SafetySpec,
    SignRule,
    TimingSpec,
    ValidationSpec,
)

if TYPE_CHECKING:  # only in a signature: prefex protocol check loads no session records
    from ..records.session import SessionMetadata


def load_protocol(path: Path | str) -> ProtocolSpec:
    """Read and validate a protocol file; raises ProtocolError naming the file and key."""
    return parse_protocol(load_yaml_mapping(path), str(path))


def protocol_from_text(text: str, source: str = "<text>") -> ProtocolSpec:
    return parse_protocol(load_yaml_mapping(source, text), source)


def parse_protocol(document: dict[str, Any], source: str) -> ProtocolSpec:
    top = Section(source, "", document)
    top.format_version(PROTOCOL_FORMAT_VERSION)
    name = top.string("name", Path(source).stem or "unnamed")
    description = top.raw("description", "")
    if not isinstance(description, str):
        raise top.error("description", "expected a text", description)
    features = _features(top.section("features"))
    shape = _shape(top.section("shape"))
    batch = top.section("batch")
    batch_size = _whole(batch, "size", _DEFAULT.batch_size)
    batch.finish()
    grid = features.grid_size()
    if grid < batch_size:
        raise batch.error(
            "size", f"expected at most {grid} (the distinct profiles on the grid)", batch_size
        )
    comparisons = _whole(top, "comparisons", _DEFAULT.comparisons)
    timing = _timing(top.section("timing"))
    familiarization = _familiarization(top.section("familiarization"), features)
    validation = _validation(top.section("validation"), features)
    treadmill = top.section("treadmill")
    speed = _number(treadmill, "speed_m_s", _DEFAULT.treadmill_speed_m_s)
    stride = _number(treadmill, "stride_time_s", _DEFAULT.stride_time_s)
    treadmill.finish()
    rates = top.section("rates")
    control_hz = _number(rates, "control_hz", _DEFAULT.control_rate_hz)
    mocap_hz = _number(rates, "mocap_hz", _DEFAULT.mocap_rate_hz)
    rates.finish()
    safety = _safety(top.section("safety"), features)
    learning = parse_learning(top.section("learning"))
    top.finish()
    check_lobes(top, features, shape)
    check_trial(top, timing, safety)
    spec = ProtocolSpec(
        name=name,
        description=description,
        features=features,
        shape=shape,
        batch_size=batch_size,
        comparisons=comparisons,
        timing=timing,
        familiarization=familiarization,
        validation=validation,
        treadmill_speed_m_s=speed,
        stride_time_s=stride,
        control_rate_hz=control_hz,
        mocap_rate_hz=mocap_hz,
        safety=safety,
        learning=learning,
        source=source,
        defaults_taken=tuple(key for key in TOP_LEVEL_KEYS if key not in document),
    )
    check_study_day(top, spec)
    return spec


def _number(section: Section, key: str, default: object) -> float:
    return section.bounded(key, default, RANGES[section.key_path(key)])


def _whole(section: Section, key: str, default: object) -> int:
    return section.bounded_integer(key, default, RANGES[section.key_path(key)])


def _features(section: Section) -> FeatureSpace:
    step = _number(section, "grid_step", 0.1)
    ranges: dict[str, tuple[float, float]] = dict(PAPER_RANGES)
    if section.has("ranges"):
        given = mapping_items(section, "ranges")
        table = Section(section.source, section.key_path("ranges"), given)
        table.expect(*FEATURE_NAMES)
        for name in FEATURE_NAMES:
            if table.has(name):
                ranges[name] = table.interval(name)
        table.finish()
    else:
        section.raw("ranges", None)
    section.finish()
    for name, (low, high) in ranges.items():
        bound = feature_bound(name)
        if low not in bound or high not in bound:
            raise section.error(
                f"ranges.{name}", f"expected [min, max] within {bound}", [low, high]
            )
    return FeatureSpace.from_mapping(ranges, step)


def _shape(section: Section) -> LobeShape:
    default = _DEFAULT.shape
    shape = LobeShape(
        extension_fall_pct=_number(section, "extension_fall_pct", default.extension_fall_pct),
        flexion_fall_pct=_number(section, "flexion_fall_pct", default.flexion_fall_pct),
        plateau_pct=_number(section, "plateau_pct", default.plateau_pct),
        smoothing=Smoothing(
            section.choice("smoothing", [s.value for s in Smoothing], default.smoothing.value)
        ),
    )
    section.finish()
    return shape


def _timing(section: Section) -> TimingSpec:
    default = _DEFAULT.timing
    timing = TimingSpec(
        trial_s=_number(section, "trial_s", default.trial_s),
        gap_s=_number(section, "gap_s", default.gap_s),
        answer_s=_number(section, "answer_s", default.answer_s),
    )
    section.finish()
    return timing


def _familiarization(section: Section, features: FeatureSpace) -> FamiliarizationSpec:
    duration = _number(section, "duration_s", _DEFAULT.familiarization.duration_s)
    values = dict(FAMILIARIZATION_PROFILE)
    given: set[str] = set()
    if section.has("profile"):
        table = Section(section.source, section.key_path("profile"), section.raw("profile"))
        table.expect(*FEATURE_NAMES)
        for name in FEATURE_NAMES:
            if table.has(name):
                check_number(table, name, table.raw(name))
                values[name] = table.raw(name)
                given.add(name)
        table.finish()
    section.finish()
    check_within_ranges(section, "profile", values, given, features)
    return FamiliarizationSpec(duration, TorqueProfile.from_mapping(values))


def _validation(section: Section, features: FeatureSpace) -> ValidationSpec:
    default = _DEFAULT.validation
    groups_raw = section.raw("groups", list(default.groups))
    if not isinstance(groups_raw, list) or not groups_raw:
        raise section.error(
            "groups", "expected a non-empty list of " + ", ".join(PERTURBATION_GROUPS), groups_raw
        )
    for index, group in enumerate(groups_raw):
        if group not in PERTURBATION_GROUPS:
            raise section.error(
                f"groups[{index}]", "expected one of " + ", ".join(PERTURBATION_GROUPS), group
            )
    spec = ValidationSpec(
        groups=tuple(groups_raw),
        torque_delta_nm=_number(section, "torque_delta_nm", default.torque_delta_nm),
        time_delta_pct=_number(section, "time_delta_pct", default.time_delta_pct),
        signs=SignRule(section.choice("signs", [s.value for s in SignRule], default.signs.value)),
        repeats=_whole(section, "repeats", default.repeats),
    )
    section.finish()
    check_perturbed_times(section, spec, features)
    return spec


def _safety(section: Section, features: FeatureSpace) -> SafetySpec:
    default = _DEFAULT.safety
    limit = _number(section, "torque_limit_nm", default.torque_limit_nm)
    largest_peak = max(features.high[0], features.high[3])
    if limit < largest_peak:
        raise section.error(
            "torque_limit_nm",
            f"expected at least {largest_peak:g} Nm (the largest peak torque in features.ranges)",
            limit,
        )
    spec = SafetySpec(
        torque_limit_nm=limit,
        rate_limit_nm_per_s=_number(section, "rate_limit_nm_per_s", default.rate_limit_nm_per_s),
        ramp_s=_number(section, "ramp_s", default.ramp_s),
    )
    section.finish()
    return spec


def recorded_protocol(metadata: SessionMetadata, source: str) -> ProtocolSpec:
    """The protocol a session file recorded (the one place that parses it); SessionFileError
    when the file holds none, ProtocolError naming the file when it does not parse."""
    if not metadata.protocol:
        raise SessionFileError(source, "holds no protocol")
    return parse_protocol(dict(metadata.protocol), f"{source} (recorded protocol)")
