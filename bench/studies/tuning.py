"""The learner's choices made on the tuning seeds: ``stop: auto`` and the fit check's threshold.

The default learner walks up to 20 comparisons with linear people (beta known and beta
inferred) and ideal-point people (beta inferred) on TUNING_SEEDS (bench/studies/common.py;
bench/studies/learning.py reports on REPORT_SEEDS, which this never looks at).

1. ``stop: auto``. Every rule of a grid (grid(): a P(best) threshold, an expected-regret
threshold or both, either crossing stops, with a minimum and a maximum of comparisons; its
size is printed) is applied to the same runs afterwards, as the session would apply it
(TraceArrays.outcome, the array form of bench/studies/learning.py stop_outcome, checked against it).
A rule *reaches* fixed-12 on a condition when its mean top-1 over the seeds is at least
fixed-12's and its mean regret at most fixed-12's. Among the rules that reach it on both
conditions, the one with the fewest comparisons walked on average (over both) is printed as
the choice. The larger the grid, the more that choice fits these seeds' noise:
bench/studies/learning.py shows what it does on the report seeds. AUTO_STOP
(prefex_cli/learning/stopping.py) says which rule it is and why.

2. The fit check's Bayes factor threshold (prefex_cli/learning/fit.py MISFIT_BAYES_FACTOR):
   after 12 comparisons, the share of linear people flagged (false alarms) and of ideal-point
   people flagged (all, and those a linear model cannot fit: bench/studies/learning.py
   CANNOT_FIT_R2), for each threshold of FIT_THRESHOLDS; the choice is the lowest threshold whose
   false-alarm rate plus two binomial standard errors stays within 0.10 (the issue's bound, with a
   margin for the report seeds).

    python -m bench.studies.tuning [--seeds 21,...] [--participants N] [--jobs J] [--cache DIR]
                                   [--quick]

Ends with one line of JSON.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import itertools
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from bench.studies.common import (
    CONDITIONS,
    TUNING_SEEDS,
    Traces,
    cell,
    condition_traces,
    mean_se,
    over_seeds,
    pooled,
)
from bench.studies.learning import (
    CANNOT_FIT_R2,
    COMPARISONS,
    STOP_COMPARISONS,
    rule_name,
    stop_outcome,
)
from prefex_cli.cli.common import default_protocol_path
from prefex_cli.learning.fit import MISFIT_BAYES_FACTOR
from prefex_cli.learning.stopping import AUTO_STOP, StopRule
from prefex_cli.protocol import load_protocol
from prefex_cli.simulate import ParticipantTrace, SimulationConfig

KEYS = ("linear_fixed", "linear_inferred")
FIT_THRESHOLDS = (1.0, 1.5, 2.0, 2.5, 3.0, 5.0)
MAX_FALSE_ALARMS = 0.10


P_BEST_THRESHOLDS = (None, *(round(0.30 + 0.025 * n, 3) for n in range(21)))  # 0.30-0.80
REGRET_THRESHOLDS = (None, *(round(0.02 + 0.005 * n, 3) for n in range(27)))  # 0.02-0.15
MIN_COMPARISONS = (4, 5, 6, 7, 8)
MAX_COMPARISONS = tuple(range(12, 21))


def grid() -> list[StopRule]:
    """The rules tried: every pair of thresholds (either crossing stops; None: not used, not
    both) with every minimum and maximum of comparisons."""
    return [
        StopRule(p_best=p, expected_regret=e, min_comparisons=lo, max_comparisons=hi)
        for p, e in itertools.product(P_BEST_THRESHOLDS, REGRET_THRESHOLDS)
        if p is not None or e is not None
        for lo in MIN_COMPARISONS
        for hi in MAX_COMPARISONS
    ]


@dataclass(frozen=True)
class TraceArrays:
    """One seed's unstopped traces as (participants, K) arrays: the learner's P(best) and
    expected regret of its preferred profile, and the truth's top-1 and regret."""

    p_best: NDArray[np.float64]
    expected_regret: NDArray[np.float64]
    top1: NDArray[np.float64]
    regret: NDArray[np.float64]

    @classmethod
    def of(cls, traces: Traces) -> TraceArrays:
        def stack(name: str) -> NDArray[np.float64]:
            return np.array([getattr(t, name) for t in traces], dtype=float)

        return cls(*(stack(n) for n in ("p_best_preferred", "expected_regret", "top1", "regret")))

    def outcome(self, rule: StopRule) -> tuple[float, float, float]:
        """Mean (comparisons walked, top-1, regret) under ``rule``: what stop_outcome gives
        each trace (StopRule.decide: stop at the first k >= the limit, or k >=
        min_comparisons with a threshold crossed), for all participants at once."""
        count = self.p_best.shape[1]
        k = np.arange(1, count + 1)
        crossed = np.zeros(self.p_best.shape, dtype=bool)
        if rule.p_best is not None:
            crossed |= self.p_best >= rule.p_best
        if rule.expected_regret is not None:
            crossed |= self.expected_regret <= rule.expected_regret
        limit = rule.limit(COMPARISONS) if rule.enabled else COMPARISONS
        stop = (crossed & (k >= rule.min_comparisons)) | (k >= min(limit or count, count))
        at = np.argmax(stop, axis=1)
        rows = np.arange(len(at))
        return (
            float(np.mean(at + 1)),
            float(self.top1[rows, at].mean()),
            float(self.regret[rows, at].mean()),
        )


