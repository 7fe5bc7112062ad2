"""Analysis benchmark: one full-protocol session file, an 8-subject report, peak memory.

Subjects are synthetic (prefex_cli/analysis/synthetic.py: the paper's protocol, 12
comparisons, 600 s of 500 Hz telemetry and 100 Hz motion capture, plus a validation file each),
written as real session files with the log package's SessionWriter and cached in the temp
folder (generation is not timed; ``--fresh`` rewrites them). Every measurement runs in a fresh
process (spawn), so imports are not counted and peak memory is that of the analysis:

- single session: read one session file and compute its subject's metrics (no figures), and
  the same plus the whole report (figures, tables, summary) for that one subject;
- 8-subject report: ``analyze_paths`` on the folder of 16 files, default workers (wall);
- peak memory: the largest resident set of any process of the report run (the parent and its
  workers), and of a one-process run (``workers=1``) for comparison.

Prints a table and ends with one line of JSON. ``--quick`` times the single session and the
8-subject report once (the first run also writes the cached files); the full run takes the
best of three and adds the one-subject report and a one-process 8-subject run.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import resource
import shutil
import tempfile
import time
from pathlib import Path

CACHE = Path(tempfile.gettempdir()) / "prefex-bench-analysis-v2"
SUBJECTS = 8


def _generate_one(index: int) -> None:
    import numpy as np

    from prefex_cli.protocol import ProtocolSpec
    from tests.support.synthetic_files import write_session_file
    from tests.support.synthetic_sessions import (
        SyntheticSubject,
        SyntheticWalker,
        synthetic_session,
        synthetic_validation,
    )

    spec = ProtocolSpec()
    rng = np.random.default_rng(index)
    walker = SyntheticWalker(
        stride_s=1.05 + 0.02 * index, stance_fraction=0.52 + 0.012 * index, phase0=0.1 * index
    )
    subject = SyntheticSubject(f"S{index + 1}", walker, tuple(rng.normal(size=6)), seed=index)
    session = synthetic_session(spec, subject, path=str(CACHE / f"s{index + 1}.mcap"))
    validation = synthetic_validation(
        spec, session, subject, path=str(CACHE / f"s{index + 1}-validation.mcap")
    )
    write_session_file(session, session.path)
    write_session_file(validation, validation.path)


def subject_files(index: int) -> list[Path]:
    """Subject ``index`` (1-based): its session and validation file in CACHE."""
    return [CACHE / f"s{index}.mcap", CACHE / f"s{index}-validation.mcap"]


def generate(fresh: bool, subjects: int = SUBJECTS) -> None:
    """Subjects 1..``subjects`` in CACHE (those already there are kept unless ``fresh``)."""
    if fresh:
        shutil.rmtree(CACHE, ignore_errors=True)
    CACHE.mkdir(parents=True, exist_ok=True)
    missing = [i for i in range(subjects) if not (CACHE / f"done-{i + 1}").exists()]
    if not missing:
        return
    with multiprocessing.get_context("spawn").Pool(2) as pool:
        pool.map(_generate_one, missing)
    for i in missing:
        (CACHE / f"done-{i + 1}").write_text("ok\n")


def _peak_mb(who: int) -> float:
    return resource.getrusage(who).ru_maxrss / 1024.0  # KiB on Linux


def _cpu_s() -> float:
    """CPU seconds of this process and its finished children (less load-dependent)."""
    own, children = (
        resource.getrusage(w) for w in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN)
    )
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


def _single(path: str) -> dict[str, float]:
    from prefex_cli.analysis.subject import analyze_subject
    from prefex_cli.log.reader import read_session

    start, cpu = time.perf_counter(), _cpu_s()
    metrics = analyze_subject(read_session(path), [])
    seconds = time.perf_counter() - start
    assert metrics.comparisons, "the synthetic session has comparisons"
    return {"seconds": seconds, "cpu_s": _cpu_s() - cpu, "peak_mb": _peak_mb(resource.RUSAGE_SELF)}


def _report(paths: list[str], out: str, workers: int | None) -> dict[str, float]:
    from prefex_cli.analysis.pipeline import analyze_paths

    start, cpu = time.perf_counter(), _cpu_s()
    result = analyze_paths(paths, Path(out), workers=workers)
    seconds = time.perf_counter() - start
    assert result.ok and not result.problems, result.problems
    return {
        "seconds": seconds,
        "cpu_s": _cpu_s() - cpu,
        "subjects": len(result.subjects),
        "peak_mb": max(_peak_mb(resource.RUSAGE_SELF), _peak_mb(resource.RUSAGE_CHILDREN)),
    }


def _run(queue, function, args) -> None:
    queue.put(function(*args))


def fresh_process(function, *args) -> dict[str, float]:
    """``function(*args)`` in a new interpreter (not a daemon: it may start workers)."""
    context = multiprocessing.get_context("spawn")
    queue = context.Queue()
    process = context.Process(target=_run, args=(queue, function, args))
    process.start()
    result = queue.get()
    process.join()
    return result


def best(function, repeats: int, *args) -> dict[str, float]:
    runs = [fresh_process(function, *args) for _ in range(repeats)]
    return min(runs, key=lambda run: run["seconds"]) | {
        "peak_mb": max(run["peak_mb"] for run in runs)
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="each measurement once")
    parser.add_argument("--fresh", action="store_true", help="rewrite the cached files")
    args = parser.parse_args()
    repeats = 1 if args.quick else 3
    generate(args.fresh)
    session = str(CACHE / "s1.mcap")
    with tempfile.TemporaryDirectory() as out:
        single = best(_single, repeats, session)
        eight = [str(p) for i in range(1, SUBJECTS + 1) for p in subject_files(i)]
        report = best(_report, repeats, eight, f"{out}/eight", None)
        rows = [
            ("one session file: read + metrics", single, "<= 1.5 s"),
            (f"{SUBJECTS}-subject report (default workers)", report, "<= 15 s, <= 500 MB"),
        ]
        figures = {
            "single_session_s": round(single["seconds"], 3),
            "single_session_cpu_s": round(single["cpu_s"], 3),
            "eight_subject_report_s": round(report["seconds"], 3),
            "eight_subject_report_cpu_s": round(report["cpu_s"], 3),
            "peak_memory_mb": round(max(report["peak_mb"], single["peak_mb"]), 1),
        }
        if not args.quick:
            one = best(_report, repeats, [session], f"{out}/one", None)
            serial = fresh_process(_report, eight, f"{out}/serial", 1)
            rows += [
                ("one session file: whole report", one, ""),
                (f"{SUBJECTS}-subject report (1 process)", serial, ""),
            ]
            figures |= {
                "single_session_report_s": round(one["seconds"], 3),
                "eight_subject_report_one_process_s": round(serial["seconds"], 3),
                "peak_memory_one_process_mb": round(serial["peak_mb"], 1),
            }
    size_mb = (CACHE / "s1.mcap").stat().st_size / 1e6
    load = os.getloadavg()[0]
    print(f"session file: {size_mb:.1f} MB, 600 s at 500 Hz; files cached in {CACHE}")
    print(
        f"{os.cpu_count()} CPUs, load average {load:.1f} (wall times grow with the load; "
        "CPU seconds much less)"
    )
    print(f"{'measurement':<42} {'wall s':>8} {'CPU s':>7} {'peak MB':>9}  target")
    for name, run, target in rows:
        print(
            f"{name:<42} {run['seconds']:>8.2f} {run['cpu_s']:>7.2f} {run['peak_mb']:>9.0f}"
            f"  {target}"
        )
    print(json.dumps(figures | {"load_average": round(load, 2)}))


if __name__ == "__main__":
    main()
