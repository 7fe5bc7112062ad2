"""The experimenter's jobs: a learning session (new or resumed) and a validation round.

Each job opens the device and the session file, runs, and on every way out (done, Q, Ctrl-C,
a lost device, a full disk, a bug) turns assistance off first, then writes the end event and
closes the file cleanly. What was recorded is never lost: answers are flushed as they are taken.

On the virtual clock (``--fast``) a session of 20 minutes is walked in seconds, so a validation
started right after it would begin (host time now) inside the session's log times, and opened
together in Foxglove the two would interleave on the same topics. A fast validation's clock
starts after the last log time of the session it validates (by ``SEGMENT_GAP_NS``), or now if
that is later; in real time the validation comes after the session anyway.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Iterator
from contextlib import contextmanager, suppress
from dataclasses import dataclass, replace

import numpy as np

from ..batch import Batch, generate_batch
from ..errors import PrefexError, SessionAborted, SessionFileError, SessionWriteError
from ..exo.device import Exoskeleton
from ..learning.learner import Learner
from ..live.derived import LiveChannels
from ..live.foxglove import FoxgloveLive
from ..log.chain import SEGMENT_GAP_NS, SessionChain
from ..log.lock import lock_new_session
from ..log.naming import next_segment_path, resume_command
from ..log.writer import SessionWriter
from ..lsl.outlets import LslStreams
from ..profiles import TorqueProfile
from ..protocol import ProtocolSpec
from ..records.events import Abort, Error, SessionEnd, SessionStart
from ..records.session import ProfileRecord, Seeds, SegmentRecord, SessionKind, ValidationSource
from .comparison import ComparisonRunner
from .frontend import NoInput, NullObserver, OperatorInput, SessionObserver
from .live_view import LiveObserver, open_live
from .parts import (
    lsl_publishers,
    make_clock,
    new_session_id,
    open_device,
    open_lsl,
    participant_factory,
    resolve_seed,
    session_metadata,
)
from .phases import LIVE_STEP_S, PhaseDriver, Publisher
from .resume import ResumePlan
from .runner import FAMILIARIZATION_ID, SessionOutcome, SessionRunner
from .session_settings import SessionSettings
from .validation import ValidationResult, plan_validation, walk_validation


@dataclass(frozen=True)
class ValidationOutcome:
    preferred: TorqueProfile
    results: tuple[ValidationResult, ...]

    def by_group(self) -> dict[str, list[bool | None]]:
        groups: dict[str, list[bool | None]] = {}
        for result in self.results:
            groups.setdefault(result.trial.group, []).append(result.preferred_chosen)
        return groups


@dataclass(frozen=True)
class _Run:
    """What one job writes: its kind, batch, seeds, extra profiles and place in its chain."""

    kind: SessionKind
    batch: Batch
    seeds: Seeds
    profiles: dict[str, ProfileRecord]
    segment: SegmentRecord
    validation: ValidationSource | None = None
    clock_origin_ns: int | None = None
    answered: int = 0  # comparisons learned before this segment


def learner_for(protocol: ProtocolSpec, batch: Batch, seed: int) -> Learner:
    """A learner on ``batch``, its features scaled with the protocol's ranges, with the
    protocol's learning settings and the session's learner seed."""
    return Learner(protocol.features.scale(batch.features()), replace(protocol.learning, seed=seed))


def run_session(
    settings: SessionSettings,
    observer: SessionObserver | None = None,
    keys: OperatorInput | None = None,
    resume: ResumePlan | None = None,
    live: FoxgloveLive | None = None,
) -> SessionOutcome:
    """Run (or continue, with ``resume``) a learning session into ``settings.out``.

    ``live``: a Foxglove server already open to publish on (kept open afterwards); without
    it, ``settings.foxglove`` opens one for the session."""
    lock = lock_new_session(settings.out) if resume is None else resume.lock
    try:
        return _run_session(settings, observer, keys, resume, live)
    finally:
        if lock is not None:
            lock.release()


def _run_session(
    settings: SessionSettings,
    observer: SessionObserver | None,
    keys: OperatorInput | None,
    resume: ResumePlan | None,
    live: FoxgloveLive | None,
) -> SessionOutcome:
    protocol = settings.protocol
    run = _session_run(settings) if resume is None else _resumed_run(resume)
    learner = learner_for(protocol, run.batch, run.seeds.learner or 0)
    with _open(settings, run, observer, keys, live) as driver:
        runner = SessionRunner(
            protocol,
            run.batch,
            learner,
            driver,
            participant_factory(settings.participant, protocol),
        )
        runner.replay(resume.chain.answers() if resume is not None else ())
        if settings.familiarize:
            runner.familiarize()
        try:
            outcome = runner.run()
        except (SessionAborted, KeyboardInterrupt):
            if runner.answers:
                _end(driver, runner.outcome(completed=False))
            raise
        _end(driver, outcome)
    return outcome


def _session_run(settings: SessionSettings) -> _Run:
    seed = resolve_seed(settings.seed)
    seeds = Seeds(
        batch=seed,
        learner=seed,
        participant=settings.participant.seed,
        walker=settings.exo.walker_seed,
    )
    batch = generate_batch(settings.protocol.features, settings.protocol.batch_size, seed)
    segment = SegmentRecord(session_id=new_session_id())
    return _Run(SessionKind.SESSION, batch, seeds, _familiarization(settings), segment)


def _resumed_run(plan: ResumePlan) -> _Run:
    metadata = plan.chain.metadata
    batch = Batch.recorded(metadata.batch, metadata.seeds.batch or 0)
    profiles = {FAMILIARIZATION_KEY: _familiarization_record(plan)}
    return _Run(
        SessionKind.SESSION,
        batch,
        metadata.seeds,
        profiles,
        plan.segment,
        clock_origin_ns=plan.clock_origin_ns,
        answered=plan.replayed,
    )


FAMILIARIZATION_KEY = str(FAMILIARIZATION_ID)


def _familiarization(settings: SessionSettings) -> dict[str, ProfileRecord]:
    profile = replace(
        settings.protocol.familiarization.profile, id=FAMILIARIZATION_ID, label="familiarization"
    )
    return {FAMILIARIZATION_KEY: profile.to_record()}


def _familiarization_record(plan: ResumePlan) -> ProfileRecord:
    recorded = plan.chain.metadata.profiles.get(FAMILIARIZATION_KEY)
    return recorded or _familiarization(plan.settings)[FAMILIARIZATION_KEY]


def run_validation(
    settings: SessionSettings,
    chain: SessionChain,
    observer: SessionObserver | None = None,
    keys: OperatorInput | None = None,
    allow_incomplete: bool = False,
    live: FoxgloveLive | None = None,
) -> ValidationOutcome:
    """Validate the finished session's preferred profile into ``settings.out`` (``live`` as
    for :func:`run_session`)."""
    preferred = preferred_profile(chain, allow_incomplete)
    seed = resolve_seed(settings.seed)
    metadata = chain.metadata
    seeds = Seeds(
        batch=metadata.seeds.batch,
        participant=settings.participant.seed,
        walker=settings.exo.walker_seed,
        validation=seed,
    )
    batch = Batch.recorded(metadata.batch, metadata.seeds.batch or 0)
    trials = plan_validation(
        preferred,
        settings.protocol.validation,
        np.random.default_rng([seed, 3]),
        settings.protocol.safety.torque_limit_nm,
    )
    profiles = {str(t.perturbed.id): t.perturbed.to_record() for t in trials}
    source = ValidationSource(
        source_session=chain.segments[-1].path,
        preferred_id=preferred.id,
        preferred_profile=preferred.as_dict(),
        session_id=metadata.segment.session_id,
        segments=chain.paths,
        answered=len(chain.learning),
        planned=chain.planned,
        incomplete_allowed=not chain.complete,
    )
    segment = SegmentRecord(session_id=new_session_id())
    origin = _after_session_ns(chain) if settings.fast else None
    run = _Run(SessionKind.VALIDATION, batch, seeds, profiles, segment, source, origin)
    with _open(settings, run, observer, keys, live) as driver:
        participant = participant_factory(settings.participant, settings.protocol)
        comparisons = ComparisonRunner(driver, settings.protocol.timing, participant)
        results = walk_validation(trials, preferred, comparisons)
        outcome = ValidationOutcome(preferred, tuple(results))
        driver.event(SessionEnd(True, preferred.id, validation=outcome.by_group()))
    return outcome


def _after_session_ns(chain: SessionChain) -> int | None:
    """A fast validation's clock origin: after the session's last log time, or now if later."""
    last = chain.last_log_time_ns
    return None if last is None else max(time.time_ns(), last + SEGMENT_GAP_NS)


def preferred_profile(chain: SessionChain, allow_incomplete: bool = False) -> TorqueProfile:
    """The session's preferred batch profile after its last answer, in its last segment."""
    first = chain.first
    if chain.metadata.kind is not SessionKind.SESSION:
        raise SessionFileError(
            first.path,
            f"is a {chain.metadata.kind} file; validate needs the learning session's file",
        )
    final = chain.final
    if final is None:
        raise SessionFileError(
            first.path, "holds no answered comparison, so no preferred profile yet"
        )
    if not chain.complete and not allow_incomplete:
        last = chain.segments[-1].path
        raise SessionFileError(
            last,
            f"the session is not finished ({len(chain.learning)} of {chain.planned} comparisons "
            f"answered); finish it with `prefex session --resume {last} --out NEW.mcap`, or "
            "pass --allow-incomplete to validate what was learned so far",
        )
    batch = chain.metadata.batch
    if not 0 <= final.preferred_id < len(batch):  # a crafted or damaged file
        raise SessionFileError(
            chain.segments[-1].path,
            f"comparison {final.comparison}'s learning record prefers profile "
            f"#{final.preferred_id}, which the session's batch of {len(batch)} profiles does "
            "not hold",
        )
    record = batch[final.preferred_id]
    return TorqueProfile(record.features, final.preferred_id)


