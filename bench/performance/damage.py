"""Fault injection: one bit flipped in a finished or a crashed session file costs no answer and
at most one chunk of telemetry.

Six files: three finished (a real ``prefex session --fast`` of protocols/demo.yaml, whose
chunks are the writer's 1 MB; a synthetic 12-comparison session flushed once a second of
session time, as a real-time session is; a real ``prefex validate --fast`` of that session,
whose answers are ``validation_result`` events) and three crashed (each of those cut inside a
chunk at about two thirds, as a kill -9 leaves a file). Each trial flips one random bit
(uniform over the file's bytes, plus a few in its first and last kilobyte, where the header,
the metadata record, the summary and the footer are) and reads the file as prefex's commands do:

* the records (``prefex inspect``, validate, analyze): every learning record (the answer, its
  comparison and pair, and the belief after it: what a resume replays) and every
  answer-bearing event (``answer``, ``answer_changed``, ``validation_result``,
  ``session_end``) must equal the undamaged file's;
* the telemetry blocks: at most one chunk's worth may be missing;
* for a crashed file, also the salvage a ``--resume`` makes: every answer still there;
* the scan may report at most one damaged chunk.

Random flips seldom land in the small chunks that hold an answer, so each file also gets one
flip ("aimed") in the middle of every chunk holding an answer or its copy: each chunk with a
message on ``/prefex/learning/copy`` or ``/prefex/events/copy`` (the copy is alone in its
chunk), and the chunk before it (the original's), as the finished file's chunk index gives them
(a crashed file: those before its cut).

Prints a table (one row per file) and ends with one line of JSON. ``--quick``: 72 flips.
"""

from __future__ import annotations

import argparse
import io
import json
import random
import subprocess
import sys
import tempfile
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

from mcap.reader import make_reader
from zstandard import ZstdDecompressor

from prefex_cli.log.channels import (
    ANSWER_EVENTS,
    EVENTS_COPY_TOPIC,
    LEARNING_COPY_TOPIC,
    TELEMETRY_BLOCK_TOPIC,
)
from prefex_cli.log.reader import read_records
from prefex_cli.log.salvage import salvage
from prefex_cli.log.scan import FileScan, _ChunkContent, _linear_records, scan_file
from prefex_cli.records.events import EventKind
from prefex_cli.records.session import SessionRecords
from tests.support.synthetic_log import SyntheticPlan, write_synthetic_session

REPO = Path(__file__).resolve().parents[2]
TELEMETRY = frozenset({TELEMETRY_BLOCK_TOPIC})
LEARNING_COPY, EVENTS_COPY = LEARNING_COPY_TOPIC, EVENTS_COPY_TOPIC


@dataclass
class Subject:
    """One file under test and what its undamaged reading gives."""

    name: str
    data: bytes
    crashed: bool
    whole: bytes = b""  # the finished file it was cut from (itself when finished)
    answers: tuple = ()  # the learning records and the answer-bearing events
    answer_count: int = 0  # the answers: learning records, or a validation's results
    blocks: int = 0
    max_chunk_blocks: int = 0  # the most telemetry blocks one chunk holds


@dataclass
class Tally:
    flips: int = 0
    aimed: int = 0  # of the flips, those in a chunk holding an answer or its copy
    answers_lost: int = 0  # flips that lost at least one answer
    over_one_chunk: int = 0  # flips that cost more than one chunk of telemetry
    errors: int = 0  # flips after which the file did not read at all
    salvage_lost: int = 0  # crashed files: the salvage lost an answer
    damage_lines: Counter = field(default_factory=Counter)
    worst_blocks_lost: int = 0
    seconds: float = 0.0


def _fast_session(folder: Path) -> bytes:
    out = folder / "demo.mcap"
    command = [
        sys.executable,
        "-m",
        "prefex_cli",
        "session",
        "-p",
        str(REPO / "protocols" / "demo.yaml"),
    ]
    command += ["--subject", "B1", "--exo", "sim", "--participant", "sim:linear", "--fast"]
    subprocess.run([*command, "-o", str(out)], check=True, capture_output=True, cwd=folder)
    return out.read_bytes()


