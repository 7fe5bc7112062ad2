"""The learning session's state machine: familiarization, K comparisons, the preferred profile.

Each comparison: the learner's query (A, B) is walked (A, off, B), the answer is taken while
walking unassisted, the learner is updated and the next query computed, and the learning
record is written (and flushed) before anything else happens. A resumed session replays the
recorded answers into a fresh learner with the same seed (identical state) and continues at
the next comparison.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, replace

from ..answers import Answer
from ..batch import Batch
from ..failpoints import failpoint
from ..learning.learner import Learner
from ..profiles import TorqueProfile
from ..protocol import ProtocolSpec
from ..records.events import Phase
from ..records.session import FinalAnswer, LearningRecord
from .comparison import ComparisonPlan, ComparisonRunner, ParticipantFor
from .frontend import Key, LearningShown, PhaseInfo
from .learning_record import learning_record
from .phases import PhaseDriver

FAMILIARIZATION_ID = 1000
FAMILIARIZATION_PROMPT = "Familiarization walk on the fixed profile. Press S to skip it."


@dataclass(frozen=True)
class SessionOutcome:
    """What a learning session ended with."""

    completed: bool
    answers: tuple[FinalAnswer, ...]
    preferred: TorqueProfile
    weights: dict[str, float]
    p_best: tuple[tuple[int, float], ...]  # the top profiles by P(best), best first
    p_best_preferred: float  # P(best) of the preferred profile itself
    beta_estimate: float | None
    model: str = "linear"  # the reward model the preferred profile comes from
    stop_reason: str | None = None  # why the stopping rule ended the session early
    misfit: str | None = None  # the fit check's line when the answers do not fit the model


class SessionRunner:
    def __init__(
        self,
        protocol: ProtocolSpec,
        batch: Batch,
        learner: Learner,
        driver: PhaseDriver,
        participant_for: ParticipantFor,
    ) -> None:
        self.protocol = protocol
        self.batch = batch
        self.learner = learner
        self.driver = driver
        self.comparisons = ComparisonRunner(
            driver, protocol.timing, participant_for, graded=self.graded
        )
        self.answers: list[FinalAnswer] = []

    @property
    def graded(self) -> bool:
        """The experimenter gives graded answers (``learning.answers: graded``)."""
        return self.learner.settings.answers == "graded"

    def replay(self, answers: Sequence[FinalAnswer]) -> None:
        """Feed answers recorded in earlier segments into the learner (resume), each with its
        grade when it has one."""
        for recorded in answers:
            self.learner.next_query()
            self._record(recorded.pair, recorded.answer, recorded.grade)
            self.answers.append(recorded)
        if answers:  # the screen starts where the session was: its weights and P(best)
            record = learning_record(
                self.learner.snapshot(None, None, planned=self.protocol.comparisons)
            )
            self._show(answers[-1].comparison, record)

    def familiarize(self) -> None:
        spec = self.protocol.familiarization
        profile = replace(spec.profile, id=FAMILIARIZATION_ID, label="familiarization")
        skipped: list[bool] = []

        def on_key(key: str) -> bool:
            if key == Key.SKIP:
                skipped.append(True)
                return True
            return False

        self.driver.exo.set_profile(profile)
        comparisons_s = (
            self.most_comparisons - len(self.answers)
        ) * self.protocol.timing.comparison_s
        info = PhaseInfo(
            Phase.FAMILIARIZATION,
            "Familiarization",
            0,
            0,
            "familiarization",
            0,
            0,
            after_s=comparisons_s,  # the session's time left counts the walk too
            graded=self.graded,
        )
        self.driver.run(
            info,
            spec.duration_s,
            True,
            profile.id,
            on_key=on_key,
            stop_early=lambda: bool(skipped),
            prompt=FAMILIARIZATION_PROMPT,
        )
        self.driver.exo.set_assistance(False)

    @property
    def most_comparisons(self) -> int:
        """The protocol's comparisons, or the stopping rule's maximum when it has one."""
        rule = self.learner.settings.stop
        limit = rule.limit(self.protocol.comparisons) if rule.enabled else None
        return self.protocol.comparisons if limit is None else limit

    def run(self) -> SessionOutcome:
        total = self.most_comparisons
        of = f"of at most {total}" if self.learner.settings.stop.enabled else f"of {total}"
        number = len(self.answers) + 1
        while number <= total and self.stop_reason is None:
            i, j = self.learner.next_query()
            attempt = 0
            while True:
                plan = ComparisonPlan(
                    f"Comparison {number} {of}", number, total, attempt, self._later_s(number)
                )
                result = self.comparisons.run(plan, self.batch.profiles[i], self.batch.profiles[j])
                if result is not None:
                    break
                attempt += 1
            self._learn(number, (i, j), result.answer, result.grade)
            number += 1
        return self.outcome(completed=True)

    @property
    def stop_reason(self) -> str | None:
        """Why the stopping rule ends the session after the answers so far (None: go on, or
        every comparison is walked anyway)."""
        if not self.answers or not self.learner.settings.stop.enabled:
            return None
        decision = self.learner.stop_decision(self.protocol.comparisons)
        early = decision.stop and decision.comparisons < self.most_comparisons
        return decision.reason if early else None

    def _later_s(self, number: int) -> float:
        """The session time of the comparisons after comparison ``number``, each at its own
        length (the session's most, if the stopping rule ends it sooner the screen says so)."""
        return (self.most_comparisons - number) * self.protocol.timing.comparison_s

    def _record(self, pair: tuple[int, int], answer: Answer, grade: int | None) -> None:
        """The answer into the learner: a graded one by its grade (the graded likelihood, as
        in ``prefex simulate``), a binary one as it is."""
        if grade is None:
            self.learner.record(pair[0], pair[1], answer)
        else:
            self.learner.record(pair[0], pair[1], None, grade=grade)

    def _learn(
        self, number: int, pair: tuple[int, int], answer: Answer, grade: int | None = None
    ) -> None:
        """Update the belief, decide whether to stop, choose the next pair (while the person
        walks on), log all three."""
        failpoint(f"update:{number}")
        started = time.perf_counter()
        self._record(pair, answer, grade)
        self.answers.append(FinalAnswer(number, pair, answer, grade))
        go_on = number < self.most_comparisons and self.stop_reason is None
        upcoming = self.learner.next_query() if go_on else None
        compute_ms = (time.perf_counter() - started) * 1e3
        snapshot = self.learner.snapshot(upcoming, compute_ms, planned=self.protocol.comparisons)
        record = learning_record(snapshot)
        if grade is not None:  # the file keeps the grade beside its sign
            record = replace(record, grade=grade)
        self.driver.writer.learning(record, self.driver.time_ns())
        failpoint(f"learned:{number}")
        self._show(number, record)

    def _show(self, number: int, record: LearningRecord) -> None:
        result = self.learner.result()
        self.driver.observer.learning_updated(
            LearningShown(
                number,
                dict(result.weights_mean),
                result.top_profiles,
                result.preferred_id,
                result.beta_estimate,
                record.p_best_preferred,
                model=record.model,
                misfit=record.fit.message if record.fit is not None and record.fit.misfit else None,
                stop_reason=self.stop_reason,
            )
        )

    def outcome(self, completed: bool) -> SessionOutcome:
        result = self.learner.result()
        return SessionOutcome(
            completed,
            tuple(self.answers),
            self.batch.profiles[result.preferred_id],
            dict(result.weights_mean),
            tuple(result.top_profiles),
            result.p_best[result.preferred_id],
            result.beta_estimate,
            model=result.model,
            stop_reason=self.stop_reason,
            misfit=self._misfit(),
        )

    def _misfit(self) -> str | None:
        check = self.learner.fit_check() if self.answers else None
        return check.message if check is not None and check.misfit else None
