"""Shared by the learning benches: populations x models over several seeds, with their figures.

A *condition* is who the participants are (linear or ideal-point preferences) and whether the
learner knows beta; it runs on every seed of a set (200 participants each, 12 comparisons
unless told), and each figure is the mean over the seeds of each seed's figure, with its
standard error across seeds. The mixed population (half linear, half ideal-point) is not run
again: participant p of a mixed study is the same person, on the same batch, with the same
answer draws and learner seed, as participant p of the linear or of the ideal-point study
(prefex_cli/simulate/simulated_study.py; tests/test_simulate.py checks it), so its traces are taken
from those two runs by the same draw. Traces can be cached (``--cache DIR``): a rerun of a
bench with a cache reuses the runs it has, keyed by the full study settings.

Tuning seeds and report seeds: every setting of the learner (models, thresholds, stopping
rules) was chosen on TUNING_SEEDS; bench/studies/learning.py reports on REPORT_SEEDS, which no
choice ever looked at.
"""

from __future__ import annotations

import hashlib
import json
import math
import pickle
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from prefex_cli.learning.models import LearningModel
from prefex_cli.simulate import (
    ParticipantTrace,
    SimulationConfig,
    aggregate,
    simulate,
)

TUNING_SEEDS = (21, 22, 23, 24, 25)
REPORT_SEEDS = (101, 102, 103, 104, 105, 106, 107, 108, 109, 110)
#: P(best) bins of the calibration table: [0, 0.1), [0.1, 0.2), ..., [0.9, 1].
CALIBRATION_EDGES = np.linspace(0.0, 1.0, 11)
MIN_BIN = 30


@dataclass(frozen=True)
class Condition:
    key: str
    label: str
    preference: str  # linear or ideal (mixed is assembled)
    model_beta: float | None


CONDITIONS = {
    "linear_fixed": Condition("linear_fixed", "linear, beta 5 known", "linear", 5.0),
    "linear_inferred": Condition("linear_inferred", "linear, beta inferred", "linear", None),
    "ideal_inferred": Condition("ideal_inferred", "ideal-point, beta inferred", "ideal", None),
    "ideal_fixed": Condition("ideal_fixed", "ideal-point, beta 5 known", "ideal", 5.0),
}
MIXED_LABEL = "half linear, half ideal-point (beta inferred)"

Traces = tuple[ParticipantTrace, ...]


def run_traces(config: SimulationConfig, cache: Path | None) -> Traces:
    """The study's traces, from ``cache`` when it holds this exact study, with the fit check's
    flags at the threshold in force (reflagged)."""
    return reflagged(_traces(config, cache), config)


def reflagged(traces: Traces, config: SimulationConfig) -> Traces:
    """The fit check's flags recomputed from the recorded Bayes factors at the settings'
    fit_threshold (a cached study may have been simulated under another threshold;
    ``average`` is never flagged, fit.py)."""
    settings = config.learner_settings(0)
    if settings.resolved_model is LearningModel.AVERAGE:
        return traces
    return tuple(replace(t, misfit=t.bayes_factor >= settings.fit_threshold) for t in traces)


def _traces(config: SimulationConfig, cache: Path | None) -> Traces:
    if cache is None:
        return simulate(config).traces
    settings = {**config.to_dict(), "jobs": None, "protocol": config.protocol.to_dict()}
    key = hashlib.sha256(json.dumps(settings, sort_keys=True).encode()).hexdigest()[:20]
    path = cache / f"{key}.pickle"
    if path.exists():
        stored = pickle.loads(path.read_bytes())
        traces: Traces = stored["traces"] if isinstance(stored, dict) else stored
        return traces
    traces = simulate(config).traces
    cache.mkdir(parents=True, exist_ok=True)
    path.write_bytes(pickle.dumps({"settings": settings, "traces": traces}))
    return traces


def condition_traces(
    base: SimulationConfig,
    condition: Condition,
    seeds: Sequence[int],
    cache: Path | None,
    progress: Callable[[str], None] = print,
) -> dict[int, Traces]:
    """Traces per seed of ``condition`` on the study ``base``."""
    runs = {}
    for seed in seeds:
        config = replace(
            base, seed=seed, preference=condition.preference, model_beta=condition.model_beta
        )
        runs[seed] = run_traces(config, cache)
        progress(f"  {condition.key} seed {seed} done")
    return runs


def mixed_traces(linear: Traces, ideal: Traces, config: SimulationConfig) -> Traces:
    """The mixed population's traces: each participant taken from the pure study whose
    preference the mixed study's draw gives it (simulate._truth)."""
    from prefex_cli.simulate import participant_seed

    chosen = []
    for linear_trace, ideal_trace in zip(linear, ideal, strict=True):
        draw = np.random.default_rng(participant_seed(config.seed, linear_trace.index, 3)).random()
        chosen.append(ideal_trace if draw < config.ideal_share else linear_trace)
    return tuple(chosen)


