"""Learning benchmark: the default learner on the report seeds, on linear and ideal-point people.

Every setting of the learner was chosen on the tuning seeds (bench/studies/common.py TUNING_SEEDS,
``python -m bench.studies.models``); this reports on REPORT_SEEDS, ten seeds no choice looked at,
200 participants each, true beta 5, and prints the mean over the seeds (standard error across
seeds) of each seed's figure:

1. Reproduction, on the old benchmark seed 0: the linear model with the paper protocol's
   other settings, beta 5 known and inferred, and APReL's settings (aprel mode): the figures
   the README carried before the other models existed, which they must match exactly.
2. The targets after 12 comparisons, for the default learner (the protocol's ``learning``
   section: ``model: auto``) and for the linear model (the learner before this one) on the
   same participants: linear people with beta known and inferred, ideal-point people
   (beta inferred), and half of each (assembled from those two runs, bench/studies/common.py).
3. Calibration: per P(best) bin, the mean P(best) the learner claims for its preferred profile
   against the share of those participants for whom it is the true best, with that share's
   binomial standard error; bins of at least 30 participants must agree within 0.07. Then
   the tests that can fail (bench/studies/calibration.py): the logistic recalibration slope with its
   95 % interval, the Hosmer-Lemeshow p, and the reliability diagram with bootstrap intervals.
4. The fit check of the linear model: the share of participants whose answers it flags after
   12 comparisons, among linear people (false alarms), among ideal-point people a linear
   model cannot fit (the best linear fit of their true rewards over the batch explains less
   than CANNOT_FIT_R2 of their variance), and among all ideal-point people.
5. Stopping: the default learner walks up to STOP_COMPARISONS comparisons; each stopping rule
   is applied to the same runs afterwards (a run that stops is the unstopped run cut where the
   rule says so: tests/test_simulate.py checks it), giving mean comparisons walked against
   top-1 and regret, beside fixed-12's.
6. Speed: median of update + query time per comparison for 40 and 1,000 profiles (one
   process), for the default learner and the linear model.

Ends with one line of JSON. ``--quick``: 8 participants on two report seeds, short speed runs.

    python -m bench.studies.learning [--quick] [--participants N] [--seeds 101,...] [--jobs J]
                                     [--cache DIR]
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import json
import math
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from bench.studies.calibration import calibration_report, print_reliability
from bench.studies.common import (
    CONDITIONS,
    MIN_BIN,
    REPORT_SEEDS,
    Traces,
    calibrated_worst_gap,
    calibration,
    cell,
    condition_traces,
    finite,
    mean_se,
    mixed_traces,
    over_seeds,
    pooled,
    run_traces,
    worst_gap,
)
from prefex_cli.cli.common import default_protocol_path
from prefex_cli.learning.stopping import AUTO_STOP, StopRule
from prefex_cli.protocol import ProtocolSpec, load_protocol
from prefex_cli.simulate import ParticipantTrace, SimulationConfig, simulate

COMPARISONS = 12
STOP_COMPARISONS = 20
CANNOT_FIT_R2 = 0.5
MAIN = ("linear_fixed", "linear_inferred", "ideal_inferred", "mixed_inferred")
TARGETS = {  # (top-1 >=, median alignment >=, regret <=)
    "linear_fixed": (0.46, 0.845, 0.068),
    "linear_inferred": (0.46, 0.80, 0.070),
    "ideal_inferred": (0.40, None, 0.12),
    "mixed_inferred": (0.42, None, 0.10),
}
#: Reproduction on seed 0: (top-1, median alignment, regret) of the linear model and of APReL's
#: settings as first recorded, printed beside this run's for comparison. They depend on the
#: machine's BLAS kernels, so another machine may differ in the last digits; the result files
#: in bench/results/ say which machine gave which.
RECORDED = {"linear, beta 5": (0.495, 0.864, 0.059), "aprel": (0.380, 0.845, 0.083)}
STOP_RULES = (
    *(StopRule(expected_regret=t, min_comparisons=6, max_comparisons=20) for t in (0.03, 0.05)),
    *(StopRule(expected_regret=t, min_comparisons=4, max_comparisons=16) for t in (0.05, 0.08)),
    *(StopRule(p_best=t, min_comparisons=4, max_comparisons=16) for t in (0.35, 0.4, 0.45, 0.5)),
    AUTO_STOP,
    *(StopRule(p_best=t, min_comparisons=6, max_comparisons=20) for t in (0.6, 0.7)),
    StopRule(expected_regret=0.05, min_comparisons=6, max_comparisons=12),
    # bench/studies/tuning.py's choice from its grid of both thresholds (fewest walked on the
    # tuning seeds)
    StopRule(p_best=0.475, expected_regret=0.065, min_comparisons=4, max_comparisons=15),
)


@dataclass(frozen=True)
class Runs:
    """Traces per condition and seed, of the default learner and of the linear model."""

    default: dict[str, dict[int, Traces]]
    linear: dict[str, dict[int, Traces]]


def _parse() -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--participants", type=int, default=None)
    parser.add_argument("--seeds", default=",".join(map(str, REPORT_SEEDS)))
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--cache", type=Path, default=None)
    args = parser.parse_args()
    if args.quick:
        args.seeds = ",".join(map(str, REPORT_SEEDS[:2]))
    args.participants = args.participants or (8 if args.quick else 200)
    return args


def _reproduction(spec: ProtocolSpec, args: argparse.Namespace) -> dict[str, Any]:
    """Section 1: the linear model and APReL's settings on seed 0."""
    print("## Reproduction: seed 0, the figures of the learner before the other models\n")
    print("| run | top-1 | median alignment | mean regret | recorded |\n|---|---|---|---|---|")
    results = {}
    base = SimulationConfig(protocol=spec, participants=args.participants, seed=0, jobs=args.jobs)
    runs = {
        "linear, beta 5": replace(base, model="linear", model_beta=5.0),
        "linear, beta inferred": replace(base, model="linear", model_beta=None),
        "aprel": replace(base, mode="aprel", model_beta=5.0),
    }
    for label, config in runs.items():
        last = simulate(config).per_comparison[COMPARISONS - 1]
        figures = (last.top1_rate, last.alignment_median, last.regret_mean)
        recorded = RECORDED.get(label)
        note = "" if recorded is None else " / ".join(f"{v:.3f}" for v in recorded)
        print(f"| {label} | {figures[0]:.3f} | {figures[1]:.3f} | {figures[2]:.3f} | {note} |")
        results[label] = dict(zip(("top1", "alignment", "regret"), figures, strict=True))
    print()
    return results


