"""Resuming an interrupted session: salvage its segments, read its chain, inherit its settings.

``prefex session --resume FILE --out NEW`` alone continues the same session: whichever segment
FILE is, the chain it belongs to is found (log/chain.py), every crashed segment is rewritten as
a valid MCAP in place (its original bytes kept beside it as ``SEGMENT.crashed``), and the new
segment inherits everything the first segment recorded: subject, protocol, batch and seeds,
participant and simulated-participant settings, exoskeleton, clock kind. An option given with
``--resume`` that contradicts the record is refused, naming both values. Only the options
declared ``OnResume.MAY_CHANGE`` in session/options.py may legitimately change (``MAY_CHANGE``:
``--exo`` to another address of the same kind of device, ``--key-file``, ``--familiarize``,
``--overwrite``), and the new segment records them.
"""

from __future__ import annotations

import errno
import os
import shutil
from contextlib import suppress
from dataclasses import dataclass, replace
from pathlib import Path

from ..errors import SessionFileError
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
from ..records.session import ClockKind, SegmentRecord, SessionKind
from .options import SessionOptions, settings_from_record
from .session_settings import SessionSettings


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
    given replaces what was recorded). What each option does is declared in
    session/options.py."""
    return settings_from_record(chain, options, out, overwrite, strict)
