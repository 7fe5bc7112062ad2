"""What damage in a session file cost, in one line.

The scan (scan.py) records every stretch of bytes it could not read as a Damage: a chunk that
failed its CRC or did not decompress, or a record whose framing was broken. This module says
what that cost the reader: how many chunks, how much telemetry (seconds of log time), and
whether any answer was lost, e.g. ``1 chunk damaged: 0.9 s of telemetry, no answer lost``.

An answer is lost when a learning record, or an answer-bearing event (an answer, a changed
answer, a validation result, the session's end), was in a damaged chunk and its copy did not
survive either (prefex writes each of them twice, in two chunks, the copy on a copy topic;
older files once). Known exactly when the chunks' message indexes could be read (the summary
path: a lost message on a copy topic whose original is not there is an answer lost, and so is
a lost learning record without its copy); otherwise a comparison missing between the first
and the last learned, or a validation result missing between index 0 and the last read, is
lost.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable
from itertools import pairwise

import orjson

from .channels import (
    ANSWER_EVENTS,
    EVENTS_COPY_TOPIC,
    EVENTS_TOPIC,
    LEARNING_COPY_TOPIC,
    LEARNING_TOPIC,
    TELEMETRY_BLOCK_TOPIC,
)
from .scan import Damage, FileScan

#: A telemetry block's time when only one was lost: 50 samples at 500 Hz (prefex's blocks).
BLOCK_NS = 100_000_000


def damage_line(
    scan: FileScan, comparisons: Iterable[int], results: Iterable[int] = ()
) -> str | None:
    """The cost of the damage ``scan`` found, given the comparisons whose learning records
    survived and the indexes of the validation results that did (their originals or their
    copies); None when nothing was damaged."""
    if not scan.damage:
        return None
    chunks = [d for d in scan.damage if d.chunk]
    if not chunks:
        count = len(scan.damage)
        return f"{count} index record{'s' if count > 1 else ''} damaged: nothing lost"
    ids = {c.topic: i for i, c in scan.channels.items()}
    # a learning session's answer is in its learning record and in its answer event: one
    lost_answers = max(
        _lost_answers(scan, chunks, ids, comparisons), _lost_results(scan, chunks, ids, results)
    )
    answers = (
        "no answer lost"
        if not lost_answers
        else f"{lost_answers} answer{'s' if lost_answers > 1 else ''} lost"
    )
    plural = "s" if len(chunks) > 1 else ""
    events = _events(scan, chunks, ids.get(EVENTS_TOPIC))
    return f"{len(chunks)} chunk{plural} damaged: {_telemetry(chunks, ids)}{events}, {answers}"


def _events(scan: FileScan, chunks: list[Damage], events_id: int | None) -> str:
    """ " and 4 events" when the chunks' message indexes say they held events that were not
    recovered from their copies."""
    lost = Counter(
        time for d in chunks if d.lost and events_id for time in d.lost.get(events_id, ())
    )
    lost.subtract(scan.recovered.get(EVENTS_TOPIC, ()))  # several events share a log time
    count = sum(n for n in lost.values() if n > 0)
    return f" and {count} event{'s' if count > 1 else ''}" if count else ""


def _times(scan: FileScan, topic: str) -> set[int]:
    return {time for time, _ in scan.messages.get(topic, [])}


def _indexed(chunks: list[Damage], channel_ids: Iterable[int | None]) -> set[int]:
    """The log times the chunks' message indexes say the channels had in them."""
    times: set[int] = set()
    for damage in chunks:
        for channel_id in channel_ids:
            if damage.lost is not None and channel_id is not None:
                times.update(damage.lost.get(channel_id, ()))
    return times


def _gaps(numbers: Iterable[int], first: int | None = None) -> int:
    """How many numbers are missing between the first (``first``, else the lowest present)
    and the last present."""
    present = sorted(set(numbers))
    if not present:
        return 0
    start = present[0] if first is None else first
    return len(set(range(start, present[-1] + 1)) - set(present))


def _lost_answers(
    scan: FileScan, chunks: list[Damage], ids: dict[str, int], comparisons: Iterable[int]
) -> int:
    """Learning records lost with their copies (a lost original, or a lost copy, whose record
    is not among those read)."""
    lost = _indexed(chunks, (ids.get(LEARNING_TOPIC), ids.get(LEARNING_COPY_TOPIC)))
    return max(len(lost - _times(scan, LEARNING_TOPIC)), _gaps(comparisons))


def _lost_results(
    scan: FileScan, chunks: list[Damage], ids: dict[str, int], results: Iterable[int]
) -> int:
    """Answer-bearing events lost with their copies: every such event has a copy, so a lost
    copy whose original is not among the events read was an answer (a file written before the
    copies says nothing here); and a validation result missing between the first and last."""
    lost = Counter(
        time
        for d in chunks
        if d.lost and EVENTS_COPY_TOPIC in ids
        for time in d.lost.get(ids[EVENTS_COPY_TOPIC], ())
    )
    lost.subtract(_answer_times(scan))  # an answer-bearing original read: its copy is spare
    # a validation file holds all its results, numbered from 0 (it is never resumed)
    return max(sum(n for n in lost.values() if n > 0), _gaps(results, first=0))


def _answer_times(scan: FileScan) -> list[int]:
    """The log times of the answer-bearing events read (originals, or copies taken)."""
    times = []
    for time, payload in scan.messages.get(EVENTS_TOPIC, []):
        try:
            kind = orjson.loads(payload).get("kind")
        except (orjson.JSONDecodeError, AttributeError):
            continue  # the reader reports a corrupt record
        if kind in ANSWER_EVENTS:  # a StrEnum: equal to its name
            times.append(time)
    return times


def _telemetry(chunks: list[Damage], ids: dict[str, int]) -> str:
    """The telemetry (exoskeleton, 500 Hz, in blocks) the damaged chunks cost, in seconds of
    log time: by the lost blocks' times (message indexes: their span plus one block), or in a
    linear scan by the blocks kept on either side (the gap between them, less one block)."""
    block_id = ids.get(TELEMETRY_BLOCK_TOPIC)
    seconds, open_end = 0.0, False
    for damage in chunks:
        if damage.lost is not None:
            times = sorted(damage.lost.get(block_id, ())) if block_id is not None else []
            if times:
                steps = [b - a for a, b in pairwise(times) if b > a]
                seconds += (times[-1] - times[0] + (min(steps) if steps else BLOCK_NS)) / 1e9
            continue
        before = damage.before.get(block_id) if block_id is not None else None
        after = damage.after.get(block_id) if block_id is not None else None
        if after is None and before is not None:
            open_end = True  # nothing after it was read: the rest of the file
        elif before is not None and after is not None:
            step = before[0] - before[1] if before[1] is not None else BLOCK_NS
            seconds += max(0, after - before[0] - step) / 1e9
    if open_end:
        return "the telemetry from there to the end of the file"
    if seconds == 0:
        return "no telemetry"
    if seconds < 0.05:
        return "under 0.1 s of telemetry"
    return f"{seconds:.1f} s of telemetry"