def outcome(per_seed: list[TraceArrays], rule: StopRule) -> dict[str, tuple[float, float]]:
    """Mean over seeds (standard error) of each seed's walked, top-1 and regret under rule."""
    rows = np.array([arrays.outcome(rule) for arrays in per_seed])
    walked, top1, regret = (mean_se(list(rows[:, column])) for column in range(3))
    return {"walked": walked, "top1": top1, "regret": regret}


def _check_outcome(per_seed: dict[int, Traces], arrays: list[TraceArrays]) -> None:
    """The array form agrees with bench.studies.learning's stop_outcome (AUTO_STOP, the first
    seed)."""
    traces = next(iter(per_seed.values()))
    slow = np.array([stop_outcome(t, AUTO_STOP) for t in traces], dtype=float).mean(axis=0)
    fast = np.array(arrays[0].outcome(AUTO_STOP))
    assert np.allclose(slow, fast), (slow, fast)


def _stop_choice(runs: dict[str, dict[int, Traces]]) -> dict[str, Any]:
    """Section 1."""
    fixed = {key: over_seeds(runs[key], COMPARISONS) for key in KEYS}
    print("## 1. stop: auto\n")
    for key in KEYS:
        f = fixed[key]
        print(
            f"- {CONDITIONS[key].label}, fixed 12: top-1 {cell(f['top1'])}, regret "
            f"{cell(f['regret'])}"
        )
    arrays = {key: [TraceArrays.of(t) for t in runs[key].values()] for key in KEYS}
    for key in KEYS:
        _check_outcome(runs[key], arrays[key])
    rules = grid()
    print(
        f"\n{len(rules)} rules: P(best) >= one of {len(P_BEST_THRESHOLDS) - 1} thresholds "
        f"({P_BEST_THRESHOLDS[1]:g}-{P_BEST_THRESHOLDS[-1]:g}) or none, and/or expected "
        f"regret <= one of {len(REGRET_THRESHOLDS) - 1} ({REGRET_THRESHOLDS[1]:g}-"
        f"{REGRET_THRESHOLDS[-1]:g}) or none, min comparisons {MIN_COMPARISONS[0]}-"
        f"{MIN_COMPARISONS[-1]}, max {MAX_COMPARISONS[0]}-{MAX_COMPARISONS[-1]}"
    )
    scored = []
    for rule in rules:
        results = {key: outcome(arrays[key], rule) for key in KEYS}
        reaches = all(
            results[k]["top1"][0] >= fixed[k]["top1"][0]
            and results[k]["regret"][0] <= fixed[k]["regret"][0]
            for k in KEYS
        )
        walked = float(np.mean([results[k]["walked"][0] for k in KEYS]))
        scored.append((not reaches, walked, rule_name(rule), rule, results))
    scored.sort(key=lambda s: (s[0], s[1]))
    print(
        "\n| rule | reaches fixed-12 | walked, beta known | top-1 | regret "
        "| walked, beta inferred | top-1 | regret |\n|---|---|---|---|---|---|---|---|"
    )
    for missed, _, label, _, results in scored[:12]:
        cells = " | ".join(
            f"{cell(results[k]['walked'], 2)} | {cell(results[k]['top1'])} | "
            f"{cell(results[k]['regret'])}"
            for k in KEYS
        )
        print(f"| {label} | {'no' if missed else 'yes'} | {cells} |")
    chosen = next((s for s in scored if not s[0]), None)
    print()
    if chosen is None:
        print("no rule of the grid reaches fixed-12 on both conditions\n")
        return {
            "fixed12": fixed,
            "grid_size": len(rules),
            "chosen": None,
            "auto_stop": rule_name(AUTO_STOP),
        }
    same = " (the same)" if chosen[3] == AUTO_STOP else " (differs)"
    print(f"chosen: {chosen[2]} (mean comparisons walked {chosen[1]:.2f})")
    print(f"AUTO_STOP today: {rule_name(AUTO_STOP)}{same}\n")
    return {
        "fixed12": fixed,
        "grid_size": len(rules),
        "chosen": chosen[2],
        "chosen_walked": chosen[1],
        "auto_stop": rule_name(AUTO_STOP),
    }


