"""Stopping by the value of the next answer, against the threshold rules, on the tuning seeds.

The threshold rules (bench/studies/tuning.py) stop on the preferred profile's P(best) and expected
regret. These rules stop on what the next comparison is worth instead
(prefex_cli/learning/value.py), computed after every answer for the pair the learner would
ask next:

- ``unchanged``: no answer to the next pair changes the preferred profile (and, in
  ``unchanged and P(best) >= p``, the preferred profile's P(best) is at least p);
- ``KG <= t``: the one-step knowledge gradient of the expected regret of the choice
  (its expected reduction by the next answer) is at most t;
- ``KG* <= t``: the most expected regret one comparison can buy when the pair is asked up to
  8 times (KG(*), the fix for the one-step gradient's blindness to answers that only move
  the choice together);
- ``KG* <= t or P(best) >= p``: either.

Each with a minimum and a maximum of comparisons, applied afterwards to runs of the default
learner up to 20 comparisons (linear people, beta 5 known and inferred), like
bench/studies/tuning.py; the same choice criterion: the rule that reaches fixed-12's top-1 and
regret on both conditions (mean over the seeds) in the fewest comparisons walked on average. The
threshold rules are evaluated on the same participants for comparison. The runs are new simulations
(the value is not in bench/studies/common.py's traces, and slow to compute); ``--cache DIR`` keeps
them per condition, seed and participant range.

    python -m bench.studies.stop_value [--quick] [--seeds 21,...] [--participants N] [--chunk N]
                                       [--cache DIR]

``--chunk``: participants per cache file; with at least two chunks, each family's rule is
also chosen on the first chunk of every seed and checked on the other participants.

Ends with one line of JSON.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import hashlib
import itertools
import json
import pickle
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from bench.studies.common import CONDITIONS, TUNING_SEEDS, cell, finite, mean_se
from bench.studies.learning import COMPARISONS, STOP_COMPARISONS, rule_name
from bench.studies.tuning import grid as threshold_grid
from prefex_cli.cli.common import default_protocol_path
from prefex_cli.learning.learner import Learner
from prefex_cli.learning.stopping import AUTO_STOP, StopRule
from prefex_cli.learning.value import next_answer_value
from prefex_cli.protocol import load_protocol
from prefex_cli.simulate import SimulationConfig, run_participant

KEYS = ("linear_fixed", "linear_inferred")
COLUMNS = ("top1", "regret", "p_best", "expected_regret", "kg", "kg_star", "can_change")
#: bench/studies/tuning.py's choice from its grid of thresholds, on the same participants.
GRID_CHOICE = StopRule(p_best=0.475, expected_regret=0.065, min_comparisons=4, max_comparisons=15)
KG_THRESHOLDS = (0.001, 0.002, 0.003, 0.005, 0.0075, 0.01, 0.015)
P_BEST_THRESHOLDS = (0.45, 0.5, 0.55, 0.6)
UNCHANGED_P_BEST = (0.3, 0.35, 0.4, 0.45, 0.5)
FAMILIES = ("thresholds", "unchanged", "unchanged and P(best)", "KG", "KG*", "KG* or P(best)")
MIN_COMPARISONS = (2, 4, 6, 8)
MAX_COMPARISONS = (12, 14, 16, 18, 20)

Columns = dict[str, NDArray[np.float64]]  # name -> (participants, K)


def _participant(config: SimulationConfig, index: int) -> dict[str, list[float]]:
    """One participant's columns; the value is computed on the linear belief (the default
    learner's model, ``auto``, is the linear one)."""
    values: dict[str, list[float]] = {"kg": [], "kg_star": [], "can_change": []}

    def observe(learner: Learner) -> None:
        w, beta, weights = learner.belief.samples()
        value = next_answer_value(
            w @ learner.features.T, weights, beta, learner.next_query(), by_mean_reward=True
        )
        values["kg"].append(value.regret_reduction)
        values["kg_star"].append(value.regret_reduction_per_answer)
        values["can_change"].append(float(value.can_change))

    trace = run_participant(config, index, observe)
    return values | {
        "top1": list(trace.top1.astype(float)),
        "regret": list(trace.regret),
        "p_best": list(trace.p_best_preferred),
        "expected_regret": list(trace.expected_regret),
    }


def columns(config: SimulationConfig, first: int, last: int, cache: Path | None) -> Columns:
    """The columns of participants first..last-1 of the study, from ``cache`` when there."""
    settings = {**config.to_dict(), "jobs": None, "protocol": config.protocol.to_dict()}
    settings["participants"] = None  # a range of participants is the same whatever the study's
    key = hashlib.sha256(json.dumps([settings, first, last], sort_keys=True).encode())
    path = None if cache is None else cache / f"value-{key.hexdigest()[:20]}.pickle"
    if path is not None and path.exists():
        stored: Columns = pickle.loads(path.read_bytes())
        return stored
    rows = [_participant(config, index) for index in range(first, last)]
    result = {name: np.array([row[name] for row in rows], dtype=float) for name in COLUMNS}
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(pickle.dumps(result))
    return result


