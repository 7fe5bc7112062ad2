"""What a running session tells the outside (the live display) and hears from it (the keys).

The runner knows nothing of the terminal: it calls a SessionObserver and polls an
OperatorInput. The CLI implements both with rich and the real terminal; tests and simulated
sessions use :class:`NullObserver` and :class:`ScriptedKeys` or no input at all.

What the display is told, and how long it holds:

- ``phase_started``: a new phase (or the same phase again, its deadlines moved after a pause);
  the prompt and the notices of the previous phase go, and the phase's own prompt
  (``PhaseInfo.prompt``, "Ask the participant: A or B?") comes with it, in the same frame.
- ``prompt``: what is expected of the people now, when it changes within the phase (a pause, a
  lost link); it goes when the phase ends.
- ``notice``: a one-off line (a key that does nothing, a link event); it also goes with its
  phase.
- ``paused``: the session clock stopped (assistance off) or running again; while paused the
  countdowns stand still.
"""

from __future__ import annotations

import enum
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any, Protocol

from ..exo.device import LinkState
from ..records.events import Phase
from ..records.telemetry import TelemetryBlock

#: How a phase is named on the screen: the paper's words.
PHASE_WORDS: dict[Phase, str] = {
    Phase.FAMILIARIZATION: "Familiarization",
    Phase.TRIAL_A: "Trial A",
    Phase.GAP: "Off",
    Phase.TRIAL_B: "Trial B",
    Phase.ANSWER: "Answer",
    Phase.REST: "Rest",
}


class Key(enum.StrEnum):
    """The experimenter's keys (case-insensitive letters)."""

    A = "a"
    B = "b"
    EQUAL = "="
    REPEAT = "r"
    PAUSE = "p"
    QUIT = "q"
    SKIP = "s"


ANSWER_KEYS = frozenset({Key.A, Key.B, Key.EQUAL})
KEY_HELP = "A, B, = (about equal), R (repeat), P (pause), Q (stop)"

#: With graded answers (``learning.answers: graded``) the answer keys are the digits 1 to 5,
#: left to right from "A clearly" to "B clearly" (docs/live-screen.md says why these keys).
GRADE_KEYS: dict[str, int] = {"1": 2, "2": 1, "3": 0, "4": -1, "5": -2}
#: What each grade key means, in the order of the keys (the keys line, the prompt, refusals).
GRADE_KEY_WORDS = "1 A clearly, 2 A slightly, 3 about equal, 4 B slightly, 5 B clearly"
GRADED_KEY_HELP = f"{GRADE_KEY_WORDS}, R (repeat), P (pause), Q (stop)"


def key_help(graded: bool) -> str:
    """The keys that answer and steer a comparison, as a refusal names them."""
    return GRADED_KEY_HELP if graded else KEY_HELP


@dataclass(frozen=True)
class PhaseInfo:
    """The phase now running, for the display: session-clock times in seconds."""

    phase: Phase
    title: str  # e.g. "Comparison 3 of 12" or "Validation 2 of 3"
    comparison: int
    total: int
    profile_label: str  # which profile is on ("#17", "off", ...)
    starts_s: float
    ends_s: float
    attempt: int = 0
    #: session time the rest of the session takes once this phase ends, every later phase at
    #: its own length (None: not a session, e.g. the familiarization walk)
    after_s: float | None = None
    prompt: str | None = None  # what is expected of the people for the length of the phase
    graded: bool = False  # the session takes graded answers (keys 1 to 5, not A, B, =)

    @property
    def words(self) -> str:
        return PHASE_WORDS[self.phase]

    def moved(self, by_s: float) -> PhaseInfo:
        """The same phase with its deadline moved later (after a pause)."""
        return replace(self, ends_s=self.ends_s + by_s)

    def session_left_s(self, now_s: float) -> float | None:
        """How long the session has to go at ``now_s`` if nothing is repeated and every answer
        comes in its window: what is left of this phase, then the phases after it. It stands
        still while a phase waits past its end (a late answer) and while paused (the display
        holds ``now_s`` at the pause)."""
        if self.after_s is None:
            return None
        return max(0.0, self.ends_s - now_s) + self.after_s


