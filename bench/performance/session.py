"""Benchmark: a full simulated session (--fast, 12 comparisons, the power participant) plus its
validation, in process and as the two CLI commands a user types; and the session file's size.

    python -m bench.performance.session [--quick]

Targets (issue 5): session + validation <= 8 s wall; a full session file <= 15 MB.
The last line printed is one JSON object with the figures.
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

REPO = Path(__file__).resolve().parents[2]
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # as the prefex command sets it
os.environ.setdefault("OMP_NUM_THREADS", "1")

# ruff: noqa: E402 (the thread settings above must come before numpy is imported)
from prefex_cli.log.chain import read_chain
from prefex_cli.protocol import load_protocol
from prefex_cli.session.jobs import run_session, run_validation
from prefex_cli.session.session_settings import (
    ExoSettings,
    ParticipantKind,
    ParticipantSettings,
    SessionSettings,
)


def in_process(directory: Path, seed: int) -> dict[str, float]:
    protocol = load_protocol(REPO / "protocols" / "ramella2024.yaml")
    common = {
        "protocol": protocol,
        "subject": "B1",
        "exo": ExoSettings("sim", None, seed),
        "participant": ParticipantSettings(ParticipantKind.POWER, seed, 5.0),
        "seed": seed,
        "fast": True,
    }
    session = directory / f"b{seed}.mcap"
    started = time.perf_counter()
    run_session(SessionSettings(out=session, **common))  # type: ignore[arg-type]
    middle = time.perf_counter()
    run_validation(
        SessionSettings(out=directory / f"b{seed}-val.mcap", **common),  # type: ignore[arg-type]
        read_chain(session),
    )
    ended = time.perf_counter()
    return {
        "session_s": middle - started,
        "validation_s": ended - middle,
        "file_mb": session.stat().st_size / 1e6,
    }


def command_line(directory: Path) -> float:
    session, validation = directory / "cli.mcap", directory / "cli-val.mcap"
    prefex = [sys.executable, "-m", "prefex_cli"]
    started = time.perf_counter()
    subprocess.run(
        [
            *prefex,
            "session",
            "--protocol",
            str(REPO / "protocols/ramella2024.yaml"),
            "--subject",
            "S1",
            "--exo",
            "sim",
            "--participant",
            "sim:power",
            "--fast",
            "--out",
            str(session),
        ],
        check=True,
        capture_output=True,
    )
    subprocess.run(
        [
            *prefex,
            "validate",
            str(session),
            "--exo",
            "sim",
            "--participant",
            "sim:power",
            "--fast",
            "--out",
            str(validation),
        ],
        check=True,
        capture_output=True,
    )
    return time.perf_counter() - started


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="one repetition instead of three")
    args = parser.parse_args()
    repeats = 1 if args.quick else 3
    with tempfile.TemporaryDirectory() as folder:
        directory = Path(folder)
        runs = [in_process(directory, seed) for seed in range(1, repeats + 1)]
        cli_s = command_line(directory)
    best = min(runs, key=lambda r: r["session_s"] + r["validation_s"])
    total = best["session_s"] + best["validation_s"]
    print(f"{'measure':44} {'value':>10} {'target':>10}")
    print(f"{'session (12 comparisons, power participant)':44} {best['session_s']:9.2f}s")
    print(f"{'validation (3 comparisons)':44} {best['validation_s']:9.2f}s")
    print(
        f"{'session + validation, in process (best of ' + str(repeats) + ')':44} "
        f"{total:9.2f}s {'<= 8 s':>10}"
    )
    print(f"{'prefex session + prefex validate (CLI)':44} {cli_s:9.2f}s {'<= 8 s':>10}")
    print(f"{'session file size':44} {best['file_mb']:8.2f}MB {'<= 15 MB':>10}")
    print(
        json.dumps(
            {
                "session_plus_validation_s": round(total, 3),
                "session_s": round(best["session_s"], 3),
                "validation_s": round(best["validation_s"], 3),
                "cli_session_plus_validation_s": round(cli_s, 3),
                "session_file_mb": round(best["file_mb"], 3),
            }
        )
    )


if __name__ == "__main__":
    main()
