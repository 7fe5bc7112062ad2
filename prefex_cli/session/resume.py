"""Resuming an interrupted session: salvage its segments, read its chain, inherit its settings.

``prefex session --resume FILE --out NEW`` alone continues the same session: whichever segment
FILE is, the chain it belongs to is found (log/chain.py), every crashed segment is rewritten as
a valid MCAP in place (its original bytes kept beside it as ``SEGMENT.crashed``), and the new
segment inherits everything the first segment recorded: subject, protocol, batch and seeds,
participant and simulated-participant settings, exoskeleton, clock kind. An option given with
``--resume`` that contradicts the record is refused, naming both values. Only these may
legitimately change, and the new segment records them: ``--exo`` (another address of the same
kind of device), ``--key-file``, ``--familiarize``, ``--overwrite``.
"""

from __future__ import annotations

import errno
import os
import shutil
from contextlib import suppress
from dataclasses import dataclass, replace
from pathlib import Path

from ..errors import SessionFileError, UsageError
from ..exo.plugins import split_spec
from ..failpoints import failpoint
from ..log.chain import (
    SEGMENT_GAP_NS,
    SegmentIdentity,
    SessionChain,
    find_segments,
    read_chain,
)
from ..log.lock import SessionLock, lock_session
from ..log.naming import named_as_given
from ..log.reader import read_session
from ..log.salvage import SalvageReport, salvage
from ..protocol import ProtocolSpec, recorded_protocol
from ..records.events import Phase, PhaseStart
from ..records.session import ClockKind, ExoKind, SegmentRecord, SessionKind
from .settings import (
    ExoSettings,
    ParticipantKind,
    ParticipantSettings,
    SessionOptions,
    SessionSettings,
)

#: Options that may differ from what the session recorded (a device's new address, a new key).
MAY_CHANGE = ("--exo (the same kind of device)", "--key-file", "--familiarize", "--overwrite")


@dataclass(frozen=True)
class ResumePlan:
    """Everything a resumed segment needs: the session so far and how to continue it."""

    chain: SessionChain
    settings: SessionSettings
    segment: SegmentRecord
    salvaged: tuple[SalvageReport, ...]
    clock_origin_ns: int | None  # the virtual clock's origin (after the previous segment)
    lock: SessionLock | None = None  # the session's lock, held until the segment is written

    @property
    def replayed(self) -> int:
        return len(self.chain.learning)


def prepare_resume(
    path: Path, out: Path, options: SessionOptions, overwrite: bool = False
) -> ResumePlan:
    """Lock, salvage, read and check the session ``path`` belongs to; the settings to
    continue it. The plan holds the session's lock (log/lock.py) until the new segment is
    written: a second writer of the session is refused before it touches any file."""
    segments = find_segments(path)
    _refuse_other_kinds(path, segments)
    lock = lock_session(segments[0].path)
    try:
        segments = find_segments(path)  # another writer may have ended just before the lock
        reports = tuple(r for s in segments if (r := salvage_in_place(Path(s.path))) is not None)
        failpoint("resume:salvaged")
        chain = read_chain([s.path for s in segments])
        plan = _plan(path, out, options, overwrite, chain, reports)
    except BaseException:
        lock.release()
        raise
    return replace(plan, lock=lock)


def _refuse_other_kinds(path: Path, segments: list[SegmentIdentity]) -> None:
    """Only a learning session resumes: a validation file is refused before anything (its
    salvage included) touches it."""
    kind = segments[0].kind
    if kind is not SessionKind.SESSION:
        raise SessionFileError(
            str(path), f"is a {kind} file; only a learning session can be resumed"
        )


def _plan(
    path: Path,
    out: Path,
    options: SessionOptions,
    overwrite: bool,
    chain: SessionChain,
    reports: tuple[SalvageReport, ...],
) -> ResumePlan:
    if chain.metadata.kind is not SessionKind.SESSION:
        raise SessionFileError(
            str(path), f"is a {chain.metadata.kind} file; only a learning session can be resumed"
        )
    if chain.complete:
        stop = chain.learning[-1].stop if chain.learning else None
        answered = len(chain.learning)
        done = (
            f"the stopping rule ended it after {answered} comparisons: {stop.reason}"
            if stop is not None and stop.stop and chain.planned and answered < chain.planned
            else f"{answered} of {chain.planned} comparisons answered"
        )
        raise SessionFileError(
            str(path), f"is complete ({done}{_segments_note(chain, path)}); nothing to resume"
        )
    if not chain.metadata.batch:
        raise SessionFileError(chain.first.path, "records an empty batch; nothing to resume")
    _refuse_a_segment_as_output(out, chain)
    settings = inherited_settings(chain, options, out, overwrite)
    last = chain.segments[-1]
    virtual = chain.metadata.clock is ClockKind.VIRTUAL
    previous_end = last_sample_time_ns(chain) if virtual else chain.last_log_time_ns
    segment = SegmentRecord(
        index=last.metadata.segment.index + 1,
        resumed_from=last.path,
        replayed_answers=len(chain.learning),
        session_id=chain.metadata.segment.session_id,
        previous_end_ns=previous_end,
    )
    origin = previous_end + SEGMENT_GAP_NS if virtual and previous_end is not None else None
    return ResumePlan(chain, settings, segment, reports, origin)