def _collect(spec: ProtocolSpec, args: argparse.Namespace, seeds: list[int]) -> Runs:
    base = SimulationConfig(
        protocol=spec, participants=args.participants, comparisons=STOP_COMPARISONS, jobs=args.jobs
    )
    linear = replace(base, comparisons=COMPARISONS, model="linear")
    # the default learner's first 12 comparisons are the linear model's when auto is linear
    same = spec.learning.resolved_model.value == "linear"
    runs = Runs({}, {})
    for key in ("linear_fixed", "linear_inferred", "ideal_inferred"):
        condition = CONDITIONS[key]
        runs.default[key] = condition_traces(base, condition, seeds, args.cache, _progress)
        runs.linear[key] = (
            runs.default[key]
            if same
            else condition_traces(linear, condition, seeds, args.cache, _progress)
        )
    for group, config in ((runs.default, base), (runs.linear, linear)):
        group["mixed_inferred"] = {
            seed: mixed_traces(
                group["linear_inferred"][seed],
                group["ideal_inferred"][seed],
                replace(config, seed=seed),
            )
            for seed in seeds
        }
    return runs


def _progress(line: str) -> None:
    print(f"[{time.strftime('%H:%M:%S')}]{line}", flush=True)


def _meets(value: tuple[float, float], target: float | None, higher: bool) -> str:
    if target is None or not math.isfinite(value[0]):
        return ""
    return " ok" if (value[0] >= target if higher else value[0] <= target) else " MISSED"


def _main_table(runs: Runs) -> dict[str, Any]:
    """Section 2."""
    print("## After 12 comparisons (mean over seeds, standard error)\n")
    print("| participants | learner | top-1 | median alignment | mean regret | target |")
    print("|---|---|---|---|---|---|")
    results: dict[str, Any] = {}
    for key in MAIN:
        label = CONDITIONS[key].label if key in CONDITIONS else "half linear, half ideal-point"
        top1_target, alignment_target, regret_target = TARGETS[key]
        target = f">= {top1_target} / " + (
            f">= {alignment_target} / " if alignment_target else "- / "
        )
        results[key] = {}
        for name, group in (("default", runs.default), ("linear model", runs.linear)):
            figures = over_seeds(group[key], COMPARISONS)
            marks = ""
            if name == "default":
                marks = (
                    _meets(figures["top1"], top1_target, True)
                    + _meets(figures["alignment"], alignment_target, True)
                    + _meets(figures["regret"], regret_target, False)
                )
            print(
                f"| {label} | {name} | {cell(figures['top1'])} | {cell(figures['alignment'])} | "
                f"{cell(figures['regret'])} | {target}<= {regret_target}{marks} |",
                flush=True,
            )
            results[key][name] = {k: {"mean": v[0], "se": v[1]} for k, v in figures.items()}
    print()
    return results


