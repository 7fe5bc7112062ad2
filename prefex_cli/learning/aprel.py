"""APReL's belief, reproduced setting for setting, for the ``aprel`` mode.

Prior uniform on the unit ball (log p = 0 if |w| <= 1, else -inf; the check is done in
floating point on the normalized proposal, so, as in APReL, about 1-2 % of unit-norm proposals
are rejected by rounding). Proposal w' = (w + 0.05 eps) / |w + 0.05 eps|, eps ~ N(0, I).
Accept if log u < log p(w'|D) - log p(w|D). One chain of 200 burn-in + 100 x 20 steps; every
20th state from the end of burn-in is kept (100 samples). Every update reruns the whole chain
on all the data, starting from the previous belief mean (the first chain, on the prior alone,
from a uniform random direction). beta is fixed (APReL cannot infer it; without a fixed value
it uses its default 1.0). The mean is the sample mean renormalized to unit length.

"About equal" answers use the weak-comparison likelihood APReL describes (its class for it
cannot be constructed, a bug); the strict answers the softmax, as APReL.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from .likelihood import answer_sign, signed_log_likelihood
from .sampling import chain_effective_sample_size, uniform_sphere
from .streams import Purpose, RandomStreams

APREL_PROPOSAL_STEP = 0.05
APREL_BURN_IN = 200
APREL_THIN = 20
APREL_SAMPLES = 100
APREL_DEFAULT_BETA = 1.0


class AprelBelief:
    """APReL's sampling-based belief: 100 chain samples, equally weighted."""

    beta_inferred = False

    def __init__(
        self, streams: RandomStreams, beta: float | None, equal_delta: float, dimension: int
    ) -> None:
        self.streams = streams
        self.beta_value = APREL_DEFAULT_BETA if beta is None else float(beta)
        self.equal_delta = equal_delta
        self.signed_differences = np.zeros((0, dimension))
        self.equal = np.zeros(0, dtype=bool)
        rng = streams.generator(Purpose.PRIOR, 0)
        start = uniform_sphere(rng, 1, dimension)[0]
        self.acceptance: float | None = None
        self.w, self.acceptance = self._chain(start, rng)
        self.ess = chain_effective_sample_size(self.w)

    @property
    def sample_count(self) -> int:
        return APREL_SAMPLES

    @property
    def beta(self) -> NDArray[np.float64]:
        return np.full(APREL_SAMPLES, self.beta_value)

    def mean(self) -> NDArray[np.float64]:
        total = self.w.mean(axis=0)
        return np.asarray(total / np.linalg.norm(total))

    def record(self, difference: NDArray[np.float64], code: int) -> None:
        """Add one answer and rerun the chain on all data from the previous mean."""
        signed = answer_sign(code) * difference
        self.signed_differences = np.vstack([self.signed_differences, signed[None, :]])
        self.equal = np.append(self.equal, code == 0)
        rng = self.streams.generator(Purpose.BELIEF, len(self.equal))
        self.w, self.acceptance = self._chain(self.mean(), rng)
        self.ess = chain_effective_sample_size(self.w)

    def samples(self) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """(w (100, 6), beta (100,), equal weights (100,))."""
        return self.w, self.beta, np.full(APREL_SAMPLES, 1.0 / APREL_SAMPLES)

    def equal_weight_samples(
        self, count: int, rng: np.random.Generator
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """APReL scores queries on its 100 samples themselves (``count`` is ignored)."""
        return self.w, self.beta

    def _log_posterior(self, w: NDArray[np.float64]) -> float:
        if not np.linalg.norm(w) <= 1.0:
            return -np.inf
        if len(self.equal) == 0:
            return 0.0
        signed_z = self.beta_value * (self.signed_differences @ w)
        return float(np.sum(signed_log_likelihood(signed_z, self.equal, self.equal_delta)))

    def _chain(
        self, start: NDArray[np.float64], rng: np.random.Generator
    ) -> tuple[NDArray[np.float64], float]:
        """Run one chain; returns (kept samples (100, d), acceptance rate of all steps)."""
        steps = APREL_BURN_IN + APREL_THIN * APREL_SAMPLES
        noise = APREL_PROPOSAL_STEP * rng.standard_normal((steps, start.shape[0]))
        log_u = np.log(rng.random(steps))
        current, current_lp = start, self._log_posterior(start)
        kept = np.empty((APREL_SAMPLES, start.shape[0]))
        accepted = 0
        for t in range(steps):
            moved = current + noise[t]
            proposal = moved / np.linalg.norm(moved)
            proposal_lp = self._log_posterior(proposal)
            if log_u[t] < proposal_lp - current_lp:
                current, current_lp = proposal, proposal_lp
                accepted += 1
            if t >= APREL_BURN_IN and (t - APREL_BURN_IN) % APREL_THIN == 0:
                kept[(t - APREL_BURN_IN) // APREL_THIN] = current
        return kept, accepted / steps
