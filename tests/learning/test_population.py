"""The beta prior learned from earlier participants: the evidence p(D | beta) against exact
values and the belief's own estimate, and the fit against the beta the answers came from."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from prefex_cli.learning.belief import ParticleBelief
from prefex_cli.learning.population import (
    DEFAULT_BOX,
    GRID,
    beta_log_evidence,
    fit_beta_prior,
    predictive_density,
    sphere_draws,
)
from prefex_cli.learning.sampling import uniform_sphere
from prefex_cli.learning.streams import RandomStreams

DRAWS = sphere_draws(6, 1000)


def _people(beta: float, count: int, answers: int, seed: int) -> np.ndarray:
    """log p(D_i | beta_g) (count, G) of ``count`` softmax people of rationality ``beta``,
    each answering ``answers`` random pairs of random scaled profiles."""
    rng = np.random.default_rng(seed)
    rows = []
    for _ in range(count):
        w = uniform_sphere(rng, 1, 6)[0]
        differences = rng.random((answers, 6)) - rng.random((answers, 6))
        p_a = 1.0 / (1.0 + np.exp(-beta * differences @ w))
        codes = [1 if u < p else -1 for u, p in zip(rng.random(answers), p_a, strict=True)]
        rows.append(beta_log_evidence(differences, codes, 0.0, DRAWS))
    return np.array(rows)


def test_one_strict_answer_has_probability_one_half_at_every_beta() -> None:
    # E_w[sigmoid(beta w.d)] = 1/2 for any d: w and -w are equally likely (antithetic draws)
    difference = np.array([[0.3, -0.2, 0.5, 0.1, -0.4, 0.2]])
    for code in (1, -1):
        assert beta_log_evidence(difference, [code], 0.0, DRAWS) == pytest.approx(
            np.full(len(GRID), np.log(0.5)), abs=1e-12
        )


def test_no_answer_is_certain_and_the_grid_spans_the_default_box() -> None:
    assert np.all(beta_log_evidence(np.zeros((0, 6)), [], 0.0, DRAWS) == 0.0)
    assert GRID[9] == pytest.approx(DEFAULT_BOX[0]) and GRID[57] == pytest.approx(DEFAULT_BOX[1])


def test_the_evidence_agrees_with_the_belief_s_sequential_estimate() -> None:
    # two independent estimators of log p(D | beta = 5): prior draws here, resample-move there
    rng = np.random.default_rng(3)
    w_star = uniform_sphere(rng, 1, 6)[0]
    differences = rng.random((12, 6)) - rng.random((12, 6))
    codes = [1 if d @ w_star > 0 else -1 for d in differences]
    codes[3] = 0  # one "about equal"
    belief = ParticleBelief(RandomStreams(5), 20000, 5.0, DEFAULT_BOX, 0.1, 6)
    for difference, code in zip(differences, codes, strict=True):
        belief.record(difference, code)
    assert belief.resample_count >= 1
    ours = beta_log_evidence(differences, codes, 0.1, sphere_draws(6), grid=np.array([5.0]))
    assert ours[0] == pytest.approx(belief.log_evidence, abs=0.08)


@pytest.mark.parametrize("beta", [1.5, 5.0])
def test_people_of_one_beta_give_a_box_around_it_narrower_than_the_default(beta: float) -> None:
    fit = fit_beta_prior(_people(beta, 60, 12, seed=int(beta * 10)), answers=720)
    assert fit.low < beta < fit.high
    assert beta / 2 < fit.typical < beta * 2
    assert np.log(fit.high / fit.low) < 0.8 * np.log(DEFAULT_BOX[1] / DEFAULT_BOX[0])
    assert (fit.participants, fit.answers) == (60, 720)


def test_answers_that_say_nothing_leave_the_box_wider_than_the_default() -> None:
    fit = fit_beta_prior(np.zeros((20, len(GRID))), answers=0)
    assert fit.low < DEFAULT_BOX[0] and fit.high > DEFAULT_BOX[1]


def test_more_people_of_one_beta_narrow_the_box() -> None:
    table = _people(5.0, 80, 12, seed=7)
    few, many = fit_beta_prior(table[:10], 120), fit_beta_prior(table, 960)
    assert np.log(many.high / many.low) < np.log(few.high / few.low)


rows = arrays(
    np.float64,
    st.tuples(st.integers(1, 5), st.just(len(GRID))),
    elements=st.floats(-30.0, 0.0, allow_nan=False),
)


@settings(max_examples=40, deadline=None)
@given(table=rows, shift=st.floats(-50.0, 50.0), seed=st.integers(0, 1000))
def test_the_predictive_is_a_distribution_blind_to_order_and_to_each_person_s_scale(
    table: np.ndarray, shift: float, seed: int
) -> None:
    density = predictive_density(table)
    assert np.all(density >= 0.0) and density.sum() == pytest.approx(1.0)
    order = np.random.default_rng(seed).permutation(len(table))
    shifted = table.copy()
    shifted[0] += shift  # a constant factor in one person's evidence is no information
    assert predictive_density(table[order]) == pytest.approx(density, abs=1e-9)
    assert predictive_density(shifted) == pytest.approx(density, abs=1e-9)