def _calibration_tables(runs: Runs) -> dict[str, Any]:
    """Section 3."""
    print("## Calibration of the default learner after 12 comparisons (all seeds pooled)\n")
    results = {}
    for key in MAIN:
        rows = calibration(pooled(runs.default[key]), COMPARISONS)
        gap = worst_gap(rows)
        floor = calibrated_worst_gap(pooled(runs.default[key]), COMPARISONS)
        label = CONDITIONS[key].label if key in CONDITIONS else "half linear, half ideal-point"
        print(
            f"{label}: worst gap {gap:.3f} over bins of >= {MIN_BIN} (target <= 0.07; a "
            f"perfectly calibrated learner's worst gap on these claims: {floor:.3f}, 95 %)\n"
        )
        print("| P(best) | participants | claimed | observed (binomial se) | gap |")
        print("|---|---|---|---|---|")
        for row in rows:
            se = math.sqrt(
                max(row["observed"] * (1 - row["observed"]), 1e-12) / row["participants"]
            )
            print(
                f"| {row['bin']} | {row['participants']} | {row['predicted']:.3f} | "
                f"{row['observed']:.3f} ({se:.3f}) | {row['gap']:+.3f} |"
            )
        print()
        traces = pooled(runs.default[key])
        claimed = np.array([t.p_best_preferred[COMPARISONS - 1] for t in traces])
        hits = np.array([t.top1[COMPARISONS - 1] for t in traces], dtype=float)
        tests = calibration_report(claimed, hits)
        slope, hl = tests["recalibration"], tests["hosmer_lemeshow"]
        print(
            f"\nrecalibration slope {slope['slope']:.2f} (95 % {slope['slope_low']:.2f} to "
            f"{slope['slope_high']:.2f}; 1 if calibrated), Hosmer-Lemeshow p {hl['p']:.3f}; "
            "reliability with 95 % bootstrap intervals:\n"
        )
        print_reliability(tests["bins"])
        print()
        results[key] = {
            "worst_gap": gap,
            "calibrated_worst_gap_95": floor,
            "bins": rows,
            "tests": tests,
        }
    return results


def _fit_check(runs: Runs) -> dict[str, Any]:
    """Section 4."""
    linear = pooled(runs.linear["linear_inferred"])
    ideal = pooled(runs.linear["ideal_inferred"])
    cannot = [t for t in ideal if t.linear_fit < CANNOT_FIT_R2]
    shares = {
        "false_alarms_linear": _flagged(linear),
        "ideal_linear_cannot_fit": _flagged(cannot),
        "ideal_all": _flagged(ideal),
    }
    print("## Fit check of the linear model after 12 comparisons (beta inferred)\n")
    print("| participants | count | flagged (target) |\n|---|---|---|")
    print(f"| linear | {len(linear)} | {shares['false_alarms_linear']:.3f} (<= 0.10) |")
    print(
        f"| ideal-point, linear fit R^2 < {CANNOT_FIT_R2} | {len(cannot)} | "
        f"{shares['ideal_linear_cannot_fit']:.3f} (>= 0.80) |"
    )
    print(f"| ideal-point, all | {len(ideal)} | {shares['ideal_all']:.3f} |\n")
    return shares | {"cannot_fit_count": len(cannot)}


def _flagged(traces: list[ParticipantTrace]) -> float:
    return float(np.mean([t.misfit[COMPARISONS - 1] for t in traces])) if traces else math.nan


def stop_outcome(trace: ParticipantTrace, rule: StopRule) -> tuple[int, bool, float]:
    """(comparisons walked, top-1, regret) of ``trace`` (an unstopped run) under ``rule``,
    decided by the learner's own rule on the P(best) and expected regret it recorded."""
    for k in range(1, len(trace.top1) + 1):
        decision = rule.decide(
            k,
            float(trace.p_best_preferred[k - 1]),
            float(trace.expected_regret[k - 1]),
            COMPARISONS,
        )
        if decision.stop:
            return k, bool(trace.top1[k - 1]), float(trace.regret[k - 1])
    k = len(trace.top1)
    return k, bool(trace.top1[k - 1]), float(trace.regret[k - 1])


Figure = tuple[float, float]  # mean over seeds, standard error