def _fit_choice(linear: list[ParticipantTrace], ideal: list[ParticipantTrace]) -> dict[str, Any]:
    """Section 2: the fit check's rates after 12 comparisons for each threshold."""
    k = COMPARISONS - 1
    cannot = [t for t in ideal if t.linear_fit < CANNOT_FIT_R2]
    print(f"## 2. The fit check's threshold, after {COMPARISONS} comparisons (beta inferred)\n")
    print(
        f"| Bayes factor >= | linear flagged (n = {len(linear)}) | ideal-point flagged "
        f"(n = {len(ideal)}) | ideal-point a linear model cannot fit (n = {len(cannot)}) |\n"
        "|---|---|---|---|"
    )
    rates = {}
    for threshold in FIT_THRESHOLDS:
        share = [
            float(np.mean([t.bayes_factor[k] >= threshold for t in group])) if group else math.nan
            for group in (linear, ideal, cannot)
        ]
        se = math.sqrt(share[0] * (1 - share[0]) / max(len(linear), 1))
        rates[threshold] = {"linear": share[0], "linear_se": se, "ideal": share[1]}
        rates[threshold]["cannot_fit"] = share[2]
        print(f"| {threshold:g} | {share[0]:.3f} ({se:.3f}) | {share[1]:.3f} | {share[2]:.3f} |")
    chosen = next(
        (t for t in FIT_THRESHOLDS if rates[t]["linear"] + 2 * rates[t]["linear_se"] <= 0.10),
        None,
    )
    same = " (the same)" if chosen == MISFIT_BAYES_FACTOR else " (differs)"
    print(f"\nchosen: {chosen} ; MISFIT_BAYES_FACTOR today: {MISFIT_BAYES_FACTOR:g}{same}\n")
    return {"rates": {str(t): r for t, r in rates.items()}, "chosen": chosen}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", default=",".join(map(str, TUNING_SEEDS)))
    parser.add_argument("--participants", type=int, default=200)
    parser.add_argument("--jobs", type=int, default=1)
    parser.add_argument("--cache", type=Path, default=None)
    parser.add_argument(
        "--quick", action="store_true", help="10 participants of seed 21 (a smoke run)"
    )
    args = parser.parse_args()
    if args.quick:
        args.participants, args.seeds = 10, "21"
    seeds = [int(s) for s in args.seeds.split(",")]
    base = SimulationConfig(
        protocol=load_protocol(default_protocol_path()),
        participants=args.participants,
        comparisons=STOP_COMPARISONS,
        jobs=args.jobs,
    )
    runs = {
        key: condition_traces(base, CONDITIONS[key], seeds, args.cache, lambda line: None)
        for key in (*KEYS, "ideal_inferred")
    }
    print(
        f"{args.participants} participants x seeds {seeds}, the default learner up to "
        f"{STOP_COMPARISONS} comparisons, true beta 5; mean over seeds (standard error)\n"
    )
    summary: dict[str, Any] = {"seeds": seeds, "participants": args.participants}
    summary["stop"] = _stop_choice({key: runs[key] for key in KEYS})
    summary["fit"] = _fit_choice(pooled(runs["linear_inferred"]), pooled(runs["ideal_inferred"]))
    print(json.dumps(summary))


if __name__ == "__main__":
    main()
