"""The typed records of a session file: its metadata, its learning records, and what a reader
hands back (SessionRecords without the telemetry, SessionData with it). docs/session-format.md
describes the file these records fill.

Times: ``time_ns`` and log times are host time (ns since the Unix epoch, the MCAP log time);
``device_time_s`` is the exoskeleton's own clock when known. JSON keys are the field names, so
a file written by prefex 0.1 (format 1) reads as it was written.
"""

from __future__ import annotations

import enum
from dataclasses import field, replace
from typing import TYPE_CHECKING, Any

from ..answers import GRADE_WORDS, Answer
from ..errors import RecordError
from .base import frozen
from .events import AnswerChanged, AnswerTaken, Event, SessionEnd
from .features import FEATURE_NAMES
from .fields import decode, encode

if TYPE_CHECKING:  # the arrays' types only: a read without telemetry imports no numpy
    import numpy as np
    from numpy.typing import NDArray

    from .telemetry import MocapBlock, TelemetryBlock

SESSION_FORMAT_VERSION = 1


class SessionKind(enum.StrEnum):
    SESSION = "session"
    VALIDATION = "validation"


class ClockKind(enum.StrEnum):
    VIRTUAL = "virtual"  # --fast: time moves as fast as the machine goes
    REAL = "real"


class ExoKind(enum.StrEnum):
    SIM = "sim"
    TCP = "tcp"
    PLUGIN = "plugin"  # any other installed exoskeleton plug-in; ``address`` is its spec


@frozen
class ProfileRecord:
    """A torque profile as files hold it: six features (Nm, %GC), its id and a label.

    In ``SessionMetadata.profiles`` the id is also the key (files of prefex 0.1 hold it only
    there); in the batch it is the profile's index.
    """

    extension_peak_torque: float
    extension_peak_time: float
    extension_rise_time: float
    flexion_peak_torque: float
    flexion_peak_time: float
    flexion_rise_time: float
    id: int = -1
    label: str = ""

    @property
    def features(self) -> tuple[float, ...]:
        return tuple(float(getattr(self, name)) for name in FEATURE_NAMES)

    def feature_map(self) -> dict[str, float]:
        return dict(zip(FEATURE_NAMES, self.features, strict=True))


@frozen
class Seeds:
    """Every random choice of a session flows from these (None: not used by this kind)."""

    batch: int | None = None
    learner: int | None = None
    participant: int | None = None
    walker: int | None = None
    validation: int | None = None


@frozen
class ExoRecord:
    """The exoskeleton as run: the simulator, a networked device or a plug-in (``address``
    its ``--exo`` spec, NAME[:ARG]), and what it reported."""

    kind: ExoKind
    address: str | None = None
    device: dict[str, Any] = field(default_factory=dict)
    key_file: str | None = None


@frozen
class ParticipantRecord:
    """Who answered: ``interactive`` (the experimenter's keys) or a simulated model.

    ``seed``, ``beta`` and ``given_weights`` are the settings as given (enough to rebuild the
    same simulated participant); ``weights`` and ``ideal`` its hidden preference as drawn.
    """

    kind: str
    seed: int | None = None
    beta: float | None = None
    given_weights: tuple[float, ...] | None = None
    weights: tuple[float, ...] | None = None
    ideal: tuple[float, ...] | None = None
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def simulated(self) -> bool:
        return self.kind != "interactive"


@frozen
class LearnerRecord:
    """How the learner ran: the resolved acquisition schedule, and what a newer learner adds."""

    schedule: str = ""
    extra: dict[str, Any] = field(default_factory=dict)


@frozen
class SegmentRecord:
    """Where this file sits in its session's chain of segments.

    ``session_id`` is the same in every segment of one session (drawn when segment 0 starts);
    ``resumed_from`` is the path of the previous segment as given to ``--resume``;
    ``previous_end_ns`` the last log time recorded before this segment (its time continues
    after it on the virtual clock).
    """

    index: int = 0
    resumed_from: str | None = None
    replayed_answers: int = 0
    session_id: str = ""
    previous_end_ns: int | None = None


@frozen
class ValidationSource:
    """In a validation file: the session validated and the profile it preferred."""

    source_session: str
    preferred_id: int
    preferred_profile: dict[str, Any]
    session_id: str = ""
    segments: tuple[str, ...] = ()
    answered: int | None = None
    planned: int | None = None
    incomplete_allowed: bool = False


