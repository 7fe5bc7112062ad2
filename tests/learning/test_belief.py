"""The importance-sampling belief: recovery, near-exactness, acceptance, determinism."""

from __future__ import annotations

import numpy as np
import pytest

from prefex_cli.learning.belief import ParticleBelief
from prefex_cli.learning.likelihood import log_likelihood
from prefex_cli.learning.posterior_summary import best_probabilities, mean_direction, summarize
from prefex_cli.learning.sampling import (
    chain_effective_sample_size,
    systematic_resample,
    uniform_sphere,
)
from prefex_cli.learning.streams import RandomStreams


def _answers(
    rng: np.random.Generator, w_star: np.ndarray, count: int, beta: float | None
) -> list[tuple[np.ndarray, int]]:
    """Random pairs of [0, 1]^6 features; noiseless answers if beta is None, else softmax."""
    data = []
    for _ in range(count):
        difference = rng.random(6) - rng.random(6)
        margin = float(difference @ w_star)
        if beta is None:
            code = 1 if margin > 0 else -1
        else:
            code = 1 if rng.random() < 1 / (1 + np.exp(-beta * margin)) else -1
        data.append((difference, code))
    return data


def _belief(seed: int, samples: int, beta: float | None = 5.0) -> ParticleBelief:
    return ParticleBelief(RandomStreams(seed), samples, beta, (0.5, 20.0), 0.1, 6)


@pytest.mark.parametrize("seed", [0, 1])
def test_recovers_w_star_from_200_noiseless_answers(seed: int) -> None:
    rng = np.random.default_rng(seed)
    w_star = uniform_sphere(rng, 1, 6)[0]
    belief = _belief(seed, 4000, beta=None)
    for difference, code in _answers(rng, w_star, 200, None):
        belief.record(difference, code)
    w, _, weights = belief.samples()
    assert float(mean_direction(w, weights) @ w_star) >= 0.95
    assert belief.resample_count > 0 and 0 < belief.ess <= 4000


def test_posterior_matches_brute_force_importance_sampling() -> None:
    rng = np.random.default_rng(3)
    w_star = uniform_sphere(rng, 1, 6)[0]
    data = _answers(rng, w_star, 12, 5.0)
    belief = _belief(3, 20000)
    for difference, code in data:
        belief.record(difference, code)
    reference = uniform_sphere(np.random.default_rng(77), 400_000, 6)
    differences = np.array([d for d, _ in data])
    codes = np.array([c for _, c in data])
    log_w = log_likelihood(5.0 * (reference @ differences.T), codes[None, :], 0.1).sum(axis=1)
    weights = np.exp(log_w - log_w.max())
    weights /= weights.sum()
    w, _, own = belief.samples()
    assert float(mean_direction(w, own) @ mean_direction(reference, weights)) > 0.999
    features = np.random.default_rng(4).random((40, 6))
    total_variation = (
        0.5
        * np.abs(
            best_probabilities(w, own, features) - best_probabilities(reference, weights, features)
        ).sum()
    )
    assert total_variation < 0.05


def test_acceptance_stays_in_its_target_band() -> None:
    rates = []
    for seed in range(3):
        rng = np.random.default_rng(seed)
        w_star = uniform_sphere(rng, 1, 6)[0]
        belief = _belief(seed, 10000)
        moved = 0
        for difference, code in _answers(rng, w_star, 30, 5.0):
            belief.record(difference, code)
            if belief.resample_count > moved:
                moved = belief.resample_count
                assert belief.acceptance is not None
                rates.append(belief.acceptance)
    assert len(rates) >= 6
    later = rates[1:]  # the first rejuvenation starts from an untuned step
    assert 0.25 <= float(np.median(later)) <= 0.40
    assert all(0.2 <= rate <= 0.5 for rate in later)


def test_summaries_p_best_sums_to_one_and_intervals_hold_the_mean() -> None:
    rng = np.random.default_rng(5)
    w_star = uniform_sphere(rng, 1, 6)[0]
    belief = _belief(5, 5000, beta=None)
    for difference, code in _answers(rng, w_star, 10, 5.0):
        belief.record(difference, code)
    features = rng.random((40, 6))
    w, beta, weights = belief.samples()
    summary = summarize(w, beta, weights, features, belief.ess, belief.acceptance)
    assert summary.p_best.shape == (40,)
    assert float(summary.p_best.sum()) == pytest.approx(1.0, abs=1e-12)
    assert np.linalg.norm(summary.mean_direction) == pytest.approx(1.0)
    mean = weights @ w
    assert np.all(summary.credible_intervals[:, 0] <= mean)
    assert np.all(mean <= summary.credible_intervals[:, 1])
    assert 0.5 <= summary.beta_median <= 20.0 and 0.5 <= summary.beta_mean <= 20.0


