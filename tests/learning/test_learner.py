"""The Learner API: queries, answers, results, snapshots, replay, argument errors."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from prefex_cli.answers import Answer
from prefex_cli.batch import generate_batch
from prefex_cli.errors import UsageError
from prefex_cli.learning.learner import Learner
from prefex_cli.learning.learner_settings import LearnerSettings, LearningMode
from prefex_cli.protocol import ProtocolSpec
from prefex_cli.records.features import FEATURE_NAMES
from tests.support.snapshots import same_snapshot

SPEC = ProtocolSpec()


def _features(seed: int = 0, size: int = 40) -> np.ndarray:
    return SPEC.features.scale(generate_batch(SPEC.features, size, seed).features())


def _session(learner: Learner, w_star: np.ndarray, count: int, seed: int = 0) -> None:
    rng = np.random.default_rng(seed)
    for _ in range(count):
        i, j = learner.next_query()
        margin = float((learner.features[i] - learner.features[j]) @ w_star)
        learner.record(i, j, Answer.A if rng.random() < 1 / (1 + np.exp(-5 * margin)) else Answer.B)


W_STAR = np.array([0.6, -0.2, 0.1, 0.5, -0.4, 0.3]) / np.linalg.norm(
    [0.6, -0.2, 0.1, 0.5, -0.4, 0.3]
)


@pytest.mark.parametrize(
    "acquisition",
    [
        "best_profile_information",
        "mutual_information",
        "volume_removal",
        "thompson",
        "disagreement",
        "random",
        "best_pair_information",
    ],
)
def test_queries_are_valid_new_pairs_and_stable_until_answered(acquisition: str) -> None:
    learner = Learner(
        _features(), LearnerSettings(acquisition=acquisition, seed=1, prior_samples=2000)
    )
    seen = set()
    for _ in range(8):
        i, j = learner.next_query()
        assert learner.next_query() == (i, j)
        assert 0 <= i < 40 and 0 <= j < 40 and i != j
        assert (min(i, j), max(i, j)) not in seen
        seen.add((min(i, j), max(i, j)))
        learner.record(i, j, Answer.B)


def test_result_and_snapshot_describe_the_belief() -> None:
    learner = Learner(_features(), LearnerSettings(seed=2, model="linear"))
    _session(learner, W_STAR, 12)
    result = learner.result()
    assert list(result.weights_mean) == list(FEATURE_NAMES)
    assert np.linalg.norm(list(result.weights_mean.values())) == pytest.approx(1.0)
    assert sum(result.p_best) == pytest.approx(1.0)
    assert len(result.p_best) == 40 and len(result.top_profiles) == 5
    assert result.top_profiles[0][1] == max(result.p_best)
    assert result.preferred_id == int(
        np.argmax(learner.features @ list(result.weights_mean.values()))
    )
    assert all(
        low <= result.weights_mean[n] <= high for n, (low, high) in result.weights_ci.items()
    )
    assert result.beta_inferred and 0.5 <= result.beta_estimate <= 20.0
    assert len(result.history) == 12 and result.ess > 0
    snapshot = learner.snapshot()
    assert snapshot.comparison == 12
    assert snapshot.pair == result.history[-1][:2]
    assert snapshot.answer is result.history[-1][2]
    assert snapshot.samples.shape == (200, 6)
    assert snapshot.beta_samples is not None and snapshot.beta_samples.shape == (200,)
    assert snapshot.compute_ms > 0
    assert snapshot.result == result


@pytest.mark.parametrize("mode", ["prefex", "aprel"])
def test_replaying_the_answers_gives_the_identical_belief(mode: str) -> None:
    settings = LearnerSettings(
        mode=mode, seed=5, prior_samples=5000, acquisition="mutual_information"
    )
    live = Learner(_features(3), settings)
    _session(live, W_STAR, 8 if mode == "prefex" else 3)
    replayed = Learner.replay(_features(3), settings, live.history)
    for a, b in zip(live.belief.samples(), replayed.belief.samples(), strict=True):
        assert np.array_equal(a, b)
    assert same_snapshot(live.snapshot(), replayed.snapshot())
    assert live.next_query() == replayed.next_query()


def test_aprel_mode_alone_is_aprels_settings() -> None:
    aprel = LearnerSettings(mode="aprel", beta=1.0)
    assert aprel.mode is LearningMode.APREL
    assert (aprel.acquisition, aprel.exclude_asked, aprel.shuffle_order) == (
        "mutual_information",
        False,
        False,
    )
    assert aprel.schedule == "mutual_information"
    prefex = LearnerSettings()
    assert (prefex.acquisition, prefex.exclude_asked, prefex.shuffle_order) == ("auto", True, True)
    # an explicit choice wins over the mode's default, and replace keeps it
    repeats = LearnerSettings(mode="aprel", exclude_asked=True)
    assert replace(repeats, seed=4).exclude_asked is True


def test_a_pair_asked_again_once_every_pair_is_used() -> None:
    learner = Learner(_features(size=3), LearnerSettings(seed=0, prior_samples=500))
    pairs = []
    for _ in range(4):
        i, j = learner.next_query()
        pairs.append((min(i, j), max(i, j)))
        learner.record(i, j, Answer.A)
    assert len(set(pairs[:3])) == 3 and pairs[3] in pairs[:3]


@pytest.mark.parametrize(
    "settings, message",
    [
        (
            dict(acquisition="entropy"),
            "acquisition: expected one of "
            "best_profile_information, mutual_information, volume_removal, thompson, disagreement, "
            "random, best_pair_information, expected_alignment, decision_value, "
            "expected_alignment_lookahead, model_information, auto, or stages name:queries then a "
            "last name (e.g. "
            "'expected_alignment:6, best_profile_information'), got 'entropy'",
        ),
        (dict(beta=0.0), "beta: expected a positive number, got 0.0"),
        (dict(beta=-2), "beta: expected a positive number, got -2"),
        (dict(mode="botorch"), "mode: expected one of prefex, aprel, got 'botorch'"),
        (
            dict(beta_prior=(2.0, 1.0)),
            "beta_prior: expected [min, max] with 0.01 <= min <= max <= 100, got [2, 1]",
        ),
        (dict(seed=-1), "seed: expected a whole number >= 0, got -1"),
        (dict(prior_samples=10), "prior_samples: expected a whole number >= 100, got 10"),
        (dict(resample_threshold=0), "resample_threshold: expected a number in (0, 1], got 0"),
    ],
)
def test_bad_settings_are_named(settings: dict, message: str) -> None:
    with pytest.raises(UsageError) as error:
        LearnerSettings(**settings)
    assert str(error.value) == message


def test_bad_features_and_answers_are_named() -> None:
    with pytest.raises(UsageError) as error:
        Learner(np.zeros((5, 3)))
    assert str(error.value) == "features must be an (N, 6) array with N >= 2, got shape (5, 3)"
    learner = Learner(_features(size=4), LearnerSettings(prior_samples=500))
    cases = [
        ((0, 4, "A"), "profile index j must be an integer in 0..3, got 4"),
        ((1, 1, "A"), "a comparison needs two different profiles, got 1 twice"),
        ((0, 1, "maybe"), "unknown answer 'maybe'; valid: A, B, equal"),
    ]
    for arguments, message in cases:
        with pytest.raises(UsageError) as error:
            learner.record(*arguments)
        assert str(error.value) == message
    assert learner.history == ()


@pytest.mark.parametrize("mode", ["prefex", "aprel"])
def test_equal_answer_without_delta_is_refused_and_changes_nothing(mode: str) -> None:
    learner = Learner(
        _features(size=4), LearnerSettings(mode=mode, beta=5.0, equal_delta=0.0, prior_samples=500)
    )
    before = [a.copy() for a in learner.belief.samples()]
    with pytest.raises(UsageError) as error:
        learner.record(0, 1, Answer.EQUAL)
    assert str(error.value).startswith("an 'equal' answer needs learning.equal_delta above 0")
    assert learner.history == ()
    for a, b in zip(before, learner.belief.samples(), strict=True):
        assert np.array_equal(a, b)
