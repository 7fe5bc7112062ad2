"""The learner's update plus query per answer, with each of issue 29's options on and off.

What a session computes after each answer while the person walks on (session/runner.py
``_learn``): record the answer, decide whether to stop, choose the next pair. Timed with
``time.perf_counter`` around those three calls for 40 profiles (the paper's batch), beta
inferred, linear people of beta 5 answering by the simulator's answer model, 12 comparisons
(the 11 answers after which a next pair is chosen), in one process, for these learners:

- ``off``: protocols/ramella2024.yaml as shipped;
- ``no_preference``: ``learning.no_preference: 0.5``; ``predictive_z``: ``predictive_z: 2``;
  ``order_bias``: ``order_bias: 0.5``; ``graded``: ``answers: graded`` (the people grade by
  graded.py's model); ``all``: the first three together.

Both on the wall clock (what the person waits for, which a busy machine lengthens) and in the
process's CPU time (what the computation costs). Also the snapshot the session logs after it
(result, fit check, stop decision: learner.py ``snapshot``), which is not part of the update
plus query but is computed before the screen is drawn. Prints p50 / p99 / max per learner
with the load average before and after, and ends with the figures as one JSON line
(bench/results.py ``record``).

    python -m bench.performance.learner_speed [--participants 20] [--quick]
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

import numpy as np

from prefex_cli.batch import generate_batch
from prefex_cli.learning.graded import draw_grade
from prefex_cli.learning.learner import Learner
from prefex_cli.learning.learner_settings import LearnerSettings
from prefex_cli.learning.sampling import uniform_sphere
from prefex_cli.participants import AnswerModel
from prefex_cli.protocol import load_protocol

PROTOCOL = Path(__file__).parents[2] / "prefex_cli" / "protocols" / "ramella2024.yaml"
PROFILES = 40
COMPARISONS = 12
PEOPLE_BETA = 5.0
SEED = 29
LEARNERS: dict[str, dict[str, Any]] = {
    "off": {},
    "no_preference": {"no_preference": 0.5},
    "predictive_z": {"predictive_z": 2.0},
    "order_bias": {"order_bias": 0.5},
    "graded": {"answers": "graded"},
    "all": {"no_preference": 0.5, "predictive_z": 2.0, "order_bias": 0.5},
}


def person_times(
    settings: LearnerSettings, index: int
) -> tuple[list[float], list[float], list[float]]:
    """(update plus query ms on the wall clock, the same in this process's CPU time, snapshot
    ms) after each of one person's answers that a next pair follows."""
    spec = load_protocol(PROTOCOL)
    rng = np.random.default_rng([SEED, index])
    batch = generate_batch(spec.features, PROFILES, int(rng.integers(2**31)))
    features = spec.features.scale(batch.features())
    rewards = features @ uniform_sphere(rng, 1, features.shape[1])[0]
    answering = AnswerModel(PEOPLE_BETA)
    learner = Learner(features, replace(settings, seed=index))
    graded = settings.answers == "graded"
    updates, cpu, snapshots = [], [], []
    pair = learner.next_query()
    for k in range(1, COMPARISONS + 1):
        i, j = pair
        uniform = float(rng.random())
        started, started_cpu = time.perf_counter(), time.process_time()
        if graded:
            z = PEOPLE_BETA * (rewards[i] - rewards[j])
            learner.record(i, j, None, grade=draw_grade(float(z), uniform))
        else:
            learner.record(i, j, answering.answer(rewards[i], rewards[j], uniform))
        go_on = k < COMPARISONS and not learner.stop_decision(COMPARISONS).stop
        if go_on:
            pair = learner.next_query()
        elapsed = (time.perf_counter() - started) * 1e3
        elapsed_cpu = (time.process_time() - started_cpu) * 1e3
        started = time.perf_counter()
        learner.snapshot(pair if go_on else None, elapsed, planned=COMPARISONS)
        if go_on:
            updates.append(elapsed)
            cpu.append(elapsed_cpu)
            snapshots.append((time.perf_counter() - started) * 1e3)
    return updates, cpu, snapshots


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--participants", type=int, default=20)
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args()
    people = 2 if args.quick else args.participants
    spec = load_protocol(PROTOCOL)
    figures: dict[str, Any] = {"profiles": PROFILES, "participants": people}
    print(f"update + query per answer, {PROFILES} profiles, {people} people x 11 answers\n")
    print(
        "| learner | updates | p50 ms | p99 ms | max ms | CPU p50 / p99 / max ms "
        "| snapshot p50 ms | load before/after |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for name, options in LEARNERS.items():
        settings = replace(spec.learning, **options)
        before = os.getloadavg()[0]
        updates: list[float] = []
        cpu: list[float] = []
        snapshots: list[float] = []
        for index in range(people):
            u, c, s = person_times(settings, index)
            updates += u
            cpu += c
            snapshots += s
        after = os.getloadavg()[0]
        times, cpu_times = np.array(updates), np.array(cpu)
        row = {
            "updates": len(updates),
            "p50_ms": round(float(np.quantile(times, 0.5)), 1),
            "p99_ms": round(float(np.quantile(times, 0.99)), 1),
            "max_ms": round(float(times.max()), 1),
            "cpu_p50_ms": round(float(np.quantile(cpu_times, 0.5)), 1),
            "cpu_p99_ms": round(float(np.quantile(cpu_times, 0.99)), 1),
            "cpu_max_ms": round(float(cpu_times.max()), 1),
            "snapshot_p50_ms": round(float(np.median(snapshots)), 1),
            "load_before": round(before, 2),
            "load_after": round(after, 2),
        }
        figures[name] = row
        print(
            f"| {name} | {row['updates']} | {row['p50_ms']} | {row['p99_ms']} | {row['max_ms']} "
            f"| {row['cpu_p50_ms']} / {row['cpu_p99_ms']} / {row['cpu_max_ms']} "
            f"| {row['snapshot_p50_ms']} | {before:.2f} / {after:.2f} |",
            flush=True,
        )
    print()
    print(json.dumps(figures))


if __name__ == "__main__":
    main()
