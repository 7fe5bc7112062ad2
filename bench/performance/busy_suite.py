"""The test suite on a busy machine: the whole suite, several times in a row, with CPU-bound
processes running beside it (as a developer's or a CI machine often is).

    python -m bench.performance.busy_suite [--runs 3] [--burners 2] [--quick]

Each run's outcome and wall time is printed, with the short summary's FAILED and ERROR lines
(which tests, and their first error line); the last line is one JSON object with them.
``--quick`` runs the suite without the slow tests once. Exit code 1 if any run failed.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


def _burn() -> None:
    while True:
        pass


def run_suite(quick: bool) -> tuple[int, float, str, list[str]]:
    """The suite's exit code, wall seconds, summary line and short-summary FAILED/ERROR lines."""
    command = [sys.executable, "-m", "pytest", "-p", "no:cacheprovider", "-rfE"]
    if quick:
        command += ["-m", "not slow"]
    started = time.monotonic()
    done = subprocess.run(command, cwd=REPO, capture_output=True, text=True)
    lines = [line for line in done.stdout.splitlines() if line.strip()]
    failures = [line for line in lines if line.startswith(("FAILED ", "ERROR "))]
    return done.returncode, time.monotonic() - started, lines[-1] if lines else "", failures


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--burners", type=int, default=2, help="CPU-bound processes beside it")
    parser.add_argument("--quick", action="store_true", help="one run, slow tests left out")
    args = parser.parse_args()
    runs = 1 if args.quick else args.runs
    burners = [multiprocessing.Process(target=_burn, daemon=True) for _ in range(args.burners)]
    for burner in burners:
        burner.start()
    results = []
    try:
        for number in range(1, runs + 1):
            code, seconds, summary, failures = run_suite(args.quick)
            results.append(
                {
                    "run": number,
                    "passed": code == 0,
                    "seconds": round(seconds, 1),
                    "failures": failures,
                }
            )
            print(
                f"run {number}: {'passed' if code == 0 else 'FAILED'} in {seconds:.0f} s  "
                f"({summary})",
                flush=True,
            )
            for line in failures:
                print(f"  {line}", flush=True)
    finally:
        for burner in burners:
            burner.terminate()
    passed = all(r["passed"] for r in results)
    print(json.dumps({"burners": args.burners, "runs": results, "all_passed": passed}))
    return 0 if passed else 1


if __name__ == "__main__":
    sys.exit(main())
