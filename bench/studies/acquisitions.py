"""Acquisition study: each acquisition on the same participants, over several seeds.

One seed's participants carry the luck of that seed (its batches, people and answer noise), so
comparing acquisitions (or stating a learner's figures) on one seed mixes the method with that
luck. This runs every acquisition (or schedule, see
prefex_cli/learning/schedule.py) named on every seed (the same batches, hidden weights and
answer noise for all, see prefex_cli/simulate/), at true beta 5 with the model's beta fixed
at 5 and inferred, and prints per acquisition the mean over the seeds of each seed's figure
after the last comparison, with its standard error across seeds. Ends with one line of JSON.
Choose acquisitions on seeds other than bench/studies/learning.py's benchmark seed (0): the defaults
here are seeds 21-25.

    python -m bench.studies.acquisitions [--acquisitions "a; b:4, c; ..."] [--seeds 21,22,...]
                                         [--participants N] [--jobs J] [--fixed-only] [--quick]
                                         [--model linear|ideal|average] [--preference linear|ideal]

The learner's model is linear unless ``--model`` says otherwise (the expected-alignment
acquisitions need its weights); ``--preference ideal`` asks ideal-point participants instead.

``--quick``: 8 participants on seeds 21 and 22, the auto schedule only.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import json
import time
from typing import Any

import numpy as np

from prefex_cli.cli.common import default_protocol_path
from prefex_cli.errors import UsageError
from prefex_cli.learning.schedule import FIXED_BETA_SCHEDULE, check_schedule
from prefex_cli.protocol import load_protocol
from prefex_cli.simulate import SimulationConfig, simulate

DEFAULT_ACQUISITIONS = (
    "best_profile_information",
    FIXED_BETA_SCHEDULE,
    "expected_alignment",
    "expected_alignment_lookahead",
    "best_pair_information",
    "decision_value",
)
MEASURES = ("alignment_median", "top1_rate", "regret_mean")


def _schedules(text: str) -> tuple[str, ...]:
    """';'-separated acquisition names or schedules (a schedule has commas of its own)."""
    try:
        return tuple(check_schedule(part) for part in text.split(";") if part.strip())
    except UsageError as error:
        raise SystemExit(f"--acquisitions: {error}") from None


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--acquisitions",
        type=_schedules,
        default=DEFAULT_ACQUISITIONS,
        help="';'-separated names or schedules",
    )
    parser.add_argument("--seeds", default="21,22,23,24,25")
    parser.add_argument("--participants", type=int, default=200)
    parser.add_argument("--comparisons", type=int, default=12)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--fixed-only", action="store_true", help="only the fixed-beta condition")
    parser.add_argument("--model", default="linear", help="the learner's reward model")
    parser.add_argument("--preference", default="linear", help="who the participants are")
    parser.add_argument(
        "--quick",
        action="store_true",
        help="8 participants, seeds 21 and 22, the auto schedule only",
    )
    args = parser.parse_args()
    if args.quick:
        args.participants, args.seeds, args.acquisitions = 8, "21,22", ("auto",)
    seeds = [int(seed) for seed in args.seeds.split(",")]
    spec = load_protocol(default_protocol_path())
    conditions: tuple[tuple[str, float | None], ...] = (("model beta 5", 5.0),)
    if not args.fixed_only:
        conditions += (("beta inferred", None),)
    started = time.perf_counter()
    print(
        f"{args.participants} participants x seeds {seeds}, {args.comparisons} comparisons, "
        f"true beta 5, {args.preference} participants, {args.model} model; mean over seeds "
        "(standard error across seeds)\n"
    )
    print("| acquisition | model | median alignment | top-1 | regret (mean) |")
    print("|---|---|---|---|---|")
    results: dict[str, Any] = {}
    for acquisition in args.acquisitions:
        results[acquisition] = {}
        for label, model_beta in conditions:
            per_seed: dict[str, list[float]] = {measure: [] for measure in MEASURES}
            for seed in seeds:
                config = SimulationConfig(
                    protocol=spec,
                    participants=args.participants,
                    seed=seed,
                    beta=5.0,
                    model_beta=model_beta,
                    acquisition=acquisition,
                    comparisons=args.comparisons,
                    jobs=args.jobs,
                    model=args.model,
                    preference=args.preference,
                )
                last = simulate(config).per_comparison[-1]
                for measure in MEASURES:
                    per_seed[measure].append(getattr(last, measure))
            summary = {
                measure: {
                    "mean": round(float(np.mean(values)), 4),
                    "se": round(float(np.std(values, ddof=1) / np.sqrt(len(values))), 4)
                    if len(values) > 1
                    else None,
                    "per_seed": [round(value, 4) for value in values],
                }
                for measure, values in per_seed.items()
            }
            results[acquisition][label] = summary
            cells = " | ".join(
                f"{summary[m]['mean']:.3f}"
                + (f" ({summary[m]['se']:.3f})" if summary[m]["se"] is not None else "")
                for m in MEASURES
            )
            print(f"| {acquisition} | {label} | {cells} |", flush=True)
    print(f"\ntotal {time.perf_counter() - started:.0f} s")
    print(
        json.dumps(
            {
                "participants": args.participants,
                "seeds": seeds,
                "comparisons": args.comparisons,
                "results": results,
            }
        )
    )


if __name__ == "__main__":
    main()
