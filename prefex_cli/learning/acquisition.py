"""Acquisition functions: how informative asking a pair would be, as a registry by name.

Every function scores the candidate pairs (P, 2) on S equally weighted belief samples
(w_m, beta_m) through an :class:`AcquisitionContext`; higher is better, the learner asks the
argmax. With r_m = Phi w_m (S, N) and p_m = P(A | w_m, beta_m) = sigmoid(beta_m (r_mi - r_mj)),
p_bar = mean_m p_m and H2(p) = -p log2 p - (1 - p) log2 (1 - p):

- ``best_profile_information``: I(answer; b) in bits, b = argmax_i r_i the best profile:
  H2(p_bar) - sum_b P(b) H2(p_bar_b), p_bar_b the mean of p_m over the samples whose best is b.
  This equals the expected drop of the entropy of P(best), computed exactly on the samples.
- ``best_pair_information``: I(answer; (b, c)) in bits, the same formula with the samples
  grouped by the ordered pair (best profile b, runner-up c) instead of b alone: between
  best_profile_information and mutual information (the limit of ever finer groups).
- ``mutual_information``: I(answer; w) in bits, APReL's formula
  (1/S) sum_m sum_r p_mr log2(S p_mr / sum_m' p_m'r) = H2(p_bar) - mean_m H2(p_m).
- ``expected_alignment``: the expected alignment of the belief's mean direction with the true
  w after the answer, E_r[cos(mean_r / |mean_r|, w)] = sum_r P(r) |mean_r|
  = |(1/S) sum_m p_m w_m| + |(1/S) sum_m (1 - p_m) w_m| (the normalized posterior mean is the
  estimate that maximizes E[cos] under the belief, and E[cos] is then |E[w]|).
- ``expected_alignment_lookahead``: the expected alignment after this pair and the best pair
  after it, planned for each answer: sum_r1 max_q2 sum_r2 |(1/S) sum_m p_m,r1 p_m,q2,r2 w_m|
  (q2 never the same pair), for the LOOKAHEAD_CANDIDATES first pairs of highest one-step
  expected alignment. The others keep their one-step value, a lower bound of their two-step
  value (a second answer never lowers the expected norm), so the argmax is a planned pair.
  The greedy rule asks the pair best if it were the last; this one, the pair that sets up the
  best next one. Cost: one (P, S) x (S, 12 K) product.
- ``decision_value``: the expected reward of the profile the learner would pick after the
  answer, E_r[max_i phi_i . mean_r] = sum_r max_i phi_i . (1/S) sum_m p_mr w_m (a one-step
  knowledge gradient for the final choice, argmax_i phi_i . E[w]).
- ``volume_removal``: min over the answers of the expected volume removed, 1 - p_bar_r,
  i.e. min(p_bar, 1 - p_bar), maximized (APReL minimizes it: the wrong sign).
- ``disagreement``: 2 q (1 - q), q the fraction of samples ranking i above j: the chance that
  two independent samples disagree on the order of the pair.
- ``thompson``: two samples m1, m2 drawn at random; score max(r_m1,i + r_m2,j, r_m1,j + r_m2,i),
  whose argmax pairs the best profile under m1 with the best under m2 (or the runner-up under
  one of them when both agree).
- ``random``: a uniform random score.
- ``model_information``: I(answer; f) in bits, f the reward family (linear or ideal-point,
  average.py) of each sample of the two families' posterior mixture: the group formula of
  best_profile_information with the samples grouped by family. It asks the pairs on which the
  two families disagree most surely, so the fit check (fit.py) can tell them apart; it learns
  little about the best profile. The learner scores it on the mixture whatever its model.

How they compare on simulated participants, and the schedules that combine them (the default
asks by expected alignment first when beta is fixed): schedule.py.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

from ..errors import UsageError

#: Size of the (pairs, S) float32 blocks scores are computed in. Blocks this small are served
#: from the heap and stay in cache; whole (P, S) arrays (3 MB for the paper's batch at
#: S = 1000) are mapped fresh by the allocator on each query, and their page faults cost more
#: than the arithmetic.
BLOCK_BYTES = 256 * 1024

#: expected_alignment_lookahead plans two steps for this many first pairs, those of highest
#: one-step expected alignment.
LOOKAHEAD_CANDIDATES = 24


@dataclass(frozen=True)
class AcquisitionContext:
    """The S equally weighted samples w (S, 6) and beta (S,), the scaled features (N, 6), the
    candidate pairs (P, 2) of profile indices, and the rng of the functions that draw.

    A non-linear model has no w: it gives its samples as rewards r_m (S, N) instead
    (``sample_rewards``, with ``w`` None; :meth:`from_rewards`), and every acquisition that
    needs only the answer probabilities and the best profile of each sample (all but the
    expected-alignment family and decision_value) scores them the same way.

    Per-pair quantities are computed for a ``block`` (a slice of the pairs) in float32 (scores
    only rank pairs; relative error 1e-7) as (b, S) arrays, one row per pair, so that every
    sum over the samples runs along contiguous memory.
    """

    w: NDArray[np.float64] | None
    beta: NDArray[np.float64]
    features: NDArray[np.float64]
    pairs: NDArray[np.int64]
    rng: np.random.Generator
    sample_rewards: NDArray[np.float64] | None = None
    sample_families: NDArray[np.int64] | None = None

    @classmethod
    def from_rewards(
        cls,
        rewards: NDArray[np.float64],
        beta: NDArray[np.float64],
        features: NDArray[np.float64],
        pairs: NDArray[np.int64],
        rng: np.random.Generator,
        families: NDArray[np.int64] | None = None,
    ) -> AcquisitionContext:
        """A context of reward samples r_m (S, N) of any model, with their beta (S,) and, for
        model_information, the family of each sample (S,)."""
        return cls(None, beta, features, pairs, rng, rewards, families)

    @property
    def linear_w(self) -> NDArray[np.float64]:
        """The samples of w (S, 6); UsageError for a model without weights."""
        if self.w is None:
            raise UsageError(
                "this acquisition needs the linear model's weights; with another model use "
                "one of " + ", ".join(REWARD_ACQUISITION_NAMES)
            )
        return self.w

    @property
    def sample_count(self) -> int:
        return int(self.beta.shape[0])

    def reordered(self, order: NDArray[np.int64]) -> AcquisitionContext:
        """The same context with its samples in ``order``."""
        return replace(
            self,
            w=None if self.w is None else self.w[order],
            beta=self.beta[order],
            sample_rewards=None if self.sample_rewards is None else self.sample_rewards[order],
            sample_families=None if self.sample_families is None else self.sample_families[order],
        )

    @cached_property
    def rewards(self) -> NDArray[np.float64]:
        """r_m = Phi w_m per sample (S, N), or the model's reward samples."""
        if self.sample_rewards is not None:
            return self.sample_rewards
        return np.asarray(self.linear_w @ self.features.T)

    @cached_property
    def best_index(self) -> NDArray[np.int64]:
        """argmax_i r_mi per sample (S,)."""
        return np.asarray(np.argmax(self.rewards, axis=1))

    @cached_property
    def runner_up_index(self) -> NDArray[np.int64]:
        """The second-highest reward's profile per sample (S,)."""
        rewards = self.rewards.copy()
        rewards[np.arange(rewards.shape[0]), self.best_index] = -np.inf
        return np.asarray(np.argmax(rewards, axis=1))

    @cached_property
    def _pair_differences(self) -> NDArray[np.float32]:
        """phi_i - phi_j per pair (P, 6)."""
        differences = self.features[self.pairs[:, 0]] - self.features[self.pairs[:, 1]]
        return np.ascontiguousarray(differences, dtype=np.float32)

    @cached_property
    def _half_beta_w(self) -> NDArray[np.float32]:
        """(beta_m / 2) w_m, transposed (6, S): its product with a difference is z_m / 2."""
        return np.ascontiguousarray((0.5 * self.beta[:, None] * self.linear_w).T, dtype=np.float32)

    @cached_property
    def _half_beta_rewards(self) -> NDArray[np.float32]:
        """(beta_m / 2) r_m, transposed (N, S): row i minus row j is z / 2 of the pair (i, j)."""
        scaled = 0.5 * self.beta[:, None] * self.rewards
        return np.ascontiguousarray(scaled.T, dtype=np.float32)

    @cached_property
    def w32(self) -> NDArray[np.float32]:
        """The samples (S, 6) in float32."""
        return self.linear_w.astype(np.float32)

    @cached_property
    def half_mean_w32(self) -> NDArray[np.float32]:
        """E[w] / 2 over the samples (6,), float32."""
        return np.asarray(0.5 * self.w32.mean(axis=0))

    def blocks(self) -> list[slice]:
        """Consecutive slices of the pairs, each about BLOCK_BYTES of (pairs, S) float32."""
        size = max(8, BLOCK_BYTES // (4 * self.sample_count))
        return [slice(start, start + size) for start in range(0, self.pairs.shape[0], size)]

    def half_logit(self, block: slice = slice(None)) -> NDArray[np.float32]:
        """z / 2 = beta_m (r_mi - r_mj) / 2 per pair of ``block`` and sample (b, S); its sign
        is the sign of the reward difference (beta > 0)."""
        if self.w is None:
            pairs = self.pairs[block]
            return np.asarray(
                self._half_beta_rewards[pairs[:, 0]] - self._half_beta_rewards[pairs[:, 1]]
            )
        return np.asarray(self._pair_differences[block] @ self._half_beta_w)

    def tanh_half_logit(self, block: slice = slice(None)) -> NDArray[np.float32]:
        """tanh(z / 2) = 2 p_m - 1 (b, S), p_m = P(A | w_m, beta_m) = sigmoid(z): the
        probabilities' affine image, so sums over samples need no pass to rescale them
        (tanh is several times faster than scipy's expit here)."""
        values = self.half_logit(block)
        return np.tanh(values, out=values)

    def probability_a(self, block: slice = slice(None)) -> NDArray[np.float32]:
        """p_m = P(A | w_m, beta_m) = (1 + tanh(z / 2)) / 2 per pair and sample (b, S)."""
        probability = self.tanh_half_logit(block)
        probability *= 0.5
        probability += 0.5
        return probability


AcquisitionFunction = Callable[[AcquisitionContext], NDArray[np.float64]]


def binary_entropy_bits(p: NDArray[np.floating]) -> NDArray[np.floating]:
    """H2(p) in bits (p's dtype), with 0 log 0 = 0."""
    tiny = np.finfo(p.dtype).tiny
    q = np.clip(1.0 - p, tiny, 1.0)
    p = np.clip(p, tiny, 1.0)
    return np.asarray(-(p * np.log2(p) + q * np.log2(q)))


def _by_block(
    context: AcquisitionContext, score: Callable[[slice], NDArray[np.floating]]
) -> NDArray[np.float64]:
    """``score(block)`` for every block of pairs, concatenated (P, ...), in float64."""
    parts = [score(block) for block in context.blocks()]
    return np.concatenate(parts).astype(np.float64) if parts else np.zeros(0)


def _group_information(
    context: AcquisitionContext, labels: NDArray[np.int64]
) -> NDArray[np.float64]:
    """I(answer; g) in bits (P,), g = ``labels`` (S,) the group of each sample:
    H2(p_bar) - sum_g P(g) H2(p_bar_g).

    The samples are put in group order first, so the per-group sums are contiguous slices of
    each row (np.add.reduceat, O(S) per pair) rather than a (G, S) indicator product, and
    p_bar = sum_g P(g) p_bar_g."""
    order = np.argsort(labels, kind="stable")
    grouped = context.reordered(order)
    sorted_labels = labels[order]
    starts = np.flatnonzero(np.r_[True, sorted_labels[1:] != sorted_labels[:-1]])
    counts = np.diff(np.r_[starts, len(labels)]).astype(np.float32)
    share = counts / counts.sum()

    def score(block: slice) -> NDArray[np.floating]:
        group_mean = np.add.reduceat(grouped.tanh_half_logit(block), starts, axis=1)
        group_mean /= 2.0 * counts
        group_mean += 0.5
        return np.asarray(
            binary_entropy_bits(group_mean @ share) - binary_entropy_bits(group_mean) @ share
        )

    return _by_block(grouped, score)


def best_profile_information(context: AcquisitionContext) -> NDArray[np.float64]:
    return _group_information(context, context.best_index)


def best_pair_information(context: AcquisitionContext) -> NDArray[np.float64]:
    return _group_information(
        context, context.best_index * context.features.shape[0] + context.runner_up_index
    )


def mutual_information(context: AcquisitionContext) -> NDArray[np.float64]:
    def score(block: slice) -> NDArray[np.floating]:
        probability = context.probability_a(block)
        return np.asarray(
            binary_entropy_bits(probability.mean(axis=1))
            - binary_entropy_bits(probability).mean(axis=1)
        )

    return _by_block(context, score)


def _answer_moments(
    context: AcquisitionContext, block: slice
) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
    """P(r) E[w | r] = (1/S) sum_m p_mr w_m for r = A, B and each pair of ``block``: (b, 6)
    each, from p_m = (1 + t_m) / 2, t = tanh(z / 2)."""
    count = np.float32(context.sample_count)
    half_moment = (context.tanh_half_logit(block) @ context.w32) / (2.0 * count)
    return context.half_mean_w32 + half_moment, context.half_mean_w32 - half_moment


def expected_alignment(context: AcquisitionContext) -> NDArray[np.float64]:
    def score(block: slice) -> NDArray[np.floating]:
        moment_a, moment_b = _answer_moments(context, block)
        return np.asarray(np.linalg.norm(moment_a, axis=1) + np.linalg.norm(moment_b, axis=1))

    return _by_block(context, score)


def expected_alignment_lookahead(context: AcquisitionContext) -> NDArray[np.float64]:
    scores = expected_alignment(context)
    if len(scores) < 2:
        return scores
    candidates = np.argsort(-scores, kind="stable")[:LOOKAHEAD_CANDIDATES]
    count = np.float32(context.sample_count)
    tanh = replace(context, pairs=context.pairs[candidates]).tanh_half_logit()  # (K, S)
    # u: (S, 2K), column 2k is P(A | w_m) of candidate k, column 2k + 1 is P(B | w_m)
    u = np.stack([0.5 + 0.5 * tanh, 0.5 - 0.5 * tanh], axis=1).reshape(-1, tanh.shape[1]).T
    half_mean = (u.T @ context.w32) / (2.0 * count)  # (2K, 6): P(r1) E[w | r1] / 2
    weighted = (u[:, :, None] * context.w32[:, None, :]).reshape(u.shape[0], -1)
    weighted /= 2.0 * count

    def second_step(block: slice) -> NDArray[np.floating]:
        half_moment = (context.tanh_half_logit(block) @ weighted).reshape(-1, u.shape[1], 6)
        moment_a = half_mean + half_moment
        half_moment -= half_mean  # minus the moment of answer B: the same norm
        return np.asarray(
            np.sqrt(np.einsum("pcd,pcd->pc", moment_a, moment_a))
            + np.sqrt(np.einsum("pcd,pcd->pc", half_moment, half_moment))
        )

    values = _by_block(context, second_step)  # (P, 2K): sum_r2 P(r1, r2) |E[w | r1, r2]|
    columns = np.arange(2 * len(candidates))
    values[candidates[columns // 2], columns] = -np.inf  # the same pair twice is not a plan
    scores[candidates] = values.max(axis=0).reshape(-1, 2).sum(axis=1)
    return scores


def decision_value(context: AcquisitionContext) -> NDArray[np.float64]:
    features = context.features.T.astype(np.float32)

    def score(block: slice) -> NDArray[np.floating]:
        moment_a, moment_b = _answer_moments(context, block)
        return np.asarray((moment_a @ features).max(axis=1) + (moment_b @ features).max(axis=1))

    return _by_block(context, score)


def volume_removal(context: AcquisitionContext) -> NDArray[np.float64]:
    def score(block: slice) -> NDArray[np.floating]:
        marginal = 0.5 + 0.5 * context.tanh_half_logit(block).mean(axis=1)
        return np.asarray(np.minimum(marginal, 1.0 - marginal))

    return _by_block(context, score)


def disagreement(context: AcquisitionContext) -> NDArray[np.float64]:
    def score(block: slice) -> NDArray[np.floating]:
        above = np.mean(context.half_logit(block) > 0.0, axis=1)
        return np.asarray(2.0 * above * (1.0 - above))

    return _by_block(context, score)


def thompson(context: AcquisitionContext) -> NDArray[np.float64]:
    first, second = context.rng.integers(0, context.rewards.shape[0], size=2)
    r1, r2 = context.rewards[first], context.rewards[second]
    i, j = context.pairs[:, 0], context.pairs[:, 1]
    return np.asarray(np.maximum(r1[i] + r2[j], r1[j] + r2[i]))


def model_information(context: AcquisitionContext) -> NDArray[np.float64]:
    if context.sample_families is None:
        raise UsageError("model_information needs samples of both reward families")
    return _group_information(context, context.sample_families)


def random(context: AcquisitionContext) -> NDArray[np.float64]:
    return np.asarray(context.rng.random(context.pairs.shape[0]))


ACQUISITIONS: dict[str, AcquisitionFunction] = {
    "best_profile_information": best_profile_information,
    "mutual_information": mutual_information,
    "volume_removal": volume_removal,
    "thompson": thompson,
    "disagreement": disagreement,
    "random": random,
    "best_pair_information": best_pair_information,
    "expected_alignment": expected_alignment,
    "decision_value": decision_value,
    "expected_alignment_lookahead": expected_alignment_lookahead,
    "model_information": model_information,
}
ACQUISITION_NAMES: tuple[str, ...] = tuple(ACQUISITIONS)
#: The acquisitions that need the linear model's weights w, not only reward samples.
LINEAR_ONLY_ACQUISITIONS = frozenset(
    {"expected_alignment", "expected_alignment_lookahead", "decision_value"}
)
#: The acquisitions scored on both families' mixture, whatever the model.
FAMILY_ACQUISITIONS = frozenset({"model_information"})
REWARD_ACQUISITION_NAMES: tuple[str, ...] = tuple(
    name for name in ACQUISITION_NAMES if name not in LINEAR_ONLY_ACQUISITIONS
)


def check_acquisition(name: str) -> str:
    """``name`` if it is a registered acquisition, else UsageError listing the valid names."""
    if name not in ACQUISITIONS:
        raise UsageError(f"unknown acquisition {name!r}; valid: " + ", ".join(ACQUISITION_NAMES))
    return name


def get_acquisition(name: str) -> AcquisitionFunction:
    return ACQUISITIONS[check_acquisition(name)]