def _fast_validation(folder: Path) -> bytes:
    """A real validation of the fast session (made first by _fast_session), as a lab runs it."""
    out = folder / "demo-val.mcap"
    command = [sys.executable, "-m", "prefex_cli", "validate", str(folder / "demo.mcap")]
    command += ["--exo", "sim", "--participant", "sim:linear", "--fast"]
    subprocess.run([*command, "--out", str(out)], check=True, capture_output=True, cwd=folder)
    return out.read_bytes()


def _synthetic(comparisons: int) -> bytes:
    plan = SyntheticPlan(comparisons=comparisons, trial_s=10.0, gap_s=2.0, answer_s=2.0)
    stream = io.BytesIO()
    write_synthetic_session(stream, plan)
    return stream.getvalue()


def _cut(data: bytes) -> bytes:
    """The file as a kill -9 two thirds in leaves it: cut inside a chunk."""
    return data[: len(data) * 2 // 3 + 517]


def _reference(subject: Subject, folder: Path) -> None:
    path = folder / f"{subject.name}.mcap"
    path.write_bytes(subject.data)
    records = read_records(path)
    subject.answers = _answers(records)
    results = sum(e.kind == EventKind.VALIDATION_RESULT for e in records.events)
    subject.answer_count = len(records.learning) + results
    whole = scan_file(path, TELEMETRY)
    subject.blocks = len(whole.messages.get(TELEMETRY_BLOCK_TOPIC, []))
    block_id = next(i for i, c in whole.channels.items() if c.topic == TELEMETRY_BLOCK_TOPIC)
    scan = FileScan(path=str(path), size_bytes=len(subject.data))
    with open(path, "rb") as handle:
        for item in _linear_records(handle, len(subject.data), ZstdDecompressor(), scan):
            if isinstance(item, _ChunkContent):
                blocks = sum(1 for message in item.messages if message[0] == block_id)
                subject.max_chunk_blocks = max(subject.max_chunk_blocks, blocks)


def _answers(records: SessionRecords) -> tuple:
    """What a resume replays and analysis decides with: each learning record's comparison,
    pair and answer, and the belief it recorded (the whole record); and every answer-bearing
    event (a validation file's answers are its ``validation_result`` events, its outcome the
    ``session_end``)."""
    events = tuple(e for e in records.events if e.kind in ANSWER_EVENTS)
    return (*records.learning, *events)


def _aimed(whole: bytes, size: int) -> list[int]:
    """The middle of each chunk of ``whole`` (a finished file) holding a copy of an answer (a
    learning record, an answer-bearing event), and of the chunk before it, that ends before
    ``size``."""
    summary = make_reader(io.BytesIO(whole)).get_summary()
    assert summary is not None
    copies = {i for i, c in summary.channels.items() if c.topic in (LEARNING_COPY, EVENTS_COPY)}
    indexes = summary.chunk_indexes
    aimed: set[int] = set()
    for k, index in enumerate(indexes):
        if index.message_index_offsets.keys() & copies:
            aimed.update(i for i in (k - 1, k) if i >= 0)
    ends = [(i.chunk_start_offset, i.chunk_start_offset + i.chunk_length) for i in indexes]
    return [(a + b) // 2 for a, b in (ends[k] for k in sorted(aimed)) if b <= size]


def _offsets(size: int, count: int, rng: random.Random) -> list[int]:
    edges = [rng.randrange(0, min(1024, size)) for _ in range(count // 12)]
    edges += [size - 1 - rng.randrange(0, min(1024, size)) for _ in range(count // 12)]
    return edges + [rng.randrange(8, size) for _ in range(count - len(edges))]


def _trial(subject: Subject, offset: int, bit: int, folder: Path, tally: Tally) -> None:
    damaged = bytearray(subject.data)
    damaged[offset] ^= 1 << bit
    path = folder / f"{subject.name}-flip.mcap"
    path.write_bytes(bytes(damaged))
    tally.flips += 1
    try:
        records = read_records(path)
        blocks = len(scan_file(path, TELEMETRY).messages.get(TELEMETRY_BLOCK_TOPIC, []))
        chunks = sum(d.chunk for d in scan_file(path, frozenset()).damage)
    except Exception as error:  # counted: the file did not read at all
        tally.errors += 1
        tally.damage_lines[f"error: {type(error).__name__}: {error}"[:120]] += 1
        return
    if _answers(records) != subject.answers:
        tally.answers_lost += 1
    lost = subject.blocks - blocks
    tally.worst_blocks_lost = max(tally.worst_blocks_lost, lost)
    if lost > subject.max_chunk_blocks or chunks > 1:
        tally.over_one_chunk += 1
    line = records.damage or "no damage found"
    tally.damage_lines[_shape(line)] += 1
    if subject.crashed:
        out = folder / f"{subject.name}-salvaged.mcap"
        try:
            salvage(path, out, overwrite=True)
            if _answers(read_records(out)) != subject.answers:
                tally.salvage_lost += 1
        except Exception:
            tally.salvage_lost += 1


def _shape(line: str) -> str:
    """A damage line with its figures blanked, to count the kinds."""
    return (
        "".join("#" if ch.isdigit() else ch for ch in line).replace("#.#", "#").replace("##", "#")
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true", help="72 flips (about a minute)")
    parser.add_argument("--flips", type=int, default=None, help="flips per file")
    parser.add_argument("--seed", type=int, default=25)
    args = parser.parse_args()
    per_file = args.flips or (12 if args.quick else 60)
    rng = random.Random(args.seed)
    with tempfile.TemporaryDirectory() as name:
        folder = Path(name)
        fast = _fast_session(folder)
        validation = _fast_validation(folder)
        synthetic = _synthetic(6 if args.quick else 12)
        subjects = [
            Subject("finished-fast", fast, crashed=False, whole=fast),
            Subject("finished-realtime", synthetic, crashed=False, whole=synthetic),
            Subject("finished-validation", validation, crashed=False, whole=validation),
            Subject("crashed-fast", _cut(fast), crashed=True, whole=fast),
            Subject("crashed-realtime", _cut(synthetic), crashed=True, whole=synthetic),
            Subject("crashed-validation", _cut(validation), crashed=True, whole=validation),
        ]
        tallies = {}
        for subject in subjects:
            _reference(subject, folder)
            tally = Tally()
            start = time.perf_counter()
            for offset in _offsets(len(subject.data), per_file, rng):
                _trial(subject, offset, rng.randrange(8), folder, tally)
            for offset in _aimed(subject.whole, len(subject.data)):
                tally.aimed += 1
                _trial(subject, offset, rng.randrange(8), folder, tally)
            tally.seconds = time.perf_counter() - start
            tallies[subject.name] = (subject, tally)
    print(
        f"{'file':<19} {'MB':>5} {'answers':>7} {'flips':>5} {'aimed':>5} {'lost':>4} "
        f"{'>1 chunk':>8} "
        f"{'errors':>6} {'salvage lost':>12} {'blocks lost (per chunk)':>23} {'s':>5}"
    )
    for name, (subject, tally) in tallies.items():
        print(
            f"{name:<19} {len(subject.data) / 1e6:>5.1f} {subject.answer_count:>7} "
            f"{tally.flips:>5} {tally.aimed:>5} {tally.answers_lost:>4} {tally.over_one_chunk:>8} "
            f"{tally.errors:>6} {tally.salvage_lost if subject.crashed else '-':>12} "
            f"{tally.worst_blocks_lost:>15} ({subject.max_chunk_blocks:>5}) {tally.seconds:>5.1f}"
        )
    lines: Counter[str] = Counter()
    for _, tally in tallies.values():
        lines.update(tally.damage_lines)
    print("What the reader said (figures as #):")
    for line, count in lines.most_common():
        print(f"  {count:>4}  {line}")
    totals = {
        "flips": sum(t.flips for _, t in tallies.values()),
        "aimed": sum(t.aimed for _, t in tallies.values()),
        "answers_lost": sum(t.answers_lost for _, t in tallies.values()),
        "over_one_chunk": sum(t.over_one_chunk for _, t in tallies.values()),
        "errors": sum(t.errors for _, t in tallies.values()),
        "salvage_lost": sum(t.salvage_lost for _, t in tallies.values()),
        "files": {
            name: {
                "bytes": len(s.data),
                "answers": s.answer_count,
                "flips": t.flips,
                "aimed": t.aimed,
                "answers_lost": t.answers_lost,
                "over_one_chunk": t.over_one_chunk,
                "errors": t.errors,
                "salvage_lost": t.salvage_lost,
                "worst_blocks_lost": t.worst_blocks_lost,
                "max_chunk_blocks": s.max_chunk_blocks,
            }
            for name, (s, t) in tallies.items()
        },
        "quick": args.quick,
        "seed": args.seed,
    }
    print(json.dumps(totals))


if __name__ == "__main__":
    main()
