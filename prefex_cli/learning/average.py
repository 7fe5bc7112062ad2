"""The two reward families side by side, and the weight each has in the learner's decisions.

With evidences Z_f = p(answers | family f) (the beliefs' ``log_evidence``) and the prior
probability pi of the linear family (``linear_prior``), Bayesian model averaging gives

    P(linear | answers) = pi Z_lin / (pi Z_lin + (1 - pi) Z_ideal)

and the averaged posterior is the mixture of the two family posteriors with these weights:
a reward sample of the mixture is a linear particle's Phi w_m with probability
P(linear | answers) W_m and an ideal-point particle's rewards with probability
P(ideal | answers) W'_m. The ``linear`` and ``ideal`` models decide with one family alone
(weights 1 and 0); ``average`` with the mixture.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
from numpy.typing import NDArray

from .belief import ParticleBelief
from .decision import RewardChunk, RewardSummary, normalized_utilities, summarize_rewards
from .ideal import CHUNK, REWARD_CACHE_ENTRIES, IdealPointBelief
from .models import LearningModel
from .posterior_summary import weighted_quantiles
from .sampling import systematic_resample


class Families:
    """The linear belief, the ideal-point belief, and the model that weighs them."""

    def __init__(
        self,
        linear: ParticleBelief,
        ideal: IdealPointBelief,
        features: NDArray[np.float64],
        model: LearningModel,
        linear_prior: float,
    ) -> None:
        self.linear = linear
        self.ideal = ideal
        self.features = features
        self.model = model
        self.linear_prior = linear_prior
        self._cache: dict[int, tuple[int, NDArray[np.float64], NDArray[np.int64]]] = {}

    def family_probabilities(self) -> tuple[float, float]:
        """(P(linear | answers), P(ideal | answers)) under the prior ``linear_prior``."""
        log_linear = np.log(self.linear_prior) + self.linear.log_evidence
        log_ideal = np.log1p(-self.linear_prior) + self.ideal.log_evidence
        p_linear = float(1.0 / (1.0 + np.exp(np.clip(log_ideal - log_linear, -700, 700))))
        return p_linear, 1.0 - p_linear

    def decision_weights(self) -> tuple[float, float]:
        """The weight of each family in the model's decisions."""
        if self.model is LearningModel.LINEAR:
            return 1.0, 0.0
        if self.model is LearningModel.IDEAL:
            return 0.0, 1.0
        return self.family_probabilities()

    def _particle_weights(
        self, mixture: bool = False
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The particles' weights under the decision weights, or the posterior mixture."""
        shares = self.family_probabilities() if mixture else self.decision_weights()
        return shares[0] * self.linear.weights(), shares[1] * self.ideal.weights()

    def summary(self) -> RewardSummary:
        """P(best) and expected normalized utilities of the decision weights' mixture.

        Each family's per-particle normalized utilities and best profile change only when its
        particles move (a resample-move), so they are kept until then and a summary after an
        answer is two products with the new weights; batches too large to keep them are
        summarized in chunks."""
        count = self.features.shape[0]
        if max(self.linear.sample_count, self.ideal.sample_count) * count > REWARD_CACHE_ENTRIES:
            return summarize_rewards(self.chunks(), count)
        p_best, expected = np.zeros(count), np.zeros(count)
        for family, weights in zip((0, 1), self._particle_weights(), strict=True):
            if not np.any(weights > 0):
                continue
            utilities, best = self._cached(family)
            p_best += np.bincount(best, weights=weights, minlength=count)
            expected += weights @ utilities
        total = float(p_best.sum())
        return RewardSummary(p_best / total, expected / total)

    def _cached(self, family: int) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
        """(normalized utilities (M, N), best profile (M,)) of a family's particles."""
        # particles move only in a resample-move, which counts itself
        key = self.linear.resample_count if family == 0 else self.ideal.resample_count
        cached = self._cache.get(family)
        if cached is None or cached[0] != key:
            rewards = self.linear.w @ self.features.T if family == 0 else self.ideal.rewards()
            cached = (key, normalized_utilities(rewards), np.argmax(rewards, axis=1))
            self._cache[family] = cached
        return cached[1], cached[2]

    def chunks(self) -> Iterator[RewardChunk]:
        """(rewards (m, N), weights (m,)) of every particle with weight, in blocks."""
        linear_weights, ideal_weights = self._particle_weights()
        for start in range(0, self.linear.sample_count, CHUNK):
            block = slice(start, start + CHUNK)
            if np.any(linear_weights[block] > 0):
                yield self.linear.w[block] @ self.features.T, linear_weights[block]
        for start in range(0, self.ideal.sample_count, CHUNK):
            block = slice(start, start + CHUNK)
            if np.any(ideal_weights[block] > 0):
                yield self.ideal.rewards(block), ideal_weights[block]

    def reward_samples(
        self, count: int, rng: np.random.Generator, mixture: bool = False
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.int64]]:
        """``count`` equally weighted draws (systematic) of the decision mixture, or of the
        posterior mixture of both families (``mixture``): rewards (S, N), beta (S,) and the
        family of each draw (S,: 0 linear, 1 ideal-point), the linear family's draws first."""
        linear_weights, ideal_weights = self._particle_weights(mixture)
        index = systematic_resample(np.r_[linear_weights, ideal_weights], count, rng)
        split = self.linear.sample_count
        linear_index, ideal_index = index[index < split], index[index >= split] - split
        rewards = np.vstack(
            [self.linear.w[linear_index] @ self.features.T, self.ideal.rewards(ideal_index)]
        )
        beta = np.r_[self.linear.beta[linear_index], self.ideal.beta[ideal_index]]
        families = np.r_[np.zeros(len(linear_index), int), np.ones(len(ideal_index), int)]
        return rewards, beta, families.astype(np.int64)

    def beta_summary(self) -> tuple[float, float]:
        """Posterior mean and median of beta under the decision mixture."""
        linear_weights, ideal_weights = self._particle_weights()
        weights = np.r_[linear_weights, ideal_weights]
        beta = np.r_[self.linear.beta, self.ideal.beta]
        median = weighted_quantiles(beta, weights, np.array([0.5]))[0]
        return float(weights @ beta / weights.sum()), float(median)

    def ideal_estimate(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Posterior means of the ideal profile c (scaled features) and importances v (6,)
        under the ideal-point family."""
        weights = self.ideal.weights()
        return weights @ self.ideal.ideal, weights @ self.ideal.importances()
