"""How well can any check tell an ideal-point person from a linear one by their answers?

The fit check (prefex_cli/learning/fit.py) flags a participant when the ideal-point family
explains the answers at least MISFIT_BAYES_FACTOR times better than the linear family: a
threshold on the Bayes factor K = p(answers | ideal) / p(answers | linear). When beta is known
and each family's prior is the simulator's own distribution of people (w uniform on the
sphere; the ideal uniform in the box and the importances uniform on the simplex, as
prefex_cli/participants.py draws them and prefex_cli/learning/ideal.py assumes), K is the
likelihood ratio of the two hypotheses "a linear person" and "an ideal-point person" given the
answers to the pairs that were asked (the pairs depend on earlier answers alone, so their
choice cancels from the ratio). By the Neyman-Pearson lemma no test on those answers, however
clever, flags more ideal-point people at the same false-alarm rate on linear ones: the ROC of
K with beta known is the ceiling of misfit detection for these people and this query policy.
With beta inferred it is the check in use.

The ceiling holds for the pairs the learner asks. Pairs asked to tell the families apart
(``--acquisition``, e.g. ``model_information:4, best_profile_information``: the first four
pairs those on which the two families disagree most surely) raise it, and cost the pick
accuracy: the table's last columns are the picks' top-1 and mean regret on each population.

For each condition pair it prints, after comparisons 6, 12 and the last, the false alarms and
detections of the threshold in force, then for false-alarm rates of 5, 10 and 20 % (chosen on
the linear people themselves: the best any threshold could do) the detection rate among the
ideal-point people a linear model cannot fit (R^2 < 0.5 over the batch, the issue's target
group) and among all of them, with binomial standard errors, and the AUC. Those thresholds
are chosen on the people they are reported on. ``--tune-on SEEDS`` chooses one honestly: on
the linear people of those other seeds, the lowest K whose false alarms plus two binomial
standard errors stay within 10 % (the rule MISFIT_BAYES_FACTOR was chosen by), reported on
``--seeds`` as the row "tuned". Ends with one line of JSON.

    python -m bench.studies.fit_power [--seeds 101,...,110] [--participants 200] [--comparisons 20]
                                      [--beta known,inferred] [--acquisition SCHEDULE] [--at 12,14]
                                      [--tune-on 21,...,25] [--jobs 2] [--cache DIR] [--quick]

With ``--comparisons 20`` and the default seeds and participants it reuses bench.studies.learning's
cached runs (same study settings) and runs the ideal-point people with beta known anew.
``--quick``: 20 participants of seed 21, 12 comparisons.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from bench.studies.common import (
    CONDITIONS,
    REPORT_SEEDS,
    Traces,
    cell,
    condition_traces,
    over_seeds,
    pooled,
)
from prefex_cli.cli.common import default_protocol_path
from prefex_cli.learning.fit import MISFIT_BAYES_FACTOR
from prefex_cli.protocol import load_protocol
from prefex_cli.simulate import SimulationConfig

#: A linear model "cannot fit" an ideal-point person whose rewards over the batch it explains
#: less than this share of (the issue's target group).
UNFIT_R2 = 0.5
FALSE_ALARM_RATES = (0.05, 0.10, 0.20)
PAIRS = {
    "known": ("linear_fixed", "ideal_fixed"),  # the ceiling
    "inferred": ("linear_inferred", "ideal_inferred"),  # the check in use
}


def log_factors(traces: list[Any], comparison: int) -> NDArray[np.float64]:
    return np.log(np.array([t.bayes_factor[comparison - 1] for t in traces], dtype=float))


def auc(positive: NDArray[np.float64], negative: NDArray[np.float64]) -> float:
    """P(a positive scores above a negative), ties counting half."""
    if len(positive) == 0 or len(negative) == 0:
        return float("nan")
    order = np.sort(negative)
    below = np.searchsorted(order, positive, side="left")
    ties = np.searchsorted(order, positive, side="right") - below
    return float((below + 0.5 * ties).sum() / (len(positive) * len(negative)))


def rate(flags: NDArray[np.bool_]) -> tuple[float, float]:
    if len(flags) == 0:
        return float("nan"), float("nan")
    p = float(flags.mean())
    return p, float(np.sqrt(p * (1.0 - p) / len(flags)))


def tuned_threshold(linear: NDArray[np.float64], limit: float = 0.10) -> float:
    """The lowest log K whose false alarms (flags: log K >= it) plus two binomial standard
    errors stay within ``limit`` on these linear people's log Bayes factors."""
    candidates = np.unique(linear)
    n = len(linear)
    for threshold in candidates:
        p = float(np.mean(linear >= threshold))
        if p + 2.0 * np.sqrt(p * (1.0 - p) / n) <= limit:
            return float(threshold)
    return float("inf")


