"""What damage in a session file cost, in one line.

The scan (scan.py) records every stretch of bytes it could not read as a Damage: a chunk that
failed its CRC or did not decompress, or a record whose framing was broken. This module says
what that cost the reader: how many chunks, how much telemetry (seconds of log time), and
whether any answer was lost, e.g. ``1 chunk damaged: 0.9 s of telemetry, no answer lost``.

An answer is lost when a learning record was in a damaged chunk and no copy of it survived
(prefex writes each learning record twice, in two chunks; older files once). Known exactly
when the chunk's message indexes could be read (the summary path); otherwise a comparison
missing between the first and last learned in the file is lost.
"""

from __future__ import annotations

from collections.abc import Iterable
from itertools import pairwise

from .channels import EVENTS_TOPIC, LEARNING_TOPIC, TELEMETRY_BLOCK_TOPIC
from .scan import Damage, FileScan

#: A telemetry block's time when only one was lost: 50 samples at 500 Hz (prefex's blocks).
BLOCK_NS = 100_000_000


def damage_line(scan: FileScan, comparisons: Iterable[int]) -> str | None:
    """The cost of the damage ``scan`` found, given the comparisons whose learning records
    survived; None when nothing was damaged."""
    if not scan.damage:
        return None
    chunks = [d for d in scan.damage if d.chunk]
    if not chunks:
        count = len(scan.damage)
        return f"{count} index record{'s' if count > 1 else ''} damaged: nothing lost"
    ids = {c.topic: i for i, c in scan.channels.items()}
    lost_answers = _lost_answers(scan, chunks, ids.get(LEARNING_TOPIC), comparisons)
    answers = (
        "no answer lost"
        if not lost_answers
        else f"{lost_answers} answer{'s' if lost_answers > 1 else ''} lost"
    )
    plural = "s" if len(chunks) > 1 else ""
    events = _events(chunks, ids.get(EVENTS_TOPIC))
    return f"{len(chunks)} chunk{plural} damaged: {_telemetry(chunks, ids)}{events}, {answers}"


def _events(chunks: list[Damage], events_id: int | None) -> str:
    """ " and 4 events" when the chunks' message indexes say they held events."""
    count = sum(len(d.lost.get(events_id, ())) for d in chunks if d.lost and events_id)
    return f" and {count} event{'s' if count > 1 else ''}" if count else ""


def _lost_answers(
    scan: FileScan, chunks: list[Damage], learning_id: int | None, comparisons: Iterable[int]
) -> int:
    survived = {time for time, _ in scan.messages.get(LEARNING_TOPIC, [])}
    indexed = 0
    for damage in chunks:
        if damage.lost is not None and learning_id is not None:
            indexed += len(set(damage.lost.get(learning_id, ())) - survived)
    learned = sorted(set(comparisons))
    missing = len(set(range(learned[0], learned[-1] + 1)) - set(learned)) if learned else 0
    return max(indexed, missing)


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
