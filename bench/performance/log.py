"""Session-file benchmark: write, read and size of a full synthetic 10-minute session.

Prints a table and ends with one line of JSON. ``--quick`` writes a 2.5-minute session.
The writer is timed on pre-generated data (the synthetic generator is not counted), twice:
flushing once per second of session time (what a real-time session does) and with the wall
clock (what ``--fast`` does, few flushes). Also times the fsync after an answer on this disk.
"""

from __future__ import annotations

import argparse
import io
import json
import os
import tempfile
import time
from pathlib import Path

from prefex_cli.log.inspect import inspect_file
from prefex_cli.log.reader import read_session
from prefex_cli.log.salvage import salvage
from prefex_cli.log.writer import SessionWriter
from tests.support.synthetic_log import (
    SessionTime,
    SyntheticPlan,
    replay,
    synthetic_metadata,
    synthetic_operations,
)


def _write(plan: SyntheticPlan, operations: list, per_session_second: bool) -> tuple[bytes, float]:
    clock = SessionTime()
    stream = io.BytesIO()
    start = time.perf_counter()
    monotonic = clock if per_session_second else time.monotonic
    writer = SessionWriter(stream, synthetic_metadata(plan), monotonic=monotonic)
    replay(writer, operations, clock)
    writer.close()
    return stream.getvalue(), time.perf_counter() - start


def _best(function, repeats: int) -> float:
    """The best wall time of ``repeats`` calls (the machine may be shared)."""
    return min(_timed(function) for _ in range(repeats))


def _timed(function) -> float:
    start = time.perf_counter()
    function()
    return time.perf_counter() - start


def _best_cpu(function, repeats: int) -> float:
    """The best CPU time of this process over ``repeats`` calls (less sensitive to load)."""
    times = []
    for _ in range(repeats):
        start = time.process_time()
        function()
        times.append(time.process_time() - start)
    return min(times)


def _fsync_ms(directory: Path, repeats: int = 20) -> float:
    path = directory / "fsync.bin"
    with open(path, "wb") as stream:
        times = []
        for _ in range(repeats):
            stream.write(b"x" * 20_000)
            stream.flush()
            start = time.perf_counter()
            os.fsync(stream.fileno())
            times.append(time.perf_counter() - start)
    times.sort()
    return times[len(times) // 2] * 1e3


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true", help="a 2.5-minute session")
    args = parser.parse_args()
    plan = SyntheticPlan(comparisons=3) if args.quick else SyntheticPlan()
    repeats = 2 if args.quick else 3
    operations = synthetic_operations(plan)
    data, write_s = min(
        (_write(plan, operations, True) for _ in range(repeats)), key=lambda pair: pair[1]
    )
    fast_data, fast_write_s = min(
        (_write(plan, operations, False) for _ in range(repeats)), key=lambda pair: pair[1]
    )
    with tempfile.TemporaryDirectory() as directory:
        folder = Path(directory)
        path = folder / "session.mcap"
        path.write_bytes(data)
        (folder / "fast.mcap").write_bytes(fast_data)
        read_s = _best(lambda: read_session(path), repeats)
        read_cpu_s = _best_cpu(lambda: read_session(path), repeats)
        fast_read_s = _best(lambda: read_session(folder / "fast.mcap"), repeats)
        inspect_s = _best(lambda: inspect_file(path), repeats)
        cut = folder / "crashed.mcap"
        cut.write_bytes(data[: len(data) * 2 // 3])
        truncated_read_s = _best(lambda: read_session(cut), repeats)
        salvage_s = _best(lambda: salvage(cut, folder / "salvaged.mcap", overwrite=True), 1)
        fsync_ms = _fsync_ms(folder)
    minutes = plan.duration_s / 60
    figures = {
        "session_minutes": round(minutes, 2),
        "telemetry_samples": round(plan.duration_s * plan.control_rate_hz),
        "file_mb": round(len(data) / 1e6, 2),
        "file_mb_fast": round(len(fast_data) / 1e6, 2),
        "file_mb_per_10_min": round(len(data) / 1e6 / minutes * 10, 2),
        "write_s": round(write_s, 3),
        "write_s_fast": round(fast_write_s, 3),
        "read_s": round(read_s, 3),
        "read_cpu_s": round(read_cpu_s, 3),
        "read_s_fast_file": round(fast_read_s, 3),
        "read_truncated_two_thirds_s": round(truncated_read_s, 3),
        "inspect_s": round(inspect_s, 3),
        "salvage_two_thirds_s": round(salvage_s, 3),
        "fsync_ms": round(fsync_ms, 2),
    }
    load = os.getloadavg()[0]
    figures["load_average"] = round(load, 2)
    print(
        f"Session file benchmark (load average {load:.1f}): synthetic {minutes:.1f}-minute "
        f"session, {figures['telemetry_samples']} telemetry samples at 500 Hz, mocap 100 Hz"
    )
    rows = [
        ("file size, flush every session second", f"{figures['file_mb']:.2f} MB"),
        ("file size, --fast (wall-clock flushes)", f"{figures['file_mb_fast']:.2f} MB"),
        ("file size per 10 minutes", f"{figures['file_mb_per_10_min']:.2f} MB"),
        ("write, flush every session second", f"{write_s:.3f} s"),
        ("write, --fast", f"{fast_write_s:.3f} s"),
        ("read_session, finished file", f"{read_s:.3f} s"),
        ("read_session, finished file, CPU time", f"{read_cpu_s:.3f} s"),
        ("read_session, --fast file", f"{fast_read_s:.3f} s"),
        ("read_session, file cut at 2/3 (linear scan)", f"{truncated_read_s:.3f} s"),
        ("inspect", f"{inspect_s:.3f} s"),
        ("salvage, file cut at 2/3", f"{salvage_s:.3f} s"),
        ("fsync after an answer (median)", f"{fsync_ms:.2f} ms"),
    ]
    width = max(len(name) for name, _ in rows)
    for name, value in rows:
        print(f"  {name:<{width}}  {value:>10}")
    print(json.dumps(figures))


if __name__ == "__main__":
    main()
