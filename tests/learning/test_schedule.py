"""Acquisition schedules: parsing, exact errors, and which acquisition asks each query."""

from __future__ import annotations

import numpy as np
import pytest

from prefex_cli.answers import Answer
from prefex_cli.errors import UsageError
from prefex_cli.learning.learner import Learner
from prefex_cli.learning.learner_settings import LearnerSettings
from prefex_cli.learning.schedule import (
    FIXED_BETA_SCHEDULE,
    AcquisitionSchedule,
    check_schedule,
    resolve_schedule,
)


def test_stages_choose_the_queries_in_order() -> None:
    schedule = AcquisitionSchedule.parse("random:2,mutual_information:3 , thompson")
    assert [schedule.name_at(step) for step in range(7)] == (
        ["random"] * 2 + ["mutual_information"] * 3 + ["thompson"] * 2
    )
    assert str(schedule) == "random:2, mutual_information:3, thompson"
    assert schedule.names == ("random", "mutual_information", "thompson")


def test_a_bare_name_is_a_one_stage_schedule() -> None:
    schedule = AcquisitionSchedule.parse("best_profile_information")
    assert (
        schedule.stages == ()
        and schedule.name_at(0) == schedule.name_at(99) == "best_profile_information"
    )


def test_auto_resolves_by_how_beta_is_treated() -> None:
    schedule = AcquisitionSchedule.parse(FIXED_BETA_SCHEDULE)
    assert [schedule.name_at(step) for step in (0, 5, 6, 11)] == [
        "expected_alignment_lookahead",
        "expected_alignment_lookahead",
        "best_profile_information",
        "best_profile_information",
    ]
    assert LearnerSettings().acquisition == "auto"
    assert LearnerSettings().schedule == "best_profile_information"  # beta inferred
    assert LearnerSettings(beta=5.0, model="linear").schedule == FIXED_BETA_SCHEDULE
    # a model without weights scores its reward samples by best-profile information
    assert LearnerSettings(beta=5.0, model="average").schedule == "best_profile_information"
    assert LearnerSettings(beta=5.0, model="ideal").schedule == "best_profile_information"
    assert LearnerSettings(mode="aprel", beta=1.0).schedule == "mutual_information"
    assert LearnerSettings(beta=5.0, acquisition="random").schedule == "random"
    assert resolve_schedule(" auto ", beta_inferred=False) == FIXED_BETA_SCHEDULE


@pytest.mark.parametrize(
    "text, message",
    [
        (
            "expected_alignment:0, random",
            "acquisition stage 'expected_alignment:0': expected "
            "name:queries with queries a whole number >= 1 (the last stage has no count)",
        ),
        (
            "random, random",
            "acquisition stage 'random': expected name:queries with queries a "
            "whole number >= 1 (the last stage has no count)",
        ),
        (
            "random:2",
            "acquisition stage 'random:2': the last stage is a bare name (it chooses "
            "every later query)",
        ),
        (
            "entropy:3, random",
            "unknown acquisition 'entropy'; valid: best_profile_information, "
            "mutual_information, volume_removal, thompson, disagreement, random, "
            "best_pair_information, expected_alignment, decision_value, "
            "expected_alignment_lookahead, model_information",
        ),
        (
            "",
            "acquisition: expected a name, auto, or stages name:queries then a last name (e.g. "
            "'expected_alignment:6, best_profile_information'), got ''",
        ),
    ],
)
def test_bad_schedules_are_named(text: str, message: str) -> None:
    with pytest.raises(UsageError) as error:
        check_schedule(text)
    assert str(error.value) == message


def _answers(learner: Learner, count: int, w: np.ndarray) -> list[tuple[int, int]]:
    asked = []
    for _ in range(count):
        i, j = learner.next_query()
        asked.append((i, j))
        better = learner.features[i] @ w >= learner.features[j] @ w
        learner.record(i, j, Answer.A if better else Answer.B)
    return asked


def test_a_learner_asks_each_query_with_its_stage() -> None:
    """The belief does not depend on the acquisition, and each query's random stream is keyed
    by its step: so a staged learner asks what each stage's learner would ask at that step."""
    rng = np.random.default_rng(3)
    features = rng.random((12, 6))
    w = np.array([0.6, -0.2, 0.3, 0.5, -0.4, 0.3])
    staged = Learner(
        features,
        LearnerSettings(acquisition="random:3, mutual_information", prior_samples=2000, seed=5),
    )
    asked = _answers(staged, 5, w)
    only_random = Learner(
        features, LearnerSettings(acquisition="random", prior_samples=2000, seed=5)
    )
    assert _answers(only_random, 3, w) == asked[:3]
    for step in (3, 4):
        later = Learner.replay(
            features,
            LearnerSettings(acquisition="mutual_information", prior_samples=2000, seed=5),
            staged.history[:step],
        )
        assert later.next_query() == asked[step]