@dataclass(frozen=True)
class Rule:
    """Stop at the first k >= low with ``crossed`` true, or at k = high."""

    name: str
    crossed: Callable[[Columns], NDArray[np.bool_]]
    low: int
    high: int
    family: str

    def outcome(self, data: Columns) -> tuple[float, float, float]:
        """Mean (comparisons walked, top-1, regret) of one seed's participants."""
        k = np.arange(1, data["top1"].shape[1] + 1)
        stop = (self.crossed(data) & (k >= self.low)) | (k >= self.high)
        at = np.argmax(stop, axis=1)
        rows = np.arange(len(at))
        walked = float(np.mean(at + 1))
        return walked, float(data["top1"][rows, at].mean()), float(data["regret"][rows, at].mean())


def threshold_rule(rule: StopRule) -> Rule:
    def crossed(data: Columns) -> NDArray[np.bool_]:
        hit = np.zeros(data["p_best"].shape, dtype=bool)
        if rule.p_best is not None:
            hit |= data["p_best"] >= rule.p_best
        if rule.expected_regret is not None:
            hit |= data["expected_regret"] <= rule.expected_regret
        return hit

    return Rule(
        rule_name(rule), crossed, rule.min_comparisons, rule.max_comparisons or 12, "thresholds"
    )


def _at_most(column: str, t: float) -> Callable[[Columns], NDArray[np.bool_]]:
    return lambda data: data[column] <= t


def _value_or_p_best(t: float, p: float) -> Callable[[Columns], NDArray[np.bool_]]:
    return lambda data: (data["kg_star"] <= t) | (data["p_best"] >= p)


def _unchanged_and_p_best(p: float) -> Callable[[Columns], NDArray[np.bool_]]:
    return lambda data: (data["can_change"] == 0) & (data["p_best"] >= p)


def rules() -> list[Rule]:
    """The value rules of the module doc, and bench/studies/tuning.py's grid of threshold rules to
    compare with (AUTO_STOP and tuning's choice among them)."""
    found = [threshold_rule(rule) for rule in threshold_grid()]
    for low, high in itertools.product(MIN_COMPARISONS, MAX_COMPARISONS):
        span = f", {low}-{high}"
        found.append(Rule("unchanged" + span, _at_most("can_change", 0.0), low, high, "unchanged"))
        found += [
            Rule(
                f"unchanged and P(best) >= {p:g}{span}",
                _unchanged_and_p_best(p),
                low,
                high,
                "unchanged and P(best)",
            )
            for p in UNCHANGED_P_BEST
        ]
        for t in KG_THRESHOLDS:
            found.append(Rule(f"KG <= {t:g}{span}", _at_most("kg", t), low, high, "KG"))
            found.append(Rule(f"KG* <= {t:g}{span}", _at_most("kg_star", t), low, high, "KG*"))
            found += [
                Rule(
                    f"KG* <= {t:g} or P(best) >= {p:g}{span}",
                    _value_or_p_best(t, p),
                    low,
                    high,
                    "KG* or P(best)",
                )
                for p in P_BEST_THRESHOLDS
            ]
    return found


def fixed_rule() -> Rule:
    never = _at_most("can_change", -1.0)
    return Rule("fixed 12", never, 1, COMPARISONS, "fixed")


def evaluate(rule: Rule, runs: dict[str, list[Columns]]) -> dict[str, dict[str, tuple]]:
    """Per condition: mean over seeds (standard error) of walked, top-1 and regret."""
    result = {}
    for key in KEYS:
        rows = np.array([rule.outcome(data) for data in runs[key]])
        walked, top1, regret = (mean_se(list(rows[:, c])) for c in range(3))
        result[key] = {"walked": walked, "top1": top1, "regret": regret}
    return result


@dataclass(frozen=True)
class Scored:
    rule: Rule
    reaches: bool
    walked: float  # mean over both conditions
    figures: dict[str, dict[str, tuple]]


def score(tried: list[Rule], runs: dict[str, list[Columns]]) -> list[Scored]:
    """Every rule's figures, the rules that reach fixed-12 on both conditions first, fewest
    walked first."""
    fixed = evaluate(fixed_rule(), runs)
    scored = []
    for rule in tried:
        figures = evaluate(rule, runs)
        reaches = all(
            figures[k]["top1"][0] >= fixed[k]["top1"][0]
            and figures[k]["regret"][0] <= fixed[k]["regret"][0]
            for k in KEYS
        )
        walked = float(np.mean([figures[k]["walked"][0] for k in KEYS]))
        scored.append(Scored(rule, reaches, walked, figures))
    return sorted(scored, key=lambda s: (not s.reaches, s.walked))


def _row(name: str, reaches: str, figures: dict[str, dict[str, tuple]]) -> str:
    cells = " | ".join(
        f"{cell(figures[k]['walked'], 2)} | {cell(figures[k]['top1'])} | "
        f"{cell(figures[k]['regret'], 4)}"
        for k in KEYS
    )
    return f"| {name} | {reaches} | {cells} |"