@frozen
class SessionMetadata:
    """What a session (or validation) is: the /prefex/metadata message, first in the file."""

    kind: SessionKind
    subject: str
    format_version: int = SESSION_FORMAT_VERSION
    software: str = ""
    created_utc: str = ""
    host: str = ""
    protocol: dict[str, Any] = field(default_factory=dict)
    protocol_source: str | None = None
    batch: tuple[ProfileRecord, ...] = ()
    profiles: dict[str, ProfileRecord] = field(default_factory=dict)
    seeds: Seeds = field(default_factory=Seeds)
    exo: ExoRecord = field(default_factory=lambda: ExoRecord(ExoKind.SIM))
    participant: ParticipantRecord = field(default_factory=lambda: ParticipantRecord("interactive"))
    learner: LearnerRecord = field(default_factory=LearnerRecord)
    clock: ClockKind = ClockKind.REAL
    origin_ns: int = 0
    segment: SegmentRecord = field(default_factory=SegmentRecord)
    validation: ValidationSource | None = None
    familiarize: bool = False
    created_utc_first: str | None = None
    extra: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        keyed = {key: _with_id(key, record) for key, record in self.profiles.items()}
        object.__setattr__(self, "profiles", keyed)

    @classmethod
    def from_json(cls, document: object) -> SessionMetadata:
        """From the decoded message; RecordError naming ``metadata.<field>``."""
        return decode(cls, document, "metadata")

    def to_json(self) -> dict[str, Any]:
        return encode(self)

    @property
    def comparisons_planned(self) -> int | None:
        """The most comparisons the session walks: the protocol's, or its stopping rule's
        maximum (``learning.stop.max_comparisons``) when it has one."""
        learning = self.protocol.get("learning")
        stop = learning.get("stop") if isinstance(learning, dict) else None
        if isinstance(stop, dict) and _whole(stop.get("max_comparisons")):
            return int(stop["max_comparisons"])
        value = self.protocol.get("comparisons")
        return value if _whole(value) else None

    @property
    def simulated(self) -> bool:
        """True when the data come from the simulator or a simulated participant."""
        return self.exo.kind is ExoKind.SIM or self.participant.simulated

    def profile(self, profile_id: int) -> ProfileRecord | None:
        """A profile of the batch or of the extra profiles, by id."""
        for record in self.batch:
            if record.id == profile_id:
                return record
        return self.profiles.get(str(profile_id))


def _with_id(key: str, record: ProfileRecord) -> ProfileRecord:
    if record.id >= 0 or not key.lstrip("-").isdigit():
        return record
    return replace(record, id=int(key))


@frozen
class TopProfile:
    id: int
    p_best: float


@frozen
class FitRecord:
    """The learner's fit check after an answer: ``misfit`` when the answers do not fit the
    model in use, the Bayes factor of the other reward family against it, the threshold it is
    compared with, P(linear | answers), and the one line the experimenter reads;
    ``no_preference`` P(no preference | answers) and ``predictive_z`` the predictive check's z
    when the protocol turns those checks on, ``order_bias`` the inferred utility of the
    second-walked profile when modelled (docs/learner.md; None otherwise)."""

    misfit: bool
    model: str
    bayes_factor: float
    threshold: float
    p_linear: float
    message: str
    no_preference: float | None = None
    predictive_z: float | None = None
    order_bias: float | None = None


@frozen
class StopRecord:
    """The stopping rule's decision after ``comparisons`` answers, and why."""

    stop: bool
    reason: str
    comparisons: int


@frozen
class LearningRecord:
    """The belief after an answer (/prefex/learning): one per answer, flushed and fsync'ed.

    ``pair`` and ``answer`` are the comparison just answered (A: the first profile preferred);
    ``p_best`` holds P(profile i is the best) for every batch profile; ``samples`` up to 200
    equally weighted belief samples of w (rows of 6); ``compute_ms`` the learner's time to
    update the belief and choose ``next_pair`` (None after the last comparison); ``model`` the
    reward model in use (linear, ideal, average), ``expected_regret`` the preferred profile's
    posterior expected regret, ``family_probabilities`` P(linear), P(ideal) (None with the
    linear model alone), ``ideal_mean`` / ``importance_mean`` the ideal-point estimates,
    ``fit`` the fit check (None in aprel mode), ``stop`` the stopping rule's decision,
    ``grade`` the answer's grade (+2 A clearly .. -2 B clearly) in a graded session, None for a
    binary answer. Files written before these fields read back with their defaults.
    """

    comparison: int
    pair: tuple[int, int]
    answer: Answer
    preferred_id: int
    weights_mean: dict[str, float] = field(default_factory=dict)
    weights_ci: dict[str, tuple[float, float]] = field(default_factory=dict)
    p_best: tuple[float, ...] = ()
    top_profiles: tuple[TopProfile, ...] = ()
    beta_estimate: float | None = None
    beta_median: float | None = None
    beta_inferred: bool = False
    ess: float | None = None
    acceptance: float | None = None
    samples: Any = None
    beta_samples: Any = None
    compute_ms: float = 0.0
    next_pair: tuple[int, int] | None = None
    model: str = "linear"
    expected_regret: float | None = None
    family_probabilities: dict[str, float] | None = None
    ideal_mean: dict[str, float] | None = None
    importance_mean: dict[str, float] | None = None
    fit: FitRecord | None = None
    stop: StopRecord | None = None
    grade: int | None = None
    extra: dict[str, Any] = field(default_factory=dict)

    @classmethod
    def from_json(cls, document: object, where: str = "learning record") -> LearningRecord:
        record: LearningRecord = decode(cls, document, where)
        if record.grade is not None and record.grade not in GRADE_WORDS:  # what a resume replays
            raise RecordError(f"{where}.grade", "a grade of 2, 1, 0, -1 or -2", record.grade)
        return record

    def to_json(self) -> dict[str, Any]:
        """The message; a field that is None is left out (it reads back as None), so every
        key the message holds has the one type its schema declares."""
        return {key: value for key, value in encode(self).items() if value is not None}

    @property
    def p_best_preferred(self) -> float | None:
        """P(best) of the preferred profile itself (not of the top of the list)."""
        if 0 <= self.preferred_id < len(self.p_best):
            return self.p_best[self.preferred_id]
        return None


