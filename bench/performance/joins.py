"""Join benchmark: a session killed 15 times mid-trial and resumed each time; does time step back?

``python -m bench.performance.joins`` runs the acceptance protocol (4 comparisons of 20 s trials,
virtual clock) with a real SIGKILL at 15 moments inside trials and gaps (PREFEX_FAILPOINT), resuming
after each, then reads every segment with its telemetry and counts the joins where the next
segment's first log time is not after the previous one's last sample (telemetry and motion
capture included). Also checks that the chain ends with the uninterrupted session's answers.
``--quick``: 5 kills. Prints one line per join and ends with one line of JSON.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from itertools import pairwise
from pathlib import Path

from prefex_cli.log.chain import read_chain
from tests.support.study_day import FAST_PROTOCOL, SEEDS, first_and_last_ns, prefex

#: 15 moments: the middle of trials A and B and of the gap, in comparisons 1 to 4 (a resumed
#: segment repeats the comparison it was killed in, so each point is reached).
KILLS = [f"mid:{phase}:{k}" for k in (1, 2, 3, 4) for phase in ("trial_a", "gap", "trial_b")]
KILLS = [*KILLS, "mid:trial_a:4", "mid:trial_b:4", "mid:gap:4"][:15]
QUICK_KILLS = ["mid:trial_b:1", "mid:trial_a:2", "mid:gap:2", "mid:trial_b:3", "mid:trial_a:4"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="5 kills")
    kills = QUICK_KILLS if parser.parse_args().quick else KILLS
    started = time.monotonic()
    with tempfile.TemporaryDirectory(prefix="prefex-joins-") as name:
        folder = Path(name)
        protocol = folder / "p.yaml"
        protocol.write_text(FAST_PROTOCOL)
        reference = folder / "ref.mcap"
        args: list[str | Path] = ["session", "-p", protocol, "--subject", "J1", *SEEDS, "--fast"]
        assert prefex(*args, "-o", reference).returncode == 0
        segments = [folder / "j.mcap"]
        first = prefex(*args, "-o", segments[0], failpoint=kills[0])
        killed = int(first.killed)
        for number, point in enumerate([*kills[1:], None], start=2):
            out = folder / f"j-{number}.mcap"
            run = prefex("session", "--resume", segments[-1], "--out", out, failpoint=point)
            killed += int(run.killed)
            if out.exists():
                segments.append(out)
            if point is None:
                assert run.returncode == 0, run.stderr
        bounds = [(s, b) for s in segments if (b := first_and_last_ns(s)) is not None]
        back = 0
        for (_, (_, end)), (segment, (start, _)) in pairwise(bounds):
            gap_ms = (start - end) / 1e6
            back += start <= end
            print(f"{segment.name:<10} starts {gap_ms:+9.3f} ms after the previous last sample")
        same = [a for a in read_chain(segments[-1]).answers()] == list(
            read_chain(reference).answers()
        )
    result = {
        "kills": killed,
        "segments": len(segments),
        "joins": len(bounds) - 1,
        "joins_stepping_back": back,
        "same_answers": same,
        "seconds": round(time.monotonic() - started, 1),
    }
    print(
        f"{killed} kills, {len(segments)} segments, {result['joins']} joins with data on both "
        f"sides: {back} step back in time; same answers as uninterrupted: {same}"
    )
    print(json.dumps(result))


if __name__ == "__main__":
    main()
