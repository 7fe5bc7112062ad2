"""Simulated participants: answer frequencies match their softmax model; seeds; the registry.

Frequencies over N = 4000 answers are compared with the model's probabilities with a tolerance
of 4 binomial standard deviations (a false alarm about once in 16000 runs per comparison).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from prefex_cli.answers import Answer
from prefex_cli.clock import VirtualClock
from prefex_cli.errors import UsageError
from prefex_cli.exo.sim.simulated import SimulatedExo
from prefex_cli.exo.sim.walker import WalkerParams
from prefex_cli.participants import (
    POWER_RATIO_SCALE,
    AnswerModel,
    IdealParticipant,
    LinearParticipant,
    PowerParticipant,
    Trial,
    answer_probabilities,
    draw_ideal_preference,
    make_participant,
    trial_power_ratio,
)
from prefex_cli.profiles import TorqueProfile
from prefex_cli.protocol import ProtocolSpec
from prefex_cli.records.telemetry import TelemetryBlock
from prefex_cli.session.device_spec import device_spec

PROTOCOL = ProtocolSpec()
SPACE = PROTOCOL.features
N = 4000
EMPTY = TelemetryBlock.empty()
A = TorqueProfile((6.0, 12.0, 14.0, 7.5, 58.0, 12.0), id=0)
B = TorqueProfile((7.0, 17.0, 18.0, 5.5, 62.0, 16.0), id=1)


def frequencies(participant: object, trial_a: Trial, trial_b: Trial) -> dict[Answer, float]:
    answers = [participant.answer(trial_a, trial_b) for _ in range(N)]  # type: ignore[attr-defined]
    return {choice: answers.count(choice) / N for choice in Answer}


def assert_matches(observed: dict[Answer, float], expected: tuple[float, float, float]) -> None:
    for choice, p in zip((Answer.A, Answer.B, Answer.EQUAL), expected, strict=True):
        sigma = math.sqrt(max(p * (1 - p), 1e-12) / N)
        assert abs(observed[choice] - p) <= 4 * sigma + 1e-9, (choice, observed, expected)


def test_answer_probabilities_follow_the_weak_comparison_softmax() -> None:
    p_a, p_b, p_equal = answer_probabilities(0.7, 0.2, beta=5.0, equal_delta=0.1)
    assert p_a == pytest.approx(1 / (1 + math.exp(0.1 + 5.0 * (0.2 - 0.7))))
    assert p_b == pytest.approx(1 / (1 + math.exp(0.1 + 5.0 * (0.7 - 0.2))))
    assert p_equal == pytest.approx((math.exp(0.2) - 1) * p_a * p_b)
    assert answer_probabilities(0.3, 0.3, 2.0, 0.0) == (0.5, 0.5, 0.0)


@pytest.mark.parametrize("beta", [1.0, 5.0, 20.0])
def test_linear_answer_frequencies_match_beta(beta: float) -> None:
    weights = np.array([0.5, -0.3, 0.2, 0.6, -0.4, 0.3])
    participant = LinearParticipant(weights, beta, SPACE, np.random.default_rng(1))
    u_a = weights @ SPACE.scale(A.vector())
    u_b = weights @ SPACE.scale(B.vector())
    assert participant.utility(Trial(A, EMPTY)) == pytest.approx(u_a)
    observed = frequencies(participant, Trial(A, EMPTY), Trial(B, EMPTY))
    assert_matches(observed, answer_probabilities(float(u_a), float(u_b), beta, 0.1))


@pytest.mark.parametrize("beta", [2.0, 10.0])
def test_ideal_answer_frequencies_match_beta(beta: float) -> None:
    ideal = np.array([6.5, 13.0, 15.0, 7.0, 59.0, 13.0])
    participant = IdealParticipant(ideal, beta, SPACE, np.random.default_rng(2))
    u_a, u_b = (participant.utility(Trial(p, EMPTY)) for p in (A, B))
    gap = SPACE.scale(A.vector()) - SPACE.scale(ideal)
    assert u_a == pytest.approx(-np.sqrt(np.sum(gap**2)))
    assert u_a > u_b  # A lies nearer the ideal
    observed = frequencies(participant, Trial(A, EMPTY), Trial(B, EMPTY))
    assert_matches(observed, answer_probabilities(u_a, u_b, beta, 0.1))
    at_ideal = Trial(TorqueProfile(tuple(ideal)), EMPTY)
    assert participant.utility(at_ideal) == 0.0


@pytest.fixture(scope="module")
def walked_trials() -> tuple[Trial, Trial]:
    """A and B walked 10 s each by the default subject (stance-to-swing 1.5)."""
    clock = VirtualClock()
    exo = SimulatedExo(device_spec(PROTOCOL), clock, walker=WalkerParams(), seed=4)
    clock.advance(3.0)
    exo.read_telemetry()
    trials = []
    for profile in (A, B):
        exo.set_profile(profile)
        exo.set_assistance(True)
        clock.advance(10.0)
        trials.append(Trial(profile, exo.read_telemetry()))
        exo.set_assistance(False)
        clock.advance(2.0)
        exo.read_telemetry()
    return trials[0], trials[1]


@pytest.mark.parametrize("beta", [5.0, 20.0])
def test_power_answer_frequencies_match_beta(
    walked_trials: tuple[Trial, Trial], beta: float
) -> None:
    trial_a, trial_b = walked_trials
    pr_a, pr_b = trial_power_ratio(trial_a), trial_power_ratio(trial_b)
    assert 0 <= pr_a < 1 and 0 <= pr_b < 1 and pr_a != pr_b
    participant = PowerParticipant(beta, np.random.default_rng(3))
    assert participant.utility(trial_a) == pytest.approx(-pr_a / POWER_RATIO_SCALE)
    observed = frequencies(participant, trial_a, trial_b)
    expected = answer_probabilities(-pr_a / POWER_RATIO_SCALE, -pr_b / POWER_RATIO_SCALE, beta, 0.1)
    assert_matches(observed, expected)
    lower = Answer.A if pr_a < pr_b else Answer.B
    assert observed[lower] > 0.5


def test_power_participant_needs_assisted_samples() -> None:
    clock = VirtualClock()
    exo = SimulatedExo(device_spec(PROTOCOL), clock)
    clock.advance(2.0)
    with pytest.raises(UsageError) as caught:
        trial_power_ratio(Trial(A, exo.read_telemetry()))
    assert str(caught.value) == (
        "power participant: the trial has no assisted samples with "
        "positive power, so there is nothing to judge"
    )


def test_make_participant_registry_and_seeds() -> None:
    linear = make_participant("linear", SPACE, seed=7)
    again = make_participant("linear", PROTOCOL, seed=7)
    assert isinstance(linear, LinearParticipant) and isinstance(again, LinearParticipant)
    np.testing.assert_array_equal(linear.weights, again.weights)
    assert np.linalg.norm(linear.weights) == pytest.approx(1.0)
    trial_a, trial_b = Trial(A, EMPTY), Trial(B, EMPTY)
    assert [linear.answer(trial_a, trial_b) for _ in range(50)] == [
        again.answer(trial_a, trial_b) for _ in range(50)
    ]
    assert isinstance(make_participant("power", SPACE, seed=1, weights=[1] * 6), PowerParticipant)
    ideal = make_participant("ideal", SPACE, seed=2, weights=[-1, 1, 1, 1, 1, 1])
    assert isinstance(ideal, IdealParticipant)
    assert np.all(ideal.weights >= 0)
    assert np.all((ideal.ideal >= SPACE.low) & (ideal.ideal <= SPACE.high))
    fixed = make_participant("linear", SPACE, seed=3, weights=[1, 0, 0, 0, 0, 0], beta=2.0)
    assert isinstance(fixed, LinearParticipant)
    assert fixed.beta == 2.0 and list(fixed.weights) == [1, 0, 0, 0, 0, 0]


def test_unknown_participant_lists_the_valid_names() -> None:
    with pytest.raises(UsageError) as caught:
        make_participant("oracle", SPACE, seed=0)
    assert str(caught.value) == "unknown participant model 'oracle'; valid: linear, power, ideal"


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"beta": -1.0}, "participant beta must be a number >= 0, got -1.0"),
        ({"weights": [1, 2]}, "linear participant weights: expected six finite numbers, got 2"),
    ],
)
def test_invalid_participant_settings(kwargs: dict[str, object], message: str) -> None:
    with pytest.raises(UsageError) as caught:
        make_participant("linear", SPACE, seed=0, **kwargs)  # type: ignore[arg-type]
    assert str(caught.value) == message


def test_position_bias_favours_the_second_of_two_equal_profiles() -> None:
    model = AnswerModel(beta=5.0, position_bias=0.2)
    p_a, p_b, p_equal = model.probabilities(0.4, 0.4)
    assert p_b == pytest.approx(1 / (1 + math.exp(-5.0 * 0.2))) and p_equal == 0.0
    assert p_a + p_b == pytest.approx(1.0)
    # a clear difference still wins over the bias
    assert model.probabilities(0.9, 0.2)[0] > 0.9
    participant = LinearParticipant(
        np.zeros(6), 5.0, SPACE, np.random.default_rng(4), equal_delta=0.0, position_bias=0.2
    )
    observed = frequencies(participant, Trial(A, EMPTY), Trial(B, EMPTY))
    assert_matches(observed, (p_a, p_b, 0.0))


def test_an_equal_threshold_makes_near_ties_about_equal() -> None:
    model = AnswerModel(beta=5.0, equal_threshold=0.05)
    assert model.probabilities(0.30, 0.34) == (0.0, 0.0, 1.0)
    assert model.answer(0.30, 0.34, 0.0) is Answer.EQUAL
    assert model.probabilities(0.30, 0.36) == answer_probabilities(0.30, 0.36, 5.0, 0.0)
    assert model.answer(0.9, 0.1, 0.5) is Answer.A and model.answer(0.1, 0.9, 0.5) is Answer.B


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"beta": -1.0}, "participant beta must be a number >= 0, got -1.0"),
        (
            {"beta": 1.0, "equal_delta": -0.5},
            "participant equal delta must be a number >= 0, got -0.5",
        ),
        (
            {"beta": 1.0, "equal_threshold": -0.1},
            "participant equal threshold must be a number >= 0, got -0.1",
        ),
        (
            {"beta": 1.0, "position_bias": math.inf},
            "participant position bias must be a finite number, got inf",
        ),
    ],
)
def test_bad_answer_models_are_named(kwargs: dict[str, float], message: str) -> None:
    with pytest.raises(UsageError) as caught:
        AnswerModel(**kwargs)
    assert str(caught.value) == message


def test_ideal_preferences_are_drawn_with_unequal_importances() -> None:
    rng = np.random.default_rng(5)
    drawn = [draw_ideal_preference(rng) for _ in range(200)]
    importances = np.array([p.importances for p in drawn])
    np.testing.assert_allclose(importances.sum(axis=1), 6.0)
    assert np.all(importances.std(axis=1) > 0.05)  # never all equal
    # uniform on the simplex: each importance has mean 1 and variance 6^2 * 5 / (36 * 7)
    assert importances.mean() == pytest.approx(1.0)
    assert importances.var() == pytest.approx(5 / 7, rel=0.2)
    ideals = np.array([p.ideal for p in drawn])
    assert np.all((ideals >= 0) & (ideals <= 1)) and ideals.mean() == pytest.approx(0.5, abs=0.05)
    features = rng.random((7, 6))
    preference = drawn[0]
    gap = features - preference.ideal
    np.testing.assert_allclose(
        preference.utilities(features), -np.sqrt((preference.importances * gap * gap).sum(axis=1))
    )


def test_session_participants_share_the_preference_models() -> None:
    ideal = make_participant("ideal", SPACE, seed=9)
    assert isinstance(ideal, IdealParticipant)
    assert not np.allclose(ideal.weights, 1.0) and ideal.weights.sum() == pytest.approx(6.0)
    trial = Trial(A, EMPTY)
    scaled = SPACE.scale(A.vector())[None, :]
    assert ideal.utility(trial) == pytest.approx(float(ideal.preference.utilities(scaled)[0]))
    linear = make_participant("linear", SPACE, seed=9, position_bias=0.1)
    assert isinstance(linear, LinearParticipant)
    assert linear.utility(trial) == pytest.approx(float(linear.preference.utilities(scaled)[0]))
    assert linear.model.position_bias == 0.1