@contextmanager
def _open(
    settings: SessionSettings,
    run: _Run,
    observer: SessionObserver | None,
    keys: OperatorInput | None,
    given_live: FoxgloveLive | None = None,
) -> Iterator[PhaseDriver]:
    observer = observer or NullObserver()
    live = given_live or open_live(settings, observer)
    try:
        lsl = open_lsl(settings, run.kind.value, observer, keys or NoInput())
    except BaseException:
        _close_live(live, given_live)
        raise
    clock = make_clock(settings, run.clock_origin_ns)
    try:
        device = open_device(settings, clock)
    except BaseException:
        _close_lsl(lsl)
        _close_live(live, given_live)
        raise
    exo = device.exo
    try:
        metadata = session_metadata(
            settings,
            run.kind,
            run.batch,
            run.seeds,
            exo,
            clock,
            run.profiles,
            run.segment,
            run.validation,
        )
        writer = SessionWriter.create(
            settings.out, metadata, overwrite=settings.overwrite, sink=live
        )
    except SessionWriteError as exc:  # not even the metadata fits: nothing was recorded
        _safe(exo)
        device.close()
        _close_lsl(lsl)
        _close_live(live, given_live)
        raise SessionFileError(
            exc.path,
            f"cannot be written ({exc.reason}); assistance is off and nothing was recorded: "
            "run the command again with --out on a disk with room",
        ) from None
    except BaseException:
        _safe(exo)
        device.close()
        _close_lsl(lsl)
        _close_live(live, given_live)
        raise
    lsl_out = lsl_publishers(lsl, clock)
    publishers: list[Publisher] = list(lsl_out)
    if live is not None:
        channels = LiveChannels(live.publish, settings.protocol, writer.metadata, clock.origin_ns)
        publishers.append(channels)
        observer = LiveObserver(observer, channels)
    closing: SessionWriteError | None = None
    driver = PhaseDriver(
        clock,
        exo,
        writer,
        observer,
        keys or NoInput(),
        device.mocap,
        publishers,
        step_s=LIVE_STEP_S if live is not None and not clock.is_virtual else None,
    )
    try:
        driver.event(SessionStart(run.kind.value, settings.subject))
        for lsl_publisher in lsl_out:
            driver.event(lsl_publisher.clock_event())
        yield driver
    except (SessionAborted, KeyboardInterrupt) as exc:
        _safe(exo)
        reason = str(exc) if isinstance(exc, SessionAborted) else _interrupted(exc)
        _log(driver, Abort(reason))
        raise SessionAborted(_stopped(settings, run, reason, writer)) from None
    except SessionWriteError as exc:
        _safe(exo)
        raise SessionFileError(exc.path, _write_failed(settings, run, exc, writer)) from None
    except PrefexError as exc:
        _safe(exo)
        _log(driver, Error(str(exc)))
        raise
    except BaseException as exc:
        _safe(exo)
        _log(driver, Error(f"{type(exc).__name__}: {exc}"))
        raise
    else:
        _safe(exo)
    finally:
        with suppress(PrefexError):
            driver.pump()
        for lsl_publisher in lsl_out:
            if lsl_publisher.failure is not None:
                _log(driver, Error(lsl_publisher.failure))
        if live is not None and live.failure is not None:
            _log(driver, Error(live.failure))
        try:
            writer.close()
        except SessionWriteError as exc:  # the summary did not fit: the records are kept
            closing = exc
        finally:
            device.close()
            _close_lsl(lsl)
            _close_live(live, given_live)
    if closing is not None:  # only reached when nothing else went wrong (said already)
        raise SessionFileError(closing.path, _write_failed(settings, run, closing, writer))


