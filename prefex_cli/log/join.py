"""A resumed session as one: its segments read with their telemetry, joined on one time axis.

``analyze`` reads a session through :func:`read_joined`: the segments log/chain.py finds (or
the files given), each read whole, checked as a chain, and joined into one SessionData whose
telemetry and motion capture are concatenated on the host log clock.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import replace
from pathlib import Path

import numpy as np

from ..records.events import AnswerTaken
from ..records.session import LearningRecord, SessionData
from ..records.telemetry import MocapBlock, TelemetryBlock
from .chain import SEGMENT_GAP_NS, SessionChain, in_segment_order, segment_paths
from .reader import read_session


def read_joined(
    path: str | Path | Sequence[str | Path], *, search: bool = True, telemetry: bool = True
) -> tuple[SessionData, tuple[str, ...]]:
    """The session a file (or the given files) belongs to, with its telemetry unless
    ``telemetry=False``, joined (:func:`joined`); ``search`` and several paths as
    log/chain.py's ``segment_paths``."""
    paths = segment_paths(path, search=search)
    return joined([read_session(p, telemetry=telemetry) for p in paths])


def joined(segments: Iterable[SessionData]) -> tuple[SessionData, tuple[str, ...]]:
    """The segments of one session (any order) as one SessionData on one log-time axis, and
    warnings for the report; SessionFileError when they are not one session's (as
    ``SessionChain.check``).

    Segments are joined in order; the events and learning records of each comparison come from
    the segment that learned it (a resumed segment's replays are dropped); telemetry and motion
    capture are concatenated with their host log times. A segment that starts before the
    previous one ends on the log clock (an older --fast chain) is shifted to start
    SEGMENT_GAP_NS after it, and a warning says so.
    """
    ordered = in_segment_order(segments)
    chain = SessionChain(tuple(ordered))
    chain.check()
    if len(ordered) == 1:
        return ordered[0], ()
    warnings: list[str] = []
    shifted: list[SessionData] = []
    previous_end: int | None = None
    for segment in ordered:
        if previous_end is not None:
            start = _first_time_ns(segment)
            if start is not None and start <= previous_end:
                shift = previous_end + SEGMENT_GAP_NS - start
                warnings.append(
                    f"{segment.path}: overlaps the previous segment on the log clock; shifted "
                    f"by {shift / 1e9:.3f} s"
                )
                segment = _shift(segment, shift)
        shifted.append(segment)
        previous_end = (
            _last_time_ns(segment) if _last_time_ns(segment) is not None else previous_end
        )
    return _concatenated(chain, shifted), tuple(warnings)


def _first_time_ns(segment: SessionData) -> int | None:
    times = [e.time_ns for e in segment.events[:1]]
    for log_ns in (segment.telemetry_log_time_ns, segment.mocap_log_time_ns):
        if len(log_ns):
            times.append(int(log_ns[0]))
    return min(times) if times else None


def _last_time_ns(segment: SessionData) -> int | None:
    times = [e.time_ns for e in segment.events[-1:]]
    if len(segment.telemetry_log_time_ns):
        times.append(int(segment.telemetry_log_time_ns[-1]))
    if len(segment.mocap_log_time_ns):
        times.append(int(segment.mocap_log_time_ns[-1]))
    return max(times) if times else segment.last_log_time_ns


def _shift(segment: SessionData, shift_ns: int) -> SessionData:
    events = tuple(replace(e, time_ns=e.time_ns + shift_ns) for e in segment.events)
    metadata = replace(segment.metadata, origin_ns=segment.metadata.origin_ns + shift_ns)
    return replace(
        segment,
        metadata=metadata,
        events=events,
        telemetry_log_time_ns=segment.telemetry_log_time_ns + shift_ns,
        mocap_log_time_ns=segment.mocap_log_time_ns + shift_ns,
        last_log_time_ns=None
        if segment.last_log_time_ns is None
        else segment.last_log_time_ns + shift_ns,
    )


def _concatenated(chain: SessionChain, segments: Iterable[SessionData]) -> SessionData:
    parts = list(segments)
    learned = {r.comparison: path for r in chain.learning for path in [_owner(chain, r)]}
    events = []
    for segment in parts:
        for event in segment.events:
            data = event.data
            replayed = isinstance(data, AnswerTaken) and learned.get(data.comparison) not in (
                None,
                segment.path,
            )
            if not replayed:
                events.append(event)
    first = parts[0]
    return SessionData(
        path=first.path,
        metadata=first.metadata,
        events=tuple(sorted(events, key=lambda e: e.time_ns)),
        learning=chain.learning,
        telemetry=TelemetryBlock.concat([s.telemetry for s in parts]),
        mocap=MocapBlock.concat([s.mocap for s in parts]),
        truncated=bool(chain.lost_ends),
        segments=tuple(s.path for s in parts),
        telemetry_log_time_ns=np.concatenate([s.telemetry_log_time_ns for s in parts]),
        mocap_log_time_ns=np.concatenate([s.mocap_log_time_ns for s in parts]),
        salvaged_from=next((s.salvaged_from for s in parts if s.salvaged_from), None),
        lost_ends=chain.lost_ends,
        damage="; ".join(chain.damage_lines()) or None,
        last_log_time_ns=_last_time_ns(parts[-1]),
    )


def _owner(chain: SessionChain, record: LearningRecord) -> str:
    for segment in reversed(chain.segments):
        if any(r.comparison == record.comparison for r in segment.learning):
            return segment.path
    return chain.segments[0].path