def test_same_seed_and_answers_give_the_identical_belief() -> None:
    data = _answers(
        np.random.default_rng(6), uniform_sphere(np.random.default_rng(6), 1, 6)[0], 15, 5.0
    )
    beliefs = [_belief(9, 3000, beta=None) for _ in range(2)]
    for belief in beliefs:
        for difference, code in data:
            belief.record(difference, code)
    first, second = beliefs
    assert first.resample_count > 0
    for a, b in zip(first.samples(), second.samples(), strict=True):
        assert np.array_equal(a, b)
    other = _belief(10, 3000, beta=None)
    assert not np.array_equal(other.w, _belief(9, 3000, beta=None).w)


def test_systematic_resampling_keeps_floor_or_ceil_copies() -> None:
    weights = np.array([0.5, 0.25, 0.125, 0.125])
    index = systematic_resample(weights, 8, np.random.default_rng(0))
    assert np.bincount(index, minlength=4).tolist() == [4, 2, 1, 1]


def test_chain_ess_of_independent_and_sticky_chains() -> None:
    rng = np.random.default_rng(0)
    independent = rng.standard_normal((1000, 2))
    assert 700 <= chain_effective_sample_size(independent) <= 1000
    sticky = np.repeat(rng.standard_normal((50, 2)), 20, axis=0)
    assert chain_effective_sample_size(sticky) < 100


def test_log_evidence_matches_the_mean_likelihood_of_prior_draws() -> None:
    """log p(answers) = log E_prior[prod_k P(D_k | w)], through resample-move steps."""
    rng = np.random.default_rng(8)
    w_star = uniform_sphere(rng, 1, 6)[0]
    data = _answers(rng, w_star, 12, 5.0)
    belief = _belief(8, 20000)
    for difference, code in data:
        belief.record(difference, code)
    assert belief.resample_count >= 1
    reference = uniform_sphere(np.random.default_rng(78), 400_000, 6)
    differences = np.array([d for d, _ in data])
    codes = np.array([c for _, c in data])
    log_weight = log_likelihood(5.0 * (reference @ differences.T), codes[None, :], 0.1).sum(axis=1)
    expected = float(np.log(np.mean(np.exp(log_weight - log_weight.max()))) + log_weight.max())
    assert belief.log_evidence == pytest.approx(expected, abs=0.05)


def _log_sigmoid(x: np.ndarray) -> np.ndarray:
    return -np.logaddexp(0.0, -x)


def test_a_known_order_bias_is_in_every_answer_s_likelihood_and_never_moves() -> None:
    """order_bias 0 with order_bias_mean b: every particle carries b (the oracle of
    bench/no_preference.py); an answer A to (A, B) has log-likelihood log sigmoid(beta (w . (phi_A
    - phi_B) - b)), an answer B log sigmoid(-beta (w . (phi_A - phi_B) - b)), and resample-move
    keeps b."""
    rng = np.random.default_rng(11)
    w_star = uniform_sphere(rng, 1, 6)[0]
    known = ParticleBelief(RandomStreams(4), 3000, 5.0, (0.5, 20.0), 0.1, 6, order_bias_mean=0.8)
    plain = _belief(4, 3000)
    assert known.bias is not None and np.all(known.bias == 0.8)
    np.testing.assert_array_equal(known.w, plain.w)  # the same prior draws of w
    first, code = _answers(rng, w_star, 1, 5.0)[0]
    w = known.w.copy()
    known.record(first, code)
    utility = w @ first - 0.8
    expected = _log_sigmoid(5.0 * utility) if code > 0 else _log_sigmoid(-5.0 * utility)
    # the answer's predictive probability is the prior mean of its likelihood (recorded before
    # any resampling, which this informative first answer may trigger)
    mean_likelihood = float(np.mean(np.exp(expected)))
    assert known.log_predictive[0] == pytest.approx(np.log(mean_likelihood), abs=1e-9)
    plain.record(first, code)
    assert abs(plain.log_predictive[0] - np.log(mean_likelihood)) > 0.01  # b matters
    for difference, code in _answers(rng, w_star, 40, 5.0):
        known.record(difference, code)
    assert known.resample_count > 0 and np.all(known.bias == 0.8)


def test_the_order_bias_prior_is_centred_on_its_mean() -> None:
    belief = ParticleBelief(
        RandomStreams(2), 20000, None, (0.5, 20.0), 0.1, 6, order_bias=0.5, order_bias_mean=-0.4
    )
    assert belief.bias is not None
    # mean within 4 standard errors (0.5 / sqrt(20000) = 0.0035), sd within 2 %
    assert abs(float(np.mean(belief.bias)) + 0.4) <= 4 * 0.5 / np.sqrt(20000)
    assert float(np.std(belief.bias)) == pytest.approx(0.5, rel=0.02)
