"""How long ``prefex demo`` takes, as a newcomer runs it: simulated subjects, sessions, their
validations and the report, from the command's start to its exit.

Each run is a real ``prefex demo --out DIR`` process (the installed console script when there
is one beside this Python, else ``python -m prefex_cli``) into a fresh temporary folder, with
the command's defaults (6 subjects, 2 in parallel); a run counts only if it exits 0 and wrote
``DIR/report/report.html``. Prints each run's wall time and ends with one line of JSON: the
fastest run (the least a busy machine added), the median, and the budget a newcomer would
notice (a minute). Exit code 1 when the fastest run is over the budget. ``--quick``: one run
instead of three.

    python -m bench.performance.demo [--quick] [--runs N]
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from bench.performance.startup import ROOT, prefex_command

BUDGET_S = 60.0
SUBJECTS = 6  # the command's default, stated so the figure says what it timed


def one_run() -> float:
    """Wall seconds of one ``prefex demo`` into a fresh folder; exits on a failed run."""
    with tempfile.TemporaryDirectory(prefix="prefex-demo-bench-") as tmp:
        out = Path(tmp) / "demo"
        command = [*prefex_command(), "demo", "--out", str(out), "--subjects", str(SUBJECTS)]
        started = time.perf_counter()
        done = subprocess.run(command, cwd=ROOT, capture_output=True, text=True, check=False)
        took = time.perf_counter() - started
        if done.returncode != 0:
            raise SystemExit(
                f"{' '.join(command)} failed ({done.returncode}): {done.stderr[-500:]}"
            )
        if not (out / "report" / "report.html").is_file():
            raise SystemExit(f"{' '.join(command)} wrote no report/report.html")
        files = len(list((out / "sessions").rglob("*.mcap")))
    print(f"prefex demo: {took:.2f} s ({files} session and validation files)")
    return took


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="one run instead of three")
    parser.add_argument("--runs", type=int, default=None, help="runs (default 3, --quick 1)")
    args = parser.parse_args()
    runs = args.runs or (1 if args.quick else 3)
    times = [one_run() for _ in range(runs)]
    fastest = min(times)
    figures = {
        "runs": runs,
        "subjects": SUBJECTS,
        "fastest_s": round(fastest, 2),
        "median_s": round(statistics.median(times), 2),
        "budget_s": BUDGET_S,
        "over_budget": fastest > BUDGET_S,
    }
    print(json.dumps(figures))
    return 1 if fastest > BUDGET_S else 0


if __name__ == "__main__":
    sys.exit(main())
