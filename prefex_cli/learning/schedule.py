"""Acquisition schedules: which acquisition chooses each query of a session.

A schedule is written as comma-separated stages ``name:queries``, then a last bare ``name``
that chooses every later query: ``expected_alignment:6, best_profile_information`` asks the
first six pairs by expected alignment and every later pair by best-profile information. A bare
name is a one-stage schedule, so every acquisition name is a schedule.

``auto`` (the default) is the schedule measured best for how beta is treated:

- beta fixed: ``expected_alignment_lookahead:6, best_profile_information``. The greedy rule
  that targets the best profile commits early to the few profiles the first answers favour
  and learns little of the weights elsewhere; the rule that targets the weights learns them
  broadly but never settles the best. Weights first, then the best, does both. The opening
  plans each pair with the best pair to follow it (expected_alignment_lookahead).
- beta inferred: ``best_profile_information`` alone. Here an opening by expected alignment
  still raises the alignment but costs top-1 and regret, which matter more to a session.
- a model other than linear (models.py): ``best_profile_information`` on its reward samples
  (the expected-alignment family needs the linear weights).

How each choice was measured (the seeds it was chosen on, the seeds it was checked on, and
the figures) is on the evaluation page (docs/evaluation.md); ``python -m
bench.studies.acquisitions`` prints them.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..errors import UsageError
from .acquisition import check_acquisition

AUTO = "auto"
FIXED_BETA_SCHEDULE = "expected_alignment_lookahead:6, best_profile_information"
INFERRED_BETA_SCHEDULE = "best_profile_information"
APREL_SCHEDULE = "mutual_information"
NONLINEAR_SCHEDULE = "best_profile_information"
SCHEDULE_STAGES = (
    "stages name:queries then a last name (e.g. 'expected_alignment:6, best_profile_information')"
)


@dataclass(frozen=True)
class AcquisitionSchedule:
    """``stages`` ((name, queries), ...) in order, then ``final`` for every later query."""

    stages: tuple[tuple[str, int], ...]
    final: str

    @classmethod
    def parse(cls, text: str) -> AcquisitionSchedule:
        """The schedule ``text`` describes; UsageError naming the stage that is wrong."""
        if not isinstance(text, str) or not text.strip():
            raise UsageError(
                f"acquisition: expected a name, auto, or {SCHEDULE_STAGES}, got {text!r}"
            )
        *leading, last = [part.strip() for part in text.split(",")]
        stages = []
        for stage in leading:
            name, _, count = stage.partition(":")
            name = name.strip()
            if not count.strip().isdigit() or int(count) < 1:
                raise UsageError(
                    f"acquisition stage {stage!r}: expected name:queries with "
                    f"queries a whole number >= 1 (the last stage has no count)"
                )
            stages.append((check_acquisition(name), int(count)))
        if ":" in last:
            raise UsageError(
                f"acquisition stage {last!r}: the last stage is a bare name "
                "(it chooses every later query)"
            )
        return cls(tuple(stages), check_acquisition(last))

    def name_at(self, step: int) -> str:
        """The acquisition of query ``step`` (0 for the first query)."""
        end = 0
        for name, queries in self.stages:
            end += queries
            if step < end:
                return name
        return self.final

    @property
    def names(self) -> tuple[str, ...]:
        return (*(name for name, _ in self.stages), self.final)

    def __str__(self) -> str:
        return ", ".join([f"{name}:{queries}" for name, queries in self.stages] + [self.final])


def check_schedule(text: str) -> str:
    """``text`` in canonical form if it is ``auto`` or a valid schedule, else UsageError."""
    if isinstance(text, str) and text.strip() == AUTO:
        return AUTO
    return str(AcquisitionSchedule.parse(text))


def resolve_schedule(
    text: str, beta_inferred: bool, aprel: bool = False, linear: bool = True
) -> str:
    """The schedule ``text`` names: ``auto`` resolved (APReL's mutual information in aprel
    mode, best-profile information for a model other than linear, else by whether beta is
    inferred), any other schedule unchanged."""
    checked = check_schedule(text)
    if checked != AUTO:
        return checked
    if aprel:
        return APREL_SCHEDULE
    if not linear:
        return NONLINEAR_SCHEDULE
    return INFERRED_BETA_SCHEDULE if beta_inferred else FIXED_BETA_SCHEDULE
