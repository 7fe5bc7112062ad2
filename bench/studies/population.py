"""A beta prior learned from a lab's earlier participants, and what it does for the next ones.

A lab first runs ``--earlier`` participants (true beta ``--beta``, tuning seed ``--fit-seed``)
with the default learner (beta inferred, prior log-uniform over [0.5, 20]); their answers give
the fitted prior (prefex_cli/learning/population.py, the same fit as ``prefex protocol
prior``), printed also for the first 10, 20 and 40 of them. Then the next participants (the
report seeds, beta ``--beta``) walk once with the default prior and once with the fitted one:
top-1, mean regret, median alignment, P(best) claimed and the worst calibration gap over
P(best) bins of at least 30 participants, mean over seeds (standard error across seeds), as in
bench.studies.models. Ends with one line of JSON.

    python -m bench.studies.population [--beta 5] [--earlier 80] [--fit-seed 21]
                                       [--seeds 101,...,110] [--participants 100] [--jobs 2]
                                       [--cache DIR] [--stop-comparisons 16]

``--stop-comparisons N``: the next participants walk N comparisons (the figures above are
still after 12), and ``stop: auto`` is applied to those runs afterwards, as bench.studies.learning
does.

``--quick``: 12 earlier participants, 8 next ones on seed 101.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import json
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from bench.studies.common import (
    CONDITIONS,
    REPORT_SEEDS,
    Traces,
    at,
    cell,
    condition_traces,
    mean_se,
    over_seeds,
)
from bench.studies.learning import COMPARISONS, stopped_figures
from bench.studies.models import row
from prefex_cli.cli.common import default_protocol_path
from prefex_cli.learning.learner import Learner
from prefex_cli.learning.likelihood import answer_code
from prefex_cli.learning.population import (
    BetaPriorFit,
    beta_log_evidence,
    fit_beta_prior,
    sphere_draws,
)
from prefex_cli.learning.stopping import AUTO_STOP
from prefex_cli.protocol import ProtocolSpec, load_protocol
from prefex_cli.simulate import SimulationConfig
from prefex_cli.simulate.simulated_study import run_participant


def _parse() -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--beta", type=float, default=5.0)
    parser.add_argument("--earlier", type=int, default=80)
    parser.add_argument("--fit-seed", type=int, default=21)
    parser.add_argument("--seeds", default=",".join(map(str, REPORT_SEEDS)))
    parser.add_argument("--participants", type=int, default=100)
    parser.add_argument("--jobs", type=int, default=1)
    parser.add_argument("--cache", type=Path, default=None)
    parser.add_argument("--stop-comparisons", type=int, default=0)
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args()
    if args.quick:
        args.earlier, args.participants, args.seeds = 12, 8, "101"
    return args


def earlier_evidence(config: SimulationConfig, index: int) -> tuple[NDArray[np.float64], int]:
    """log p(answers | beta) on the grid of one earlier participant, and its answer count."""
    seen: list[Learner] = []  # the participant's learner (observe gets it after each answer)
    run_participant(config, index, observe=seen.append)
    learner = seen[-1]
    differences = np.array(
        [learner.features[i] - learner.features[j] for i, j, _ in learner.history]
    )
    codes = [answer_code(answer) for _, _, answer in learner.history]
    draws = sphere_draws(differences.shape[1])
    delta = config.protocol.learning.equal_delta
    return beta_log_evidence(differences, codes, delta, draws), len(codes)


def fit_from_earlier(
    spec: ProtocolSpec, beta: float, count: int, seed: int, jobs: int
) -> dict[int, BetaPriorFit]:
    """The fit from the first 10, 20, 40 and all ``count`` earlier participants."""
    config = SimulationConfig(
        protocol=spec, participants=count, seed=seed, beta=beta, model_beta=None
    )
    with ProcessPoolExecutor(max_workers=max(1, jobs)) as pool:
        results = list(pool.map(earlier_evidence, [config] * count, range(count)))
    table = np.array([evidence for evidence, _ in results])
    answers = np.cumsum([n for _, n in results])
    sizes = sorted({n for n in (10, 20, 40) if n < count} | {count})
    return {n: fit_beta_prior(table[:n], int(answers[n - 1])) for n in sizes}


def paired_differences(
    default: dict[int, Traces], fitted: dict[int, Traces]
) -> dict[str, tuple[float, float]]:
    """Per seed, the fitted prior's figure minus the default's on the same participants; the
    mean and standard error over seeds of top-1, mean regret and median alignment."""
    differences: dict[str, list[float]] = {"top-1": [], "regret": [], "alignment": []}
    for seed in default:
        a, b = at(default[seed], 12), at(fitted[seed], 12)
        for name, key in (("top-1", "top1"), ("regret", "regret"), ("alignment", "alignment")):
            differences[name].append(b[key] - a[key])
    return {name: mean_se(values) for name, values in differences.items()}


def stopping(runs: dict[str, dict[int, Traces]]) -> dict[str, Any]:
    """``stop: auto`` applied to each prior's unstopped runs (as bench.studies.learning does),
    beside the same learner's fixed 12 comparisons."""
    print(
        "\n`stop: auto` on the same runs (mean over seeds, standard error)\n\n"
        "| beta_prior | rule | comparisons walked | top-1 | mean regret |\n|---|---|---|---|---|"
    )
    results: dict[str, Any] = {}
    for label, per_seed in runs.items():
        fixed = over_seeds(per_seed, COMPARISONS)
        walked, top1, regret = stopped_figures(per_seed, AUTO_STOP)
        print(f"| {label} | fixed 12 | 12 | {cell(fixed['top1'])} | {cell(fixed['regret'])} |")
        print(f"| {label} | auto | {cell(walked, 2)} | {cell(top1)} | {cell(regret)} |")
        results[label] = {
            "fixed": fixed,
            "auto": {"walked": walked, "top1": top1, "regret": regret},
        }
    return results


