"""One logical session from its segment files: find them, order them, check them, join them.

A session interrupted and resumed is a chain of segment files (segment index 0, 1, ...), each
naming the session it belongs to (``segment.session_id``, drawn when segment 0 started) and the
file it continued (``segment.resumed_from``). Given any segment, :func:`find_segments` follows
the links back to the first segment and looks beside every segment (``*.mcap`` in the same
folders) for the ones that continued it; :func:`read_chain` reads their records (not their
telemetry) into a :class:`SessionChain`, which checks that no comparison is missing or learned
twice and exposes the answers in order, the final result, and what was lost. ``inspect``,
``validate`` and ``--resume`` read sessions through it; ``analyze`` through log/join.py, which
reads the same segments with their telemetry and joins them on one log-time axis.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import TypeVar

from ..errors import SessionFileError
from ..files import input_problem, is_regular_file
from ..records.base import frozen
from ..records.events import AnswerTaken
from ..records.session import (
    FinalAnswer,
    LearningRecord,
    SessionKind,
    SessionMetadata,
    SessionRecords,
)
from .channels import METADATA_RECORD
from .reader import read_metadata, read_records
from .scan import leading_metadata, summary_metadata

#: A resumed segment's first log time must come after the previous segment's last; an older
#: chain whose segments overlap on the log clock is shifted to start this long after it.
SEGMENT_GAP_NS = 1_000_000

_Segment = TypeVar("_Segment", bound=SessionRecords)


@frozen
class SegmentIdentity:
    """What a file says of its place in a chain (read cheaply, without its telemetry)."""

    path: str
    kind: SessionKind
    subject: str
    index: int
    session_id: str
    resumed_from: str | None

    @classmethod
    def of(cls, path: str | Path) -> SegmentIdentity:
        """From the file's ``prefex`` Metadata record: through the summary of a finished file,
        else among the first records of a crashed one (a few small reads either way); a file
        whose record lacks the segment keys (an older prefex) is read instead. A path that is
        not a regular file (a named pipe, a device) is refused before it is opened."""
        problem = input_problem(path)
        if problem is not None:
            raise SessionFileError(str(path), problem)
        record = summary_metadata(path, METADATA_RECORD) or leading_metadata(path, METADATA_RECORD)
        if record is not None and "session_id" in record and "resumed_from" in record:
            return cls(
                str(path),
                SessionKind(record.get("kind", "session")),
                record.get("subject", ""),
                int(record.get("segment_index") or 0),
                record["session_id"],
                record["resumed_from"] or None,
            )
        metadata = read_metadata(path)
        return cls.from_metadata(str(path), metadata)

    @classmethod
    def from_metadata(cls, path: str, metadata: SessionMetadata) -> SegmentIdentity:
        segment = metadata.segment
        return cls(
            path,
            metadata.kind,
            metadata.subject,
            segment.index,
            segment.session_id,
            segment.resumed_from,
        )


def find_segments(
    path: str | Path, *, identity: SegmentIdentity | None = None, last: bool = False
) -> list[SegmentIdentity]:
    """The segments of the session ``path`` belongs to, first to last.

    ``identity``: ``path``'s own, when the caller has read the file already. ``last``: the
    caller knows ``path`` ended its session (resume refuses a finished session), so no file
    continues it and the folder is not searched. Every other file is identified by its
    Metadata record alone (:meth:`SegmentIdentity.of`), each file of a folder once. Raises
    SessionFileError naming the file when a link is broken: an earlier segment is missing, two
    files continue the same segment, or a file is not the segment it should be.
    """
    chain = [identity or SegmentIdentity.of(path)]
    while chain[0].resumed_from:
        chain.insert(0, _previous(chain[0]))
    beside = _Beside()
    while not last and (following := _next(chain, beside)) is not None:
        chain.append(following)
    return chain


def _resolve(link: str, beside: str) -> Path | None:
    """A recorded path: as recorded, else a file of that name beside ``beside`` (folders move)."""
    as_recorded = Path(link)
    if as_recorded.is_file():
        return as_recorded
    moved = Path(beside).parent / as_recorded.name
    return moved if moved.is_file() else None


def _same(a: str | Path, b: str | Path) -> bool:
    return Path(a).resolve() == Path(b).resolve()


def _previous(segment: SegmentIdentity) -> SegmentIdentity:
    link = segment.resumed_from or ""
    found = _resolve(link, segment.path)
    if found is None:
        raise SessionFileError(
            segment.path,
            f"continues {link}, which is missing; every earlier segment is needed (put it "
            "beside this file, or pass all the segments)",
        )
    previous = SegmentIdentity.of(found)
    if previous.index != segment.index - 1 or (
        segment.session_id and previous.session_id != segment.session_id
    ):
        raise SessionFileError(
            segment.path, f"continues {found}, which is not the segment before it"
        )
    return previous


class _Beside:
    """The resumed segments among the session files of the folders searched, each file
    identified once (what each continues, resolved), however long the chain grows."""

    def __init__(self) -> None:
        self._folders: dict[Path, list[tuple[Path, SegmentIdentity, Path]]] = {}

    def resumed_in(self, folder: Path) -> list[tuple[Path, SegmentIdentity, Path]]:
        """(file, its identity, the file it continues) of each resumed segment in ``folder``."""
        if folder not in self._folders:
            found = []
            for candidate in sorted(folder.glob("*.mcap")):
                if not is_regular_file(candidate):  # a named pipe would hang the search
                    continue
                identity = _identify_quietly(candidate)
                if identity is None or identity.resumed_from is None:
                    continue
                continued = _resolve(identity.resumed_from, str(candidate))
                if continued is not None:
                    found.append((candidate.resolve(), identity, continued.resolve()))
            self._folders[folder] = found
        return self._folders[folder]


def _next(chain: list[SegmentIdentity], beside: _Beside) -> SegmentIdentity | None:
    last = Path(chain[-1].path).resolve()
    members = {Path(s.path).resolve() for s in chain}
    continuing = [
        identity
        for folder in sorted({member.parent for member in members})
        for candidate, identity, continued in beside.resumed_in(folder)
        if candidate not in members and continued == last
    ]
    if len(continuing) > 1:
        names = " and ".join(c.path for c in continuing)
        raise SessionFileError(
            chain[-1].path,
            f"is continued by two files ({names}); pass the segments of one session explicitly",
        )
    return continuing[0] if continuing else None


def _identify_quietly(path: Path) -> SegmentIdentity | None:
    try:
        return SegmentIdentity.of(path)
    except Exception:  # a foreign or broken file beside the session is none of its segments
        return None


@frozen
class SessionChain:
    """The segments of one session, in order (one segment for a session never interrupted)."""

    segments: tuple[SessionRecords, ...]

    @property
    def first(self) -> SessionRecords:
        return self.segments[0]

    @property
    def metadata(self) -> SessionMetadata:
        """The session as configured: the first segment's metadata."""
        return self.segments[0].metadata

    @property
    def subject(self) -> str:
        return self.metadata.subject

    @property
    def paths(self) -> tuple[str, ...]:
        return tuple(s.path for s in self.segments)

    @property
    def learning(self) -> tuple[LearningRecord, ...]:
        """One learning record per comparison learned, in comparison order."""
        latest: dict[int, LearningRecord] = {}
        for segment in self.segments:
            for record in segment.learning:
                latest[record.comparison] = record
        return tuple(latest[k] for k in sorted(latest))

    @property
    def final(self) -> LearningRecord | None:
        """The learning record of the last comparison learned (None before any)."""
        learning = self.learning
        return learning[-1] if learning else None

    def answers(self) -> tuple[FinalAnswer, ...]:
        """The answers the learner recorded, in order (what a resume replays)."""
        return tuple(FinalAnswer(r.comparison, r.pair, r.answer, r.grade) for r in self.learning)

    @property
    def planned(self) -> int | None:
        return self.metadata.comparisons_planned

    @property
    def complete(self) -> bool:
        """Every planned comparison was learned (or the learner stopped the session)."""
        planned = self.planned
        if planned is not None and len(self.learning) >= planned:
            return True
        last = self.learning[-1] if self.learning else None
        if last is not None and last.stop is not None and last.stop.stop:
            return True  # the stopping rule ended the session (its end may be lost)
        end = self.segments[-1].session_end()
        return bool(end is not None and end.completed)

    def damage_lines(self) -> tuple[str, ...]:
        """``SEGMENT: what damage cost`` for each damaged segment (log/damage.py)."""
        return tuple(f"{s.path}: {s.damage}" for s in self.segments if s.damage)

    @property
    def lost_ends(self) -> tuple[str, ...]:
        """The segments whose end was lost in a crash."""
        return tuple(path for s in self.segments for path in s.lost_ends)

    def unlearned(self) -> tuple[tuple[str, int], ...]:
        """(segment, comparison) of answers taken but lost before the learner recorded them:
        the resume walks those comparisons again."""
        learned = {r.comparison for r in self.learning}
        lost = []
        for segment in self.segments:
            for event in segment.events:
                data = event.data
                if isinstance(data, AnswerTaken) and data.comparison not in learned:
                    lost.append((segment.path, data.comparison))
        return tuple(dict.fromkeys(lost))

    @property
    def last_log_time_ns(self) -> int | None:
        """The last log time recorded in any segment (telemetry included)."""
        times = [s.last_log_time_ns for s in self.segments if s.last_log_time_ns is not None]
        return max(times) if times else None

    def check(self) -> None:
        """SessionFileError when the segments do not form one session: another subject or
        kind, a segment twice, or a comparison missing or learned in two segments."""
        first = self.segments[0]
        seen: dict[int, str] = {}
        for segment in self.segments:
            index = segment.metadata.segment.index
            if index in seen:
                raise SessionFileError(
                    segment.path, f"segment {index + 1} again (also {seen[index]})"
                )
            seen[index] = segment.path
            if (segment.subject, segment.kind) != (first.subject, first.kind):
                raise SessionFileError(
                    segment.path,
                    f"a {segment.kind} of subject {segment.subject}, not a segment of "
                    f"{first.path} ({first.kind} of {first.subject})",
                )
        owner: dict[int, str] = {}
        for segment in self.segments:
            for record in segment.learning:
                if record.comparison in owner and owner[record.comparison] != segment.path:
                    raise SessionFileError(
                        segment.path,
                        f"learns comparison {record.comparison} again (also in "
                        f"{owner[record.comparison]}): not one session",
                    )
                owner[record.comparison] = segment.path
        missing = sorted(set(range(1, max(owner, default=0) + 1)) - set(owner))
        if missing:
            raise SessionFileError(
                self.segments[-1].path,
                f"the segments skip comparison {missing[0]} (segments: {', '.join(self.paths)})",
            )


