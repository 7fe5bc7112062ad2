"""Everyday commands against the cost of their work, as whole-process wall times in one run.

Each row is a real process, timed from start to exit, several repeats interleaved round-robin
(so a burst of load on a shared machine touches every row alike), reported as median and min;
the targets are ratios of medians measured in the same run, which a busy machine moves far less
than absolute times:

- ``prefex --help`` and ``prefex protocol check protocols/demo.yaml`` against
  ``python -c "import typer, rich, numpy"`` (target <= 1.5x);
- ``prefex inspect`` of a full-protocol session file against ``prefex --help`` (<= 1.5x);
- ``prefex analyze`` of that one session (``--workers 1``, and the default workers) against
  reading and decoding its messages (every message with the mcap reader, each decoded with
  orjson, in a process of its own: ``--read FILE...``) (<= 3x);
- ``prefex analyze`` of 8 and of 32 subjects (session + validation each, default workers)
  against 8 and 32 times the read of one subject's two files (<= 3x).

Each row also records the CPU seconds of its process tree (user + system, from the children's
resource usage): on a machine shared with other work the wall times swell with the load, the
CPU seconds much less, so the CPU ratios say what the code costs while the wall ratios say
what a user waits for. Two more baselines, without targets: the same imports with one BLAS
thread (prefex sets ``OPENBLAS_NUM_THREADS=1`` before numpy loads; the plain baseline pays
OpenBLAS starting and stopping a thread per core), and ``import typer, numpy`` with one BLAS
thread, the least a command that reads a session's telemetry can cost (``analyze``).
``prefex inspect`` reads the records alone and imports no numpy, so this floor does not bound
it: what it adds to ``prefex --help`` is the session records' and the log readers' imports and
its reading.

Files are the synthetic subjects of bench/analysis.py (the paper's protocol: 12 comparisons,
600 s of 500 Hz telemetry and 100 Hz motion capture, and a validation file), cached in the temp
folder. Bytecode is compiled first and the processes run without PYTHONDONTWRITEBYTECODE, as an
installed prefex does. The start-up rows (about 0.1 s a run, where a few milliseconds of noise
move a ratio by 10 %) run STARTUP_RUNS times in each repeat. ``--quick`` takes 3 repeats and
leaves out the 32-subject row (about a minute with the files cached; the first run writes 8
subjects, about 30 s; the full run writes 32, about 2 minutes more, and takes 5 repeats).
Prints a table and ends with one line of JSON.
"""

from __future__ import annotations

import argparse
import compileall
import json
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from bench.analysis import CACHE, generate, subject_files

ROOT = Path(__file__).resolve().parents[1]
BLAS_BASE = "imports, one BLAS thread (as prefex)"
FLOOR = "floor: typer, numpy, one BLAS thread"
SERIAL = "analyze: one session, --workers 1"
#: Runs per repeat of the rows that take about 0.1 s (imports, --help, protocol check, inspect):
#: their ratios move by 10 % with a few milliseconds of noise, and more runs cost little.
STARTUP_RUNS = 4


@dataclass
class Row:
    name: str
    command: list[str]
    seconds: list[float] = field(default_factory=list)
    cleanup: Path | None = None  # an output folder removed before each run
    environment: dict[str, str] = field(default_factory=dict)  # set for this row only
    cpu_seconds: list[float] = field(default_factory=list)  # user + system, process tree
    runs: int = 1  # runs per repeat (the start-up rows: STARTUP_RUNS)

    @property
    def median(self) -> float:
        return statistics.median(self.seconds)

    @property
    def best(self) -> float:
        return min(self.seconds)

    @property
    def cpu(self) -> float:
        return statistics.median(self.cpu_seconds)


def read_files(paths: Sequence[str]) -> int:
    """The raw read: every message of every file with the mcap reader, decoded with orjson."""
    import orjson
    from mcap.reader import make_reader

    count = 0
    for path in paths:
        with open(path, "rb") as handle:
            for _schema, _channel, message in make_reader(handle).iter_messages():
                orjson.loads(message.data)
                count += 1
    return count


def _prefex() -> list[str]:
    script = Path(sys.executable).with_name("prefex")
    return [str(script)] if script.exists() else [sys.executable, "-m", "prefex_cli"]


def _environment() -> dict[str, str]:
    env = dict(os.environ)
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    return env


def _folder(out: Path, name: str, subjects: int) -> Path:
    """A folder of links to the first ``subjects`` subjects' files."""
    folder = out / name
    folder.mkdir()
    for index in range(1, subjects + 1):
        for path in subject_files(index):
            (folder / path.name).symlink_to(path)
    return folder