def main() -> None:
    args = _parse()
    seeds = [int(seed) for seed in args.seeds.split(",")]
    spec = load_protocol(default_protocol_path())
    started = time.perf_counter()
    print(
        f"{args.earlier} earlier participants (seed {args.fit_seed}, true beta {args.beta:g}, "
        f"default prior {list(spec.learning.beta_prior)}); the fitted prior from the first n:\n"
    )
    print("| earlier participants | answers | fitted beta_prior | typical beta (exp mean log) |")
    print("|---|---|---|---|")
    fits = fit_from_earlier(spec, args.beta, args.earlier, args.fit_seed, args.jobs)
    for n, fit in fits.items():
        shown = f"[{fit.low:g}, {fit.high:g}]"
        print(f"| {n} | {fit.answers} | {shown} | {fit.typical:g} |", flush=True)
    fitted = fits[args.earlier]
    print(
        f"\nthe next participants: {args.participants} x seeds {seeds}, true beta {args.beta:g},"
        " 12 comparisons, beta inferred; mean over seeds (standard error across seeds)\n"
    )
    print(
        "| beta_prior | model | top-1 | regret (mean) | alignment (median) | P(best) claimed | "
        "calibration worst gap | fit check flags |\n|---|---|---|---|---|---|---|---|"
    )
    results: dict[str, Any] = {"fits": {n: fit.box for n, fit in fits.items()}}
    condition = CONDITIONS["linear_inferred"]
    runs: dict[str, dict[int, Traces]] = {}
    for label, box in (("default", spec.learning.beta_prior), ("fitted", fitted.box)):
        prior_spec = replace(spec, learning=replace(spec.learning, beta_prior=box))
        base = SimulationConfig(
            protocol=prior_spec,
            participants=args.participants,
            beta=args.beta,
            jobs=args.jobs,
            comparisons=max(COMPARISONS, args.stop_comparisons),
        )
        runs[label] = condition_traces(base, condition, seeds, args.cache, lambda _: None)
        results[label] = row(f"{label} {list(box)}", "linear", runs[label], 12)
    results["paired"] = paired_differences(runs["default"], runs["fitted"])
    print(
        "\nfitted minus default on the same people, mean over seeds (standard error): "
        + ", ".join(
            f"{name} {mean:+.4f} ({se:.4f})" for name, (mean, se) in results["paired"].items()
        )
    )
    if args.stop_comparisons:
        results["stopping"] = stopping(runs)
    print(f"\ntotal {time.perf_counter() - started:.0f} s")
    print(json.dumps({"seeds": seeds, "participants": args.participants, "results": results}))


if __name__ == "__main__":
    main()
