"""A beta prior learned from the lab's own earlier participants (hierarchical Bayes).

The learner's beta prior is log-uniform over ``learning.beta_prior`` = [low, high]. The default
[0.5, 20] is wide because nothing is known about the people yet; P(best) is then conservative for
people more rational than it expects, and a narrow prior overstates it for people less rational
(docs/learner.md; the figures in docs/evaluation.md). After some sessions the lab knows more:
each participant's answers D_i say how likely each beta is, through

    p(D_i | beta) = E_w[ prod_k P(D_ik | w, beta) ],   w uniform on the unit sphere of R^6,

the same softmax and weak-comparison likelihood as the learner (the pairs were chosen from
earlier answers only, so they do not enter it). It is estimated on a grid of log beta, on a
fixed set of antithetic pairs of sphere draws (w and -w: a single strict answer then has
p = 1/2 exactly, as it must).

The population's prior is itself unknown: a box [a, b] of the grid, every box equally likely
before the answers. Each box's posterior is proportional to prod_i (mean of p(D_i | beta) over
the grid points in [a, b]), and the prior for the next participant is the posterior predictive
q(beta) = sum over boxes of P(box | answers) x (log-uniform density of the box). The learner
takes a log-uniform box, so the fit returns the box with q's mean m and standard deviation s of
log beta (a box of log-width 2 sqrt(3) s centred on m), and exp(m), q's typical beta. A box
covering q's central 95 % instead would have a much larger spread than q (q is peaked, with
long tails).
With few participants the boxes stay uncertain and q stays wide (about the default after 10
people); with many it closes around the betas the people have (``python -m
bench.studies.population`` fits it to simulated people of one beta); a population of mixed betas
keeps it as wide as they are. It is a prior: the learner still infers each person's beta from it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.special import logsumexp

from .learner_settings import BETA_PRIOR_RANGE
from .likelihood import signed_log_likelihood
from .sampling import uniform_sphere

DEFAULT_BOX = (0.5, 20.0)
#: the beta grid: 48 equal steps of log beta across the default box, 9 more on either side
#: (about 0.25 to 40; the settings allow 0.01 to 100)
GRID = DEFAULT_BOX[0] * (DEFAULT_BOX[1] / DEFAULT_BOX[0]) ** (np.arange(-9, 58) / 48)
SPHERE_PAIRS = 10_000


@dataclass(frozen=True)
class BetaPriorFit:
    """The box to set (``low``, ``high``: the log-uniform box with the mean and spread of log
    beta of the next participant's posterior predictive) and ``typical`` = exp(that mean), from
    ``participants`` participants' ``answers`` answers."""

    low: float
    high: float
    typical: float
    participants: int
    answers: int

    @property
    def box(self) -> tuple[float, float]:
        return (self.low, self.high)


def sphere_draws(dimension: int, pairs: int = SPHERE_PAIRS) -> NDArray[np.float64]:
    """``2 pairs`` fixed draws, w then -w (the estimate is the same for every call)."""
    half = uniform_sphere(np.random.default_rng(0), pairs, dimension)
    return np.concatenate([half, -half])


def beta_log_evidence(
    differences: NDArray[np.float64],
    codes: Sequence[int],
    equal_delta: float,
    draws: NDArray[np.float64],
    grid: NDArray[np.float64] = GRID,
) -> NDArray[np.float64]:
    """log p(D | beta) at every ``grid`` beta (G,): ``differences`` (K, 6) phi_i - phi_j of
    each answered pair (scaled features), ``codes`` +1 (A), -1 (B), 0 (about equal)."""
    signs = np.array([-1.0 if code < 0 else 1.0 for code in codes])
    equal = np.array([code == 0 for code in codes])
    if len(signs) == 0:
        return np.zeros(len(grid))
    utility = draws @ (np.asarray(differences, dtype=float) * signs[:, None]).T  # (M, K)
    out = np.empty(len(grid))
    for g, beta in enumerate(grid):
        total = signed_log_likelihood(beta * utility, equal, equal_delta).sum(axis=1)
        out[g] = float(logsumexp(total)) - np.log(len(draws))
    return out


def fit_beta_prior(
    log_evidence: NDArray[np.float64], answers: int, grid: NDArray[np.float64] = GRID
) -> BetaPriorFit:
    """The prior for the next participant (module doc) from ``log_evidence`` (N participants,
    G grid points), :func:`beta_log_evidence` of each participant's answers."""
    table = np.atleast_2d(np.asarray(log_evidence, dtype=float))
    if table.shape[0] == 0 or table.shape[1] != len(grid):
        raise ValueError(f"log_evidence must be (N >= 1, {len(grid)}), got {table.shape}")
    predictive = predictive_density(table)
    log_grid = np.log(grid)
    mean = float(predictive @ log_grid)
    spread = float(np.sqrt(predictive @ (log_grid - mean) ** 2))
    half = np.sqrt(3.0) * spread  # a uniform of half-width h has standard deviation h / sqrt(3)
    low, high = (float(np.clip(np.exp(v), *BETA_PRIOR_RANGE)) for v in (mean - half, mean + half))
    return BetaPriorFit(
        _round(low),
        _round(high),
        _round(np.exp(mean)),
        table.shape[0],
        answers,
    )


def predictive_density(table: NDArray[np.float64]) -> NDArray[np.float64]:
    """q over the grid points (G,), summing to 1: every box [a, b] weighted by its posterior
    given ``table`` (N, G) of log p(D_i | beta_g), spread evenly over its points."""
    people, count = table.shape
    peak = table.max(axis=1, keepdims=True)
    running = np.concatenate([np.zeros((people, 1)), np.cumsum(np.exp(table - peak), 1)], 1)
    widths = np.arange(1, count + 1)
    log_post = np.full((count, count), -np.inf)  # row a, column b: the box [a, b], b >= a
    with np.errstate(divide="ignore"):  # a box in which some answer is impossible: log 0
        for a in range(count):
            sums = running[:, a + 1 :] - running[:, [a]]  # (N, count - a): [a, a], [a, a+1]..
            mean = np.log(sums) + peak - np.log(widths[: count - a])
            log_post[a, a:] = mean.sum(axis=0)
    post = np.exp(log_post - logsumexp(log_post))
    density = np.zeros(count)
    for a in range(count):
        spread = post[a, a:] / widths[: count - a]  # what box [a, a + k] gives each point
        density[a:] += np.cumsum(spread[::-1])[::-1]  # point a + j: the boxes reaching it
    return density / density.sum()


def _round(value: float) -> float:
    """Two significant digits (0.37, 2.9, 13): a prior's bounds need no more."""
    return float(f"{value:.2g}")
