"""What was walked when, and what was answered: trial windows, answers, validation outcomes.

Read from a session's typed events (the contract in docs/session-format.md). All analysis times
are on the session clock: seconds since the metadata's ``origin_ns`` (host ns at session time
0), from host log times, the one axis events, telemetry and motion capture share (timeline.py
puts the signals on it). Device times are not used: a restarted device may restart its clock.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..records.events import (
    TRIAL_PHASES,
    Event,
    Phase,
    PhaseEnd,
    PhaseStart,
    ValidationResult,
    ValidationTrial,
)
from ..records.session import FinalAnswer, SessionData


@dataclass(frozen=True)
class TrialWindow:
    """One assisted walk with one profile, on the session clock (s)."""

    comparison: int  # 1-based; 0 for familiarization (validation: the validation index + 1)
    phase: Phase  # familiarization | trial_a | trial_b
    profile_id: int
    attempt: int
    start_s: float
    stop_s: float


@dataclass(frozen=True)
class ValidationOutcome:
    index: int
    group: str
    sign: int
    preferred_id: int
    perturbed_id: int
    answer: str
    preferred_chosen: bool | None  # None for "about equal"


def event_time_s(event: Event, origin_ns: int) -> float:
    """The event's time on the session clock (s since ``origin_ns``)."""
    return (event.time_ns - origin_ns) / 1e9


def origin_ns(session: SessionData) -> int:
    return session.metadata.origin_ns or (session.events[0].time_ns if session.events else 0)


def trial_windows(session: SessionData, end_s: float | None = None) -> tuple[TrialWindow, ...]:
    """Every trial phase, start to end; a phase left open (crashed file) ends at ``end_s``."""
    origin = origin_ns(session)
    open_phases: dict[tuple[Phase, int, int], tuple[float, int]] = {}
    windows: list[TrialWindow] = []
    for event in session.events:
        data = event.data
        if not isinstance(data, PhaseStart | PhaseEnd) or data.phase not in TRIAL_PHASES:
            continue
        key = (data.phase, data.comparison, data.attempt)
        if isinstance(data, PhaseStart):
            profile = -1 if data.profile_id is None else data.profile_id
            open_phases[key] = (event_time_s(event, origin), profile)
        elif key in open_phases:
            start, profile = open_phases.pop(key)
            windows.append(
                TrialWindow(key[1], key[0], profile, key[2], start, event_time_s(event, origin))
            )
    if end_s is not None:
        windows += [
            TrialWindow(k[1], k[0], p, k[2], s, end_s)
            for k, (s, p) in open_phases.items()
            if end_s > s
        ]
    return tuple(sorted(windows, key=lambda w: w.start_s))


def answers(session: SessionData) -> tuple[FinalAnswer, ...]:
    """The last word on each comparison: the learning records when the session has them (what
    the learner learned), else the answer events (a validation, or a file cut before)."""
    if session.learning:
        return tuple(FinalAnswer(r.comparison, r.pair, r.answer, r.grade) for r in session.learning)
    return session.answers()


def validation_outcomes(session: SessionData) -> tuple[ValidationOutcome, ...]:
    """Each validation comparison: its group and sign (from validation_trial) and result."""
    trials: dict[int, ValidationTrial] = {}
    outcomes = []
    for event in session.events:
        data = event.data
        if isinstance(data, ValidationTrial):
            trials[data.index] = data
        elif isinstance(data, ValidationResult):
            trial = trials.get(data.index)
            outcomes.append(
                ValidationOutcome(
                    data.index,
                    data.group,
                    data.sign,
                    -1 if trial is None else trial.preferred_id,
                    -1 if trial is None else trial.perturbed_id,
                    data.answer.value,
                    data.preferred_chosen,
                )
            )
    return tuple(outcomes)