def last_sample_time_ns(chain: SessionChain) -> int | None:
    """The chain's last log time, its telemetry's and motion capture's last samples included.

    A block's message carries its first sample's log time, so the records alone end up to a
    block early; the segments' samples are read (from the last segment back to the first one
    that has any), so a resumed segment on the virtual clock starts after every sample."""
    last = chain.last_log_time_ns
    for segment in reversed(chain.segments):
        data = read_session(segment.path, telemetry=True)
        samples = [
            int(times[-1])
            for times in (data.telemetry_log_time_ns, data.mocap_log_time_ns)
            if len(times)
        ]
        if samples:
            return max([*samples, *([] if last is None else [last])])
    return last


def salvage_in_place(path: Path) -> SalvageReport | None:
    """Rewrite a crashed file as a valid MCAP at its own path (None when it needs nothing).

    The original bytes are copied to ``FILE.crashed`` first and the salvage is read from that
    copy into ``FILE.salvaged``, which then replaces FILE in one rename: an interruption at any
    point leaves FILE either as it was or salvaged, and running the resume again finishes it.
    """
    data = read_session(path, telemetry=False)
    if not data.truncated or data.salvaged_from is not None:
        return None
    backup = path.with_name(path.name + ".crashed")
    repaired = path.with_name(path.name + ".salvaged")
    had_backup = backup.exists()
    try:
        shutil.copyfile(path, backup)
        report = salvage(backup, repaired, overwrite=True)
        os.replace(repaired, path)
    except OSError as exc:  # a full disk, a size limit, a read-only folder: FILE is as it was
        leftovers = [repaired, repaired.with_name(repaired.name + ".partial")]
        for leftover in leftovers if had_backup else [*leftovers, backup]:
            with suppress(OSError):
                leftover.unlink()
        raise SessionFileError(str(path), _cannot_salvage(exc)) from None
    return replace(report, out_path=str(path))  # the salvage now lives at FILE


def _cannot_salvage(exc: OSError) -> str:
    reason = exc.strerror or str(exc)
    if exc.errno in (errno.EROFS, errno.EACCES, errno.EPERM):
        hint = "copy the session's files to a folder you can write and resume there"
    else:
        hint = "make room (the salvage needs about twice the file's size) and run it again"
    return f"crashed, and cannot be salvaged in place ({reason}); nothing was changed: {hint}"


def _segments_note(chain: SessionChain, given: Path) -> str:
    """The segments, named as the user named the file (relative stays relative)."""
    if len(chain.segments) == 1:
        return ""
    names = ", ".join(named_as_given(p, given) for p in chain.paths)
    return f" in {len(chain.segments)} segments: {names}"


def _refuse_a_segment_as_output(out: Path, chain: SessionChain) -> None:
    if not out.exists():
        return
    for segment in chain.segments:
        if Path(segment.path).resolve() == out.resolve():
            raise SessionFileError(
                str(out),
                "is a segment of this session already; choose a new file for --out",
            )


def inherited_settings(
    chain: SessionChain,
    options: SessionOptions,
    out: Path,
    overwrite: bool,
    strict: bool = True,
) -> SessionSettings:
    """The settings the session recorded, for a job that continues it (``strict``: an option
    that contradicts the record is refused) or follows it, like its validation (an option
    given replaces what was recorded)."""
    metadata = chain.metadata
    protocol = recorded_protocol(metadata, chain.first.path)
    if strict:
        _refuse_contradictions(chain, options, protocol)
    elif options.protocol is not None:
        protocol = options.protocol
    fast = metadata.clock is ClockKind.VIRTUAL
    settings = SessionSettings(
        protocol=protocol,
        subject=metadata.subject,
        out=out,
        exo=_exo(chain, options, strict),
        participant=_participant(chain),
        seed=metadata.seeds.batch,
        fast=fast,
        familiarize=_familiarize(chain, options),
        overwrite=overwrite,
    )
    if strict:
        return settings
    return _overridden(settings, options)