def read_chain(
    path: str | Path | Sequence[str | Path],
    *,
    search: bool = True,
    read: SessionRecords | None = None,
) -> SessionChain:
    """The session a file (or the given files) belongs to, its segments' records, checked.

    ``search`` and several paths as :func:`segment_paths`. ``read``: one of the files as the
    caller has read it already, used as it is rather than read again (inspect reads its file
    once); when it ended its session (its SessionEnd says completed), the folder is not
    searched for segments after it.
    """
    known, last = None, False
    if read is not None and isinstance(path, str | Path) and _same(read.path, path):
        known = SegmentIdentity.from_metadata(str(path), read.metadata)
        end = read.session_end()
        last = end is not None and end.completed
    paths = segment_paths(path, search=search, identity=known, last=last)
    segments = (
        read if read is not None and _same(read.path, p) else read_records(p) for p in paths
    )
    chain = SessionChain(tuple(in_segment_order(segments)))
    chain.check()
    return chain


def segment_paths(
    path: str | Path | Sequence[str | Path],
    *,
    search: bool = True,
    identity: SegmentIdentity | None = None,
    last: bool = False,
) -> list[str]:
    """The files of the session: one path with ``search``, its segments found
    (:func:`find_segments`, ``identity`` its own if known, ``last`` if it ended the session);
    one path without, only that file; several paths, exactly those (read them, then order them
    with :func:`in_segment_order`)."""
    if isinstance(path, str | Path):
        if not search:
            return [str(path)]
        return [s.path for s in find_segments(path, identity=identity, last=last)]
    paths = [str(p) for p in path]
    if not paths:
        raise SessionFileError("<no files>", "a session needs at least one segment file")
    return paths


def in_segment_order(segments: Iterable[_Segment]) -> list[_Segment]:
    """The segments by segment index (first to last)."""
    return sorted(segments, key=lambda s: s.metadata.segment.index)
