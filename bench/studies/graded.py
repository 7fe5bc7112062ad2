"""Graded answers against binary ones, on the same people (docs/learner.md, graded.py).

Linear people of true beta 5 (participant p of seed s is the same person, batch and answer
draws in both runs); the learner with beta known (5) or inferred, ``learning.answers: graded``
(five grades, the ordinal model of prefex_cli/learning/graded.py, which the simulated people
answer by) against binary answers. Prints top-1 and mean regret after 12 comparisons and,
for binary answers, after each comparison up to --binary-comparisons, so the comparisons binary
answers need to match 12 graded ones can be read off. Mean over seeds (standard error across
seeds). Writes bench/results/graded-<date>.json.

The binary run has the no-preference component on at bench.studies.no_preference's REFERENCE_PRIOR:
it changes P(best) alone, never the queries or the pick (nopreference.py), so top-1 and
regret are those of the learner without it, and with beta inferred and 16 comparisons the
binary run is bench.studies.no_preference's ``linear5`` condition, whose cached runs
(``--cache``, the same directory) serve both.

    python -m bench.studies.graded [--seeds 101,102] [--participants 40] [--binary-comparisons 16]
                                   [--beta known|inferred] [--jobs 1] [--cache DIR]
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import json
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

from bench.studies.common import REPORT_SEEDS, mean_se, run_traces
from bench.studies.no_preference import REFERENCE_PRIOR, kept
from prefex_cli.learning.stopping import NO_STOP
from prefex_cli.protocol import load_protocol
from prefex_cli.simulate import SimulationConfig

RESULTS = Path(__file__).parents[1] / "results"
PROTOCOL = Path(__file__).parents[2] / "prefex_cli" / "protocols" / "ramella2024.yaml"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", default=",".join(map(str, REPORT_SEEDS[:2])))
    parser.add_argument("--participants", type=int, default=40)
    parser.add_argument("--binary-comparisons", type=int, default=16)
    parser.add_argument("--beta", choices=("known", "inferred"), default="known")
    parser.add_argument("--jobs", type=int, default=1)
    parser.add_argument("--cache", type=Path, default=None)
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args()
    seeds = [int(s) for s in args.seeds.split(",")]
    started = time.perf_counter()
    spec = load_protocol(PROTOCOL)
    base = SimulationConfig(
        protocol=spec,
        participants=args.participants,
        model_beta=5.0 if args.beta == "known" else None,
        model="linear",
        stop=NO_STOP,
        jobs=args.jobs,
    )
    graded_spec = replace(spec, learning=replace(spec.learning, answers="graded"))
    binary_spec = replace(spec, learning=replace(spec.learning, no_preference=REFERENCE_PRIOR))
    runs = {
        "graded": (replace(base, protocol=graded_spec, comparisons=12), 12),
        "binary": (
            replace(base, protocol=binary_spec, comparisons=args.binary_comparisons),
            args.binary_comparisons,
        ),
    }
    figures: dict[str, Any] = {}
    for name, (config, count) in runs.items():
        per_seed = [run_traces(replace(config, seed=seed), args.cache) for seed in seeds]
        print(f"[{time.strftime('%H:%M:%S')}] {name} done", flush=True)
        figures[name] = {
            str(k): {
                "top1": mean_se(
                    [float(sum(t.top1[k - 1] for t in tr)) / len(tr) for tr in per_seed]
                ),
                "regret": mean_se(
                    [float(sum(t.regret[k - 1] for t in tr)) / len(tr) for tr in per_seed]
                ),
            }
            for k in range(1, count + 1)
        }
    print(f"\n{args.participants} linear people of beta 5 x seeds {seeds}, beta {args.beta}\n")
    print("| answers | comparisons | top-1 | mean regret |\n|---|---|---|---|")
    rows = [("graded", 12)] + [("binary", k) for k in range(12, args.binary_comparisons + 1)]
    for name, k in rows:
        top1, regret = figures[name][str(k)]["top1"], figures[name][str(k)]["regret"]
        print(
            f"| {name} | {k} | {top1[0]:.3f} ({top1[1]:.3f}) | {regret[0]:.3f} ({regret[1]:.3f}) |"
        )
    graded_top1 = figures["graded"]["12"]["top1"][0]
    matched = next(
        (k for k in range(1, args.binary_comparisons + 1)
         if figures["binary"][str(k)]["top1"][0] >= graded_top1),
        None,
    )  # fmt: skip
    print(
        "\nbinary answers reach 12 graded answers' top-1 after "
        + (f"{matched} comparisons" if matched else f"more than {args.binary_comparisons}")
    )
    document = {
        "command": "python -m bench.studies.graded " + " ".join(sys.argv[1:]),
        "seeds": seeds,
        "participants_per_seed": args.participants,
        "date": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "seconds": round(time.perf_counter() - started, 1),
        "note": "figures are [mean over seeds, standard error across seeds] per comparison",
        "binary_comparisons_to_match_graded_12": matched,
        "figures": figures,
    }
    stamp = time.strftime("%Y%m%d-%H%M%S", time.gmtime())
    out = args.out or RESULTS / f"graded-{stamp}.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(kept(out) | document, indent=1) + "\n")
    print(f"written {out}")


if __name__ == "__main__":
    main()
