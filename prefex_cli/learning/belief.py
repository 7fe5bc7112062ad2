"""The near-exact belief: importance sampling from the prior, with resample-move.

Particles (w_m, beta_m), m = 1..M, are drawn from the prior: w uniform on the unit sphere of
R^6, beta fixed or log-uniform over ``beta_prior`` (inferred). After answers D_1..D_k, the
importance weight of particle m is prod_k P(D_k | w_m, beta_m) (prior = proposal), kept as
cumulative log-weights. When Kish's effective sample size falls under
``resample_threshold * M``, the particles are resampled (systematic) to equal weights and
rejuvenated by ``move_sweeps`` Metropolis-Hastings sweeps on the full posterior: proposal
w' = (w + s eps) / |w + s eps| jointly with log beta' = log beta + s eta (beta inferred; the
log-uniform prior is flat in log beta, moves outside its bounds are rejected). The step s
follows the posterior's width (s is scaled by the ratio of sqrt(1 - |mean w|^2) to its value
at the previous rejuvenation) and after each sweep is multiplied by
exp(2 (acceptance - 0.325)) (capped at 2), which holds the acceptance rate in 25-40 %
(above only when the posterior is so broad that even capped steps, near-independent draws on
the sphere, are accepted more often; e.g. beta 1).

Order bias (``order_bias`` sigma_b > 0, off by default): each particle also carries b, the
utility the second-walked profile gets for free (prior N(0, sigma_b^2), drawn from a stream of
its own, ORDER_PRIOR, so w and beta draw as without it), and an answer to the pair (A, B) as
walked has z = beta (w . (phi_A - phi_B) - b). The MH sweep moves b with a Gaussian random walk
of step s sigma_b beside w and beta, accepted with the prior ratio. P(best) and the queries use
w and beta alone (b shifts every pair's preference by the same amount). ``order_bias_mean``
mu_b is the prior's mean (N(mu_b, sigma_b^2)); with sigma_b = 0 and mu_b != 0 the bias is known:
every particle carries b = mu_b and no sweep moves it (bench/no_preference.py's oracle, the
learner told the people's true order bias).

Every random draw comes from a stream keyed by the number of answers (see streams.py), so the
particles are a deterministic function of the seed and the answers.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.special import logsumexp

from .graded import graded_log_likelihood
from .likelihood import answer_sign, signed_log_likelihood
from .sampling import (
    effective_sample_size,
    normalized_weights,
    sphere_proposal,
    systematic_resample,
    uniform_sphere,
)
from .streams import Purpose, RandomStreams

BLOCK_BYTES = 256 * 1024
TARGET_ACCEPTANCE = 0.325
INITIAL_STEP = 1.5
MAX_STEP = 2.0


class ParticleBelief:
    """Weighted particles of p(w, beta | answers); see the module docstring for the math."""

    def __init__(
        self,
        streams: RandomStreams,
        sample_count: int,
        beta: float | None,
        beta_prior: tuple[float, float],
        equal_delta: float,
        dimension: int,
        resample_threshold: float = 0.5,
        move_sweeps: int = 5,
        order_bias: float = 0.0,
        order_bias_mean: float = 0.0,
    ) -> None:
        rng = streams.generator(Purpose.PRIOR, 0)
        self.streams = streams
        self.equal_delta = equal_delta
        self.beta_inferred = beta is None
        self.resample_threshold = resample_threshold
        self.move_sweeps = move_sweeps
        self.log_beta_bounds = (float(np.log(beta_prior[0])), float(np.log(beta_prior[1])))
        self.w = uniform_sphere(rng, sample_count, dimension)
        if beta is None:
            self.beta = np.exp(rng.uniform(*self.log_beta_bounds, size=sample_count))
        else:
            self.beta = np.full(sample_count, float(beta))
        self.order_bias = order_bias
        self.order_bias_mean = order_bias_mean
        self.bias: NDArray[np.float64] | None = None
        if order_bias > 0:
            bias_rng = streams.generator(Purpose.ORDER_PRIOR, 0)
            self.bias = order_bias_mean + order_bias * bias_rng.standard_normal(sample_count)
        elif order_bias_mean != 0:  # known, never moved
            self.bias = np.full(sample_count, float(order_bias_mean))
        self.order_signs = np.zeros(0)  # the coefficient of b in each signed z: -sign
        self.magnitudes = np.zeros(0, dtype=int)  # a graded answer's |grade|, -1 if not graded
        self.log_weight = np.zeros(sample_count)
        self.log_likelihood = np.zeros(sample_count)
        self.signed_differences = np.zeros((0, dimension))
        self.equal = np.zeros(0, dtype=bool)
        self.step = INITIAL_STEP
        self._spread: float | None = None
        self._proposal = np.empty((0, dimension))  # reused buffer of the MH proposals
        self.acceptance: float | None = None
        self.resample_count = 0
        self.ess = float(sample_count)
        self.log_evidence = 0.0
        self.log_predictive: list[float] = []  # log p(D_k | D_1..D_k-1), one per answer

    @property
    def sample_count(self) -> int:
        return int(self.w.shape[0])

    def record(self, difference: NDArray[np.float64], code: int, grade: int | None = None) -> None:
        """Add one answer: ``difference`` = phi_i - phi_j (6,), ``code`` +1 / -1 / 0, or a
        graded answer ``grade`` in -2..2 (graded.py; ``code`` is then its sign)."""
        step = len(self.equal)
        if grade is not None:
            code = int(np.sign(grade))
        signed = answer_sign(code) * difference
        utility = self.w @ signed
        if self.bias is not None:
            utility = utility - answer_sign(code) * self.bias
        if grade is None:
            increment = signed_log_likelihood(self.beta * utility, code == 0, self.equal_delta)
        else:
            increment = graded_log_likelihood(self.beta * utility, abs(grade))
        previous = self.log_weight - logsumexp(self.log_weight)
        predictive = float(logsumexp(previous + increment))
        self.log_evidence += predictive
        self.log_predictive.append(predictive)
        self.log_weight = self.log_weight + increment
        self.log_likelihood = self.log_likelihood + increment
        self.signed_differences = np.vstack([self.signed_differences, signed[None, :]])
        self.equal = np.append(self.equal, code == 0 and grade is None)
        self.magnitudes = np.append(self.magnitudes, -1 if grade is None else abs(grade))
        self.order_signs = np.append(self.order_signs, -answer_sign(code))
        self.ess = effective_sample_size(self.weights())
        if self.ess < self.resample_threshold * self.sample_count:
            self._resample_move(self.streams.generator(Purpose.BELIEF, step + 1))

    def weights(self) -> NDArray[np.float64]:
        """Normalized importance weights (M,)."""
        return normalized_weights(self.log_weight)

    def samples(self) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """(w (M, 6), beta (M,), normalized weights (M,))."""
        return self.w, self.beta, self.weights()

    def equal_weight_samples(
        self, count: int, rng: np.random.Generator
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``count`` equally weighted draws (systematic resampling): (w (S, 6), beta (S,))."""
        index = systematic_resample(self.weights(), count, rng)
        return self.w[index], self.beta[index]

    def _full_log_likelihood(
        self,
        w: NDArray[np.float64],
        beta: NDArray[np.float64],
        bias: NDArray[np.float64] | None = None,
    ) -> NDArray[np.float64]:
        """sum_k log P(D_k | w_m, beta_m) (M,), for the MH moves.

        Evaluated in float32 (relative error 1e-7, far below what changes an MH decision) and
        summed in float64, in blocks of particles of about BLOCK_BYTES: the (M, K) log-sigmoid
        is most of a sweep's cost, float32 makes it four times faster, and small blocks avoid
        the page faults of fresh large arrays. Current and proposed states both use this.
        """
        differences = self.signed_differences.T.astype(np.float32)
        graded = self.magnitudes >= 0
        total = np.empty(w.shape[0])
        rows = max(256, BLOCK_BYTES // (4 * max(1, differences.shape[1])))
        for start in range(0, w.shape[0], rows):
            block = slice(start, start + rows)
            signed_z = w[block].astype(np.float32) @ differences
            if bias is not None:
                signed_z += np.outer(bias[block], self.order_signs).astype(np.float32)
            signed_z *= beta[block].astype(np.float32)[:, None]
            terms = signed_log_likelihood(signed_z, self.equal[None, :], self.equal_delta)
            if graded.any():
                grades = graded_log_likelihood(signed_z, np.maximum(self.magnitudes, 0)[None, :])
                terms = np.where(graded[None, :], grades, terms)
            total[block] = terms.sum(axis=1, dtype=np.float64)
        return total

    def _resample_move(self, rng: np.random.Generator) -> None:
        index = systematic_resample(self.weights(), self.sample_count, rng)
        self.w, self.beta = self.w[index], self.beta[index]
        if self.bias is not None:
            self.bias = self.bias[index]
        spread = float(np.sqrt(max(1.0 - np.sum(np.mean(self.w, axis=0) ** 2), 1e-6)))
        if self._spread is not None:
            self.step *= spread / self._spread
        self._spread = spread
        # recomputed (not indexed) so current and proposed values come from the same sums
        self.log_likelihood = self._full_log_likelihood(self.w, self.beta, self.bias)
        self.log_weight = np.zeros(self.sample_count)
        rates = [self._sweep(rng) for _ in range(self.move_sweeps)]
        self.acceptance = float(np.mean(rates))
        self.resample_count += 1
        self.ess = float(self.sample_count)

    def _sweep(self, rng: np.random.Generator) -> float:
        """One MH move of every particle; returns its acceptance rate and adapts the step."""
        if self._proposal.shape != self.w.shape:
            self._proposal = np.empty_like(self.w)
        proposed_w = sphere_proposal(self.w, self.step, rng, out=self._proposal)
        proposed_beta = self.beta
        inside = np.ones(self.sample_count, dtype=bool)
        if self.beta_inferred:
            log_beta = np.log(self.beta) + self.step * rng.standard_normal(self.sample_count)
            low, high = self.log_beta_bounds
            inside = (log_beta >= low) & (log_beta <= high)
            proposed_beta = np.exp(np.clip(log_beta, low, high))
        proposed_bias: NDArray[np.float64] | None = None
        log_prior_ratio: NDArray[np.float64] | float = 0.0
        if self.bias is not None and self.order_bias > 0:
            scale, mean = self.order_bias, self.order_bias_mean
            proposed_bias = self.bias + self.step * scale * rng.standard_normal(self.sample_count)
            log_prior_ratio = ((self.bias - mean) ** 2 - (proposed_bias - mean) ** 2) / (
                2.0 * scale**2
            )
        elif self.bias is not None:  # known: every state, current and proposed, has it
            proposed_bias = self.bias
        proposed_ll = self._full_log_likelihood(proposed_w, proposed_beta, proposed_bias)
        log_u = np.log(rng.random(self.sample_count))
        accept = inside & (log_u < proposed_ll - self.log_likelihood + log_prior_ratio)
        if self.bias is not None and proposed_bias is not None and self.order_bias > 0:
            self.bias = np.where(accept, proposed_bias, self.bias)
        np.copyto(self.w, proposed_w, where=accept[:, None])
        self.beta = np.where(accept, proposed_beta, self.beta)
        self.log_likelihood = np.where(accept, proposed_ll, self.log_likelihood)
        rate = float(np.mean(accept))
        self.step = float(min(MAX_STEP, self.step * np.exp(2.0 * (rate - TARGET_ACCEPTANCE))))
        return rate
