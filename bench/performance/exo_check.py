"""``prefex exo check`` against the reference device and every planted fault: verdicts, times.

    python -m bench.performance.exo_check          # the reference in full (the 60 s target)
                                                   # and --quick, then each fault of
                                                   # tests/support/faulty_device.py
    python -m bench.performance.exo_check --quick  # --quick only

Each device is a real process on loopback (``prefex exo serve``, or the reference device with
one fault switched on); each check is the ``prefex exo check`` command itself, timed from its
start to its exit, one at a time. Prints a line per run (verdict, exit code, seconds, the
failure lines) and ends with one JSON line: ``reference_passed``, ``all_caught`` (every fault
failed the item it must fail), and per run its failed items and time.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from tests.support.faulty_device import CAUGHT_BY, FAULTS, REPO, FaultyDevice


def check(address: str, key_file: Path, quick: bool, out: Path) -> dict[str, Any]:
    argv = [sys.executable, "-m", "prefex_cli", "exo", "check", address]
    argv += ["--key-file", str(key_file), "--json", str(out)] + (["--quick"] if quick else [])
    env = {**os.environ, "PYTHONPATH": f"{REPO}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}
    started = time.monotonic()
    done = subprocess.run(argv, cwd=REPO, env=env, capture_output=True, text=True, timeout=120)
    took = time.monotonic() - started
    report = json.loads(out.read_text()) if out.exists() else {}
    failed = [i["key"] for i in report.get("items", []) if i["verdict"] != "pass"]
    return {
        "exit": done.returncode,
        "s": round(took, 2),
        "check_s": report.get("duration_s"),
        "failed": failed,
        "failures": report.get("failures", []),
        "error": done.stderr.strip().splitlines()[-1:] if done.returncode and not report else [],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true", help="--quick runs only")
    args = parser.parse_args()
    from prefex_cli.exo.link.auth import write_key_file

    results: dict[str, Any] = {}
    with tempfile.TemporaryDirectory() as tmp:
        key_file = write_key_file(Path(tmp) / "bench.key")
        runs: list[tuple[str, str | None, bool]] = []
        if not args.quick:
            runs.append(("reference (full)", None, False))
        runs.append(("reference (--quick)", None, True))
        runs += [(fault, fault, True) for fault in FAULTS]
        for k, (name, fault, quick) in enumerate(runs):
            with FaultyDevice(fault, key_file) as device:
                result = check(device.address, key_file, quick, Path(tmp) / f"{k}.json")
            if fault is None:
                verdict = "passed" if result["exit"] == 0 and not result["failed"] else "FAILED"
            else:
                result["caught"] = CAUGHT_BY[fault] in result["failed"] and result["exit"] == 1
                verdict = "caught" if result["caught"] else "NOT CAUGHT"
            print(f"{name:24} {verdict:10} exit {result['exit']}  {result['s']:5.1f} s", flush=True)
            for line in result["failures"] + result["error"]:
                print(f"    {line}", flush=True)
            results[name] = result
    references = [r for n, r in results.items() if n.startswith("reference")]
    summary = {
        "bench": "exo_check",
        "reference_passed": all(r["exit"] == 0 and not r["failed"] for r in references),
        "all_caught": all(results[f].get("caught") for f in FAULTS),
        "faults": len(FAULTS),
        "runs": {
            n: {"exit": r["exit"], "s": r["s"], "check_s": r["check_s"], "failed": r["failed"]}
            for n, r in results.items()
        },
    }
    print(json.dumps(summary))


if __name__ == "__main__":
    main()
