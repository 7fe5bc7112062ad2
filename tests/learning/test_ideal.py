"""The ideal-point belief: its rewards, its posterior and evidence against brute force."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.special import expit, logsumexp

from prefex_cli.learning.ideal import (
    IMPORTANCE_TOTAL,
    IdealPointBelief,
    ideal_rewards,
    importance_weights,
    reflect_unit,
)
from prefex_cli.learning.streams import RandomStreams

unit = st.floats(0.0, 1.0, allow_nan=False)


@settings(max_examples=50, deadline=None)
@given(
    arrays(np.float64, (5, 6), elements=unit),
    arrays(np.float64, (3, 6), elements=unit),
    arrays(np.float64, (3, 6), elements=st.floats(0.0, 6.0)),
)
def test_rewards_are_minus_the_weighted_distance(
    features: np.ndarray, ideal: np.ndarray, importance: np.ndarray
) -> None:
    got = ideal_rewards(features, ideal, importance)
    for m in range(3):
        for i in range(5):
            gap = features[i] - ideal[m]
            expected = -np.sqrt(np.sum(importance[m] * gap * gap))
            assert got[m, i] == pytest.approx(expected, abs=1e-6)


@settings(max_examples=50, deadline=None)
@given(arrays(np.float64, (4, 6), elements=st.floats(-30.0, 30.0)))
def test_importances_sum_to_six_and_reflection_stays_in_the_box(log_g: np.ndarray) -> None:
    v = importance_weights(log_g)
    assert np.all(v >= 0)
    np.testing.assert_allclose(v.sum(axis=1), IMPORTANCE_TOTAL)
    folded = reflect_unit(log_g)
    assert np.all((folded >= 0) & (folded <= 1))


def test_reflection_is_the_identity_inside_and_a_mirror_at_the_faces() -> None:
    np.testing.assert_allclose(
        reflect_unit(np.array([0.0, 0.3, 1.0, 1.2, -0.3, 2.5, -1.75])),
        [0.0, 0.3, 1.0, 0.8, 0.3, 0.5, 0.25],
    )


FEATURES = np.random.default_rng(11).random((4, 6))
ANSWERS = [(0, 1, 1), (2, 3, -1), (0, 2, 1), (1, 3, 1), (0, 3, -1), (1, 2, 0), (2, 0, 1)]
BETA = 4.0


def _brute_force(draws: int) -> tuple[np.ndarray, float]:
    """P(best) and log evidence by independent prior draws weighted by the likelihood."""
    rng = np.random.default_rng(99)
    ideal = rng.random((draws, 6))
    g = rng.standard_exponential((draws, 6))
    rewards = ideal_rewards(FEATURES, ideal, IMPORTANCE_TOTAL * g / g.sum(axis=1, keepdims=True))
    log_weight = np.zeros(draws)
    delta = 0.1
    for i, j, code in ANSWERS:
        z = BETA * (rewards[:, i] - rewards[:, j])
        if code == 0:
            log_weight += np.log(np.expm1(2 * delta) * expit(z - delta) * expit(-z - delta))
        else:
            log_weight += np.log(expit(code * z))
    weights = np.exp(log_weight - log_weight.max())
    p_best = np.bincount(np.argmax(rewards, axis=1), weights=weights, minlength=4)
    return p_best / p_best.sum(), float(logsumexp(log_weight) - np.log(draws))


def test_posterior_and_evidence_match_brute_force_through_resample_move() -> None:
    belief = IdealPointBelief(RandomStreams(3), FEATURES, 20000, BETA, (0.5, 20.0), 0.1)
    for i, j, code in ANSWERS:
        belief.record(i, j, code)
    assert belief.resample_count >= 1  # the moves were exercised
    rewards = belief.rewards()
    p_best = np.bincount(np.argmax(rewards, axis=1), weights=belief.weights(), minlength=4)
    expected_p_best, expected_log_evidence = _brute_force(400_000)
    # Monte Carlo error: about 0.01 on P(best) and 0.03 on the log evidence at M = 20000
    np.testing.assert_allclose(p_best, expected_p_best, atol=0.03)
    assert belief.log_evidence == pytest.approx(expected_log_evidence, abs=0.08)


def test_the_belief_is_a_function_of_the_seed_and_the_answers() -> None:
    first, second = (
        IdealPointBelief(RandomStreams(5), FEATURES, 3000, None, (0.5, 20.0), 0.1) for _ in range(2)
    )
    for belief in (first, second):
        for i, j, code in ANSWERS:
            belief.record(i, j, code)
    np.testing.assert_array_equal(first.ideal, second.ideal)
    np.testing.assert_array_equal(first.log_beta, second.log_beta)
    assert first.log_evidence == second.log_evidence
    beta = first.beta
    assert np.all((beta >= 0.5 - 1e-12) & (beta <= 20.0 + 1e-12))


def test_reward_samples_are_equally_weighted_draws_of_the_particles() -> None:
    belief = IdealPointBelief(RandomStreams(6), FEATURES, 2000, 5.0, (0.5, 20.0), 0.1)
    for i, j, code in ANSWERS[:3]:
        belief.record(i, j, code)
    rewards, beta = belief.reward_samples(500, np.random.default_rng(0))
    assert rewards.shape == (500, 4) and np.all(beta == 5.0)
    # systematic resampling keeps P(best) within 1 / S of the weighted particles'
    weighted = np.bincount(
        np.argmax(belief.rewards(), axis=1), weights=belief.weights(), minlength=4
    )
    drawn = np.bincount(np.argmax(rewards, axis=1), minlength=4) / 500
    np.testing.assert_allclose(drawn, weighted, atol=0.02)


GRADED = [(0, 1, 2), (2, 3, -1), (0, 2, 1), (1, 3, 0), (0, 3, -2), (1, 2, 1), (2, 0, -1)]


def test_graded_answers_match_brute_force_by_the_ordinal_likelihood() -> None:
    """The ideal-point family takes a grade with the linear family's ordinal likelihood, so
    the two evidences are of the same answers: P(grade) = F(z - c) differences, c = (0.5, 2)."""
    belief = IdealPointBelief(RandomStreams(3), FEATURES, 20000, BETA, (0.5, 20.0), 0.1)
    for i, j, grade in GRADED:
        belief.record(i, j, int(np.sign(grade)), grade)
    assert belief.resample_count >= 1
    rng = np.random.default_rng(99)
    draws = 400_000
    ideal = rng.random((draws, 6))
    g = rng.standard_exponential((draws, 6))
    rewards = ideal_rewards(FEATURES, ideal, IMPORTANCE_TOTAL * g / g.sum(axis=1, keepdims=True))
    log_weight = np.zeros(draws)
    for i, j, grade in GRADED:
        z = BETA * (rewards[:, i] - rewards[:, j]) * (1.0 if grade >= 0 else -1.0)
        if abs(grade) == 2:
            p = expit(z - 2.0)
        elif abs(grade) == 1:
            p = expit(z - 0.5) - expit(z - 2.0)
        else:
            p = expit(z + 0.5) - expit(z - 0.5)
        log_weight += np.log(p)
    weights = np.exp(log_weight - log_weight.max())
    expected = np.bincount(np.argmax(rewards, axis=1), weights=weights, minlength=4)
    got = np.bincount(np.argmax(belief.rewards(), axis=1), weights=belief.weights(), minlength=4)
    np.testing.assert_allclose(got, expected / expected.sum(), atol=0.03)
    assert belief.log_evidence == pytest.approx(
        float(logsumexp(log_weight) - np.log(draws)), abs=0.08
    )