def _close_live(live: FoxgloveLive | None, given: FoxgloveLive | None) -> None:
    """Stop the server this job opened (one handed in stays open for its owner)."""
    if live is not None and live is not given:
        live.close()


def _close_lsl(streams: LslStreams | None) -> None:
    if streams is not None:
        streams.close()


def _interrupted(exc: BaseException) -> str:
    """Ctrl-C, or the signal the CLI turned into one (SIGTERM, SIGHUP)."""
    return f"interrupted ({exc})" if str(exc) else "interrupted (Ctrl-C)"


def _log(driver: PhaseDriver, data: Abort | Error) -> None:
    """Log why the session stopped, unless the file can no longer be written."""
    with suppress(SessionWriteError):
        driver.event(data)


def _safe(exo: Exoskeleton) -> None:
    # A device that cannot be told goes to zero on its own when it hears nothing.
    with contextlib.suppress(PrefexError):
        exo.safe_stop()


def _end(driver: PhaseDriver, outcome: SessionOutcome) -> None:
    end = SessionEnd(
        completed=outcome.completed,
        preferred_id=outcome.preferred.id,
        weights_mean=outcome.weights,
        p_best_preferred=outcome.p_best_preferred,
        model=outcome.model,
        stop_reason=outcome.stop_reason,
        misfit=outcome.misfit,
    )
    driver.event(end)