HEADER = (
    "| rule | reaches fixed-12 | walked, beta known | top-1 | regret | walked, beta inferred "
    "| top-1 | regret |\n|---|---|---|---|---|---|---|---|"
)


def _choose(runs: dict[str, list[Columns]]) -> dict[str, Any]:
    """All participants: the best rule of each family, the threshold rules in use, the best."""
    tried = rules()
    counts = {family: sum(rule.family == family for rule in tried) for family in FAMILIES}
    print(f"{len(tried)} rules: " + ", ".join(f"{n} {family}" for family, n in counts.items()))
    print("(the best rule of each family, AUTO_STOP, tuning's choice, then the best overall)\n")
    scored = score(tried, runs)
    print(HEADER)
    print(_row("fixed 12", "-", evaluate(fixed_rule(), runs)))
    shown = set()
    for family in FAMILIES:
        best = next((s for s in scored if s.rule.family == family), None)
        if best is not None:
            shown.add(best.rule.name)
            print(_row(best.rule.name, "yes" if best.reaches else "no", best.figures))
    for rule, note in ((AUTO_STOP, "AUTO_STOP"), (GRID_CHOICE, "tuning's choice")):
        match = next(s for s in scored if s.rule.name == rule_name(rule))
        print(_row(f"{match.rule.name} ({note})", "yes" if match.reaches else "no", match.figures))
    for s in scored[:8]:
        if s.rule.name not in shown:
            print(_row(s.rule.name, "yes" if s.reaches else "no", s.figures))
    chosen = next((s for s in scored if s.reaches), None)
    print()
    if chosen is not None:
        print(f"chosen: {chosen.rule.name} (mean comparisons walked {chosen.walked:.2f})\n")
    return {
        "rules": counts,
        "chosen": None if chosen is None else chosen.rule.name,
        "chosen_walked": None if chosen is None else chosen.walked,
        "best": [
            {"rule": s.rule.name, "reaches": s.reaches, "walked": s.walked} for s in scored[:8]
        ],
    }


def _held_out(runs: dict[str, list[Columns]], chunk: int) -> dict[str, Any]:
    """Each family's rule chosen on the first ``chunk`` participants of every seed, and what
    it does on the others (the same seeds' other people: how much of a choice is noise)."""
    first = {k: [{n: v[:chunk] for n, v in d.items()} for d in runs[k]] for k in KEYS}
    rest = {k: [{n: v[chunk:] for n, v in d.items()} for d in runs[k]] for k in KEYS}
    print(f"## Chosen on participants 0-{chunk - 1} of each seed, checked on the others\n")
    print(HEADER.replace("| rule |", "| rule (on the others) |"))
    tried = rules()
    chosen_first = score(tried, first)
    result = {}
    for family in FAMILIES:
        best = next((s for s in chosen_first if s.rule.family == family and s.reaches), None)
        if best is None:
            continue
        check = score([best.rule], rest)[0]
        print(_row(best.rule.name, "yes" if check.reaches else "no", check.figures))
        result[family] = {"rule": best.rule.name, "first": best.walked, "others": check.walked}
        result[family]["reaches_on_others"] = check.reaches
    print()
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", default=",".join(map(str, TUNING_SEEDS)))
    parser.add_argument("--participants", type=int, default=200)
    parser.add_argument("--chunk", type=int, default=100, help="participants per cache file")
    parser.add_argument("--cache", type=Path, default=None)
    parser.add_argument("--quick", action="store_true", help="4 participants on two seeds")
    args = parser.parse_args()
    if args.quick:
        args.seeds, args.participants, args.chunk = "21,22", 4, 2
    seeds = [int(s) for s in args.seeds.split(",")]
    base = SimulationConfig(
        protocol=load_protocol(default_protocol_path()),
        participants=args.participants,
        comparisons=STOP_COMPARISONS,
        jobs=1,
    )
    started = time.perf_counter()
    runs: dict[str, list[Columns]] = {}
    for key in KEYS:
        condition = CONDITIONS[key]
        runs[key] = []
        for seed in seeds:
            config = replace(
                base, seed=seed, preference=condition.preference, model_beta=condition.model_beta
            )
            parts = [
                columns(config, first, min(first + args.chunk, args.participants), args.cache)
                for first in range(0, args.participants, args.chunk)
            ]
            runs[key].append({name: np.concatenate([p[name] for p in parts]) for name in COLUMNS})
    print(
        f"{args.participants} participants x seeds {seeds}, the default learner up to "
        f"{STOP_COMPARISONS} comparisons, true beta 5, linear people; mean over seeds "
        f"(standard error); runs {time.perf_counter() - started:.0f} s\n"
    )
    summary = {"seeds": seeds, "participants": args.participants, **_choose(runs)}
    if args.participants >= 2 * args.chunk:
        summary["held_out"] = _held_out(runs, args.chunk)
    print(json.dumps(finite(summary)))


if __name__ == "__main__":
    main()
