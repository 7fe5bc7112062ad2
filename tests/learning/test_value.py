"""What the next answer is worth: the one-step and KG(*) regret reductions, by hand."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from prefex_cli.learning.value import next_answer_value

# two samples of three profiles' rewards; beta = ln 3 makes P(A | sample) of the pair (0, 1)
# 3/4 for the first sample and 1/4 for the second
REWARDS = np.array([[1.0, 0.0, 0.5], [0.0, 1.0, 0.5]])
BETA = np.full(2, np.log(3.0))


def test_an_even_belief_gains_a_quarter_from_one_answer() -> None:
    value = next_answer_value(REWARDS, np.array([0.5, 0.5]), BETA, (0, 1), by_mean_reward=True)
    # choice 0 (E[r] ties, the first), regret 0.5; after A (weights 3/8, 1/8) profile 0 with
    # E[u] 3/8, after B profile 1 with 3/8: expected regret 1 - 3/4
    assert value.regret_reduction == pytest.approx(0.25)
    assert value.p_best_gain == pytest.approx(0.25)
    assert value.can_change
    assert value.regret_reduction_per_answer == pytest.approx(0.25)  # n = 1 buys the most


def test_an_answer_that_cannot_move_the_choice_is_worth_nothing_but_two_are_not() -> None:
    value = next_answer_value(REWARDS, np.array([0.8, 0.2]), BETA, (0, 1), by_mean_reward=True)
    # after B the weights are 0.2 and 0.15: profile 0 stays
    assert not value.can_change
    assert value.regret_reduction == pytest.approx(0.0, abs=1e-12)
    assert value.p_best_gain == pytest.approx(0.0, abs=1e-12)
    # two answers B (probability 0.8 / 16 + 0.2 * 9 / 16) move it to profile 1: regret 0.2
    # falls to 1 - (0.1125 + 0.3 + 0.45) = 0.1375, 0.0625 for two comparisons
    assert value.regret_reduction_per_answer == pytest.approx(0.03125)


@settings(max_examples=60, deadline=None)
@given(
    rewards=arrays(float, (5, 4), elements=st.floats(-3, 3)),
    raw_weights=arrays(float, 5, elements=st.floats(0.01, 1)),
    beta=st.floats(0.1, 20),
)
def test_the_bayes_choice_never_loses_by_asking(rewards, raw_weights, beta) -> None:
    """With the choice of lowest expected regret, information cannot raise the expected
    regret (the knowledge gradient is >= 0), and KG(*) is at least the one-step gradient."""
    value = next_answer_value(rewards, raw_weights, np.full(5, beta), (0, 1), by_mean_reward=False)
    assert value.regret_reduction >= -1e-12
    assert value.regret_reduction_per_answer >= value.regret_reduction - 1e-12
    assert value.can_change or value.regret_reduction == pytest.approx(0.0, abs=1e-12)