@frozen
class FinalAnswer:
    """The last word on one comparison: its answer event, or the answer it was changed to;
    ``grade`` its grade in a graded session (None: a binary answer)."""

    comparison: int
    pair: tuple[int, int]
    answer: Answer
    grade: int | None = None

    @property
    def chosen_id(self) -> int | None:
        return {Answer.A: self.pair[0], Answer.B: self.pair[1]}.get(self.answer)

    @property
    def discarded_id(self) -> int | None:
        return {Answer.A: self.pair[1], Answer.B: self.pair[0]}.get(self.answer)


def _whole(value: object) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


@frozen
class SessionRecords:
    """What one session or validation file (or a chain of segments) records apart from its
    telemetry and motion capture: the metadata, the events, the learning records (what
    ``prefex inspect``, a resume and a chain of segments read)."""

    path: str
    metadata: SessionMetadata
    events: tuple[Event, ...]
    learning: tuple[LearningRecord, ...]
    truncated: bool = False
    segments: tuple[str, ...] = ()
    #: The crashed copy this file was salvaged from (then ``truncated`` says whether its end
    #: was lost), None for a file as its writer left it.
    salvaged_from: str | None = None
    #: The segments (paths) whose end was lost in a crash.
    lost_ends: tuple[str, ...] = ()
    #: The last log time of any message in the file (telemetry included, even when it was not
    #: read), None for an empty file.
    last_log_time_ns: int | None = None
    #: What damage in the file cost, one line ("1 chunk damaged: 0.9 s of telemetry, no answer
    #: lost"), None for an undamaged file (log/damage.py).
    damage: str | None = None

    @property
    def kind(self) -> SessionKind:
        return self.metadata.kind

    @property
    def subject(self) -> str:
        return self.metadata.subject

    def answers(self) -> tuple[FinalAnswer, ...]:
        """The final answer of each comparison, by comparison number (an ``answer_changed``
        event replaces the answer it changed)."""
        final: dict[int, FinalAnswer] = {}
        for event in self.events:
            data = event.data
            if isinstance(data, AnswerTaken):
                final[data.comparison] = FinalAnswer(
                    data.comparison, data.pair, data.answer, data.grade
                )
            elif isinstance(data, AnswerChanged) and data.comparison in final:
                taken = final[data.comparison]
                final[data.comparison] = FinalAnswer(
                    taken.comparison, taken.pair, data.answer, data.grade
                )
        return tuple(final[k] for k in sorted(final))

    def session_end(self) -> SessionEnd | None:
        """The last session_end event's data (None when the session never ended)."""
        ends = [e.data for e in self.events if isinstance(e.data, SessionEnd)]
        return ends[-1] if ends else None


@frozen
class SessionData(SessionRecords):
    """Everything read back from one session or validation file (or a chain of segments): its
    records, and all its telemetry (``n`` samples) and motion capture (``m`` frames) as single
    blocks in time order."""

    telemetry: TelemetryBlock = field(kw_only=True)
    mocap: MocapBlock = field(kw_only=True)
    #: Host log time (ns since the Unix epoch) of each telemetry sample (n,) / mocap frame
    #: (m,), the one time axis shared with the events across resumed segments (device time
    #: may restart).
    telemetry_log_time_ns: NDArray[np.int64] = field(kw_only=True)
    mocap_log_time_ns: NDArray[np.int64] = field(kw_only=True)
