"""Answers that carry no preference, and answers less predictable than the model expects.

The no-preference component (``learning.no_preference``, the prior probability pi0 > 0 turns
it on). Beside the reward model in use (linear, ideal-point, or their average), the learner
keeps the hypothesis H0 "these answers carry no preference": every strict answer is a coin
flip, P(A) = P(B) = sigmoid(0) = 1/2, and "about equal" has the weak model's probability at
zero reward difference, (e^{2 delta} - 1) sigmoid(-delta)^2 (likelihood.py). It is the limit
beta -> 0 of every family, a point mass at beta = 0 that the log-uniform prior on beta lacks.
Its evidence is exact, Z0 = prod_k P0(D_k), and with the evidence Z of the model in use (the
family's sequential Monte Carlo estimate; for ``average`` pi Z_lin + (1 - pi) Z_ideal):

    P(no preference | answers) = pi0 Z0 / (pi0 Z0 + (1 - pi0) Z)

Under H0 no profile is better than another, so P(best) is 1/K for each of the K profiles,
and the averaged P(best) is (1 - P0) P(best | model) + P0 / K. The preferred profile, the
queries and the expected utilities are the model's (H0 adds the same to every profile).

The predictive check (``learning.predictive_z``, a threshold z* > 0 turns it on) asks
whether the answers were as predictable as the model in use expects them to be. Before
answer k the model predicts P(A) = p_k (its posterior predictive given answers 1..k-1); the
answer's log score is log q_k (q_k = p_k for A, 1 - p_k for B). If the person answers as the
model predicts, log q_k has mean -H(p_k) = p_k log p_k + (1 - p_k) log(1 - p_k) and variance
p_k (1 - p_k) (log(p_k / (1 - p_k)))^2, and the standardized sum over the strict answers

    z = (sum_k log q_k + sum_k H(p_k)) / sqrt(sum_k Var_k)

is a martingale sum of mean 0 and variance 1 (Dawid's prequential check). A strongly
negative z says the answers were less predictable than the model's own belief expects:
random answers, answers that follow the order rather than the assistance, or a preference
no family explains. The answers are flagged when z <= -z*. "About equal" answers are left
out (the weak model's three answers do not share one predictive). With fewer than two
strict answers or no spread of the predictions, z is 0.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .likelihood import signed_log_likelihood

NO_PREFERENCE_MAX = 0.99
PREDICTIVE_Z_MAX = 10.0


def no_preference_log_evidence(equal: Sequence[bool], delta: float) -> float:
    """log Z0 = sum_k log P0(D_k): log 1/2 per strict answer, the weak model's P(equal) at
    zero reward difference per "about equal"."""
    flags = np.asarray(equal, dtype=bool)
    if len(flags) == 0:
        return 0.0
    terms = signed_log_likelihood(np.zeros(len(flags)), flags, delta)
    return float(np.sum(terms))


def no_preference_probability(prior: float, log_z0: float, log_z: float) -> float:
    """P(no preference | answers) = pi0 Z0 / (pi0 Z0 + (1 - pi0) Z)."""
    log_ratio = math.log1p(-prior) + log_z - math.log(prior) - log_z0
    return float(1.0 / (1.0 + math.exp(min(700.0, max(-700.0, log_ratio)))))


@dataclass(frozen=True)
class PredictiveCheck:
    """The prequential check of the module doc: ``z``, the log score of the strict answers,
    its expectation and standard deviation under the model, and how many answers count."""

    z: float
    score: float
    expected: float
    sd: float
    answers: int


def predictive_check(log_predictive: Sequence[float], equal: Sequence[bool]) -> PredictiveCheck:
    """The check from the model's log predictive of each answer given the ones before."""
    flags = np.asarray(equal, dtype=bool)
    log_q = np.asarray(log_predictive, dtype=float)[~flags[: len(log_predictive)]]
    q = np.clip(np.exp(log_q), 1e-12, 1.0 - 1e-12)
    log_other = np.log1p(-q)
    score = float(np.sum(log_q))
    expected = float(np.sum(q * log_q + (1.0 - q) * log_other))
    variance = float(np.sum(q * (1.0 - q) * (log_q - log_other) ** 2))
    sd = math.sqrt(variance)
    z = (score - expected) / sd if len(q) >= 2 and sd > 1e-9 else 0.0
    return PredictiveCheck(z, score, expected, sd, len(q))


def mixture_log_predictive(
    linear: Sequence[float], ideal: Sequence[float], linear_prior: float
) -> list[float]:
    """log p(D_k | D_<k) of the average model: each family's predictive weighted by its
    posterior probability after the answers before k."""
    first, second = np.asarray(linear, dtype=float), np.asarray(ideal, dtype=float)
    log_linear = math.log(linear_prior) + np.r_[0.0, np.cumsum(first)[:-1]]
    log_ideal = math.log1p(-linear_prior) + np.r_[0.0, np.cumsum(second)[:-1]]
    total = np.logaddexp(log_linear, log_ideal)
    mixed = np.logaddexp(log_linear - total + first, log_ideal - total + second)
    return [float(v) for v in mixed]
