"""Posterior summaries of a weighted sample set: direction, intervals, P(best), beta.

All take samples w (M, 6) on the unit sphere, beta (M,), normalized weights (M,) and the
scaled features Phi (N, 6) of the batch.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

CREDIBLE_LEVEL = 0.95


@dataclass(frozen=True)
class BeliefSummary:
    """What the belief says after some answers.

    mean_direction (6,): E[w] / |E[w]| (the paper's normalized weights).
    credible_intervals (6, 2): equal-tailed 95 % interval of each component of w.
    p_best (N,): P(profile i has the highest reward w . phi_i), summing to 1.
    expected_reward (N,): Phi E[w]; its argmax is the preferred profile.
    beta_mean, beta_median: posterior mean and median of beta (the fixed value if fixed).
    ess: effective sample size; acceptance: the last MH acceptance rate (None before any).
    """

    mean_direction: NDArray[np.float64]
    credible_intervals: NDArray[np.float64]
    p_best: NDArray[np.float64]
    expected_reward: NDArray[np.float64]
    beta_mean: float
    beta_median: float
    ess: float
    acceptance: float | None

    @property
    def preferred_id(self) -> int:
        return int(np.argmax(self.expected_reward))


def mean_direction(w: NDArray[np.float64], weights: NDArray[np.float64]) -> NDArray[np.float64]:
    """E[w] / |E[w]| (6,)."""
    total = weights @ w
    return np.asarray(total / np.linalg.norm(total))


def best_probabilities(
    w: NDArray[np.float64], weights: NDArray[np.float64], features: NDArray[np.float64]
) -> NDArray[np.float64]:
    """P(best) (N,): the weight of the samples whose highest-reward profile is i."""
    best = np.argmax(w @ features.T, axis=1)
    counts = np.bincount(best, weights=weights, minlength=features.shape[0])
    return np.asarray(counts / counts.sum())


def weighted_quantiles(
    values: NDArray[np.float64], weights: NDArray[np.float64], levels: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Quantiles of weighted samples (M,) at ``levels`` in [0, 1], by the weighted CDF
    (midpoint rule, linear interpolation)."""
    order = np.argsort(values, kind="stable")
    sorted_values, sorted_weights = values[order], weights[order]
    cdf = np.cumsum(sorted_weights) - 0.5 * sorted_weights
    cdf /= np.sum(sorted_weights)
    return np.asarray(np.interp(levels, cdf, sorted_values))


def summarize(
    w: NDArray[np.float64],
    beta: NDArray[np.float64],
    weights: NDArray[np.float64],
    features: NDArray[np.float64],
    ess: float,
    acceptance: float | None,
) -> BeliefSummary:
    """The full :class:`BeliefSummary` of a weighted sample set."""
    tail = (1.0 - CREDIBLE_LEVEL) / 2.0
    levels = np.array([tail, 1.0 - tail])
    intervals = np.array([weighted_quantiles(w[:, k], weights, levels) for k in range(w.shape[1])])
    direction = mean_direction(w, weights)
    return BeliefSummary(
        mean_direction=direction,
        credible_intervals=intervals,
        p_best=best_probabilities(w, weights, features),
        expected_reward=features @ (weights @ w),
        beta_mean=float(weights @ beta),
        beta_median=float(weighted_quantiles(beta, weights, np.array([0.5]))[0]),
        ess=float(ess),
        acceptance=acceptance,
    )
