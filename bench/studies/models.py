"""Model choice: each reward model (learning.model) on each population, over the tuning seeds.

The evidence the default model was chosen by (README, "How the learner works"): for every
model named and every condition (linear participants with beta known and inferred,
ideal-point participants with beta inferred, and the half-and-half population assembled from
those two, bench/studies/common.py), the mean over the seeds (standard error across seeds) of top-1,
mean regret and median alignment after the last comparison, the mean P(best) the learner
claims for its preferred profile, the worst calibration gap over P(best) bins holding at least
30 participants, and the share of participants whose answers the fit check flags. Ends with
one line of JSON.

    python -m bench.studies.models [--models linear,ideal,average] [--seeds 21,22,23,24,25]
                                   [--conditions linear_fixed,linear_inferred,ideal_inferred]
                                   [--participants N] [--comparisons K] [--at K] [--jobs J]
                                   [--cache DIR]
                                   [--beta B] [--linear-prior P] [--beta-prior LOW,HIGH]
                                   [--prior-samples M]
                                   [--acquisition SCHEDULE] [--curve] [--quick]

``--quick``: 8 participants on seed 21, models linear and average.
``--curve``: each row's JSON also holds ``curve``: top-1 and mean regret after every
comparison 1..K, each ``[mean over seeds, standard error across seeds]`` (from the same
traces: the learner records its pick after every answer, so the curve costs no extra runs).
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import json
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

from bench.studies.common import (
    CONDITIONS,
    MIXED_LABEL,
    TUNING_SEEDS,
    Traces,
    calibrated_worst_gap,
    calibration,
    cell,
    condition_traces,
    finite,
    mixed_traces,
    over_seeds,
    pooled,
    worst_gap,
)
from prefex_cli.cli.common import default_protocol_path
from prefex_cli.protocol import load_protocol
from prefex_cli.simulate import SimulationConfig


def _parse() -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--models", default="linear,ideal,average")
    parser.add_argument("--seeds", default=",".join(map(str, TUNING_SEEDS)))
    parser.add_argument("--conditions", default="linear_fixed,linear_inferred,ideal_inferred")
    parser.add_argument("--participants", type=int, default=200)
    parser.add_argument("--comparisons", type=int, default=12)
    parser.add_argument(
        "--at", type=int, default=None, help="report after this comparison (default: the last)"
    )
    parser.add_argument("--jobs", type=int, default=1)
    parser.add_argument("--cache", type=Path, default=None)
    parser.add_argument("--linear-prior", type=float, default=None)
    parser.add_argument(
        "--beta", type=float, default=5.0, help="the participants' true rationality (default 5)"
    )
    parser.add_argument(
        "--beta-prior",
        default=None,
        metavar="LOW,HIGH",
        help="the learner's log-uniform beta prior (default: the protocol's)",
    )
    parser.add_argument(
        "--acquisition", default=None, help="an acquisition or schedule (default: auto)"
    )
    parser.add_argument(
        "--prior-samples", type=int, default=None, help="particles (default: the protocol's)"
    )
    parser.add_argument(
        "--curve", action="store_true", help="record top-1 and regret after every comparison"
    )
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args()
    args.at = args.comparisons if args.at is None else args.at
    if args.quick:
        args.participants, args.seeds, args.models = 8, "21", "linear,average"
    return args


def row(
    label: str, model: str, per_seed: dict[int, Traces], k: int, curve: bool = False
) -> dict[str, Any]:
    figures = over_seeds(per_seed, k)
    gap = worst_gap(calibration(pooled(per_seed), k))
    floor = calibrated_worst_gap(pooled(per_seed), k)
    print(
        f"| {label} | {model} | {cell(figures['top1'])} | {cell(figures['regret'])} | "
        f"{cell(figures['alignment'])} | {cell(figures['p_best'])} | {gap:.3f} | {floor:.3f} | "
        f"{cell(figures['misfit'])} |",
        flush=True,
    )
    result: dict[str, Any] = {name: {"mean": v[0], "se": v[1]} for name, v in figures.items()}
    result |= {"calibration_worst_gap": gap, "calibrated_worst_gap_95": floor}
    if curve:
        result["curve"] = per_comparison(per_seed)
    return result


def per_comparison(per_seed: dict[int, Traces]) -> dict[str, list[list[float]]]:
    """Top-1 and mean regret after each comparison 1..K: [mean, standard error] across seeds."""
    comparisons = min(len(trace.top1) for traces in per_seed.values() for trace in traces)
    points = [over_seeds(per_seed, k) for k in range(1, comparisons + 1)]
    curve = {name: [list(point[name]) for point in points] for name in ("top1", "regret")}
    finite_curve: dict[str, list[list[float]]] = finite(curve)
    return finite_curve


def main() -> None:
    args = _parse()
    seeds = [int(seed) for seed in args.seeds.split(",")]
    spec = load_protocol(default_protocol_path())
    if args.beta_prior is not None:
        low, high = (float(part) for part in args.beta_prior.split(","))
        spec = replace(spec, learning=replace(spec.learning, beta_prior=(low, high)))
    if args.prior_samples is not None:
        spec = replace(spec, learning=replace(spec.learning, prior_samples=args.prior_samples))
    started = time.perf_counter()
    print(
        f"{args.participants} participants x seeds {seeds}, figures after comparison {args.at} "
        f"(of {args.comparisons}), true beta {args.beta:g}, the learner's beta prior log-uniform "
        f"over {list(spec.learning.beta_prior)} when it infers beta, {spec.learning.prior_samples} "
        "particles; mean over seeds (standard error across seeds)\n"
    )
    header = (
        "| participants | model | top-1 | regret (mean) | alignment (median) | "
        "P(best) claimed | calibration worst gap | a calibrated learner's worst gap (95 %) | "
        "fit check flags |"
    )
    print(header + "\n|---|---|---|---|---|---|---|---|---|")
    results: dict[str, Any] = {}
    for model in args.models.split(","):
        base = SimulationConfig(
            protocol=spec,
            participants=args.participants,
            comparisons=args.comparisons,
            beta=args.beta,
            model=model,
            linear_prior=args.linear_prior,
            acquisition=args.acquisition,
            jobs=args.jobs,
        )
        runs = {}
        for key in args.conditions.split(","):
            condition = CONDITIONS[key]
            runs[key] = condition_traces(base, condition, seeds, args.cache, lambda _: None)
            results.setdefault(key, {})[model] = row(
                condition.label, model, runs[key], args.at, args.curve
            )
        if "linear_inferred" in runs and "ideal_inferred" in runs:
            mixed = {
                seed: mixed_traces(
                    runs["linear_inferred"][seed], runs["ideal_inferred"][seed], base
                )
                for seed in seeds
            }
            results.setdefault("mixed_inferred", {})[model] = row(
                MIXED_LABEL, model, mixed, args.at, args.curve
            )
    print(f"\ntotal {time.perf_counter() - started:.0f} s")
    print(json.dumps({"seeds": seeds, "participants": args.participants, "results": results}))


if __name__ == "__main__":
    main()
