"""Running a simulated study: each participant's truth, answers and learner; the study."""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed
from contextlib import contextmanager
from dataclasses import dataclass
from multiprocessing import get_context

import numpy as np
from numpy.typing import NDArray

from ..batch import generate_batch
from ..learning.graded import draw_grade
from ..learning.learner import Learner
from ..learning.sampling import uniform_sphere
from ..participants import draw_ideal_preference
from ..records.features import FEATURE_NAMES
from .config import SimulationConfig, check_weights
from .metrics import ParticipantTrace, SimulationReport, aggregate, linear_fit

_THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")

ProgressCallback = Callable[[int, int], None]
"""Called with (participants done, participants in all) after each participant."""


def participant_seed(base: int, participant: int, purpose: int) -> int:
    """The seed of ``purpose`` (0 batch, 1 w* and answers, 2 learner, 3 ideal-point preference
    and the mixed population's draw) of participant ``participant`` of a study seeded ``base``."""
    sequence = np.random.SeedSequence(base, spawn_key=(participant, purpose))
    return int(sequence.generate_state(1)[0])


@dataclass(frozen=True)
class _Truth:
    """A participant's hidden preference on its batch: rewards r* (N,), w* (linear only),
    one uniform per comparison."""

    preference: str
    rewards: NDArray[np.float64]
    w_star: NDArray[np.float64] | None
    uniforms: NDArray[np.float64]


def _truth(config: SimulationConfig, index: int, features: NDArray[np.float64]) -> _Truth:
    """w* and the uniforms from stream 1 (as they always were), the ideal-point preference
    and the mixed population's draw from stream 3."""
    truth_rng = np.random.default_rng(participant_seed(config.seed, index, 1))
    w_star = (
        check_weights(config.weights)
        if config.weights is not None
        else uniform_sphere(truth_rng, 1, len(FEATURE_NAMES))[0]
    )
    uniforms = truth_rng.random(config.max_comparisons)
    if config.preference == "linear":
        return _Truth("linear", features @ w_star, w_star, uniforms)
    ideal_rng = np.random.default_rng(participant_seed(config.seed, index, 3))
    ideal_draw = ideal_rng.random()
    preference = draw_ideal_preference(ideal_rng)
    if config.preference == "mixed" and ideal_draw >= config.ideal_share:
        return _Truth("linear", features @ w_star, w_star, uniforms)
    return _Truth("ideal", preference.utilities(features), None, uniforms)


def run_participant(
    config: SimulationConfig, index: int, observe: Callable[[Learner], None] | None = None
) -> ParticipantTrace:
    """Simulate participant ``index`` of the study (deterministic in config.seed and index);
    ``observe`` is called with the learner after each answer (a bench's extra columns)."""
    spec = config.protocol
    batch = generate_batch(
        spec.features, config.profile_count, participant_seed(config.seed, index, 0)
    )
    features = spec.features.scale(batch.features())
    truth = _truth(config, index, features)
    rewards = truth.rewards
    best, worst = float(rewards.max()), float(rewards.min())
    learner = Learner(features, config.learner_settings(participant_seed(config.seed, index, 2)))
    answering = config.answer_model()
    graded = learner.settings.answers == "graded"
    columns: dict[str, list[float]] = {name: [] for name in _COLUMNS}
    asked: set[tuple[int, int]] = set()
    stopped_at = 0
    for k in range(config.max_comparisons):
        if stopped_at:
            for values in columns.values():
                values.append(values[-1])
            continue
        i, j = learner.next_query()
        if graded:  # the ordinal model of graded.py, with the person's beta and bias
            z = answering.beta * (rewards[i] - rewards[j] - answering.position_bias)
            learner.record(i, j, None, grade=draw_grade(float(z), float(truth.uniforms[k])))
        else:
            learner.record(i, j, answering.answer(rewards[i], rewards[j], truth.uniforms[k]))
        chosen = learner.preferred_id()
        pair = (min(i, j), max(i, j))
        columns["repeated"].append(pair in asked)
        asked.add(pair)
        alignment = np.nan if truth.w_star is None else learner.mean_direction() @ truth.w_star
        columns["alignment"].append(float(alignment))
        columns["top1"].append(bool(rewards[chosen] == best))
        columns["regret"].append((best - rewards[chosen]) / (best - worst))
        columns["update_ms"].append(learner.last_update_ms)
        columns["query_ms"].append(learner.last_query_ms)
        _learner_columns(learner, columns)
        if observe is not None:
            observe(learner)
        if config.stop_rule.enabled and learner.stop_decision(config.comparison_count).stop:
            stopped_at = k + 1
    return ParticipantTrace(
        index=index,
        **{name: np.array(values, dtype=_COLUMNS[name]) for name, values in columns.items()},
        preference=truth.preference,
        stopped_at=stopped_at or config.max_comparisons,
        linear_fit=linear_fit(features, rewards),
    )


_COLUMNS: dict[str, type] = {
    "alignment": float,
    "top1": bool,
    "regret": float,
    "repeated": bool,
    "update_ms": float,
    "query_ms": float,
    "p_best_preferred": float,
    "expected_regret": float,
    "misfit": bool,
    "bayes_factor": float,
    "no_preference": float,
    "predictive_z": float,
}


def _learner_columns(learner: Learner, columns: dict[str, list[float]]) -> None:
    """The learner's own view after an answer: P(best) and expected regret of its preferred
    profile, its fit check, P(no preference) (NaN when off) and the predictive check's z
    (NaN / False in aprel mode)."""
    summary, preferred = learner.decision()
    check = learner.fit_check()
    chance, predictive = learner.no_preference(), learner.predictive()
    columns["no_preference"].append(np.nan if chance is None else chance)
    columns["predictive_z"].append(np.nan if predictive is None else predictive.z)
    columns["p_best_preferred"].append(float(summary.p_best[preferred]))
    columns["expected_regret"].append(summary.expected_regret(preferred))
    columns["misfit"].append(bool(check is not None and check.misfit))
    columns["bayes_factor"].append(np.nan if check is None else check.bayes_factor)


@contextmanager
def _single_threaded_children() -> Iterator[None]:
    """One BLAS thread per worker: J workers each spinning several BLAS threads on J cores
    slow the small matrix products of the learner several times. Spawned workers read these
    variables when they start; the parent's environment is restored afterwards."""
    saved = {name: os.environ.get(name) for name in _THREAD_VARIABLES}
    os.environ.update({name: "1" for name in _THREAD_VARIABLES})
    try:
        yield
    finally:
        for name, value in saved.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value


def simulate(
    config: SimulationConfig, progress: ProgressCallback | None = None
) -> SimulationReport:
    """Run every participant (in ``config.jobs`` processes) and aggregate their metrics."""
    jobs = config.jobs or os.cpu_count() or 1
    total = config.participants
    traces: list[ParticipantTrace] = []
    if jobs == 1:
        for index in range(total):
            traces.append(run_participant(config, index))
            if progress is not None:
                progress(len(traces), total)
    else:
        with (
            _single_threaded_children(),
            ProcessPoolExecutor(
                max_workers=min(jobs, total), mp_context=get_context("spawn")
            ) as pool,
        ):
            futures = [pool.submit(run_participant, config, index) for index in range(total)]
            for future in as_completed(futures):
                traces.append(future.result())
                if progress is not None:
                    progress(len(traces), total)
    ordered = tuple(sorted(traces, key=lambda trace: trace.index))
    return SimulationReport(config, aggregate(ordered), ordered)
