"""Driving the real ``prefex`` commands as a lab user would, for the acceptance suite.

Every step is a real subprocess of ``python -m prefex_cli``; an interruption is a real signal:
SIGKILL (a crash), SIGTERM or SIGHUP, delivered at an exact moment through PREFEX_FAILPOINT
(prefex_cli/failpoints.py) or by the test from outside.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from prefex_cli.log.chain import SessionChain, read_chain
from prefex_cli.log.reader import read_session

PREFEX = [sys.executable, "-m", "prefex_cli"]
REPO = Path(__file__).resolve().parents[2]

#: The paper's comparison (20 s trials: about 18 gait cycles, enough for a power ratio that a
#: re-walked trial reproduces within a few per cent), four of them on a batch of ten, and a 30 s
#: familiarization: on the virtual clock a day takes about a second.
FAST_PROTOCOL = """
name: acceptance
batch: {size: 10}
comparisons: 4
familiarization: {duration_s: 30.0}
learning: {prior_samples: 4000}
"""
#: Seeds every case shares, so that every interrupted day can be compared with one reference.
SEEDS = ["--participant", "sim:linear", "--sim-seed", "4", "--seed", "9"]


@dataclass(frozen=True)
class Run:
    args: tuple[str, ...]
    returncode: int
    stdout: str
    stderr: str

    @property
    def killed(self) -> bool:
        return self.returncode == -9


def prefex(*args: str | Path, failpoint: str | None = None, timeout_s: float = 120.0) -> Run:
    """Run ``prefex ARGS`` to its end (or its interruption)."""
    env = {**os.environ}
    env.pop("PREFEX_FAILPOINT", None)
    if failpoint is not None:
        env["PREFEX_FAILPOINT"] = failpoint
    words = tuple(str(a) for a in args)
    done = subprocess.run(
        [*PREFEX, *words], capture_output=True, text=True, env=env, timeout=timeout_s, cwd=REPO
    )
    return Run(words, done.returncode, done.stdout, done.stderr)


def resume_until_done(first: Path, folder: Path, failpoints: list[str | None]) -> list[Path]:
    """Resume ``first``'s session (each time given only --resume and --out), once per entry of
    ``failpoints`` (None: to the end), naming the segments FIRST-2, -3, ...; returns every
    segment file."""
    segments = [first]
    for number, point in enumerate(failpoints, start=2):
        out = folder / f"{first.stem}-{number}.mcap"
        run = prefex("session", "--resume", segments[-1], "--out", out, failpoint=point)
        if point is None:
            assert run.returncode == 0 or "nothing to resume" in run.stderr, run.stderr
        if out.exists():
            segments.append(out)
        if point is None:
            break
    return segments


def inspected_counts(paths: list[Path]) -> list[int]:
    """The 'answered in this file' count ``prefex inspect`` prints for each file."""
    run = prefex("inspect", *paths)
    assert run.returncode == 0, run.stderr
    counts = re.findall(r"Comparisons: (\d+) of \d+ answered in this file", run.stdout)
    assert len(counts) == len(paths), run.stdout
    return [int(count) for count in counts]


def records_in(path: Path) -> int:
    return len(read_session(path, telemetry=False).learning)


def chain_of(path: Path) -> SessionChain:
    return read_chain(path)


def summary(folder: Path) -> dict[str, Any]:
    document: dict[str, Any] = json.loads((folder / "summary.json").read_text())
    return document


def first_and_last_ns(path: Path) -> tuple[int, int] | None:
    """The first and last log time (ns) of a segment's events, telemetry and motion capture;
    None for a file without any."""
    data = read_session(path)
    firsts = [e.time_ns for e in data.events[:1]]
    lasts = [e.time_ns for e in data.events[-1:]]
    for times in (data.telemetry_log_time_ns, data.mocap_log_time_ns):
        if len(times):
            firsts.append(int(times[0]))
            lasts.append(int(times[-1]))
    return (min(firsts), max(lasts)) if firsts else None
