"""What a participant is asked and answers: two trials walked, an answer A, B or about equal."""

from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import Protocol

from .exo.base import TelemetryBlock
from .profiles import TorqueProfile


class Answer(enum.StrEnum):
    A = "A"
    B = "B"
    EQUAL = "equal"


@dataclass(frozen=True, eq=False)
class Trial:
    """One assisted trial as the person walked it: the profile and the telemetry of the trial."""

    profile: TorqueProfile
    telemetry: TelemetryBlock


class Participant(Protocol):
    """Answers from what a person has (the two trials they walked), never the learner's state."""

    def answer(self, trial_a: Trial, trial_b: Trial) -> Answer: ...
