"""The events of a session file (/prefex/events): their kinds and their typed data.

An event is ``{kind, data, device_time_s}`` at a host log time. Each kind has one frozen data
class (``EVENT_DATA``); the writer takes the data record, the reader returns it, and no other
module spells an event name or a data key. A kind this prefex does not know (a newer writer's)
is read as :class:`UnknownEvent` and kept as it is. docs/session-format.md section 4 lists them.
"""

from __future__ import annotations

import enum
from dataclasses import field
from typing import Any

from ..answers import Answer
from ..errors import RecordError
from .base import frozen
from .fields import decode, encode


class EventKind(enum.StrEnum):
    SESSION_START = "session_start"
    PHASE_START = "phase_start"
    PHASE_END = "phase_end"
    ANSWER = "answer"
    ANSWER_CHANGED = "answer_changed"
    REPEAT = "repeat"
    PAUSE = "pause"
    RESUME = "resume"
    ABORT = "abort"
    LINK_LOST = "link_lost"
    LINK_RESTORED = "link_restored"
    LINK_TAKEN_OVER = "link_taken_over"
    DEVICE_FAULT = "device_fault"
    DEVICE_LINK = "device_link"
    ERROR = "error"
    VALIDATION_TRIAL = "validation_trial"
    VALIDATION_RESULT = "validation_result"
    SESSION_END = "session_end"
    LSL_CLOCK = "lsl_clock"


class Phase(enum.StrEnum):
    """The timed phases of a session, as files name them."""

    FAMILIARIZATION = "familiarization"
    TRIAL_A = "trial_a"
    GAP = "gap"
    TRIAL_B = "trial_b"
    ANSWER = "answer"
    REST = "rest"


#: The phases walked with a profile on.
TRIAL_PHASES = (Phase.FAMILIARIZATION, Phase.TRIAL_A, Phase.TRIAL_B)


class PhaseOutcome(enum.StrEnum):
    COMPLETED = "completed"
    REPEAT = "repeat"  # R pressed: the comparison is walked again
    LINK_LOST = "link_lost"  # the link dropped and came back: the comparison is walked again


class Reason(enum.StrEnum):
    """Why a comparison was repeated or the session paused."""

    KEY = "key"
    LINK_LOST = "link_lost"


@frozen
class SessionStart:
    kind: str
    subject: str


@frozen
class PhaseStart:
    phase: Phase
    comparison: int  # 1-based; 0 for familiarization
    profile_id: int | None = None
    attempt: int = 0


@frozen
class PhaseEnd:
    phase: Phase
    comparison: int
    profile_id: int | None = None
    attempt: int = 0
    outcome: PhaseOutcome = PhaseOutcome.COMPLETED


@frozen
class AnswerTaken:
    """An answer key taken; ``grade`` (+2 A clearly .. -2 B clearly) in a graded session
    (``learning.answers: graded``), None otherwise (left out of the file)."""

    comparison: int
    pair: tuple[int, int]
    answer: Answer
    chosen_id: int | None = None
    grade: int | None = None


@frozen
class AnswerChanged:
    """An answer replaced by another key in the same window; with graded answers also the
    grades (a change of grade alone, A clearly to A slightly, is a change too)."""

    comparison: int
    previous: Answer
    answer: Answer
    chosen_id: int | None = None
    grade: int | None = None
    previous_grade: int | None = None


@frozen
class Repeat:
    comparison: int
    reason: Reason


@frozen
class Pause:
    reason: Reason
    phase: Phase | None = None
    comparison: int | None = None


@frozen
class Resume:
    paused_s: float


@frozen
class Abort:
    reason: str


@frozen
class LinkLost:
    detail: str


@frozen
class LinkRestored:
    detail: str
    down_s: float


@frozen
class LinkTakenOver:
    """Another host took the device over (its address as the device reports it)."""

    other_host: str


@frozen
class DeviceFault:
    detail: str


@frozen
class DeviceLink:
    """The network client's own report (connected, lost, telemetry_gap, ...)."""

    link_event: str
    message: str


@frozen
class Error:
    message: str


@frozen
class ValidationTrial:
    index: int
    group: str
    sign: int
    preferred_id: int
    perturbed_id: int
    order: str  # preferred_first | perturbed_first


@frozen
class ValidationResult:
    index: int
    group: str
    sign: int
    answer: Answer
    preferred_chosen: bool | None = None  # None for "about equal"


