"""Validation: the preferred profile against perturbed versions of it, in random order.

The protocol's validation section gives the groups (peak torques, peak times, rise times),
the deltas (+/-2.0 Nm, +/-7.0 %GC), the sign rule and the repeats. One comparison per group
and repeat; the sign of each is drawn (or fixed), the order of the comparisons is shuffled,
and within each comparison whether the preferred profile is A or B is drawn too. All draws
come from one seeded Generator, recorded in the file.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..answers import Answer
from ..profiles import TorqueProfile
from ..protocol import SignRule, ValidationSpec
from ..records.events import ValidationResult as ValidationResultEvent
from ..records.events import ValidationTrial as ValidationTrialEvent
from ..records.features import FEATURE_NAMES
from .comparison import ComparisonPlan, ComparisonRunner

PERTURBED_ID_BASE = 2000


@dataclass(frozen=True)
class ValidationTrial:
    index: int
    group: str
    sign: int
    perturbed: TorqueProfile
    preferred_first: bool


@dataclass(frozen=True)
class ValidationResult:
    trial: ValidationTrial
    answer: Answer

    @property
    def preferred_chosen(self) -> bool | None:
        """True when the preferred profile was chosen, None for "about equal"."""
        if self.answer is Answer.EQUAL:
            return None
        chose_a = self.answer is Answer.A
        return chose_a == self.trial.preferred_first


def plan_validation(
    preferred: TorqueProfile, spec: ValidationSpec, rng: np.random.Generator, torque_limit_nm: float
) -> list[ValidationTrial]:
    """The validation comparisons, in the order they will be walked.

    A perturbed peak torque may leave the batch range but never the torque limit: it is
    clamped to ``torque_limit_nm`` (the device would refuse the profile otherwise).
    """
    jobs = [group for group in spec.groups for _ in range(spec.repeats)]
    order = rng.permutation(len(jobs))
    trials = []
    for index, job in enumerate(order):
        group = jobs[int(job)]
        if spec.signs is SignRule.RANDOM:
            sign = 1 if rng.random() < 0.5 else -1
        else:
            sign = 1 if spec.signs is SignRule.PLUS else -1
        moved = preferred.perturbed(group, sign, spec.torque_delta_nm, spec.time_delta_pct)
        features = tuple(
            min(v, torque_limit_nm) if name.endswith("peak_torque") else v
            for name, v in zip(FEATURE_NAMES, moved.features, strict=True)
        )
        perturbed = replace(moved, features=features, id=PERTURBED_ID_BASE + index)
        trials.append(ValidationTrial(index, group, sign, perturbed, bool(rng.random() < 0.5)))
    return trials


def walk_validation(
    trials: list[ValidationTrial], preferred: TorqueProfile, comparisons: ComparisonRunner
) -> list[ValidationResult]:
    driver = comparisons.driver
    results = []
    total = len(trials)
    comparison_s = comparisons.timing.comparison_s
    for trial in trials:
        first, second = (
            (preferred, trial.perturbed) if trial.preferred_first else (trial.perturbed, preferred)
        )
        order = "preferred_first" if trial.preferred_first else "perturbed_first"
        driver.event(
            ValidationTrialEvent(
                trial.index, trial.group, trial.sign, preferred.id, trial.perturbed.id, order
            )
        )
        attempt = 0
        while True:
            plan = ComparisonPlan(
                f"Validation {trial.index + 1} of {total} ({trial.group})",
                trial.index + 1,
                total,
                attempt,
                (total - trial.index - 1) * comparison_s,
            )
            outcome = comparisons.run(plan, first, second)
            if outcome is not None:
                break
            attempt += 1
        result = ValidationResult(trial, outcome.answer)
        driver.event(
            ValidationResultEvent(
                trial.index, trial.group, trial.sign, outcome.answer, result.preferred_chosen
            )
        )
        driver.writer.flush()
        results.append(result)
    return results