def at(traces: Traces, comparison: int) -> dict[str, float]:
    """One seed's figures after ``comparison`` (1-based; a stopped participant's last)."""
    metrics = aggregate(traces)[comparison - 1]
    return {
        "top1": metrics.top1_rate,
        "alignment": metrics.alignment_median,
        "regret": metrics.regret_mean,
        "p_best": metrics.p_best_preferred_mean,
        "misfit": metrics.misfit_rate,
    }


def mean_se(values: Sequence[float]) -> tuple[float, float]:
    """Mean and standard error across seeds (NaN values left out)."""
    array = np.array([v for v in values if np.isfinite(v)], dtype=float)
    if len(array) == 0:
        return float("nan"), float("nan")
    se = float(np.std(array, ddof=1) / np.sqrt(len(array))) if len(array) > 1 else float("nan")
    return float(np.mean(array)), se


def over_seeds(per_seed: dict[int, Traces], comparison: int) -> dict[str, tuple[float, float]]:
    """Mean and standard error over the seeds of each figure after ``comparison``."""
    figures = [at(traces, comparison) for traces in per_seed.values()]
    return {name: mean_se([f[name] for f in figures]) for name in figures[0]}


def _claims(traces: Sequence[ParticipantTrace], comparison: int) -> tuple[np.ndarray, np.ndarray]:
    """Each participant's claimed P(best) of the preferred profile, and its calibration bin."""
    predicted = np.array([t.p_best_preferred[comparison - 1] for t in traces])
    bins = np.clip(np.digitize(predicted, CALIBRATION_EDGES) - 1, 0, len(CALIBRATION_EDGES) - 2)
    return predicted, bins


def calibration(traces: Sequence[ParticipantTrace], comparison: int) -> list[dict[str, Any]]:
    """Per P(best) bin: participants, mean predicted P(best) of the preferred profile, observed
    top-1 rate, and their gap (all participants of all seeds pooled)."""
    predicted, bins = _claims(traces, comparison)
    observed = np.array([t.top1[comparison - 1] for t in traces], dtype=float)
    rows = []
    for b in range(len(CALIBRATION_EDGES) - 1):
        inside = bins == b
        if not np.any(inside):
            continue
        rows.append(
            {
                "bin": f"{CALIBRATION_EDGES[b]:.1f}-{CALIBRATION_EDGES[b + 1]:.1f}",
                "participants": int(inside.sum()),
                "predicted": float(predicted[inside].mean()),
                "observed": float(observed[inside].mean()),
                "gap": float(observed[inside].mean() - predicted[inside].mean()),
            }
        )
    return rows


def worst_gap(rows: list[dict[str, Any]]) -> float:
    """The largest |observed - predicted| over bins of at least MIN_BIN participants."""
    gaps = [abs(row["gap"]) for row in rows if row["participants"] >= MIN_BIN]
    return max(gaps) if gaps else float("nan")


def calibrated_worst_gap(
    traces: Sequence[ParticipantTrace], comparison: int, draws: int = 4000, quantile: float = 0.95
) -> float:
    """The worst gap that a perfectly calibrated learner would show ``quantile`` of the time on
    these participants: each one's hit drawn with the probability the learner claimed, the
    same bins, the largest |observed - predicted| over bins of at least MIN_BIN. A bin of 30
    claiming 0.3 has a binomial standard error of 0.08 on its own, so a worst gap is to be read
    against this floor."""
    predicted, bins = _claims(traces, comparison)
    hits = np.random.default_rng(0).random((draws, len(predicted))) < predicted
    worst = np.full(draws, np.nan)
    for b in range(len(CALIBRATION_EDGES) - 1):
        inside = bins == b
        if inside.sum() >= MIN_BIN:
            gap = np.abs(hits[:, inside].mean(axis=1) - predicted[inside].mean())
            worst = np.fmax(worst, gap)
    return float(np.quantile(worst, quantile))


def pooled(per_seed: dict[int, Traces]) -> list[ParticipantTrace]:
    return [trace for traces in per_seed.values() for trace in traces]


def cell(value: tuple[float, float], digits: int = 3) -> str:
    mean, se = value
    if not np.isfinite(mean):
        return "-"
    return f"{mean:.{digits}f} ({se:.{digits}f})" if np.isfinite(se) else f"{mean:.{digits}f}"


def finite(value: Any) -> Any:
    """The figures with NaN as null (JSON has no NaN)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {str(k): finite(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [finite(v) for v in value]
    return value
