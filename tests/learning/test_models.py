"""The reward models: linear reproduces the learner of before, ideal and average decide from
their own posteriors, the family posterior follows the evidence, fit check and stopping."""

from __future__ import annotations

import numpy as np
import pytest

from prefex_cli.answers import Answer
from prefex_cli.batch import generate_batch
from prefex_cli.learning.acquisition import REWARD_ACQUISITION_NAMES
from prefex_cli.learning.learner import Learner
from prefex_cli.learning.learner_settings import LearnerSettings
from prefex_cli.learning.stopping import StopDecision, StopRule
from prefex_cli.protocol import ProtocolSpec
from tests.support.snapshots import same_snapshot

SPEC = ProtocolSpec()


def _features(seed: int = 1, size: int = 40) -> np.ndarray:
    return SPEC.features.scale(generate_batch(SPEC.features, size, seed).features())


#: Recorded with the learner of commit e557cc4 (before the other models existed): default
#: settings, seed 4, answers drawn by np.random.default_rng(0).integers(3) per comparison.
RECORDED = [
    ((23, 3), "equal", 20, 0.063625655802),
    ((0, 28), "B", 28, 0.084589096648),
    ((9, 21), "B", 1, 0.0928),
    ((1, 16), "A", 1, 0.132998994545),
    ((8, 5), "A", 1, 0.16897538242),
    ((16, 20), "A", 8, 0.125376600729),
    ((34, 35), "A", 8, 0.1716),
    ((30, 26), "A", 2, 0.165907300672),
]


def test_the_linear_model_asks_and_decides_exactly_as_before() -> None:
    learner = Learner(_features(), LearnerSettings(seed=4, model="linear"))
    rng = np.random.default_rng(0)
    for pair, answer, preferred, top in RECORDED:
        i, j = learner.next_query()
        drawn = [Answer.A, Answer.B, Answer.EQUAL][int(rng.integers(3))]
        assert ((i, j), drawn.value) == (pair, answer)
        learner.record(i, j, drawn)
        result = learner.snapshot().result
        assert result.preferred_id == preferred
        assert max(result.p_best) == pytest.approx(top, abs=1e-9)


def _ideal_answers(features: np.ndarray, ideal: np.ndarray, i: int, j: int) -> Answer:
    """A noiseless ideal-point person with equal importances."""
    distance = np.linalg.norm(features[[i, j]] - ideal, axis=1)
    return Answer.A if distance[0] < distance[1] else Answer.B


@pytest.mark.parametrize("model", ["ideal", "average"])
@pytest.mark.parametrize("acquisition", REWARD_ACQUISITION_NAMES)
def test_every_reward_acquisition_asks_valid_new_pairs(model: str, acquisition: str) -> None:
    features = _features(size=12)
    learner = Learner(
        features,
        LearnerSettings(model=model, acquisition=acquisition, seed=3, prior_samples=1000),
    )
    seen = set()
    for _ in range(4):
        i, j = learner.next_query()
        assert learner.next_query() == (i, j) and i != j
        assert (min(i, j), max(i, j)) not in seen
        seen.add((min(i, j), max(i, j)))
        learner.record(i, j, _ideal_answers(features, np.full(6, 0.5), i, j))


def test_the_average_model_decides_by_expected_regret_and_reports_its_families() -> None:
    features = _features()
    learner = Learner(features, LearnerSettings(model="average", seed=2, prior_samples=4000))
    for _ in range(8):
        i, j = learner.next_query()
        learner.record(i, j, _ideal_answers(features, np.full(6, 0.5), i, j))
    summary, preferred = learner.decision()
    result = learner.result()
    assert preferred == result.preferred_id == int(np.argmax(summary.expected_utility))
    assert (
        result.p_best_preferred
        == result.p_best[preferred]
        == pytest.approx(summary.p_best[preferred])
    )
    assert sum(result.p_best) == pytest.approx(1.0)
    assert result.expected_regret == pytest.approx(1.0 - summary.expected_utility[preferred])
    families = result.family_probabilities
    assert families is not None and families["linear"] + families["ideal"] == pytest.approx(1.0)
    assert result.ideal_mean is not None and all(0 <= v <= 1 for v in result.ideal_mean.values())
    assert result.importance_mean is not None
    assert sum(result.importance_mean.values()) == pytest.approx(6.0)
    snapshot = learner.snapshot(planned=12)
    assert snapshot.result == result and snapshot.result.model == "average"
    assert snapshot.fit is not None and not snapshot.fit.misfit
    assert snapshot.stop == StopDecision(stop=False, reason="no stopping rule", comparisons=8)
    replayed = Learner.replay(features, learner.settings, learner.history)
    assert same_snapshot(replayed.snapshot(planned=12), snapshot)


def test_the_evidence_picks_the_family_that_answered() -> None:
    features = _features(seed=5)
    w_star = np.array([0.5, -0.4, 0.3, 0.5, -0.3, 0.4])
    settings = LearnerSettings(model="average", beta=20.0, seed=1)
    linear, ideal = Learner(features, settings), Learner(features, settings)
    for _ in range(24):
        i, j = linear.next_query()
        linear.record(i, j, Answer.A if features[i] @ w_star > features[j] @ w_star else Answer.B)
        i, j = ideal.next_query()
        ideal.record(i, j, _ideal_answers(features, np.full(6, 0.5), i, j))
    assert linear.result().family_probabilities["linear"] > 0.9  # type: ignore[index]
    assert ideal.result().family_probabilities["ideal"] > 0.9  # type: ignore[index]
    check = Learner.replay(
        features, LearnerSettings(model="linear", beta=20.0, seed=1), ideal.history
    ).fit_check()
    assert (
        check is not None
        and check.misfit
        and check.message.startswith("the answers are not consistent with a linear preference")
    )


def test_a_stopping_rule_is_decided_after_each_answer() -> None:
    features = _features(size=10)
    rule = StopRule(p_best=0.5, min_comparisons=3, max_comparisons=6)
    learner = Learner(
        features, LearnerSettings(model="linear", beta=20.0, seed=0, prior_samples=2000, stop=rule)
    )
    decisions: list[StopDecision] = []
    while not decisions or not decisions[-1].stop:
        i, j = learner.next_query()
        learner.record(i, j, Answer.A if features[i, 0] > features[j, 0] else Answer.B)
        decisions.append(learner.stop_decision(planned=12))
    assert 3 <= len(decisions) <= 6
    assert all(not d.stop for d in decisions[:-1]) and decisions[-1].comparisons == len(decisions)
    p_best = learner.result().p_best_preferred
    assert decisions[-1].reason in (
        f"P(best) of the preferred profile {p_best:.2f} >= 0.5",
        "all 6 comparisons done",
    )
    assert learner.snapshot(planned=12).stop == decisions[-1]


def test_aprel_mode_has_no_fit_check_and_stays_linear() -> None:
    learner = Learner(_features(size=6), LearnerSettings(mode="aprel", beta=5.0))
    i, j = learner.next_query()
    learner.record(i, j, Answer.A)
    assert learner.fit_check() is None and learner.model.value == "linear"
    snapshot = learner.snapshot()
    assert snapshot.fit is None and snapshot.result.family_probabilities is None
