"""From settings to parts: the exoskeleton, the participant, the seeds, the file metadata and
the Lab Streaming Layer outlets."""

from __future__ import annotations

import math
import secrets
import socket
from collections.abc import Callable
from dataclasses import asdict, dataclass
from datetime import UTC, datetime

import numpy as np

from .. import __version__
from ..batch import Batch
from ..clock import Clock, RealClock, VirtualClock
from ..errors import UsageError
from ..exo.device import Acquisition, Exoskeleton, WithMotionCapture
from ..exo.plugins import ExoContext, open_exoskeleton
from ..lsl.clock_map import measure_mapping
from ..lsl.outlets import LslStreams, StreamsSpec, open_streams
from ..lsl.publisher import LslPublisher
from ..participants import IdealParticipant, Participant, PowerParticipant, make_participant
from ..protocol import ProtocolSpec
from ..records.session import (
    ClockKind,
    ExoKind,
    ExoRecord,
    LearnerRecord,
    ParticipantRecord,
    ProfileRecord,
    Seeds,
    SegmentRecord,
    SessionKind,
    SessionMetadata,
    ValidationSource,
)
from .comparison import ParticipantFor
from .device_spec import device_spec
from .frontend import OperatorInput, SessionObserver
from .options import options_record
from .session_settings import ParticipantSettings, SessionSettings


def resolve_seed(seed: int | None) -> int:
    """The given seed, or a fresh random one (recorded in the file, so it can be replayed)."""
    return secrets.randbelow(2**31) if seed is None else seed


def make_clock(settings: SessionSettings, origin_ns: int | None = None) -> Clock:
    """The session clock; ``origin_ns`` places a resumed virtual segment after its previous one
    (a real clock's origin is the wall time now)."""
    return VirtualClock(origin_ns=origin_ns) if settings.fast else RealClock()


@dataclass
class Device:
    """An opened exoskeleton, its motion capture (simulator only), and how to release it."""

    exo: Exoskeleton
    mocap: Acquisition | None = None
    release: Callable[[], None] = lambda: None

    def close(self) -> None:
        try:
            self.exo.close()
        finally:
            self.release()


def open_device(settings: SessionSettings, clock: Clock) -> Device:
    """The exoskeleton plug-in ``--exo`` names (exo/plugins.py: ``sim``, ``tcp://``, a lab's),
    with the simulator's motion capture where the device supplies one."""
    if settings.exo.simulated and settings.exo.key_file is not None:
        raise UsageError(
            f"--key-file {settings.exo.key_file}: the simulator (--exo sim) takes no key; a "
            "key file is for a networked exoskeleton (--exo tcp://HOST:PORT)"
        )
    device = device_spec(settings.protocol)
    context = ExoContext(device, clock, settings.exo.key_file, settings.exo.walker_seed)
    exo = open_exoskeleton(settings.exo.address, context)
    return Device(exo, exo.mocap if isinstance(exo, WithMotionCapture) else None)


def exo_kind(settings: SessionSettings) -> ExoKind:
    """How the session file names the kind of device (sim, tcp or another plug-in)."""
    plugin = settings.exo.plugin
    return ExoKind.SIM if plugin == "sim" else ExoKind.TCP if plugin == "tcp" else ExoKind.PLUGIN


def open_lsl(
    settings: SessionSettings, kind: str, observer: SessionObserver, keys: OperatorInput
) -> LslStreams | None:
    """The LSL outlets of ``--lsl``, open once a recorder is connected (lsl/outlets.py)."""
    if not settings.lsl:
        return None
    spec = StreamsSpec(
        subject=settings.subject,
        device=settings.exo.address,
        session_file=settings.out.name,
        kind=kind,
        protocol=settings.protocol.name,
        protocol_source=settings.protocol.source,
        rate_hz=settings.protocol.control_rate_hz,
        software=f"prefex {__version__}",
    )
    # -inf: the session clock has not started, so no scripted key is due yet
    return open_streams(spec, settings.lsl_wait_s, observer.notice, lambda: keys.poll(-math.inf))