def rows(out: Path, quick: bool) -> list[Row]:
    py, prefex = sys.executable, _prefex()
    session = str(CACHE / "s1.mcap")
    one_subject = [str(p) for p in subject_files(1)]
    read = [py, "-m", "bench.cli", "--read"]
    one_thread = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
    short = STARTUP_RUNS
    table = [
        Row("imports: typer, rich, numpy", [py, "-c", "import typer, rich, numpy"], runs=short),
        Row(BLAS_BASE, [py, "-c", "import typer, rich, numpy"], environment=one_thread, runs=short),
        Row(FLOOR, [py, "-c", "import typer, numpy"], environment=one_thread, runs=short),
        Row("prefex --help", [*prefex, "--help"], runs=short),
        Row(
            "prefex protocol check",
            [*prefex, "protocol", "check", "protocols/demo.yaml"],
            runs=short,
        ),
        Row("prefex inspect (full session)", [*prefex, "inspect", session], runs=short),
        Row("read: one session", [*read, session]),
        Row("read: one subject (2 files)", [*read, *one_subject]),
    ]
    for name, args in (
        (SERIAL, [session, "--workers", "1"]),
        ("analyze: one session", [session]),
        ("analyze: 8 subjects", [str(_folder(out, "eight", 8))]),
        *(() if quick else (("analyze: 32 subjects", [str(_folder(out, "all", 32))]),)),
    ):
        target = out / f"report-{len(table)}"
        table.append(Row(name, [*prefex, "analyze", *args, "--out", str(target)], [], target))
    return table


def measure(table: list[Row], repeats: int) -> None:
    env = _environment()
    for row in table:  # warm-up: caches, bytecode, the file system
        _run(row, env)
    for _ in range(repeats):
        for row in table:
            for _ in range(row.runs):
                seconds, cpu_seconds = _run(row, env)
                row.seconds.append(seconds)
                row.cpu_seconds.append(cpu_seconds)


def _run(row: Row, env: dict[str, str]) -> tuple[float, float]:
    """(wall seconds, CPU seconds of the process and its children) of one run."""
    if row.cleanup is not None:
        shutil.rmtree(row.cleanup, ignore_errors=True)
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    done = subprocess.run(
        row.command, cwd=ROOT, env=env | row.environment, capture_output=True, text=True
    )
    seconds = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode != 0:
        raise SystemExit(f"{row.name} failed ({done.returncode}): {done.stderr.strip()[-500:]}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return seconds, cpu


@dataclass(frozen=True)
class Ratio:
    what: str
    median: float  # of the wall medians
    best: float  # of the wall mins
    cpu: float  # of the CPU medians
    target: str


def ratios(by: dict[str, Row], quick: bool) -> list[Ratio]:
    """The targets' ratios (and two without a target), each of wall and of CPU seconds."""

    def ratio(what: str, a: str, b: str, target: str, times: float = 1.0) -> Ratio:
        x, y = by[a], by[b]
        return Ratio(
            what,
            x.median / (times * y.median),
            x.best / (times * y.best),
            x.cpu / (times * y.cpu),
            target,
        )

    base, help_ = "imports: typer, rich, numpy", "prefex --help"
    check, inspect = "prefex protocol check", "prefex inspect (full session)"
    subject, session = "read: one subject (2 files)", "read: one session"
    result = [
        ratio("--help / imports", help_, base, "<= 1.5"),
        ratio("protocol check / imports", check, base, "<= 1.5"),
        ratio("protocol check / imports, one BLAS thread", check, BLAS_BASE, ""),
        ratio("inspect / --help", inspect, help_, "<= 1.5"),
        ratio("floor (typer, numpy) / --help", FLOOR, help_, ""),
        ratio("analyze one session (1 worker) / its read", SERIAL, session, "<= 3"),
        ratio("analyze one session / its read", "analyze: one session", session, "<= 3"),
        ratio(
            "analyze 8 subjects / 8 x a subject's read", "analyze: 8 subjects", subject, "<= 3", 8
        ),
    ]
    if not quick:
        result.append(
            ratio(
                "analyze 32 subjects / 32 x a subject's read",
                "analyze: 32 subjects",
                subject,
                "<= 3",
                32,
            )
        )
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="3 repeats, no 32-subject row")
    parser.add_argument("--repeats", type=int, default=None, help="repeats per row")
    parser.add_argument("--read", nargs="+", metavar="FILE", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.read:
        print(read_files(args.read))
        return
    repeats = args.repeats or (3 if args.quick else 5)
    generate(False, 8 if args.quick else 32)
    compileall.compile_dir(ROOT / "prefex_cli", quiet=1)
    with tempfile.TemporaryDirectory() as folder:
        table = rows(Path(folder), args.quick)
        measure(table, repeats)
    by = {row.name: row for row in table}
    load = os.getloadavg()[0]
    print(
        f"{os.cpu_count()} CPUs, load average {load:.1f}; {repeats} repeats (the start-up rows "
        f"{STARTUP_RUNS} runs each), seconds"
    )
    print(f"{'process':<42} {'median':>8} {'min':>8} {'CPU':>8}")
    for row in table:
        print(f"{row.name:<42} {row.median:>8.3f} {row.best:>8.3f} {row.cpu:>8.3f}")
    print(f"\n{'ratio':<46} {'medians':>8} {'mins':>8} {'CPU':>8}  target")
    found = ratios(by, args.quick)
    for r in found:
        print(f"{r.what:<46} {r.median:>8.2f} {r.best:>8.2f} {r.cpu:>8.2f}  {r.target}")
    figures = {row.name: round(row.median, 3) for row in table}
    figures |= {f"cpu {row.name}": round(row.cpu, 3) for row in table}
    figures |= {f"ratio {r.what}": round(r.median, 2) for r in found}
    figures |= {f"cpu ratio {r.what}": round(r.cpu, 2) for r in found}
    print(json.dumps(figures | {"repeats": repeats, "load_average": round(load, 2)}))


if __name__ == "__main__":
    main()
