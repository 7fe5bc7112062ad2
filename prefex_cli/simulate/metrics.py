"""What a simulated study measured: per-participant traces, per-comparison figures, the report."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .config import SimulationConfig


@dataclass(frozen=True)
class ParticipantTrace:
    """One participant's metrics after each comparison, each array of shape (K,) (module
    doc); ``preference``: linear or ideal; ``linear_fit``: R^2 of the least-squares linear
    fit (with intercept) of the true rewards over the batch (1 for linear participants);
    ``no_preference``: P(no preference | answers) (NaN when off), ``predictive_z``: the
    predictive check's z (docs/learner.md; None in traces of before)."""

    index: int
    alignment: NDArray[np.float64]
    top1: NDArray[np.bool_]
    regret: NDArray[np.float64]
    repeated: NDArray[np.bool_]
    update_ms: NDArray[np.float64]
    query_ms: NDArray[np.float64]
    p_best_preferred: NDArray[np.float64]
    expected_regret: NDArray[np.float64]
    misfit: NDArray[np.bool_]
    bayes_factor: NDArray[np.float64]
    preference: str = "linear"
    stopped_at: int = 0
    linear_fit: float = 1.0
    no_preference: NDArray[np.float64] | None = None
    predictive_z: NDArray[np.float64] | None = None


@dataclass(frozen=True)
class ComparisonMetrics:
    """Metrics over all participants after comparison ``comparison`` (1-based); alignment
    over the linear participants (NaN without any)."""

    comparison: int
    alignment_median: float
    alignment_mean: float
    top1_rate: float
    regret_mean: float
    repeat_rate: float
    update_ms_median: float
    query_ms_median: float
    p_best_preferred_mean: float
    misfit_rate: float
    walking_rate: float


@dataclass(frozen=True)
class SimulationReport:
    config: SimulationConfig
    per_comparison: tuple[ComparisonMetrics, ...]
    traces: tuple[ParticipantTrace, ...]

    @property
    def comparisons_walked_mean(self) -> float:
        return float(np.mean([trace.stopped_at for trace in self.traces]))

    def to_json(self) -> dict[str, Any]:
        """``{"config": {...}, "per_comparison": [{"comparison": k, ...}, ...],
        "participants": [...]}``; each comparison also lists every participant's
        ``p_best_preferred`` and ``true_best`` (top-1) after it, for calibration."""
        rows = []
        for k, metrics in enumerate(self.per_comparison):
            row: dict[str, Any] = vars(metrics).copy()
            row["p_best_preferred"] = [round(float(t.p_best_preferred[k]), 5) for t in self.traces]
            row["true_best"] = [bool(t.top1[k]) for t in self.traces]
            rows.append(row)
        return {
            "config": self.config.to_dict(),
            "comparisons_walked_mean": self.comparisons_walked_mean,
            "per_comparison": rows,
            "participants": [
                {
                    "index": t.index,
                    "preference": t.preference,
                    "stopped_at": t.stopped_at,
                    "linear_fit": round(t.linear_fit, 5),
                }
                for t in self.traces
            ],
        }


def linear_fit(features: NDArray[np.float64], rewards: NDArray[np.float64]) -> float:
    """R^2 of the least-squares fit of ``rewards`` (N,) by a + w . phi over ``features``."""
    design = np.c_[features, np.ones(len(rewards))]
    coefficients, *_ = np.linalg.lstsq(design, rewards, rcond=None)
    spread = float(np.var(rewards))
    return 1.0 if spread == 0 else 1.0 - float(np.var(rewards - design @ coefficients)) / spread


def _median(values: NDArray[np.float64]) -> float:
    finite = values[np.isfinite(values)]
    return float(np.median(finite)) if len(finite) else float("nan")


def _mean(values: NDArray[np.float64]) -> float:
    finite = values[np.isfinite(values)]
    return float(np.mean(finite)) if len(finite) else float("nan")


def aggregate(traces: tuple[ParticipantTrace, ...]) -> tuple[ComparisonMetrics, ...]:
    """Per-comparison metrics over the participants' traces."""

    def stack(name: str) -> NDArray[np.float64]:
        return np.array([getattr(trace, name) for trace in traces], dtype=float)

    alignment, top1, regret = stack("alignment"), stack("top1"), stack("regret")
    repeated, update, query = stack("repeated"), stack("update_ms"), stack("query_ms")
    p_best, misfit = stack("p_best_preferred"), stack("misfit")
    stopped = np.array([trace.stopped_at for trace in traces])
    return tuple(
        ComparisonMetrics(
            comparison=k + 1,
            alignment_median=_median(alignment[:, k]),
            alignment_mean=_mean(alignment[:, k]),
            top1_rate=float(np.mean(top1[:, k])),
            regret_mean=float(np.mean(regret[:, k])),
            repeat_rate=float(np.mean(repeated[:, k])),
            update_ms_median=float(np.median(update[:, k])),
            query_ms_median=float(np.median(query[:, k])),
            p_best_preferred_mean=float(np.mean(p_best[:, k])),
            misfit_rate=float(np.mean(misfit[:, k])),
            walking_rate=float(np.mean(stopped > k)),
        )
        for k in range(alignment.shape[1])
    )