@frozen
class SessionEnd:
    """A learning session: what it concluded; a validation: the outcome per group."""

    completed: bool
    preferred_id: int | None = None
    weights_mean: dict[str, float] | None = None
    p_best_preferred: float | None = None
    validation: dict[str, list[bool | None]] | None = None
    model: str | None = None  # the reward model the preferred profile comes from
    stop_reason: str | None = None  # why the stopping rule ended the session early
    misfit: str | None = None  # the fit check's warning, when the answers did not fit
    extra: dict[str, Any] = field(default_factory=dict)


@frozen
class LslClock:
    """How the session clock maps onto Lab Streaming Layer time (lsl/clock_map.py):
    LSL time = session time + ``lsl_minus_session_s``, and the streams it applies to."""

    lsl_minus_session_s: float
    uncertainty_s: float
    markers: dict[str, str]
    telemetry: dict[str, str]
    session_file: str


EventData = (
    SessionStart
    | PhaseStart
    | PhaseEnd
    | AnswerTaken
    | AnswerChanged
    | Repeat
    | Pause
    | Resume
    | Abort
    | LinkLost
    | LinkRestored
    | LinkTakenOver
    | DeviceFault
    | DeviceLink
    | Error
    | ValidationTrial
    | ValidationResult
    | SessionEnd
    | LslClock
)

EVENT_DATA: dict[EventKind, type] = {
    EventKind.SESSION_START: SessionStart,
    EventKind.PHASE_START: PhaseStart,
    EventKind.PHASE_END: PhaseEnd,
    EventKind.ANSWER: AnswerTaken,
    EventKind.ANSWER_CHANGED: AnswerChanged,
    EventKind.REPEAT: Repeat,
    EventKind.PAUSE: Pause,
    EventKind.RESUME: Resume,
    EventKind.ABORT: Abort,
    EventKind.LINK_LOST: LinkLost,
    EventKind.LINK_RESTORED: LinkRestored,
    EventKind.LINK_TAKEN_OVER: LinkTakenOver,
    EventKind.DEVICE_FAULT: DeviceFault,
    EventKind.DEVICE_LINK: DeviceLink,
    EventKind.ERROR: Error,
    EventKind.VALIDATION_TRIAL: ValidationTrial,
    EventKind.VALIDATION_RESULT: ValidationResult,
    EventKind.SESSION_END: SessionEnd,
    EventKind.LSL_CLOCK: LslClock,
}
KIND_OF: dict[type, EventKind] = {cls: kind for kind, cls in EVENT_DATA.items()}


@frozen
class UnknownEvent:
    """An event of a kind this prefex does not know: kept, never interpreted."""

    kind: str
    raw: dict[str, Any]


@frozen
class Event:
    """One thing that happened, at host log time ``time_ns`` (and device time if known)."""

    time_ns: int
    data: EventData | UnknownEvent
    device_time_s: float | None = None

    @property
    def kind(self) -> EventKind | str:
        if isinstance(self.data, UnknownEvent):
            return self.data.kind
        return KIND_OF[type(self.data)]


def event_message(data: EventData, device_time_s: float | None) -> dict[str, Any]:
    """The /prefex/events message of ``data``. A field that is None is left out (its default
    when read back): the channel's schema declares each key with one type, as Foxglove needs."""
    fields = {key: value for key, value in encode(data).items() if value is not None}
    return {"kind": KIND_OF[type(data)].value, "data": fields, "device_time_s": device_time_s}


def event_from_message(time_ns: int, message: object, where: str) -> Event:
    """The Event of a decoded /prefex/events message; RecordError naming the field."""
    if not isinstance(message, dict) or not isinstance(message.get("kind"), str):
        raise RecordError(f"{where}.kind", "an event kind", None)
    device_time = message.get("device_time_s")
    if device_time is not None and (
        isinstance(device_time, bool) or not isinstance(device_time, int | float)
    ):
        raise RecordError(f"{where}.device_time_s", "a number or null", device_time)
    raw = message.get("data")
    try:
        kind = EventKind(message["kind"])
    except ValueError:
        unknown = UnknownEvent(message["kind"], raw if isinstance(raw, dict) else {})
        return Event(time_ns, unknown, None if device_time is None else float(device_time))
    data: EventData = decode(EVENT_DATA[kind], raw, f"{where}.data ({kind.value})")
    return Event(time_ns, data, None if device_time is None else float(device_time))