def lsl_publishers(streams: LslStreams | None, clock: Clock) -> list[LslPublisher]:
    """The publisher of ``streams`` (none without), its clock mapping measured on ``clock``."""
    if streams is None:
        return []
    mapping = measure_mapping(clock.now_s, streams.local_clock)
    return [LslPublisher(streams, mapping, clock.origin_ns)]


def participant_factory(settings: ParticipantSettings, protocol: ProtocolSpec) -> ParticipantFor:
    """A simulated participant per comparison and attempt, or None for the interactive one.

    The hidden preference (linear weights, ideal profile) comes from the participant seed
    once; each comparison's answer draws come from their own seed (participant seed,
    comparison, attempt), so a resumed session answers exactly as an uninterrupted one would.
    """
    if not settings.simulated:
        return None
    name = settings.kind.value.split(":", 1)[1]
    hidden = hidden_preference(settings, protocol)

    def build(comparison: int, attempt: int) -> Participant:
        seed = int(
            np.random.SeedSequence([settings.seed, comparison, attempt]).generate_state(1)[0]
        )
        return make_participant(
            name,
            protocol.features,
            seed=seed,
            beta=settings.beta,
            equal_delta=protocol.learning.equal_delta,
            weights=hidden.get("weights"),
            ideal=hidden.get("ideal"),
        )

    return build


def hidden_preference(
    settings: ParticipantSettings, protocol: ProtocolSpec
) -> dict[str, list[float]]:
    """What the simulated participant prefers (given, or drawn from its seed): JSON-able."""
    name = settings.kind.value.split(":", 1)[1]
    if name == "power":
        return {}
    canonical = make_participant(
        name, protocol.features, seed=settings.seed, beta=settings.beta, weights=settings.weights
    )
    assert not isinstance(canonical, PowerParticipant)  # handled above
    hidden = {"weights": [round(float(v), 6) for v in canonical.weights]}
    if isinstance(canonical, IdealParticipant):
        hidden["ideal"] = [round(float(v), 6) for v in canonical.ideal]
    return hidden


def session_metadata(
    settings: SessionSettings,
    kind: SessionKind,
    batch: Batch,
    seeds: Seeds,
    exo: Exoskeleton,
    clock: Clock,
    profiles: dict[str, ProfileRecord],
    segment: SegmentRecord,
    validation: ValidationSource | None = None,
) -> SessionMetadata:
    """Everything the file says the session is, as configured (what a resume inherits)."""
    participant = settings.participant
    hidden = hidden_preference(participant, settings.protocol) if participant.simulated else {}
    options = options_record(settings)  # the declared options recorded as "options.NAME"
    return SessionMetadata(
        kind=kind,
        subject=settings.subject,
        software=f"prefex {__version__}",
        created_utc=datetime.now(UTC).isoformat(timespec="seconds"),
        host=socket.gethostname(),
        protocol=settings.protocol.to_dict(),
        protocol_source=settings.protocol.source,
        batch=batch.profile_records(),
        profiles=profiles,
        seeds=seeds,
        exo=ExoRecord(
            exo_kind(settings),
            None if settings.exo.simulated else settings.exo.address,
            asdict(exo.info),
            None if settings.exo.key_file is None else str(settings.exo.key_file),
        ),
        participant=ParticipantRecord(
            participant.kind.value,
            participant.seed if participant.simulated else None,
            participant.beta if participant.simulated else None,
            participant.weights,
            _floats(hidden.get("weights")),
            _floats(hidden.get("ideal")),
        ),
        learner=LearnerRecord(settings.protocol.learning.schedule),
        clock=ClockKind.VIRTUAL if clock.is_virtual else ClockKind.REAL,
        origin_ns=clock.origin_ns,
        segment=segment,
        validation=validation,
        familiarize=settings.familiarize,
        extra={"options": options} if options else {},
    )


def _floats(values: list[float] | None) -> tuple[float, ...] | None:
    return None if values is None else tuple(values)


def new_session_id() -> str:
    """The id every segment of one session carries (not a random choice of the session: it
    only names it)."""
    return secrets.token_hex(8)
