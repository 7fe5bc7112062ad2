"""What a session file holds, for ``prefex inspect``: channels, counts, answers, state, chain.

Works on a file cut short by a crash (it reports what survived) and on any segment of a resumed
session (it reports the whole session too). Reads the file once and no telemetry chunk (the
chain reuses that read; its other segments are read the same way), so it takes a fraction of a
full read. Counts are of the records present: "answered" counts learning records (what a
resume replays); an answer taken but lost before the learner recorded it is listed apart.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from ..answers import answer_words
from ..errors import SessionFileError
from ..records.base import frozen
from ..records.events import (
    Abort,
    AnswerTaken,
    DeviceFault,
    LinkLost,
    LinkRestored,
    ValidationResult,
)
from ..records.features import FEATURE_NAMES, FEATURE_UNITS, feature_value
from ..records.session import (
    FinalAnswer,
    LearningRecord,
    SessionKind,
    SessionMetadata,
    SessionRecords,
)
from .chain import SessionChain, read_chain
from .channels import SALVAGE_RECORD
from .naming import named_as_given, resume_command
from .reader import SUMMARY_TOPICS, records_from_scan
from .scan import scan_file


@frozen
class Inspection:
    """The facts ``prefex inspect`` shows about one file and the session it belongs to."""

    path: str
    size_bytes: int
    metadata: SessionMetadata
    channels: tuple[tuple[str, int], ...]  # (topic, messages)
    duration_s: float
    truncated: bool
    salvaged_from: str | None
    learned: tuple[FinalAnswer, ...]  # this file's learning records, as answers
    unlearned: tuple[int, ...]  # comparisons answered here but lost before being learned
    preferred_id: int | None
    completed: bool | None  # session_end's "completed"; None when there is no session_end
    aborted: bool  # the file records an abort (Q, Ctrl-C, a signal)
    link_events: tuple[str, ...]  # link losses and device faults, one line each
    validation_results: tuple[ValidationResult, ...]
    chain: SessionChain | None  # the whole session (None: a validation, or unreadable)
    chain_problem: str | None
    stop_reason: str | None = None  # the stopping rule ended the session early, and why
    misfit: str | None = None  # the fit check's warning after the last answer of this file
    damage: str | None = None  # what damage in the file cost, one line (log/damage.py)


def _stop_reason(learning: Sequence[LearningRecord], planned: int | None) -> str | None:
    """Why the last record stopped the session before its most comparisons (None: it walked
    them all, or goes on)."""
    stop = learning[-1].stop if learning else None
    if stop is None or not stop.stop or planned is None or stop.comparisons >= planned:
        return None
    return stop.reason


def inspect_file(path: str | Path) -> Inspection:
    """Inspect ``path``; SessionFileError (one line) when it is not a readable session file."""
    scan = scan_file(path, SUMMARY_TOPICS)
    session = records_from_scan(scan)
    end = session.session_end()
    learned = tuple(FinalAnswer(r.comparison, r.pair, r.answer, r.grade) for r in session.learning)
    comparisons = {a.comparison for a in learned}
    taken = {e.data.comparison for e in session.events if isinstance(e.data, AnswerTaken)}
    preferred = end.preferred_id if end is not None else None
    if preferred is None and session.learning:
        preferred = session.learning[-1].preferred_id
    if preferred is None and session.metadata.validation is not None:
        preferred = session.metadata.validation.preferred_id
    chain, problem = _chain(path, session)
    first, last = scan.first_log_time_ns, scan.last_log_time_ns
    return Inspection(
        path=str(path),
        size_bytes=scan.size_bytes,
        metadata=session.metadata,
        channels=tuple(scan.topic_counts().items()),
        duration_s=0.0 if first is None or last is None else (last - first) / 1e9,
        truncated=session.truncated,
        salvaged_from=scan.metadata.get(SALVAGE_RECORD, {}).get("source"),
        learned=learned,
        unlearned=tuple(sorted(taken - comparisons - _learned_elsewhere(chain))),
        preferred_id=preferred,
        completed=None if end is None else end.completed,
        aborted=any(isinstance(e.data, Abort) for e in session.events),
        stop_reason=_stop_reason(session.learning, session.metadata.comparisons_planned),
        misfit=next((r.fit.message for r in session.learning[-1:] if r.fit and r.fit.misfit), None),
        link_events=tuple(_link_line(e.data) for e in session.events if _is_link(e.data)),
        validation_results=tuple(
            e.data for e in session.events if isinstance(e.data, ValidationResult)
        ),
        chain=chain,
        chain_problem=problem,
        damage=session.damage,
    )


def _chain(path: str | Path, session: SessionRecords) -> tuple[SessionChain | None, str | None]:
    """The whole session ``path`` belongs to, its own segment as already read."""
    if session.kind is not SessionKind.SESSION:
        return None, None
    try:
        return read_chain(path, read=session), None
    except SessionFileError as exc:
        return None, str(exc)


def _learned_elsewhere(chain: SessionChain | None) -> set[int]:
    return set() if chain is None else {r.comparison for r in chain.learning}


def _is_link(data: object) -> bool:
    return isinstance(data, LinkLost | LinkRestored | DeviceFault)


def _link_line(data: object) -> str:
    if isinstance(data, LinkLost):
        return f"link lost ({data.detail})"
    if isinstance(data, LinkRestored):
        return f"link restored after {data.down_s:.1f} s ({data.detail})"
    if isinstance(data, DeviceFault):
        return f"device fault ({data.detail})"
    return str(data)


def inspection_lines(inspection: Inspection) -> list[str]:
    """The report, line by line (the command prints them as they are)."""
    i = inspection
    meta = i.metadata
    segment = meta.segment.index
    lines = [
        f"File:        {i.path} ({i.size_bytes / 1e6:.1f} MB)",
        f"Format:      prefex {meta.kind} file, format {meta.format_version}, written by "
        f"{meta.software}" + (f", segment {segment + 1}" if segment else ""),
        f"Subject:     {meta.subject}",
        f"Created:     {meta.created_utc}",
        f"Duration:    {i.duration_s:.1f} s of log time",
        f"State:       {_state(i)}",
    ]
    if i.damage is not None:
        lines.append(f"Damage:      {i.damage}")
    if meta.kind is SessionKind.SESSION:
        planned = f" of {meta.comparisons_planned}" if meta.comparisons_planned is not None else ""
        lines.append(f"Comparisons: {len(i.learned)}{planned} answered in this file")
        if i.stop_reason is not None:
            lines.append(f"             the stopping rule ended the session: {i.stop_reason}")
        if i.misfit is not None:
            lines.append(f"Warning:     {i.misfit}")
        if i.unlearned:
            numbers = ", ".join(str(k) for k in i.unlearned)
            lines.append(
                f"             comparison {numbers}: answer taken but lost before the learner "
                "recorded it (a resume walks it again)"
            )
        lines += _session_lines(i)
        lines += _resume_lines(i)
    lines.append(f"Preferred:   {_preferred(i)}")
    lines += [f"Link:        {line}" for line in i.link_events]
    lines.append("Channels:")
    width = max((len(topic) for topic, _ in i.channels), default=0)
    lines += [f"  {topic:<{width}}  {count:>7} messages" for topic, count in i.channels]
    if i.learned:
        lines.append("Answers:")
        lines += [
            f"  {a.comparison:>3}. {a.pair[0]} vs {a.pair[1]}: {_answer(a)}" for a in i.learned
        ]
    if i.validation_results:
        lines.append("Validation:")
        lines += [
            f"  {r.group} {'+' if r.sign > 0 else '-'}: {r.answer}, {_chosen(r.preferred_chosen)}"
            for r in i.validation_results
        ]
    return lines


def _session_lines(i: Inspection) -> list[str]:
    """The whole session this file belongs to (its chain of segments)."""
    if i.chain_problem is not None:
        return [f"Session:     cannot be followed: {i.chain_problem}"]
    chain = i.chain
    if chain is None or len(chain.segments) == 1:
        return []
    state = "complete" if chain.complete else "not finished"
    names = ", ".join(_as_named(path, i.path) for path in chain.paths)
    return [
        f"Session:     {len(chain.segments)} segments ({names}); "
        f"{len(chain.learning)} of {chain.planned} comparisons answered; {state}"
    ]


def _as_named(path: str, inspected: str) -> str:
    """A segment beside the inspected file named as that file was (``s1-2.mcap`` for
    ``prefex inspect s1.mcap``, however the chain found it); any other as found."""
    return named_as_given(path, inspected)


def _resume_lines(i: Inspection) -> list[str]:
    """How to continue a session that did not finish: the exact command (from the chain's
    last segment, named as the inspected file was)."""
    chain = i.chain
    if chain is None or chain.complete or i.chain_problem is not None:
        return []
    last = Path(named_as_given(chain.paths[-1], i.path)) if chain.paths else Path(i.path)
    return [f"Resume:      {resume_command(last)}"]


def _answer(answer: FinalAnswer) -> str:
    chosen = answer.chosen_id
    shown = answer_words(answer.answer, answer.grade)
    return shown + (f" (profile {chosen})" if chosen is not None else "")


def _state(i: Inspection) -> str:
    if i.salvaged_from is not None:
        lost = "its end was lost" if i.truncated else "it was complete"
        return f"salvaged from {i.salvaged_from} ({lost})"
    if i.truncated:
        return (
            "truncated: the writer did not finish the file (a crash?); everything up to "
            "the last flush was read"
        )
    if i.aborted or i.completed is False:
        return "complete file; the session was stopped early (aborted)"
    if i.completed is None:
        return "complete file; the session did not reach its end"
    return "complete"


def _preferred(i: Inspection) -> str:
    if i.preferred_id is None:
        return "none yet"
    features = _features(i.metadata, i.preferred_id)
    if features is None:
        return f"profile {i.preferred_id}"
    shown = ", ".join(
        f"{name} {feature_value(value)} {FEATURE_UNITS[name]}" for name, value in features.items()
    )
    return f"profile {i.preferred_id} ({shown})"


def _features(metadata: SessionMetadata, profile_id: int) -> dict[str, float] | None:
    """The six features of a profile id, from the batch, the extra profiles or validation."""
    record = metadata.profile(profile_id)
    if record is not None:
        return record.feature_map()
    validation = metadata.validation
    if validation is not None and validation.preferred_id == profile_id:
        values = validation.preferred_profile
        if all(isinstance(values.get(name), int | float) for name in FEATURE_NAMES):
            return {name: float(values[name]) for name in FEATURE_NAMES}
    return None


def _chosen(preferred_chosen: bool | None) -> str:
    if preferred_chosen is None:
        return "about equal"
    return "preferred chosen" if preferred_chosen else "perturbed chosen"