@dataclass(frozen=True)
class AnswerShown:
    """An answer as taken, shown back to the experimenter."""

    comparison: int
    pair: tuple[int, int]
    answer: str
    changed_from: str | None = None
    label: str = ""  # what was answered: "comparison 3", "validation 2" ("": comparison)


@dataclass(frozen=True)
class LearningShown:
    """The learner's state after an answer.

    preferred_id: the profile the session would end with (the highest expected reward for the
    linear model, the lowest expected regret for the others), with its own P(best)
    ``p_best_preferred``; top: the profiles most likely to be the best,
    (id, P(best)), highest first. The two can differ: the expected reward averages over the
    belief, P(best) counts how often a profile comes out on top.
    """

    comparison: int
    weights: dict[str, float]
    top: Sequence[tuple[int, float]]
    preferred_id: int
    beta_estimate: float | None = None
    p_best_preferred: float | None = None
    model: str = "linear"
    misfit: str | None = None  # the fit check's warning when the answers do not fit the model
    stop_reason: str | None = None  # the stopping rule ends the session here, and why
    extra: dict[str, Any] = field(default_factory=dict)


class SessionObserver(Protocol):
    def phase_started(self, info: PhaseInfo) -> None: ...

    def tick(self, now_s: float, block: TelemetryBlock, link: LinkState) -> None: ...

    def paused(self, paused: bool, now_s: float) -> None: ...

    def prompt(self, text: str) -> None: ...

    def answer_taken(self, shown: AnswerShown) -> None: ...

    def learning_updated(self, shown: LearningShown) -> None: ...

    def notice(self, text: str) -> None: ...


class NullObserver:
    """Shows nothing (simulated sessions without a display, tests)."""

    def phase_started(self, info: PhaseInfo) -> None:
        pass

    def tick(self, now_s: float, block: TelemetryBlock, link: LinkState) -> None:
        pass

    def paused(self, paused: bool, now_s: float) -> None:
        pass

    def prompt(self, text: str) -> None:
        pass

    def answer_taken(self, shown: AnswerShown) -> None:
        pass

    def learning_updated(self, shown: LearningShown) -> None:
        pass

    def notice(self, text: str) -> None:
        pass


class RecordingObserver(NullObserver):
    """Keeps what it was shown (for tests and the demo's progress)."""

    def __init__(self) -> None:
        self.notices: list[str] = []
        self.prompts: list[str] = []
        self.phases: list[PhaseInfo] = []
        self.answers: list[AnswerShown] = []
        self.learning: list[LearningShown] = []
        self.pauses: list[bool] = []

    def phase_started(self, info: PhaseInfo) -> None:
        self.phases.append(info)
        if info.prompt is not None:
            self.prompts.append(info.prompt)

    def paused(self, paused: bool, now_s: float) -> None:
        self.pauses.append(paused)

    def prompt(self, text: str) -> None:
        self.prompts.append(text)

    def answer_taken(self, shown: AnswerShown) -> None:
        self.answers.append(shown)

    def learning_updated(self, shown: LearningShown) -> None:
        self.learning.append(shown)

    def notice(self, text: str) -> None:
        self.notices.append(text)


class OperatorInput(Protocol):
    def poll(self, now_s: float) -> list[str]:
        """Keys pressed since the previous poll (raw characters, not yet validated)."""


class NoInput:
    """No experimenter at the keyboard (simulated participants)."""

    exhausted = True

    def poll(self, now_s: float) -> list[str]:
        return []


class ScriptedKeys:
    """Keys pressed at given session times: ``[(t_s, "a"), ...]`` (scripted rehearsals, tests)."""

    def __init__(self, presses: Sequence[tuple[float, str]]) -> None:
        self._presses = sorted(presses, key=lambda p: p[0])
        self._next = 0

    def poll(self, now_s: float) -> list[str]:
        keys = []
        while self._next < len(self._presses) and self._presses[self._next][0] <= now_s:
            keys.append(self._presses[self._next][1])
            self._next += 1
        return keys

    @property
    def exhausted(self) -> bool:
        return self._next >= len(self._presses)