def _refuse_contradictions(
    chain: SessionChain, options: SessionOptions, protocol: ProtocolSpec
) -> None:
    metadata, source = chain.metadata, chain.first.path
    if options.protocol is not None and options.protocol.to_dict() != protocol.to_dict():
        raise UsageError(
            f"--protocol {options.protocol.source} is not the protocol {source} was recorded "
            "with; resume without --protocol"
        )
    if options.fast is not None and options.fast != (metadata.clock is ClockKind.VIRTUAL):
        ran = "on the virtual clock (--fast)" if options.fast is False else "in real time"
        raise UsageError(
            f"--{'fast' if options.fast else 'real-time'}: the session ran {ran} (recorded in "
            f"{source}); resume with --resume and --out only"
        )
    participant = metadata.participant
    recorded = {
        "--subject": metadata.subject,
        "--participant": participant.kind,
        "--sim-seed": participant.seed,
        "--sim-beta": participant.beta,
        "--sim-weights": participant.given_weights,
        "--seed": metadata.seeds.batch,
    }
    given = {
        "--subject": options.subject,
        "--participant": None if options.participant is None else options.participant.value,
        "--sim-seed": options.sim_seed,
        "--sim-beta": options.sim_beta,
        "--sim-weights": options.sim_weights,
        "--seed": options.seed,
    }
    for option, value in given.items():
        if value is not None and value != recorded[option]:
            raise UsageError(
                f"{option} {_shown(value)} contradicts the session's {_shown(recorded[option])} "
                f"(recorded in {source}); resume with --resume and --out only"
            )


def _overridden(settings: SessionSettings, options: SessionOptions) -> SessionSettings:
    """A following job's settings: what was recorded, with every option given in its place."""
    participant = settings.participant
    if (
        options.participant is not None
        or options.sim_seed is not None
        or (options.sim_beta is not None or options.sim_weights is not None)
    ):
        participant = ParticipantSettings(
            options.participant or participant.kind,
            participant.seed if options.sim_seed is None else options.sim_seed,
            participant.beta if options.sim_beta is None else options.sim_beta,
            options.sim_weights if options.sim_weights is not None else participant.weights,
        )
    exo = settings.exo
    if options.sim_seed is not None:
        exo = ExoSettings(exo.address, exo.key_file, options.sim_seed)
    return replace(
        settings,
        subject=settings.subject if options.subject is None else options.subject,
        participant=participant,
        exo=exo,
        seed=options.seed,
        fast=settings.fast if options.fast is None else options.fast,
    )


def _exo(chain: SessionChain, options: SessionOptions, strict: bool) -> ExoSettings:
    recorded = chain.segments[-1].metadata.exo  # the address the device was last reached at
    walker_seed = chain.metadata.seeds.walker or 0
    address = "sim" if recorded.kind is ExoKind.SIM else (recorded.address or "")
    # the same plug-in may be reached elsewhere (another tcp:// address), never another one
    kind_changes = options.exo is not None and split_spec(options.exo)[0] != split_spec(address)[0]
    if strict and kind_changes:
        raise UsageError(
            f"--exo {options.exo} contradicts the session's exoskeleton "
            f"({address}, recorded in {chain.first.path}); a resumed session keeps its device"
        )
    key_file = options.key_file or (Path(recorded.key_file) if recorded.key_file else None)
    return ExoSettings(options.exo or address, key_file, walker_seed)


def _participant(chain: SessionChain) -> ParticipantSettings:
    recorded = chain.metadata.participant
    kind = ParticipantKind(recorded.kind)
    if kind is ParticipantKind.INTERACTIVE:
        return ParticipantSettings(kind)
    beta = 5.0 if recorded.beta is None else recorded.beta
    return ParticipantSettings(kind, recorded.seed or 0, beta, recorded.given_weights)


def _familiarize(chain: SessionChain, options: SessionOptions) -> bool:
    """Walk the familiarization again only if asked, or if it was asked for and the session
    never got past it."""
    if options.familiarize is not None:
        return options.familiarize
    if not chain.metadata.familiarize:
        return False
    started = any(
        isinstance(e.data, PhaseStart) and e.data.phase is not Phase.FAMILIARIZATION
        for s in chain.segments
        for e in s.events
    )
    return not started


def _shown(value: object) -> str:
    if isinstance(value, bool):
        return "given" if value else "not given"
    if isinstance(value, tuple):
        return ",".join(f"{v:g}" for v in value)
    if isinstance(value, float):
        return f"{value:g}"
    return str(value)
