"""Everything the report says about one subject, computed from their session and validations.

:func:`analyze_subject` takes the subject's session (or None when only validation files were
given), their validation files and optionally external motion capture already on the session's
clock (an imported MVNX), and returns a :class:`SubjectMetrics` that holds only small arrays,
so the telemetry can be released before the next subject is read.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from ..errors import UsageError
from ..profiles import PERTURBATION_GROUPS, TorqueProfile
from ..protocol import ProtocolSpec
from ..records.events import Phase
from ..records.features import FEATURE_NAMES
from ..records.session import FinalAnswer, SessionData
from ..records.telemetry import MocapBlock
from .exo_cycles import LegCycles, ProfileCycles, leg_cycles, mean_assisted, profile_cycles
from .gait import StrikeAgreement, match_strikes
from .kinematics import (
    SOURCE_EXO,
    SOURCE_MOCAP,
    MocapLeg,
    StanceSwing,
    SynergyCurve,
    exo_stance_swing,
    mocap_leg,
    ratio_within,
    synergies,
)
from .preferred import PreferredCurve, preferred_curve
from .provenance import Provenance, provenance_of
from .session_meta import LearningSummary, learning_summary, profiles_of, protocol_of
from .timeline import on_session_clock
from .trials import (
    TrialWindow,
    ValidationOutcome,
    answers,
    trial_windows,
    validation_outcomes,
)


@dataclass(frozen=True)
class ComparisonMetrics:
    """One comparison: what was shown, answered and learned, and the gait during it."""

    comparison: int
    pair: tuple[int, int]
    answer: str
    chosen_id: int | None
    weights_after: dict[str, float] | None
    preferred_after: int | None
    stance_swing_ratio: float  # NaN when no cycle had a known foot-off
    pr_a: float  # PR of profile A over all its cycles (NaN if none)
    pr_b: float
    grade: int | None = None  # a graded answer's grade (+2 A clearly .. -2 B clearly)


@dataclass(frozen=True, eq=False)
class SubjectMetrics:
    subject: str
    session_file: str | None
    validation_files: tuple[str, ...]
    truncated: bool
    segments: tuple[str, ...]  # the session's segment files, in order
    lost_ends: tuple[str, ...]  # files whose end was lost in a crash (salvaged or not)
    completed: bool
    protocol: ProtocolSpec
    profiles: dict[int, TorqueProfile]
    preferred_id: int | None
    final_features: dict[str, float] | None
    final_weights: dict[str, float] | None
    p_best_preferred: float | None
    learning_model: str  # the reward model of the preferred profile (linear, ideal, average)
    stop_reason: str | None  # why the stopping rule ended the session early (None: it did not)
    misfit: str | None  # the learner's warning that the answers do not fit its model
    comparisons: tuple[ComparisonMetrics, ...]
    profile_power: dict[int, ProfileCycles]
    pr_chosen_mean: float
    pr_discarded_mean: float
    stance_swing_source: str
    stance_swing_ratio_mean: float
    preferred: PreferredCurve | None
    mean_velocity_deg_s: NDArray[np.float64] | None  # (101,) over all assisted cycles
    synergies: tuple[SynergyCurve, ...]
    strike_agreement: tuple[StrikeAgreement, ...]
    mocap_source: str
    validation: tuple[ValidationOutcome, ...]
    notes: tuple[str, ...]
    provenance: Provenance

    def validation_by_group(self) -> dict[str, bool]:
        """Group -> the preferred profile won more than half of that group's comparisons
        ("about equal" counts as not won)."""
        groups: dict[str, list[bool]] = {}
        for outcome in self.validation:
            groups.setdefault(outcome.group, []).append(outcome.preferred_chosen is True)
        order = list(PERTURBATION_GROUPS)
        return {
            g: sum(groups[g]) * 2 > len(groups[g])
            for g in sorted(groups, key=lambda g: (order.index(g) if g in order else 99, g))
        }


def analyze_subject(
    session: SessionData | None,
    validations: Sequence[SessionData],
    mocap: MocapBlock | None = None,
    mocap_source: str = "",
) -> SubjectMetrics:
    """Per-subject metrics (the paper's data analysis); ``mocap`` (on the session clock) overrides
    the session's own motion-capture stream. Files as read (timeline.py converts their times).
    """
    if session is None and not validations:
        raise UsageError("analyze_subject needs a session or a validation file")
    session = on_session_clock(session) if session is not None else None
    validations = [on_session_clock(v) for v in validations]
    primary = session if session is not None else validations[0]
    notes: list[str] = []
    spec = protocol_of(primary, notes)
    profiles = profiles_of(primary, validations)
    learned = learning_summary(session) if session is not None else None
    data = (
        session
        if session is not None
        else replace(
            primary,
            events=(),
            learning=(),
            telemetry=primary.telemetry.empty(),
            mocap=primary.mocap.empty(),
        )
    )
    gait = _gait(data, mocap, mocap_source)
    windows = trial_windows(data, float(data.telemetry.time_s[-1]) if len(data.telemetry) else None)
    comparisons = _comparisons(answers(data), learned, windows, gait.phases, gait.power)
    chosen, discarded = _chosen_discarded(comparisons)
    preferred_id = learned.preferred_id if learned else _validated_id(validations)
    notes += _notes(session, comparisons, len(data.telemetry) > 0, bool(gait.capture))
    return SubjectMetrics(
        subject=primary.subject,
        session_file=session.path if session else None,
        validation_files=tuple(v.path for v in validations),
        truncated=any(d.truncated for d in (session, *validations) if d is not None),
        segments=() if session is None else (session.segments or (session.path,)),
        lost_ends=tuple(p for d in (session, *validations) if d is not None for p in d.lost_ends),
        completed=bool(learned and learned.completed),
        protocol=spec,
        profiles=profiles,
        preferred_id=preferred_id,
        final_features=_features(profiles, preferred_id),
        final_weights=learned.final_weights if learned else None,
        p_best_preferred=learned.p_best_preferred if learned else None,
        learning_model=learned.model if learned else "linear",
        stop_reason=learned.stop_reason if learned else None,
        misfit=learned.misfit if learned else None,
        comparisons=comparisons,
        profile_power=gait.power,
        pr_chosen_mean=chosen,
        pr_discarded_mean=discarded,
        stance_swing_source=gait.phase_source,
        stance_swing_ratio_mean=_nanmean(
            np.array([c.stance_swing_ratio for c in comparisons], dtype=float)
        ),
        preferred=preferred_curve(preferred_id, profiles, gait.power, validations, spec),
        mean_velocity_deg_s=mean_assisted(gait.legs, "velocity_deg_s"),
        synergies=synergies(gait.capture, windows),
        strike_agreement=_agreement(gait.legs, gait.capture),
        mocap_source=gait.mocap_source,
        validation=tuple(o for v in validations for o in validation_outcomes(v)),
        notes=tuple(notes),
        provenance=provenance_of(
            [d for d in (session, *validations) if d is not None], gait.mocap_source
        ),
    )


@dataclass(frozen=True, eq=False)
class _Gait:
    legs: list[LegCycles]
    power: dict[int, ProfileCycles]
    capture: list[MocapLeg]
    phases: list[StanceSwing]
    phase_source: str
    mocap_source: str


def _gait(data: SessionData, mocap: MocapBlock | None, mocap_source: str) -> _Gait:
    """Exoskeleton and motion-capture cycles, and the stance/swing phases to use."""
    legs = [leg_cycles(data.telemetry, leg) for leg in (0, 1)]
    if mocap is None and len(data.mocap):
        mocap, mocap_source = data.mocap, "session file"
    capture = [mocap_leg(mocap, leg) for leg in (0, 1)] if mocap is not None else []
    phases, phase_source = _stance_phases(capture, [exo_stance_swing(leg) for leg in legs])
    return _Gait(
        legs,
        profile_cycles(legs),
        capture,
        phases,
        phase_source,
        mocap_source if capture else "none",
    )


def _notes(
    session: SessionData | None,
    comparisons: Sequence[ComparisonMetrics],
    telemetry: bool,
    capture: bool,
) -> list[str]:
    if session is None:
        return ["no session file: validation only"]
    notes = [] if comparisons else ["no comparison was answered in the session"]
    if not telemetry:
        return [*notes, "no telemetry: no gait, torque or power metrics"]
    if not capture:
        notes.append("no motion capture: no synergies, stance/swing from the exoskeleton")
    return notes


def _stance_phases(
    capture: list[MocapLeg], exo: list[StanceSwing]
) -> tuple[list[StanceSwing], str]:
    mocap = [leg.phases for leg in capture]
    if any(np.any(np.isfinite(p.stance_s)) for p in mocap):
        return mocap, SOURCE_MOCAP
    if any(np.any(np.isfinite(p.stance_s)) for p in exo):
        return exo, SOURCE_EXO
    return [], "none"


def _comparisons(
    given: tuple[FinalAnswer, ...],
    learned: LearningSummary | None,
    windows: Sequence[TrialWindow],
    phases: list[StanceSwing],
    power: dict[int, ProfileCycles],
) -> tuple[ComparisonMetrics, ...]:
    after = learned.by_comparison if learned is not None else {}
    result = []
    for answer in given:
        mine = [
            w
            for w in windows
            if w.comparison == answer.comparison and w.phase in (Phase.TRIAL_A, Phase.TRIAL_B)
        ]
        record = after.get(answer.comparison)
        result.append(
            ComparisonMetrics(
                answer.comparison,
                answer.pair,
                answer.answer.value,
                answer.chosen_id,
                None if record is None else record.weights_mean,
                None if record is None else record.preferred_id,
                ratio_within(phases, mine) if phases else float("nan"),
                _pr(power, answer.pair[0]),
                _pr(power, answer.pair[1]),
                answer.grade,
            )
        )
    return tuple(result)


def _chosen_discarded(comparisons: Sequence[ComparisonMetrics]) -> tuple[float, float]:
    """Mean PR of the chosen and of the discarded profile over the decided comparisons
    where both profiles have a PR."""
    chosen, discarded = [], []
    for c in comparisons:
        if c.answer not in ("A", "B") or not (np.isfinite(c.pr_a) and np.isfinite(c.pr_b)):
            continue
        chosen.append(c.pr_a if c.answer == "A" else c.pr_b)
        discarded.append(c.pr_b if c.answer == "A" else c.pr_a)
    return _nanmean(np.array(chosen)), _nanmean(np.array(discarded))


def _agreement(legs: list[LegCycles], capture: list[MocapLeg]) -> tuple[StrikeAgreement, ...]:
    """Exoskeleton strikes against motion-capture strikes (the reference), per leg, over the
    span both cover."""
    result = []
    for exo, mocap in zip(legs, capture, strict=False):
        if not mocap.strike_s.size or not exo.strike_s.size:
            continue
        lo = max(mocap.strike_s[0], exo.strike_s[0]) - 0.5
        hi = min(mocap.strike_s[-1], exo.strike_s[-1]) + 0.5
        ref = mocap.strike_s[(mocap.strike_s >= lo) & (mocap.strike_s <= hi)]
        other = exo.strike_s[(exo.strike_s >= lo) & (exo.strike_s <= hi)]
        result.append(match_strikes(ref, other, exo.cycles.leg))
    return tuple(result)


def _pr(power: dict[int, ProfileCycles], profile_id: int) -> float:
    entry = power.get(profile_id)
    return entry.pr_mean if entry is not None else float("nan")


def _features(
    profiles: dict[int, TorqueProfile], profile_id: int | None
) -> dict[str, float] | None:
    if profile_id is None or profile_id not in profiles:
        return None
    return dict(zip(FEATURE_NAMES, profiles[profile_id].features, strict=True))


def _validated_id(validations: Sequence[SessionData]) -> int | None:
    for v in validations:
        if v.metadata.validation is not None:
            return v.metadata.validation.preferred_id
    return None


def _nanmean(values: NDArray[np.float64]) -> float:
    finite = values[np.isfinite(values)] if values.size else values
    return float(np.mean(finite)) if finite.size else float("nan")
