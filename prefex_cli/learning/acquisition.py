"""Acquisition functions: how informative asking a pair would be, as a registry by name.

Every function scores the candidate pairs (P, 2) on S equally weighted belief samples
(w_m, beta_m) through an :class:`AcquisitionContext`; higher is better, the learner asks the
argmax. With r_m = Phi w_m (S, N) and p_m = P(A | w_m, beta_m) = sigmoid(beta_m (r_mi - r_mj)),
p_bar = mean_m p_m and H2(p) = -p log2 p - (1 - p) log2 (1 - p):

- ``best_profile_information``: I(answer; b) in bits, b = argmax_i r_i the best profile:
  H2(p_bar) - sum_b P(b) H2(p_bar_b), p_bar_b the mean of p_m over the samples whose best is b.
  This equals the expected drop of the entropy of P(best), computed exactly on the samples.
- ``mutual_information``: I(answer; w) in bits, APReL's formula
  (1/S) sum_m sum_r p_mr log2(S p_mr / sum_m' p_m'r) = H2(p_bar) - mean_m H2(p_m).
- ``volume_removal``: min over the answers of the expected volume removed, 1 - p_bar_r,
  i.e. min(p_bar, 1 - p_bar), maximized (APReL minimizes it: the wrong sign).
- ``disagreement``: 2 q (1 - q), q the fraction of samples ranking i above j: the chance that
  two independent samples disagree on the order of the pair.
- ``thompson``: two samples m1, m2 drawn at random; score max(r_m1,i + r_m2,j, r_m1,j + r_m2,i),
  whose argmax pairs the best profile under m1 with the best under m2 (or the runner-up under
  one of them when both agree).
- ``random``: a uniform random score.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

from ..errors import UsageError


@dataclass(frozen=True)
class AcquisitionContext:
    """The S equally weighted samples w (S, 6) and beta (S,), the scaled features (N, 6), the
    candidate pairs (P, 2) of profile indices, and the rng of the functions that draw."""

    w: NDArray[np.float64]
    beta: NDArray[np.float64]
    features: NDArray[np.float64]
    pairs: NDArray[np.int64]
    rng: np.random.Generator

    @cached_property
    def rewards(self) -> NDArray[np.float64]:
        """r_m = Phi w_m per sample (S, N)."""
        return np.asarray(self.w @ self.features.T)

    @cached_property
    def reward_difference(self) -> NDArray[np.float32]:
        """r_mi - r_mj per sample and pair (S, P), as w_m . (phi_i - phi_j), in float32.

        Scores only rank pairs, and float32 (relative error 1e-7) halves the memory traffic of
        these S x P arrays, the cost of query selection.
        """
        differences = self.features[self.pairs[:, 0]] - self.features[self.pairs[:, 1]]
        return np.asarray(self.w.astype(np.float32) @ differences.T.astype(np.float32))

    @cached_property
    def probability_a(self) -> NDArray[np.float32]:
        """p_m = P(A | w_m, beta_m) = sigmoid(z) = (1 + tanh(z / 2)) / 2 per sample and pair
        (S, P), z = beta_m (r_mi - r_mj); tanh is several times faster than scipy's expit."""
        probability = self.reward_difference * (0.5 * self.beta).astype(np.float32)[:, None]
        np.tanh(probability, out=probability)
        probability *= 0.5
        probability += 0.5
        return probability

    @cached_property
    def best_index(self) -> NDArray[np.int64]:
        """argmax_i r_mi per sample (S,)."""
        return np.asarray(np.argmax(self.rewards, axis=1))


AcquisitionFunction = Callable[[AcquisitionContext], NDArray[np.float64]]


def binary_entropy_bits(p: NDArray[np.floating]) -> NDArray[np.floating]:
    """H2(p) in bits (p's dtype), with 0 log 0 = 0."""
    tiny = np.finfo(p.dtype).tiny
    q = np.clip(1.0 - p, tiny, 1.0)
    p = np.clip(p, tiny, 1.0)
    return np.asarray(-(p * np.log2(p) + q * np.log2(q)))


def best_profile_information(context: AcquisitionContext) -> NDArray[np.float64]:
    probability = context.probability_a
    groups, members = np.unique(context.best_index, return_inverse=True)
    indicator = np.zeros((len(groups), probability.shape[0]), dtype=probability.dtype)
    indicator[members, np.arange(probability.shape[0])] = 1.0
    counts = indicator.sum(axis=1)
    group_mean = (indicator @ probability) / counts[:, None]
    share = counts / counts.sum()
    marginal = probability.mean(axis=0)
    return np.asarray(binary_entropy_bits(marginal) - share @ binary_entropy_bits(group_mean))


def mutual_information(context: AcquisitionContext) -> NDArray[np.float64]:
    probability = context.probability_a
    marginal = probability.mean(axis=0)
    return np.asarray(binary_entropy_bits(marginal)
                      - binary_entropy_bits(probability).mean(axis=0))


def volume_removal(context: AcquisitionContext) -> NDArray[np.float64]:
    marginal = context.probability_a.mean(axis=0)
    return np.asarray(np.minimum(marginal, 1.0 - marginal))


def disagreement(context: AcquisitionContext) -> NDArray[np.float64]:
    above = np.mean(context.reward_difference > 0.0, axis=0)
    return np.asarray(2.0 * above * (1.0 - above))


def thompson(context: AcquisitionContext) -> NDArray[np.float64]:
    first, second = context.rng.integers(0, context.rewards.shape[0], size=2)
    r1, r2 = context.rewards[first], context.rewards[second]
    i, j = context.pairs[:, 0], context.pairs[:, 1]
    return np.asarray(np.maximum(r1[i] + r2[j], r1[j] + r2[i]))


def random(context: AcquisitionContext) -> NDArray[np.float64]:
    return np.asarray(context.rng.random(context.pairs.shape[0]))


ACQUISITIONS: dict[str, AcquisitionFunction] = {
    "best_profile_information": best_profile_information,
    "mutual_information": mutual_information,
    "volume_removal": volume_removal,
    "thompson": thompson,
    "disagreement": disagreement,
    "random": random,
}
ACQUISITION_NAMES: tuple[str, ...] = tuple(ACQUISITIONS)


def check_acquisition(name: str) -> str:
    """``name`` if it is a registered acquisition, else UsageError listing the valid names."""
    if name not in ACQUISITIONS:
        raise UsageError(f"unknown acquisition {name!r}; valid: " + ", ".join(ACQUISITION_NAMES))
    return name


def get_acquisition(name: str) -> AcquisitionFunction:
    return ACQUISITIONS[check_acquisition(name)]