def _stopped(settings: SessionSettings, run: _Run, reason: str, writer: SessionWriter) -> str:
    if run.kind is SessionKind.VALIDATION:
        return (
            f"Stopped: {reason}. Assistance is off and {settings.out} is closed. To validate, run "
            "`prefex validate` again with a new --out."
        )
    learned = run.answered + writer.learning_records
    planned = settings.protocol.comparisons
    return (
        f"Stopped: {reason}. Assistance is off and {settings.out} is closed ({learned} of "
        f"{planned} comparisons answered). To continue: {resume_command(settings.out)}"
    )


def _write_failed(
    settings: SessionSettings, run: _Run, exc: SessionWriteError, writer: SessionWriter
) -> str:
    """The one line of a write failure: why, that assistance is off, what is kept, and the
    exact command that goes on (once there is room, or with --out on another disk)."""
    if run.kind is SessionKind.VALIDATION:
        source = run.validation.source_session if run.validation is not None else "SESSION"
        return (
            f"cannot be written ({exc.reason}); assistance is off and the validation stopped. "
            f"Once there is room, validate again: prefex validate {source} --out "
            f"{next_segment_path(settings.out)} (or --out on a disk with room)"
        )
    learned = run.answered + writer.learning_records
    planned = settings.protocol.comparisons
    if learned >= planned:  # only the file's end (its summary and index) did not fit
        return (
            f"cannot be written ({exc.reason}); assistance is off and all {planned} answers "
            "are kept: the session is complete (its file lacks only its index, which prefex "
            "reads without)"
        )
    return (
        f"cannot be written ({exc.reason}); assistance is off and what was answered is kept "
        f"({learned} of {planned} comparisons). Once there is room, continue: "
        f"{resume_command(settings.out)} (or --out on a disk with room)"
    )
