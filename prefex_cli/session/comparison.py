"""One pairwise comparison: A for trial_s, off for gap_s, B for trial_s, then the answer.

Used by the learning session and by validation alike. The answer comes either from a
simulated participant (who gets the two trials they walked) or from the experimenter's keys
(A, B, =; in a graded session, ``learning.answers: graded``, the keys 1 to 5 for "A clearly"
to "B clearly", frontend.GRADE_KEYS), and can be changed until the answer phase ends; an
answer that comes after the window has run out opens it again for LATE_ANSWER_GRACE_S, so
that it too can be changed. A validation round's answers stay binary. A simulated
participant in a graded session grades by learning/graded.py's model (``draw_grade``), as in
``prefex simulate``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import partial

from ..answers import Answer, answer_of_grade, answer_words
from ..learning.graded import draw_grade
from ..participants import Participant, Trial
from ..profiles import TorqueProfile
from ..protocol import TimingSpec
from ..records.events import AnswerChanged, AnswerTaken, Phase, PhaseOutcome, Reason, Repeat
from ..records.telemetry import TelemetryBlock
from .frontend import GRADE_KEY_WORDS, GRADE_KEYS, AnswerShown, Key, PhaseInfo
from .phases import PhaseDriver

_ANSWER_KEYS = {Key.A: Answer.A, Key.B: Answer.B, Key.EQUAL: Answer.EQUAL}
ANSWER_PROMPT = "Ask the participant: A or B?"  # the keys line lists the keys
GRADED_ANSWER_PROMPT = f"Ask the participant: A or B, and how clearly? Keys {GRADE_KEY_WORDS}"
#: After an answer that came when the answer window had already run out, the window stays
#: open this long, so a mistyped key can still be changed before the next comparison starts.
LATE_ANSWER_GRACE_S = 2.0
LATE_ANSWER_PROMPT = (
    f"Answer taken after the window: another answer key within {LATE_ANSWER_GRACE_S:g} s "
    "changes it."
)

#: Builds the simulated participant for a comparison and attempt (None: interactive).
ParticipantFor = Callable[[int, int], Participant] | None


@dataclass(frozen=True)
class ComparisonResult:
    answer: Answer
    trial_a: Trial
    trial_b: Trial
    grade: int | None = None  # a graded answer's grade (None: binary)


@dataclass(frozen=True)
class ComparisonPlan:
    """Which comparison this is, for the display and the log."""

    title: str  # "Comparison 3 of 12", "Validation 1 of 3 (peak_times)"
    number: int
    total: int
    attempt: int = 0
    later_s: float | None = None  # session time of the comparisons after this one


class ComparisonRunner:
    def __init__(
        self,
        driver: PhaseDriver,
        timing: TimingSpec,
        participant_for: ParticipantFor,
        graded: bool = False,
    ) -> None:
        """``graded``: the experimenter's keys give graded answers (1 to 5), not A, B, =."""
        self.driver = driver
        self.timing = timing
        self.participant_for = participant_for
        self.graded = graded

    def run(
        self, plan: ComparisonPlan, profile_a: TorqueProfile, profile_b: TorqueProfile
    ) -> ComparisonResult | None:
        """The comparison's four phases; None when it must be repeated (R, a lost link)."""
        driver, timing = self.driver, self.timing
        if not driver.command(lambda: driver.exo.set_assistance(False)):
            self._repeat(plan.number, PhaseOutcome.LINK_LOST)
            return None
        walked: list[TelemetryBlock] = []
        # The profile is set while assistance is off (before A, during the gap before B), so
        # the device's crossfade never shows in a trial.
        steps = (
            (Phase.TRIAL_A, profile_a, timing.trial_s),
            (Phase.GAP, None, timing.gap_s),
            (Phase.TRIAL_B, profile_b, timing.trial_s),
        )
        after_s = timing.comparison_s
        for phase, profile, duration_s in steps:
            after_s -= duration_s
            if profile is not None and not driver.command(partial(driver.exo.set_profile, profile)):
                self._repeat(plan.number, PhaseOutcome.LINK_LOST)
                return None
            label = "off" if profile is None else _name(profile)
            on = profile is not None
            result = driver.run(
                _info(plan, phase, label, after_s, self.graded),
                duration_s,
                on,
                None if profile is None else profile.id,
            )
            if result.outcome is not PhaseOutcome.COMPLETED:
                self._repeat(plan.number, result.outcome)
                return None
            walked.append(result.telemetry)
        trial_a, trial_b = Trial(profile_a, walked[0]), Trial(profile_b, walked[2])
        given = self._answer(plan, (profile_a.id, profile_b.id), trial_a, trial_b)
        if given is None:
            return None
        answer, grade = given
        return ComparisonResult(answer, trial_a, trial_b, grade)

    def _answer(
        self, plan: ComparisonPlan, pair: tuple[int, int], trial_a: Trial, trial_b: Trial
    ) -> tuple[Answer, int | None] | None:
        """The last answer (and its grade, graded) given in the window; None: repeat."""
        driver = self.driver
        given: list[tuple[Answer, int | None]] = []

        def take(answer: Answer, grade: int | None = None) -> None:
            previous = given[-1] if given else None
            given.append((answer, grade))
            chosen = {Answer.A: pair[0], Answer.B: pair[1]}.get(answer)
            if previous is None:
                driver.event(AnswerTaken(plan.number, pair, answer, chosen, grade))
            elif previous != (answer, grade):
                was, was_grade = previous
                driver.event(AnswerChanged(plan.number, was, answer, chosen, grade, was_grade))
            if previous != (answer, grade):
                changed = None if previous is None else answer_words(*previous)
                label = plan.title.split(" of ")[0].lower()
                shown = AnswerShown(plan.number, pair, answer_words(answer, grade), changed, label)
                driver.observer.answer_taken(shown)

        def on_key(key: str) -> bool:
            if self.graded:
                if key in GRADE_KEYS:
                    take(answer_of_grade(GRADE_KEYS[key]), GRADE_KEYS[key])
                    return True
                return False
            if key in _ANSWER_KEYS:
                take(_ANSWER_KEYS[Key(key)])
                return True
            return False

        info = _info(plan, Phase.ANSWER, "off", 0.0, self.graded)
        if self.participant_for is not None:
            participant = self.participant_for(plan.number, plan.attempt)
            grading = getattr(participant, "grade", None) if self.graded else None
            if grading is not None:  # graded as prefex simulate grades (graded.draw_grade)
                grade = int(grading(trial_a, trial_b, draw_grade))
                take(answer_of_grade(grade), grade)
            else:
                take(participant.answer(trial_a, trial_b))
            result = driver.run(info, self.timing.answer_s, False, None)
        else:
            result = driver.run(
                info,
                self.timing.answer_s,
                False,
                None,
                on_key=on_key,
                until=lambda: bool(given),
                prompt=GRADED_ANSWER_PROMPT if self.graded else ANSWER_PROMPT,
                late=(LATE_ANSWER_GRACE_S, LATE_ANSWER_PROMPT),
            )
        if result.outcome is not PhaseOutcome.COMPLETED:
            self._repeat(plan.number, result.outcome)
            return None
        return given[-1]

    def _repeat(self, number: int, outcome: PhaseOutcome) -> None:
        reason = Reason.KEY if outcome is PhaseOutcome.REPEAT else Reason.LINK_LOST
        self.driver.event(Repeat(number, reason))
        self.driver.observer.notice(f"Repeating comparison {number}.")


def _info(
    plan: ComparisonPlan, phase: Phase, label: str, after_s: float, graded: bool = False
) -> PhaseInfo:
    """``after_s``: what the comparison still takes once this phase ends."""
    later = None if plan.later_s is None else plan.later_s + after_s
    return PhaseInfo(
        phase,
        plan.title,
        plan.number,
        plan.total,
        label,
        0.0,
        0.0,
        plan.attempt,
        after_s=later,
        graded=graded,
    )


def _name(profile: TorqueProfile) -> str:
    if profile.label:
        return profile.label
    return f"#{profile.id}" if profile.id >= 0 else "profile"
