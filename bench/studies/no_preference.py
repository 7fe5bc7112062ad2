"""Does the learner know when the answers carry no preference? (docs/learner.md)

Runs the paper's protocol (linear model, beta inferred, no stopping, up to 16 comparisons,
AUTO_STOP's maximum) with the no-preference component at the reference prior pi0 = 0.5 on
these participants:

- ``random``: answers that carry no preference (true beta 1e-6, a coin flip per answer);
- ``linear5`` / ``linear2``: linear people of true beta 5 / 2;
- ``bias03`` / ``bias1``: linear people of beta 5 with a position bias of 0.3 / 1.0 (utility
  the second-walked profile gets; the order of each pair is randomized);
- ``ideal``: ideal-point people of beta 5;
- ``linear5_ob`` / ``random_ob`` / ``bias03_ob`` / ``bias1_ob``: the same people, the learner
  inferring an order bias (``learning.order_bias: 0.5``);
- ``bias03_oracle`` / ``bias1_oracle``: the same people, the learner told their true order
  bias (``learning.order_bias_mean`` 0.3 / 1.0 with ``order_bias`` 0: b known, belief.py), the
  bound of what the answers support when nothing about the bias needs learning.

Neither the queries nor the preferred profile depend on pi0 (nopreference.py), and
P(no preference) for any other prior follows exactly from the one recorded at 0.5
(logit P0 = logit pi0 + log Z0 / Z), so every prior of PRIORS, and pi0 = 0 (the learner of
before), is evaluated on the same runs: the mean claimed P(best) of the preferred profile
after 12 comparisons, the share of sessions ``stop: auto`` ends by comparison 12 (with the
no-preference guard of stopping.py), top-1 and regret under ``stop: auto`` and under
PLANNABLE_STOP (with the comparisons each walks: mean, and pooled median, 90th percentile and
maximum), and the share
flagged after 12 by the fit check (Z0 / Z >= NO_PREFERENCE_BAYES_FACTOR, the predictive
check z <= -z* for each z* of Z_THRESHOLDS, the family Bayes factor >= MISFIT_BAYES_FACTOR).
Then the calibration of the default learner's claims on linear5 pooled (calibration.py).
Mean over seeds (standard error across seeds). Writes its figures as JSON to
bench/results/no_preference-<date>.json.

    python -m bench.studies.no_preference [--seeds 21,22] [--participants 40] [--jobs 1]
                                          [--conditions random,linear5,...] [--cache DIR] [--quick]
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import json
import math
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from bench.results import machine
from bench.studies.calibration import calibration_report, print_reliability
from bench.studies.common import TUNING_SEEDS, Traces, finite, mean_se, run_traces
from prefex_cli import __version__
from prefex_cli.learning.fit import MISFIT_BAYES_FACTOR, NO_PREFERENCE_BAYES_FACTOR
from prefex_cli.learning.stopping import (
    AUTO_STOP,
    NO_PREFERENCE_STOP,
    NO_STOP,
    PLANNABLE_STOP,
    StopRule,
)
from prefex_cli.protocol import load_protocol
from prefex_cli.simulate import ParticipantTrace, SimulationConfig

COMPARISONS = 12
REFERENCE_PRIOR = 0.5
PRIORS = (0.0, 0.5, 0.7, 0.8, 0.9)
Z_THRESHOLDS = (1.5, 2.0, 2.5)
RESULTS = Path(__file__).parents[1] / "results"
PROTOCOL = Path(__file__).parents[2] / "prefex_cli" / "protocols" / "ramella2024.yaml"
CONDITIONS: dict[str, dict[str, Any]] = {
    "random": {"beta": 1e-6},
    "linear5": {"beta": 5.0},
    "linear2": {"beta": 2.0},
    "bias03": {"beta": 5.0, "position_bias": 0.3},
    "bias1": {"beta": 5.0, "position_bias": 1.0},
    "ideal": {"beta": 5.0, "preference": "ideal"},
    # beta known (5): log Z0 / Z is then the Neyman-Pearson statistic of "a coin-flipper"
    # against "a linear person of beta 5" on the pairs asked (bench/studies/fit_power.py's argument)
    "random_known": {"beta": 1e-6, "model_beta": 5.0},
    "linear5_known": {"beta": 5.0, "model_beta": 5.0},
    # the learner infers an order bias (learning.order_bias: ORDER_BIAS, belief.py)
    "linear5_ob": {"beta": 5.0, "learning": {"order_bias": 0.5}},
    "random_ob": {"beta": 1e-6, "learning": {"order_bias": 0.5}},
    "bias03_ob": {"beta": 5.0, "position_bias": 0.3, "learning": {"order_bias": 0.5}},
    "bias1_ob": {"beta": 5.0, "position_bias": 1.0, "learning": {"order_bias": 0.5}},
    # the oracle: the learner told the people's true order bias (learning.order_bias_mean with
    # order_bias 0: b known and fixed, belief.py), the same people and answers as bias03 / bias1;
    # what the answers support when nothing about the bias needs learning
    "bias03_oracle": {"beta": 5.0, "position_bias": 0.3, "learning": {"order_bias_mean": 0.3}},
    "bias1_oracle": {"beta": 5.0, "position_bias": 1.0, "learning": {"order_bias_mean": 1.0}},
}
#: (detected, fit) population pairs of the ROC section.
ROC_PAIRS = (
    ("random", "linear5"),
    ("random_known", "linear5_known"),
    ("bias1", "linear5"),
    ("ideal", "linear5"),
)
FALSE_ALARMS = (0.05, 0.10)
FACTORS = (1.5, 2.0, 3.0, 4.0)
GUARDS = (0.05, 0.2, 0.35, 0.5, 1.01)  # 1.01: no guard
#: The priors of the trade-off section (prior_tradeoff): what random answerers claim and what
#: linear people lose as pi0 grows, on the same runs.
TRADEOFF_PRIORS = (*(round(0.5 + 0.02 * i, 2) for i in range(25)), 0.99)
TRADEOFF_KEYS = ("p_best_claimed_12", "p_no_preference_12", "stopped_by_12", "auto_walked",
                 "auto_top1", "auto_regret", "flag_all_2")  # fmt: skip
#: The width of the recalibration slope's 95 % interval issue 29 asks for.
SLOPE_WIDTH = 0.2


def _logit(p: np.ndarray | float) -> np.ndarray:
    p = np.clip(np.asarray(p, dtype=float), 1e-300, 1 - 1e-16)
    return np.asarray(np.log(p) - np.log1p(-p))


def at_prior(trace: ParticipantTrace, prior: float, profiles: int) -> tuple[np.ndarray, np.ndarray]:
    """(P(no preference), claimed P(best) of the preferred profile) per comparison at prior
    ``prior`` (0: the component off), from a trace recorded at REFERENCE_PRIOR."""
    assert trace.no_preference is not None
    recorded = np.asarray(trace.no_preference, dtype=float)
    plain = (trace.p_best_preferred - recorded / profiles) / (1.0 - recorded)
    if prior <= 0:
        return np.zeros_like(recorded), plain
    log_ratio = _logit(recorded) - _logit(REFERENCE_PRIOR)  # log Z0 / Z
    chance = 1.0 / (1.0 + np.exp(-(_logit(prior) + log_ratio)))
    return chance, (1.0 - chance) * plain + chance / profiles


def stop_outcome(
    trace: ParticipantTrace,
    rule: StopRule,
    chance: np.ndarray,
    claimed: np.ndarray,
    guard: float = NO_PREFERENCE_STOP,
) -> tuple[int, bool, float]:
    """(comparisons walked, top-1, regret) under ``rule`` (bench.studies.learning's stop_outcome)
    with the no-preference guard at ``guard`` (stopping.py's NO_PREFERENCE_STOP by default)."""
    limit = rule.limit(COMPARISONS)
    for k in range(1, len(trace.top1) + 1):
        decision = rule.decide(
            k, float(claimed[k - 1]), float(trace.expected_regret[k - 1]), COMPARISONS
        )
        held = limit is not None and k < limit and chance[k - 1] >= guard
        if decision.stop and not held:
            return k, bool(trace.top1[k - 1]), float(trace.regret[k - 1])
    k = len(trace.top1)
    return k, bool(trace.top1[k - 1]), float(trace.regret[k - 1])


def figures(traces: Traces, prior: float, profiles: int) -> dict[str, float]:
    """One seed's figures at ``prior``."""
    k = COMPARISONS - 1
    rows = []
    for trace in traces:
        chance, claimed = at_prior(trace, prior, profiles)
        walked, top1, regret = stop_outcome(trace, AUTO_STOP, chance, claimed)
        family = bool(trace.bayes_factor[k] >= MISFIT_BAYES_FACTOR)
        assert trace.no_preference is not None
        log_factor = float(_logit(trace.no_preference[k]) - _logit(REFERENCE_PRIOR))
        nopref = bool(prior > 0 and log_factor >= math.log(NO_PREFERENCE_BAYES_FACTOR))
        assert trace.predictive_z is not None
        row = {
            "p_best_claimed_12": float(claimed[k]),
            "p_no_preference_12": float(chance[k]),
            "stopped_by_12": float(walked <= COMPARISONS),
            "auto_walked": float(walked),
            "auto_top1": float(top1),
            "auto_regret": regret,
            "top1_12": float(trace.top1[k]),
            "regret_12": float(trace.regret[k]),
            "flag_family": float(family),
            "flag_no_preference": float(nopref),
            "flag_no_preference_or_family": float(nopref or family),
            # the recorded misfit column; bench.studies.common.run_traces recomputes it from the
            # family Bayes factor (reflagged), so it is the family flag, not the order flag
            "flag_runtime": float(trace.misfit[k]),
        }
        for z in Z_THRESHOLDS:
            predictive = bool(trace.predictive_z[k] <= -z)
            row[f"flag_predictive_{z:g}"] = float(predictive)
            row[f"flag_all_{z:g}"] = float(nopref or family or predictive)
        for factor in FACTORS:
            row[f"flag_bf_{factor:g}"] = float(log_factor >= math.log(factor))
        walked_p, top1_p, regret_p = stop_outcome(trace, PLANNABLE_STOP, chance, claimed)
        row["plannable_walked"] = float(walked_p)
        row["plannable_top1"] = float(top1_p)
        row["plannable_regret"] = regret_p
        for guard in GUARDS:
            walked_g, top1_g, regret_g = stop_outcome(trace, AUTO_STOP, chance, claimed, guard)
            row[f"stopped_by_12_guard_{guard:g}"] = float(walked_g <= COMPARISONS)
            row[f"auto_walked_guard_{guard:g}"] = float(walked_g)
            row[f"auto_top1_guard_{guard:g}"] = float(top1_g)
            row[f"auto_regret_guard_{guard:g}"] = regret_g
        rows.append(row)
    return {name: float(np.mean([r[name] for r in rows])) for name in rows[0]}


def walked_distribution(
    per_seed: dict[int, Traces], prior: float, profiles: int, rule: StopRule = AUTO_STOP
) -> dict[str, float]:
    """Median, 90th percentile and maximum of the comparisons ``rule`` walks (pooled)."""
    walked = []
    for traces in per_seed.values():
        for trace in traces:
            chance, claimed = at_prior(trace, prior, profiles)
            walked.append(stop_outcome(trace, rule, chance, claimed)[0])
    array = np.array(walked, dtype=float)
    return {
        "median": float(np.median(array)),
        "p90": float(np.quantile(array, 0.9)),
        "max": float(array.max()),
    }


def _parse() -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", default=",".join(map(str, TUNING_SEEDS[:2])))
    parser.add_argument("--participants", type=int, default=40)
    parser.add_argument("--jobs", type=int, default=1)
    parser.add_argument("--conditions", default=",".join(CONDITIONS))
    parser.add_argument("--cache", type=Path, default=None)
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args()
    if args.quick:
        args.participants, args.seeds = 6, str(TUNING_SEEDS[0])
    return args


def main() -> None:
    args = _parse()
    seeds = [int(s) for s in args.seeds.split(",")]
    names = args.conditions.split(",")
    spec = load_protocol(PROTOCOL)
    spec = replace(spec, learning=replace(spec.learning, no_preference=REFERENCE_PRIOR))
    started = time.perf_counter()
    base = SimulationConfig(
        protocol=spec,
        participants=args.participants,
        comparisons=AUTO_STOP.max_comparisons,
        model_beta=None,
        model="linear",
        stop=NO_STOP,
        jobs=args.jobs,
    )
    profiles = base.profile_count
    print(f"{args.participants} participants x seeds {seeds}, linear model, beta inferred\n")
    results: dict[str, Any] = {}
    pooled_linear: list[ParticipantTrace] = []
    last_traces: dict[str, list[ParticipantTrace]] = {}
    for name in names:
        fields = dict(CONDITIONS[name])
        learning = fields.pop("learning", {})
        config = replace(base, **fields)
        if learning:
            changed = replace(spec.learning, **learning)
            config = replace(config, protocol=replace(spec, learning=changed))
        per_seed = {seed: run_traces(replace(config, seed=seed), args.cache) for seed in seeds}
        print(f"[{time.strftime('%H:%M:%S')}] {name} done", flush=True)
        last_traces[name] = [t for traces in per_seed.values() for t in traces]
        if name == "linear5":
            pooled_linear = [t for traces in per_seed.values() for t in traces]
        results[name] = {}
        for prior in PRIORS:
            per = [figures(traces, prior, profiles) for traces in per_seed.values()]
            results[name][f"prior_{prior:g}"] = {
                key: mean_se([f[key] for f in per]) for key in per[0]
            } | {
                "auto_walked_distribution": walked_distribution(per_seed, prior, profiles),
                "plannable_walked_distribution": walked_distribution(
                    per_seed, prior, profiles, PLANNABLE_STOP
                ),
            }
    _print(results)
    results["roc"] = _roc(last_traces)
    if "random" in last_traces and "linear5" in last_traces:
        results["prior_tradeoff"] = prior_tradeoff(
            {name: _per_seed(last_traces[name], seeds) for name in ("random", "linear5")},
            profiles,
        )
    if pooled_linear:
        calibrations = {}
        for prior in (0.0, REFERENCE_PRIOR):
            claimed = np.array(
                [at_prior(t, prior, profiles)[1][COMPARISONS - 1] for t in pooled_linear]
            )
            hits = np.array([t.top1[COMPARISONS - 1] for t in pooled_linear], dtype=float)
            calibrations[f"prior_{prior:g}"] = calibration_report(claimed, hits)
            calibrations[f"prior_{prior:g}"]["slope_width"] = slope_width(
                calibrations[f"prior_{prior:g}"]["recalibration"], len(claimed)
            )
            print(f"\nreliability, linear5 pooled, prior {prior:g}:")
            print_reliability(calibrations[f"prior_{prior:g}"]["bins"])
            print(f"calibration, linear5 pooled, prior {prior:g}: " + json.dumps(
                {k: v for k, v in calibrations[f"prior_{prior:g}"].items() if k != "bins"}
            ))  # fmt: skip
        results["calibration_linear5"] = calibrations
    document = {
        "command": "python -m bench.studies.no_preference " + " ".join(sys.argv[1:]),
        "seeds": seeds,
        "participants_per_seed": args.participants,
        "date": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "seconds": round(time.perf_counter() - started, 1),
        "note": "figures are [mean over seeds, standard error across seeds]",
        "figures": finite(results),
    }
    out = (
        args.out or RESULTS / f"no_preference-{time.strftime('%Y%m%d-%H%M%S', time.gmtime())}.json"
    )
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(kept(out) | document, indent=1) + "\n")
    print(f"\nwritten {out} ({document['seconds']:.0f} s)")


def kept(out: Path) -> dict[str, Any]:
    """What a result file says that a run does not measure (its place and heading on the
    evaluation page, the write-up and how the page shows the figures), kept when the run
    rewrites the file, with this run's machine and prefex version (as bench/results.py
    ``record`` writes them)."""
    previous = json.loads(out.read_text()) if out.exists() else {}
    commit = subprocess.run(
        ["git", "rev-parse", "--short", "HEAD"], cwd=Path(__file__).parent, capture_output=True,
        text=True, check=False,
    ).stdout.strip()  # fmt: skip
    keys = ("order", "title", "finding", "list_figures", "table")
    return {key: previous[key] for key in keys if key in previous} | {
        "machine": machine(),
        "prefex": f"{__version__} at {commit}",
    }


def slope_width(recalibration: dict[str, float], participants: int) -> dict[str, float]:
    """The recalibration slope's 95 % interval width, and the participants an interval of
    SLOPE_WIDTH would need (the width falls as 1 / sqrt(n): n (width / SLOPE_WIDTH)^2)."""
    width = recalibration["slope_high"] - recalibration["slope_low"]
    return {
        "width": width,
        "target": SLOPE_WIDTH,
        f"participants_for_{SLOPE_WIDTH:g}": participants * (width / SLOPE_WIDTH) ** 2,
    }


def _per_seed(traces: list[ParticipantTrace], seeds: list[int]) -> list[list[ParticipantTrace]]:
    """The pooled traces of a condition split back into its seeds (run in seed order)."""
    size = len(traces) // len(seeds)
    return [traces[i * size : (i + 1) * size] for i in range(len(seeds))]


def prior_tradeoff(
    per_seed: dict[str, list[list[ParticipantTrace]]], profiles: int
) -> dict[str, Any]:
    """For each prior of TRADEOFF_PRIORS, TRADEOFF_KEYS of random answerers and of linear
    people (mean over seeds, se across seeds), and the smallest prior at which random
    answerers' mean claimed P(best) after 12 is at most 0.06 (issue 29's target), with what
    linear people claim, walk and reach there."""
    rows: dict[str, Any] = {}
    for prior in TRADEOFF_PRIORS:
        row = {}
        for name, seeds in per_seed.items():
            per = [figures(tuple(traces), prior, profiles) for traces in seeds]
            row[name] = {key: mean_se([f[key] for f in per]) for key in TRADEOFF_KEYS}
        rows[f"{prior:g}"] = row
    reaching = [
        p for p in TRADEOFF_PRIORS if rows[f"{p:g}"]["random"]["p_best_claimed_12"][0] <= 0.06
    ]
    first = reaching[0] if reaching else None
    return {
        "priors": rows,
        "smallest_prior_random_claim_0.06": first,
        "at_smallest": None if first is None else rows[f"{first:g}"],
    }


def _roc(traces: dict[str, list[ParticipantTrace]]) -> dict[str, Any]:
    """Detection of one population at the false-alarm rates FALSE_ALARMS on another (the
    threshold chosen on the fit population itself: the best any threshold on that statistic
    could do), for log Z0 / Z (the no-preference Bayes factor) and for -z (the predictive
    check), after 12 comparisons, pooled over seeds, with binomial standard errors."""
    k = COMPARISONS - 1
    statistics = {
        "log_bf_no_preference": lambda t: _logit(t.no_preference[k]) - _logit(REFERENCE_PRIOR),
        "minus_predictive_z": lambda t: -float(t.predictive_z[k]),
    }
    out: dict[str, Any] = {}
    print("\n| detected | against | statistic | false alarms | detected (se) | AUC |")
    print("|---|---|---|---|---|---|")
    for detected, fit in ROC_PAIRS:
        if detected not in traces or fit not in traces:
            continue
        for name, statistic in statistics.items():
            positive = np.array([float(statistic(t)) for t in traces[detected]])
            negative = np.array([float(statistic(t)) for t in traces[fit]])
            auc = float(np.mean(positive[:, None] > negative[None, :]))
            auc += 0.5 * float(np.mean(positive[:, None] == negative[None, :]))
            rows = {}
            for rate in FALSE_ALARMS:
                threshold = float(np.quantile(negative, 1.0 - rate))
                power = float(np.mean(positive > threshold))
                se = math.sqrt(power * (1 - power) / len(positive))
                rows[f"{rate:g}"] = {"threshold": threshold, "detected": power, "se": se}
                print(
                    f"| {detected} | {fit} | {name} | {rate:g} | {power:.3f} ({se:.3f}) | "
                    f"{auc:.3f} |"
                )
            out[f"{detected}_vs_{fit}_{name}"] = {"auc": auc, "at_false_alarms": rows}
    return out


def _print(results: dict[str, Any]) -> None:
    keys = (
        "p_best_claimed_12", "p_no_preference_12", "stopped_by_12", "auto_top1", "auto_regret",
        "top1_12", "regret_12", "flag_family", "flag_no_preference_or_family",
        "flag_predictive_2", "flag_all_2", "flag_runtime",
    )  # fmt: skip
    print("| condition | prior | " + " | ".join(keys) + " | auto walked median/p90/max |")
    print("|---" * (len(keys) + 3) + "|")
    for name, per_prior in results.items():
        for prior, values in per_prior.items():
            cells = [
                f"{values[k][0]:.3f} ({values[k][1]:.3f})"
                if math.isfinite(values[k][1])
                else f"{values[k][0]:.3f}"
                for k in keys
            ]
            d = values["auto_walked_distribution"]
            print(
                f"| {name} | {prior} | " + " | ".join(cells)
                + f" | {d['median']:g}/{d['p90']:g}/{d['max']:g} |"
            )  # fmt: skip


if __name__ == "__main__":
    main()
