"""How long everyday commands take from start to exit, against the budgets a person notices.

Each row is a real ``prefex`` process (the installed console script when there is one beside
this Python, else ``python -m prefex_cli``), run RUNS times round-robin; the fastest run is
the figure (the least a busy machine added), printed beside the median and the budget:

- ``prefex --help``: under 0.5 s;
- ``prefex protocol check protocols/demo.yaml``: under 0.5 s;
- ``prefex inspect`` of a full session file (the paper's protocol: 12 comparisons, 600 s of
  500 Hz telemetry and 100 Hz motion capture; bench/performance/analysis.py's subject 1, cached in
  the temp folder, written on the first run): under 1 s.

Bytecode is compiled first, as an installed prefex has it. Exit code 1 when a row is over its
budget. ``--quick``: 5 runs instead of 10. ``--against DIR`` times another checkout's prefex
(its prefex_cli/ first on PYTHONPATH) in the same round-robin, for a before/after figure on a
shared machine. Ends with one line of JSON.
"""

from __future__ import annotations

import argparse
import compileall
import json
import os
import statistics
import subprocess
import sys
import time
from dataclasses import dataclass, replace
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
RUNS = 10


@dataclass(frozen=True)
class Row:
    name: str
    args: tuple[str, ...]
    budget_s: float


def prefex_command() -> list[str]:
    script = Path(sys.executable).with_name("prefex")
    return [str(script)] if script.exists() else [sys.executable, "-m", "prefex_cli"]


def rows() -> list[Row]:
    from bench.performance.analysis import generate, subject_files

    generate(fresh=False, subjects=1)
    session = subject_files(1)[0]
    return [
        Row("prefex --help", ("--help",), 0.5),
        Row(
            "prefex protocol check protocols/demo.yaml",
            ("protocol", "check", "protocols/demo.yaml"),
            0.5,
        ),
        Row("prefex inspect <full session>", ("inspect", str(session)), 1.0),
    ]


def wall_s(command: list[str], env: dict[str, str] | None = None) -> float:
    started = time.perf_counter()
    done = subprocess.run(command, cwd=ROOT, capture_output=True, text=True, env=env, check=False)
    took = time.perf_counter() - started
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(command)} failed ({done.returncode}): {done.stderr[-500:]}")
    return took


def variants(against: list[Path]) -> dict[str, dict[str, str] | None]:
    """This checkout (the environment as it is), then each other checkout's prefex first on
    PYTHONPATH (a before/after comparison in the same minutes of a shared machine)."""
    found: dict[str, dict[str, str] | None] = {"": None}
    for other in against:
        path = os.pathsep.join([str(other.resolve()), os.environ.get("PYTHONPATH", "")])
        found[f" [{other}]"] = {**os.environ, "PYTHONPATH": path}
    return found


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="5 runs a row instead of 10")
    parser.add_argument("--runs", type=int, default=None, help="runs a row (default 10)")
    parser.add_argument(
        "--against",
        type=Path,
        action="append",
        default=[],
        help="also time another checkout's prefex (a folder holding prefex_cli/), interleaved",
    )
    options = parser.parse_args(argv)
    runs = options.runs or (5 if options.quick else RUNS)
    compileall.compile_dir(ROOT / "prefex_cli", quiet=1)
    for other in options.against:
        compileall.compile_dir(other / "prefex_cli", quiet=1)
    base = prefex_command()
    envs = variants(options.against)
    table = [
        (replace(row, name=row.name + suffix), env)
        for row in rows()
        for suffix, env in envs.items()
    ]
    times: dict[str, list[float]] = {row.name: [] for row, _ in table}
    for row, env in table:  # one unmeasured run each: files into the page cache
        wall_s([*base, *row.args], env)
    for _ in range(runs):
        for row, env in table:
            times[row.name].append(wall_s([*base, *row.args], env))
    width = max(len(row.name) for row, _ in table)
    print(f"{'command':<{width}}  fastest  median  budget")
    over = []
    for row, _ in table:
        fastest, median = min(times[row.name]), statistics.median(times[row.name])
        verdict = "ok" if fastest < row.budget_s else "OVER"
        if verdict == "OVER":
            over.append(row.name)
        print(
            f"{row.name:<{width}}  {fastest:6.3f}s {median:6.3f}s  < {row.budget_s:g} s  {verdict}"
        )
    print(f"({runs} runs a row, fastest and median wall time; {' '.join(base)})")
    result = {
        "runs": runs,
        "command": base,
        "rows": {
            row.name: {
                "fastest_s": round(min(times[row.name]), 4),
                "median_s": round(statistics.median(times[row.name]), 4),
                "budget_s": row.budget_s,
            }
            for row, _ in table
        },
        "over_budget": over,
        "typer": _version("typer"),
    }
    print(json.dumps(result))
    return 1 if over else 0


def _version(package: str) -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version(package)
    except PackageNotFoundError:
        return "?"


if __name__ == "__main__":
    sys.exit(main())