def stopped_figures(per_seed: dict[int, Traces], rule: StopRule) -> tuple[Figure, Figure, Figure]:
    """Comparisons walked, top-1 and mean regret under ``rule`` (:func:`stop_outcome` of each
    unstopped run), each as the mean over seeds and its standard error."""
    outcomes = [
        np.array([stop_outcome(t, rule) for t in traces], dtype=float)
        for traces in per_seed.values()
    ]
    walked, top1, regret = (
        mean_se([float(o[:, column].mean()) for o in outcomes]) for column in range(3)
    )
    return walked, top1, regret


def _stopping(runs: Runs) -> dict[str, Any]:
    """Section 5."""
    print(
        f"## Stopping: the default learner, up to {STOP_COMPARISONS} comparisons "
        "(mean over seeds, standard error)\n"
    )
    print(
        "| participants | rule | comparisons walked | top-1 | mean regret |\n|---|---|---|---|---|"
    )
    results: dict[str, Any] = {}
    for key in MAIN:
        label = CONDITIONS[key].label if key in CONDITIONS else "half linear, half ideal-point"
        per_seed = runs.default[key]
        fixed = over_seeds(per_seed, COMPARISONS)
        print(f"| {label} | fixed 12 | 12 | {cell(fixed['top1'])} | {cell(fixed['regret'])} |")
        results[key] = {"fixed": {"top1": fixed["top1"], "regret": fixed["regret"]}}
        rules = STOP_RULES if key.startswith("linear") else (AUTO_STOP,)
        for rule in rules:
            walked, top1, regret = stopped_figures(per_seed, rule)
            name = rule_name(rule) + (" (auto)" if rule == AUTO_STOP else "")
            print(f"| {label} | {name} | {cell(walked, 2)} | {cell(top1)} | {cell(regret)} |")
            results[key][name] = {"walked": walked, "top1": top1, "regret": regret}
    print()
    return results


def rule_name(rule: StopRule) -> str:
    """A rule in a table's words, e.g. 'P(best) >= 0.45, 8-16' or 'P(best) >= 0.45 or
    expected regret <= 0.05, 4-15'."""
    thresholds = []
    if rule.p_best is not None:
        thresholds.append(f"P(best) >= {rule.p_best:g}")
    if rule.expected_regret is not None:
        thresholds.append(f"expected regret <= {rule.expected_regret:g}")
    return f"{' or '.join(thresholds)}, {rule.min_comparisons}-{rule.max_comparisons}"


def _speed(spec: ProtocolSpec, args: argparse.Namespace) -> dict[str, float]:
    """Section 6."""
    counts = (3, 1) if args.quick else (20, 3)
    speed = {}
    for name, model in (("default", None), ("linear model", "linear")):
        for size, count in zip((40, 1000), counts, strict=True):
            config = SimulationConfig(
                protocol=spec,
                participants=count,
                seed=1,
                comparisons=COMPARISONS,
                batch_size=size,
                model=model,
                model_beta=None,
                jobs=1,
            )
            traces = run_traces(config, None)
            times = np.concatenate([t.update_ms + t.query_ms for t in traces])
            speed[f"{name}_{size}"] = float(np.median(times))
    print("## Update + query, median per comparison (one process, beta inferred)\n")
    for name in ("default", "linear model"):
        print(
            f"- {name}: {speed[f'{name}_40']:.1f} ms for 40 profiles, "
            f"{speed[f'{name}_1000']:.1f} ms for 1,000 (targets <= 50 ms, <= 1000 ms)"
        )
    print()
    return speed


def main() -> None:
    args = _parse()
    seeds = [int(seed) for seed in args.seeds.split(",")]
    spec = load_protocol(default_protocol_path())
    started = time.perf_counter()
    settings = spec.learning
    print(
        f"{args.participants} participants x report seeds {seeds}, true beta 5, protocol "
        f"{spec.name}; default learner: model {settings.model.value} "
        f"({settings.resolved_model.value}), acquisition {settings.acquisition}, "
        f"jobs {args.jobs}, load average {os.getloadavg()[0]:.1f}\n"
    )
    results: dict[str, Any] = {"reproduction": _reproduction(spec, args)}
    runs = _collect(spec, args, seeds)
    results["targets"] = _main_table(runs)
    results["calibration"] = _calibration_tables(runs)
    results["fit_check"] = _fit_check(runs)
    results["stopping"] = _stopping(runs)
    results["speed_ms"] = _speed(spec, args)
    print(
        f"total {time.perf_counter() - started:.0f} s, load average now "
        f"{os.getloadavg()[0]:.1f} (timings grow with other processes' load)"
    )
    summary = {"participants": args.participants, "seeds": seeds, **results}
    print(json.dumps(finite(summary)))


if __name__ == "__main__":
    main()