def figures(
    linear_runs: dict[int, Traces],
    ideal_runs: dict[int, Traces],
    comparison: int,
    tuned: float | None = None,
) -> dict[str, Any]:
    linear, ideal = pooled(linear_runs), pooled(ideal_runs)
    lin = log_factors(linear, comparison)
    every = log_factors(ideal, comparison)
    unfit = log_factors([t for t in ideal if t.linear_fit < UNFIT_R2], comparison)
    in_force = float(np.log(MISFIT_BAYES_FACTOR))
    result: dict[str, Any] = {
        "comparison": comparison,
        "linear": len(lin),
        "ideal": len(every),
        "ideal_unfit": len(unfit),
        "in_force": {
            "false_alarms": rate(lin >= in_force),
            "detected_unfit": rate(unfit >= in_force),
            "detected_all": rate(every >= in_force),
        },
        "roc": [],
        "auc_unfit": auc(unfit, lin),
        "auc_all": auc(every, lin),
        "picks": {
            population: {name: seen[name] for name in ("top1", "regret")}
            for population, seen in (
                ("linear", over_seeds(linear_runs, comparison)),
                ("ideal", over_seeds(ideal_runs, comparison)),
            )
        },
    }
    if tuned is not None:
        result["tuned"] = {
            "bayes_factor": float(np.exp(tuned)),
            "false_alarms": rate(lin >= tuned),
            "detected_unfit": rate(unfit >= tuned),
            "detected_all": rate(every >= tuned),
        }
    for false_alarms in FALSE_ALARM_RATES:
        threshold = float(np.quantile(lin, 1.0 - false_alarms))
        result["roc"].append(
            {
                "false_alarms": false_alarms,
                "bayes_factor": float(np.exp(threshold)),
                "detected_unfit": rate(unfit > threshold),
                "detected_all": rate(every > threshold),
            }
        )
    return result


def _pct(value: tuple[float, float]) -> str:
    if not np.isfinite(value[0]):
        return "-"
    return f"{100 * value[0]:.1f} % ({100 * value[1]:.1f})"


def show(label: str, result: dict[str, Any]) -> None:
    k = result["comparison"]
    force = result["in_force"]
    picks = " | ".join(f"{cell(p['top1'])} / {cell(p['regret'])}" for p in result["picks"].values())
    print(
        f"| {label} | {k} | K >= {MISFIT_BAYES_FACTOR:g} (in force) | "
        f"{_pct(force['false_alarms'])} | {_pct(force['detected_unfit'])} | "
        f"{_pct(force['detected_all'])} | {picks} |"
    )
    if "tuned" in result:
        tuned = result["tuned"]
        print(
            f"| {label} | {k} | K >= {tuned['bayes_factor']:.2f} (tuned) | "
            f"{_pct(tuned['false_alarms'])} | {_pct(tuned['detected_unfit'])} | "
            f"{_pct(tuned['detected_all'])} | | |"
        )
    for row in result["roc"]:
        print(
            f"| {label} | {k} | K > {row['bayes_factor']:.2f} | "
            f"{100 * row['false_alarms']:.0f} % (chosen) | {_pct(row['detected_unfit'])} | "
            f"{_pct(row['detected_all'])} | | |"
        )
    print(f"| {label} | {k} | AUC | - | {result['auc_unfit']:.3f} | {result['auc_all']:.3f} | | |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", default=",".join(map(str, REPORT_SEEDS)))
    parser.add_argument("--participants", type=int, default=200)
    parser.add_argument("--comparisons", type=int, default=20)
    parser.add_argument(
        "--beta", default="known,inferred", help="known (the ceiling), inferred (in use)"
    )
    parser.add_argument(
        "--acquisition", default=None, help="an acquisition or schedule (default: auto)"
    )
    parser.add_argument(
        "--at", default=None, help="comparisons to report after (default: 6, 12 and the last)"
    )
    parser.add_argument(
        "--tune-on", default=None, help="seeds to choose the flag threshold on (its linear people)"
    )
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--cache", type=Path, default=None)
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args()
    if args.quick:
        args.seeds, args.participants, args.comparisons = "21", 20, 12
    seeds = [int(seed) for seed in args.seeds.split(",")]
    spec = load_protocol(default_protocol_path())
    base = SimulationConfig(
        protocol=spec,
        participants=args.participants,
        comparisons=args.comparisons,
        acquisition=args.acquisition,
        jobs=args.jobs,
    )
    print(
        f"{args.participants} participants x seeds {seeds}, true beta 5, pairs by "
        f"{args.acquisition or 'auto'}; the linear model's fit check (K = p(answers | ideal) / "
        "p(answers | linear)); detection among the ideal-point people a linear model cannot "
        f"fit (R^2 < {UNFIT_R2:g}) and among all; binomial standard errors; the picks' top-1 / "
        "mean regret (standard error across seeds)\n"
    )
    print(
        "| beta | after | flag when | false alarms (linear) | detected (R^2 < 0.5) | all | "
        "picks, linear | picks, ideal-point |"
    )
    print("|---|---|---|---|---|---|---|---|")
    results: dict[str, Any] = {}
    checkpoints = (
        sorted({min(6, args.comparisons), min(12, args.comparisons), args.comparisons})
        if args.at is None
        else [int(k) for k in args.at.split(",")]
    )
    for label in args.beta.split(","):
        linear_key, ideal_key = PAIRS[label]
        runs: dict[str, dict[int, Traces]] = {
            key: condition_traces(base, CONDITIONS[key], seeds, args.cache, lambda _: None)
            for key in (linear_key, ideal_key)
        }
        thresholds: dict[int, float | None] = dict.fromkeys(checkpoints)
        if args.tune_on is not None:
            tuning = pooled(
                condition_traces(
                    base,
                    CONDITIONS[linear_key],
                    [int(seed) for seed in args.tune_on.split(",")],
                    args.cache,
                    lambda _: None,
                )
            )
            thresholds = {k: tuned_threshold(log_factors(tuning, k)) for k in checkpoints}
        results[label] = [
            figures(runs[linear_key], runs[ideal_key], k, thresholds[k]) for k in checkpoints
        ]
        for result in results[label]:
            show(f"{label}", result)
    print(
        json.dumps(
            {
                "seeds": seeds,
                "participants": args.participants,
                "acquisition": args.acquisition,
                "tune_on": args.tune_on,
                "results": results,
            }
        )
    )


if __name__ == "__main__":
    main()
