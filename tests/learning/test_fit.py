"""The fit check: the Bayes factor against the other family, its threshold and its messages."""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml

from prefex_cli.learning.fit import MISFIT_BAYES_FACTOR, fit_check
from prefex_cli.learning.learner import Learner
from prefex_cli.learning.learner_settings import LearnerSettings, parse_learning
from prefex_cli.learning.models import LearningModel
from prefex_cli.yaml_section import Section


def test_a_linear_model_is_flagged_when_the_ideal_family_explains_the_answers_better() -> None:
    check = fit_check(LearningModel.LINEAR, -8.0, -8.0 + math.log(12.5), p_linear=0.074)
    assert check.misfit and check.bayes_factor == pytest.approx(12.5)
    assert check.message == (
        "the answers are not consistent with a linear preference (an ideal-point preference "
        "explains them 12.5 times better); P(best) is unreliable"
    )
    assert check.to_dict() == {
        "misfit": True,
        "model": "linear",
        "bayes_factor": 12.5,
        "threshold": MISFIT_BAYES_FACTOR,
        "p_linear": 0.074,
        "message": check.message,
    }


def test_below_the_threshold_the_answers_fit() -> None:
    factor = MISFIT_BAYES_FACTOR * 0.9
    check = fit_check(LearningModel.LINEAR, 0.0, math.log(factor), p_linear=0.3)
    assert not check.misfit
    assert check.message == (
        f"the answers fit a linear preference (Bayes factor {factor:.1f} for an ideal-point "
        f"one, below {MISFIT_BAYES_FACTOR:g})"
    )


def test_the_ideal_model_is_checked_against_the_linear_family() -> None:
    check = fit_check(LearningModel.IDEAL, -3.0, -3.0 - math.log(40.0), p_linear=0.97)
    assert check.misfit and check.bayes_factor == pytest.approx(40.0)
    assert check.message.startswith(
        "the answers are not consistent with an ideal-point preference (a linear preference "
        "explains them 40.0 times better)"
    )


def test_the_average_model_is_never_flagged_and_says_what_the_answers_favour() -> None:
    check = fit_check(LearningModel.AVERAGE, -5.0, -1.0, p_linear=0.018)
    assert not check.misfit and check.bayes_factor == pytest.approx(math.exp(4.0))
    assert check.message == (
        "the answers favour the ideal-point family (P 0.98); the learner averages both"
    )


def test_the_learner_warns_at_the_protocol_s_threshold() -> None:
    features = np.random.default_rng(3).random((8, 6))
    checks = {}
    for threshold in (1.0, MISFIT_BAYES_FACTOR, 1000.0):
        learner = Learner(features, LearnerSettings(prior_samples=2000, fit_threshold=threshold))
        for i, j, answer in ((0, 1, "A"), (2, 3, "B"), (4, 5, "A"), (6, 7, "B")):
            learner.record(i, j, answer)
        checks[threshold] = learner.fit_check()
    factors = {check.bayes_factor for check in checks.values() if check is not None}
    assert len(factors) == 1  # the same answers, the same evidence: only the threshold moves
    for threshold, check in checks.items():
        assert check is not None and check.threshold == threshold
        assert check.misfit == (check.bayes_factor >= threshold)
    strict = checks[1000.0]
    assert strict is not None and not strict.misfit and strict.message.endswith("below 1000)")


def test_a_protocol_sets_the_threshold_and_records_it() -> None:
    section = yaml.safe_load("learning:\n  fit_threshold: 1.85\n")["learning"]
    settings = parse_learning(Section("p.yaml", "learning", section))
    assert settings.fit_threshold == 1.85
    assert settings.to_document()["fit_threshold"] == 1.85
    assert LearnerSettings().fit_threshold == MISFIT_BAYES_FACTOR


@pytest.mark.parametrize("grade", [2, 1, 0, -1, -2])
def test_one_graded_answer_is_no_evidence_against_the_linear_family(grade: int) -> None:
    """Both families take a grade by the same ordinal likelihood: one answer about two
    profiles of an uninformative prior says little about which family is right (before, the
    ideal-point family took only the grade's sign, and one "A slightly" flagged a misfit)."""
    features = np.random.default_rng(3).random((8, 6))
    learner = Learner(features, LearnerSettings(prior_samples=4000, answers="graded"))
    learner.record(0, 1, None, grade=grade)
    check = learner.fit_check()
    assert check is not None and not check.misfit
    assert 1 / 1.5 < check.bayes_factor < 1.5, check.message
