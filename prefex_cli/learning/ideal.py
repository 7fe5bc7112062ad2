"""The ideal-point belief: a preferred profile, and a distance to it that the person minimizes.

Reward of a profile with scaled features phi (6,), ideal c (6,) and importances v (6,)::

    r(phi) = -sqrt(sum_d v_d (phi_d - c_d)^2)

too much and too little of a feature are both worse, the more so the more important it is.
Prior: c uniform in the scaled box [0, 1]^6 (an ideal inside the protocol's ranges);
v = 6 g / sum(g) with g_d ~ Exp(1) i.i.d., i.e. v uniform on the simplex scaled so that the
importances sum to 6 (mean 1; equal importances are the centre of the prior, not its rule);
beta fixed or log-uniform over ``beta_prior``. Answers follow the same softmax and
weak-comparison likelihoods as the linear model (likelihood.py), on these rewards.

The posterior is sampled as the linear belief is (belief.py): M particles (c, log g, log beta)
from the prior, importance weights prod_k P(D_k | particle), and when Kish's ESS falls under
``resample_threshold * M`` a systematic resample followed by ``move_sweeps`` random-walk
Metropolis-Hastings sweeps on the full posterior. The proposal moves every coordinate at once,
by lambda times that coordinate's spread over the resampled particles (c reflected at the
box's faces, which keeps the walk symmetric), and lambda follows the acceptance rate towards
TARGET_ACCEPTANCE. The prior density of x = log g is sum_d (x_d - e^{x_d}); c and log beta are
flat inside their bounds.

``log_evidence`` is the sequential Monte Carlo estimate of log p(answers | this model): after
each answer it adds log sum_m W_m P(D_k | particle m), W the normalized weights before the
answer (unbiased for p(answers) through resampling and moves). Comparing it with the linear
belief's estimate is the Bayes factor between the two families (average.py, fit.py).

Every draw comes from the streams IDEAL_PRIOR and IDEAL_BELIEF (streams.py), so adding this
belief beside the linear one changes none of the linear belief's draws.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.special import logsumexp

from .graded import graded_log_likelihood
from .likelihood import answer_sign, signed_log_likelihood
from .sampling import effective_sample_size, normalized_weights, systematic_resample
from .streams import Purpose, RandomStreams

DIMENSION = 6
IMPORTANCE_TOTAL = float(DIMENSION)
TARGET_ACCEPTANCE = 0.25
INITIAL_SCALE = 0.5
MAX_SCALE = 3.0
#: Particles per block when rewards of the whole batch are computed for every particle.
CHUNK = 8192
#: The batch's rewards are kept for every particle up to this many (particles x profiles).
REWARD_CACHE_ENTRIES = 4_000_000


def ideal_rewards(
    features: NDArray[np.float64], ideal: NDArray[np.float64], importance: NDArray[np.float64]
) -> NDArray[np.float64]:
    """r (M, N) of features (N, 6) for ideals (M, 6) and importances (M, 6).

    sum_d v_d (phi_d - c_d)^2 expanded as v . phi^2 - 2 (v c) . phi + v . c^2: three (M, 6) x
    (6, N) products instead of an (M, N, 6) array; clipped at 0 against rounding.
    """
    squared = importance @ (features * features).T
    squared -= 2.0 * ((importance * ideal) @ features.T)
    squared += np.sum(importance * ideal * ideal, axis=1)[:, None]
    return np.asarray(-np.sqrt(np.maximum(squared, 0.0)))


def importance_weights(log_g: NDArray[np.float64]) -> NDArray[np.float64]:
    """v = 6 g / sum(g) per row of log g (M, 6)."""
    g = np.exp(log_g - np.max(log_g, axis=1, keepdims=True))
    return np.asarray(IMPORTANCE_TOTAL * g / np.sum(g, axis=1, keepdims=True))


def reflect_unit(values: NDArray[np.float64]) -> NDArray[np.float64]:
    """Values folded into [0, 1] by reflection at 0 and 1 (a mirror at each face)."""
    return np.asarray(1.0 - np.abs(np.mod(values, 2.0) - 1.0))


class IdealPointBelief:
    """Weighted particles of p(c, v, beta | answers); see the module docstring for the math.

    The rewards of the whole batch are kept for every particle (``REWARD_CACHE_ENTRIES``
    permitting: 20,000 particles x 40 profiles is 6 MB) and rebuilt after each
    resample-move; the Metropolis-Hastings sweeps evaluate only the profiles asked so far, in
    float32 (relative error 1e-7, far below what changes an MH decision), current and
    proposed states alike.
    """

    def __init__(
        self,
        streams: RandomStreams,
        features: NDArray[np.float64],
        sample_count: int,
        beta: float | None,
        beta_prior: tuple[float, float],
        equal_delta: float,
        resample_threshold: float = 0.5,
        move_sweeps: int = 5,
    ) -> None:
        rng = streams.generator(Purpose.IDEAL_PRIOR, 0)
        self.streams = streams
        self.features = features
        self.equal_delta = equal_delta
        self.beta_inferred = beta is None
        self.fixed_beta = None if beta is None else float(beta)
        self.resample_threshold = resample_threshold
        self.move_sweeps = move_sweeps
        self.log_beta_bounds = (float(np.log(beta_prior[0])), float(np.log(beta_prior[1])))
        self.ideal = rng.random((sample_count, DIMENSION))
        self.log_g = np.log(rng.standard_exponential((sample_count, DIMENSION)))
        if beta is None:
            self.log_beta = rng.uniform(*self.log_beta_bounds, size=sample_count)
        else:
            self.log_beta = np.full(sample_count, float(np.log(beta)))
        self.log_weight = np.zeros(sample_count)
        self.log_likelihood = np.zeros(sample_count)
        self.first: list[int] = []
        self.second: list[int] = []
        self.signs: list[float] = []
        self.equal = np.zeros(0, dtype=bool)
        self.magnitudes = np.zeros(0, dtype=int)  # a graded answer's |grade|, -1 if not graded
        self.scale = INITIAL_SCALE
        self.acceptance: float | None = None
        self.resample_count = 0
        self.ess = float(sample_count)
        self.log_evidence = 0.0
        self.log_predictive: list[float] = []  # log p(D_k | D_1..D_k-1), one per answer
        self._particles_changed()

    def _particles_changed(self) -> None:
        """Recompute what is cached per particle: v, the prior term of log g, the rewards."""
        self.importance = importance_weights(self.log_g)
        self._log_prior_g = _log_prior_g(self.log_g)
        cache = self.sample_count * self.features.shape[0] <= REWARD_CACHE_ENTRIES
        self._batch_rewards = (
            ideal_rewards(self.features, self.ideal, self.importance) if cache else None
        )

    @property
    def sample_count(self) -> int:
        return int(self.ideal.shape[0])

    @property
    def beta(self) -> NDArray[np.float64]:
        return self._beta_of(self.log_beta)

    def _beta_of(self, log_beta: NDArray[np.float64]) -> NDArray[np.float64]:
        """beta of each particle: the fixed value itself (not exp(log)), or exp(log beta)."""
        if self.fixed_beta is not None:
            return np.full(log_beta.shape, self.fixed_beta)
        return np.asarray(np.exp(log_beta))

    def importances(self) -> NDArray[np.float64]:
        """The importances v (M, 6) of the particles."""
        return self.importance

    def weights(self) -> NDArray[np.float64]:
        """Normalized importance weights (M,)."""
        return normalized_weights(self.log_weight)

    def rewards(self, index: NDArray[np.int64] | slice = slice(None)) -> NDArray[np.float64]:
        """Rewards of every batch profile for the particles ``index`` (m, N)."""
        if self._batch_rewards is not None:
            return np.asarray(self._batch_rewards[index])
        return ideal_rewards(self.features, self.ideal[index], self.importance[index])

    def record(self, i: int, j: int, code: int, grade: int | None = None) -> None:
        """Add one answer to the pair (i, j) as walked: ``code`` +1 (i) / -1 (j) / 0 equal, or
        a graded answer ``grade`` in -2..2 (graded.py; ``code`` is then its sign), taken with
        the same ordinal likelihood as the linear family's, so that the two families' evidences
        (the fit check, the model average) are of the same answers."""
        step = len(self.equal)
        if grade is not None:
            code = int(np.sign(grade))
        sign = answer_sign(code)
        if self._batch_rewards is not None:
            pair_rewards = self._batch_rewards[:, [i, j]]
        else:
            pair_rewards = ideal_rewards(self.features[[i, j]], self.ideal, self.importance)
        signed_z = sign * self.beta * (pair_rewards[:, 0] - pair_rewards[:, 1])
        if grade is None:
            increment = signed_log_likelihood(signed_z, code == 0, self.equal_delta)
        else:
            increment = graded_log_likelihood(signed_z, abs(grade))
        previous = self.log_weight - logsumexp(self.log_weight)
        predictive = float(logsumexp(previous + increment))
        self.log_evidence += predictive
        self.log_predictive.append(predictive)
        self.log_weight = self.log_weight + increment
        self.log_likelihood = self.log_likelihood + increment
        self.first.append(int(i))
        self.second.append(int(j))
        self.signs.append(sign)
        self.equal = np.append(self.equal, code == 0 and grade is None)
        self.magnitudes = np.append(self.magnitudes, -1 if grade is None else abs(grade))
        self.ess = effective_sample_size(self.weights())
        if self.ess < self.resample_threshold * self.sample_count:
            self._resample_move(self.streams.generator(Purpose.IDEAL_BELIEF, step + 1))

    def samples(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(beta (M,), normalized weights (M,)); rewards by :meth:`rewards`."""
        return self.beta, self.weights()

    def reward_samples(
        self, count: int, rng: np.random.Generator
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``count`` equally weighted draws (systematic): (rewards (S, N), beta (S,))."""
        index = systematic_resample(self.weights(), count, rng)
        return self.rewards(index), self.beta[index]

    def _full_log_likelihood(
        self, ideal: NDArray[np.float64], importance: NDArray[np.float64], beta: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """sum_k log P(D_k | particle) (M,) on the profiles asked so far, in float32."""
        asked, inverse = np.unique(np.r_[self.first, self.second], return_inverse=True)
        count = len(self.first)
        rewards = ideal_rewards(
            self.features[asked].astype(np.float32),
            ideal.astype(np.float32),
            importance.astype(np.float32),
        )
        signed_z = rewards[:, inverse[:count]] - rewards[:, inverse[count:]]
        signed_z *= np.asarray(self.signs, dtype=np.float32)
        signed_z *= beta.astype(np.float32)[:, None]
        terms = signed_log_likelihood(signed_z, self.equal[None, :], self.equal_delta)
        graded = self.magnitudes >= 0
        if graded.any():
            grades = graded_log_likelihood(signed_z, np.maximum(self.magnitudes, 0)[None, :])
            terms = np.where(graded[None, :], grades, terms)
        return np.asarray(terms.sum(axis=1, dtype=np.float64))

    def _resample_move(self, rng: np.random.Generator) -> None:
        index = systematic_resample(self.weights(), self.sample_count, rng)
        self.ideal, self.log_g, self.log_beta = (
            self.ideal[index],
            self.log_g[index],
            self.log_beta[index],
        )
        self.importance, self._log_prior_g = self.importance[index], self._log_prior_g[index]
        # recomputed (not indexed) so current and proposed values come from the same sums
        self.log_likelihood = self._full_log_likelihood(self.ideal, self.importance, self.beta)
        self.log_weight = np.zeros(self.sample_count)
        spread = (
            np.std(self.ideal, axis=0) + 1e-3,
            np.std(self.log_g, axis=0) + 1e-3,
            float(np.std(self.log_beta)) + 1e-3,
        )
        rates = [self._sweep(rng, spread) for _ in range(self.move_sweeps)]
        self.acceptance = float(np.mean(rates))
        self.resample_count += 1
        self.ess = float(self.sample_count)
        self._particles_changed()

    def _sweep(
        self,
        rng: np.random.Generator,
        spread: tuple[NDArray[np.float64], NDArray[np.float64], float],
    ) -> float:
        """One MH move of every particle; returns its acceptance rate and adapts the scale."""
        count = self.sample_count
        ideal = reflect_unit(self.ideal + self.scale * spread[0] * rng.standard_normal((count, 6)))
        log_g = self.log_g + self.scale * spread[1] * rng.standard_normal((count, 6))
        log_beta = self.log_beta
        inside = np.ones(count, dtype=bool)
        if self.beta_inferred:
            log_beta = self.log_beta + self.scale * spread[2] * rng.standard_normal(count)
            low, high = self.log_beta_bounds
            inside = (log_beta >= low) & (log_beta <= high)
            log_beta = np.clip(log_beta, low, high)
        importance = importance_weights(log_g)
        proposed_ll = self._full_log_likelihood(ideal, importance, self._beta_of(log_beta))
        proposed_prior = _log_prior_g(log_g)
        log_u = np.log(rng.random(count))
        log_ratio = proposed_ll - self.log_likelihood + proposed_prior - self._log_prior_g
        accept = inside & (log_u < log_ratio)
        rows = accept[:, None]
        self.ideal = np.where(rows, ideal, self.ideal)
        self.log_g = np.where(rows, log_g, self.log_g)
        self.importance = np.where(rows, importance, self.importance)
        self.log_beta = np.where(accept, log_beta, self.log_beta)
        self.log_likelihood = np.where(accept, proposed_ll, self.log_likelihood)
        self._log_prior_g = np.where(accept, proposed_prior, self._log_prior_g)
        rate = float(np.mean(accept))
        self.scale = float(min(MAX_SCALE, self.scale * np.exp(2.0 * (rate - TARGET_ACCEPTANCE))))
        return rate


def _log_prior_g(log_g: NDArray[np.float64]) -> NDArray[np.float64]:
    """log density of x = log g, g_d ~ Exp(1): sum_d (x_d - e^{x_d}) per row (M,)."""
    return np.asarray(np.sum(log_g - np.exp(log_g), axis=1))
