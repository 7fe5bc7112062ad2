"""The aprel mode: APReL's chain settings, its rounding rejections, repeats, fixed beta."""

from __future__ import annotations

import numpy as np

from prefex_cli.answers import Answer
from prefex_cli.learning.aprel import APREL_DEFAULT_BETA, APREL_SAMPLES, AprelBelief
from prefex_cli.learning.learner import Learner
from prefex_cli.learning.learner_settings import LearnerSettings
from prefex_cli.learning.streams import RandomStreams


def test_prior_chain_rejects_only_by_rounding_and_samples_are_unit_vectors() -> None:
    belief = AprelBelief(RandomStreams(0), beta=None, equal_delta=0.1, dimension=6)
    w, beta, weights = belief.samples()
    assert w.shape == (APREL_SAMPLES, 6) and np.all(beta == APREL_DEFAULT_BETA)
    np.testing.assert_allclose(np.linalg.norm(w, axis=1), 1.0, atol=1e-12)
    assert np.all(weights == 1 / APREL_SAMPLES)
    # with no data every proposal is accepted unless |w'| > 1 in floating point
    assert belief.acceptance is not None and 0.97 <= belief.acceptance <= 0.999


def test_chain_mixes_poorly_as_measured() -> None:
    rng = np.random.default_rng(1)
    belief = AprelBelief(RandomStreams(1), beta=5.0, equal_delta=0.1, dimension=6)
    w_star = np.ones(6) / np.sqrt(6)
    for _ in range(6):
        difference = rng.random(6) - rng.random(6)
        belief.record(difference, 1 if difference @ w_star > 0 else -1)
    assert belief.acceptance is not None and belief.acceptance > 0.85
    assert belief.ess < 50


def test_aprel_mode_allows_repeats_and_keeps_the_pair_order() -> None:
    features = np.random.default_rng(2).random((3, 6))
    settings = LearnerSettings(
        mode="aprel",
        acquisition="mutual_information",
        beta=5.0,
        exclude_asked=False,
        shuffle_order=False,
        seed=3,
    )
    learner = Learner(features, settings)
    pairs = []
    for _ in range(4):
        i, j = learner.next_query()
        assert i < j
        pairs.append((i, j))
        learner.record(i, j, Answer.A)
    assert len(set(pairs)) < 4
    assert learner.result().beta_estimate == 5.0 and not learner.result().beta_inferred
