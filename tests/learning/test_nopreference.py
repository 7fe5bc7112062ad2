"""The no-preference component and the predictive check (nopreference.py), in the learner, the
fit check, the stopping rule and the protocol."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from prefex_cli.errors import ProtocolError, UsageError
from prefex_cli.learning.fit import NO_PREFERENCE_BAYES_FACTOR, NO_PREFERENCE_MESSAGE, fit_check
from prefex_cli.learning.learner import Learner
from prefex_cli.learning.learner_settings import LearnerSettings
from prefex_cli.learning.models import LearningModel
from prefex_cli.learning.nopreference import (
    mixture_log_predictive,
    no_preference_log_evidence,
    no_preference_probability,
    predictive_check,
)
from prefex_cli.learning.stopping import AUTO_STOP, MEASURED_LENGTHS, NO_PREFERENCE_STOP, StopRule
from prefex_cli.protocol import protocol_from_text


def _sigmoid(x: float) -> float:
    return 1.0 / (1.0 + math.exp(-x))


def test_no_preference_evidence_is_a_coin_flip_per_strict_answer() -> None:
    delta = 0.1
    expected = 3 * math.log(0.5) + math.log((math.exp(0.2) - 1) * _sigmoid(-delta) ** 2)
    assert no_preference_log_evidence([False, True, False, False], delta) == pytest.approx(
        expected, abs=1e-12
    )
    assert no_preference_log_evidence([], delta) == 0.0


def test_no_preference_probability_is_bayes_rule() -> None:
    # pi0 Z0 / (pi0 Z0 + (1 - pi0) Z) with pi0 0.5, Z0 0.25, Z 0.75: 0.25
    assert no_preference_probability(0.5, math.log(0.25), math.log(0.75)) == pytest.approx(0.25)
    assert no_preference_probability(0.8, math.log(1.0), math.log(1.0)) == pytest.approx(0.8)


def test_the_predictive_check_against_hand_computed_values() -> None:
    q = np.array([0.8, 0.3, 0.5])
    check = predictive_check(list(np.log(q)), [False, False, False])
    expected = float(np.sum(q * np.log(q) + (1 - q) * np.log(1 - q)))
    variance = float(np.sum(q * (1 - q) * np.log(q / (1 - q)) ** 2))
    score = float(np.sum(np.log(q)))
    assert check.answers == 3
    assert check.score == pytest.approx(score)
    assert check.expected == pytest.approx(expected)
    assert check.z == pytest.approx((score - expected) / math.sqrt(variance))
    # "about equal" answers are left out; one strict answer gives z 0
    assert predictive_check([math.log(0.9), math.log(0.2)], [False, True]).z == 0.0


def test_the_average_model_predicts_with_each_family_s_posterior_share() -> None:
    linear, ideal = [math.log(0.5), math.log(0.9)], [math.log(0.5), math.log(0.3)]
    mixed = mixture_log_predictive(linear, ideal, 0.25)
    # first answer: 0.25 * 0.5 + 0.75 * 0.5; then P(linear | D1) still 0.25 (equal predictions)
    assert mixed[0] == pytest.approx(math.log(0.5))
    assert mixed[1] == pytest.approx(math.log(0.25 * 0.9 + 0.75 * 0.3))


def _learner(no_preference: float, seed: int = 3) -> Learner:
    features = np.random.default_rng(seed).random((12, 6))
    settings = LearnerSettings(
        prior_samples=2000, scoring_samples=200, seed=seed, no_preference=no_preference,
        model="linear",
    )  # fmt: skip
    return Learner(features, settings)


def _walk(learner: Learner, answers: str) -> None:
    for answer in answers:
        i, j = learner.next_query()
        learner.record(i, j, answer)


def test_the_component_changes_p_best_alone_never_the_queries_or_the_pick() -> None:
    answers = "ABBABAAB"
    on, off = _learner(0.5), _learner(0.0)
    _walk(on, answers)
    _walk(off, answers)
    assert on.history == off.history and on.preferred_id() == off.preferred_id()
    chance = on.no_preference()
    assert off.no_preference() is None and chance is not None and 0.0 < chance < 1.0
    p_on, p_off = np.array(on.result().p_best), np.array(off.result().p_best)
    np.testing.assert_allclose(p_on, (1 - chance) * p_off + chance / 12, atol=1e-12)
    assert on.result().no_preference == pytest.approx(chance)
    # the evidence is the linear family's: P0 follows from Z0 and Z_lin exactly
    log_z0 = len(answers) * math.log(0.5)
    log_z = on.families.linear.log_evidence  # type: ignore[union-attr]
    assert chance == pytest.approx(no_preference_probability(0.5, log_z0, log_z))


def test_answers_flagged_as_no_preference_say_so_in_the_record_and_the_result() -> None:
    learner = _learner(0.5)
    for answer in "AB" * 8:  # one pair, answered both ways in turn
        learner.record(0, 1, answer)
    log_factor = learner.no_preference_log_factor()
    assert log_factor is not None and math.exp(log_factor) >= NO_PREFERENCE_BAYES_FACTOR
    check = learner.fit_check()
    assert check is not None and check.misfit and check.no_preference is not None
    assert check.no_preference == pytest.approx(1 / (1 + math.exp(-log_factor)))
    assert check.message.startswith(NO_PREFERENCE_MESSAGE + " (P(no preference) 0.")
    assert ", Bayes factor " in check.message
    assert check.message.endswith("; P(best) is near chance")
    result = learner.result()
    assert result.notice == check.message
    assert result.summary_lines()[0] == f"Note: {check.message}"
    snapshot = learner.snapshot()
    assert snapshot.fit is not None and snapshot.fit.no_preference == pytest.approx(
        check.no_preference, abs=1e-4
    )


def test_without_the_checks_the_fit_record_is_as_before() -> None:
    """With both absolute checks off (the predictive one is on by default) the record is the
    family check's alone, as files written before the checks existed hold it."""
    learner = _learner(0.0)
    learner = Learner(learner.features, replace(learner.settings, predictive_z=0.0))
    _walk(learner, "AB")
    check = learner.fit_check()
    assert check is not None and check.no_preference is None and check.predictive_z is None
    assert set(check.to_dict()) == {
        "misfit", "model", "bayes_factor", "threshold", "p_linear", "message",
    }  # fmt: skip
    assert learner.result().no_preference is None


def test_the_predictive_check_flags_answers_below_its_threshold() -> None:
    check = fit_check(
        LearningModel.LINEAR, -8.0, -8.0, 0.5, predictive_z=-2.6, predictive_threshold=2.0
    )
    assert check.misfit and check.predictive_z == -2.6
    assert check.message == (
        "the answers were less predictable than a linear preference expects (predictive z "
        "-2.6 <= -2): random answers, an order effect or a preference no model explains; "
        "P(best) is unreliable"
    )
    calm = fit_check(
        LearningModel.AVERAGE, -8.0, -8.0, 0.5, predictive_z=-1.0, predictive_threshold=2.0
    )
    assert not calm.misfit


def test_no_early_stop_while_the_answers_may_carry_no_preference() -> None:
    rule = StopRule(p_best=0.4, min_comparisons=2, max_comparisons=16)
    assert rule.decide(6, 0.5, 0.1, 12).stop
    held = rule.decide(6, 0.5, 0.1, 12, no_preference=NO_PREFERENCE_STOP)
    assert not held.stop
    assert held.reason == (
        f"P(best) of the preferred profile 0.50 >= 0.4, but the answers may carry no "
        f"preference (P {NO_PREFERENCE_STOP:.2f} >= {NO_PREFERENCE_STOP:g})"
    )
    assert rule.decide(16, 0.5, 0.1, 12, no_preference=0.9).stop  # the maximum still ends it


def test_the_protocol_keys_and_their_ranges() -> None:
    spec = protocol_from_text("learning:\n  no_preference: 0.5\n  predictive_z: 2\n")
    assert spec.learning.no_preference == 0.5 and spec.learning.predictive_z == 2.0
    document = spec.learning.to_document()
    assert document["no_preference"] == 0.5 and document["predictive_z"] == 2.0
    assert "no_preference" not in protocol_from_text("name: x\n").learning.to_document()
    for text, message in (
        ("no_preference: 1", "learning.no_preference: expected a number in [0, 0.99], got 1"),
        ("predictive_z: -1", "learning.predictive_z: expected a number in [0, 10], got -1"),
    ):
        with pytest.raises(ProtocolError) as caught:
            protocol_from_text(f"learning:\n  {text}\n")
        assert message in str(caught.value)


def test_answers_that_always_take_the_second_profile_show_an_order_bias() -> None:
    features = np.random.default_rng(5).random((12, 6))
    settings = LearnerSettings(
        prior_samples=2000, scoring_samples=200, seed=5, order_bias=0.5, model="linear"
    )
    learner = Learner(features, settings)
    _walk(learner, "B" * 12)
    bias = learner.order_bias()
    assert bias is not None and bias[0] >= 0.3 and bias[0] >= 2 * bias[1]
    check = learner.fit_check()
    assert check is not None and check.misfit and check.order_bias == pytest.approx(bias[0])
    assert check.message.startswith("the answers follow the walking order: the profile walked "
                                    "second gains ")  # fmt: skip
    result = learner.result()
    assert result.order_bias == pytest.approx(bias[0])
    assert result.summary_lines()[1].startswith(f"order bias {bias[0]:+.2f} (sd ")
    plain = _learner(0.0)
    assert plain.order_bias() is None and plain.result().order_bias is None


def test_protocol_show_states_the_stopping_rule_s_maximum_and_its_measured_lengths(
    tmp_path: Path,
) -> None:
    from typer.testing import CliRunner

    from prefex_cli.cli.app import app

    path = tmp_path / "p.yaml"
    path.write_text("learning:\n  stop: auto\n", encoding="utf-8")
    shown = CliRunner().invoke(app, ["protocol", "show", str(path)]).stdout
    median, p90, most, source = MEASURED_LENGTHS[AUTO_STOP]
    assert shown.endswith(
        "# learning.stop: a session walks at most 16 comparisons\n"
        f"# measured: median {median:g}, 90th percentile {p90:g}, maximum {most:g} comparisons "
        f"({source})\n"
    )
    assert protocol_from_text(shown, "shown.yaml").learning.stop == AUTO_STOP
    plain = tmp_path / "q.yaml"
    plain.write_text("name: q\n", encoding="utf-8")
    assert "#" not in CliRunner().invoke(app, ["protocol", "show", str(plain)]).stdout
    custom = StopRule(p_best=0.6, min_comparisons=4)
    assert custom.length_lines(12) == ["learning.stop: a session walks at most 12 comparisons"]


def test_the_graded_likelihood_sums_to_one_and_matches_its_formula() -> None:
    from prefex_cli.learning.graded import (
        GRADE_THRESHOLDS,
        GRADES,
        draw_grade,
        grade_probabilities,
        graded_log_likelihood,
    )

    c1, c2 = GRADE_THRESHOLDS
    for z in (-3.0, -0.4, 0.0, 0.7, 2.5):
        probabilities = grade_probabilities(z)
        assert sum(probabilities.values()) == pytest.approx(1.0)
        assert probabilities[1] == pytest.approx(_sigmoid(z - c1) - _sigmoid(z - c2))
        assert probabilities[0] == pytest.approx(_sigmoid(z + c1) - _sigmoid(z - c1))
        for grade in GRADES:  # signed towards the grade's side, by its magnitude
            signed = z if grade >= 0 else -z
            value = graded_log_likelihood(np.array([signed]), abs(grade))[0]
            assert value == pytest.approx(math.log(probabilities[grade]), abs=1e-9)
    # the draw follows the cumulative order +2, +1, 0, -1, -2
    first = grade_probabilities(1.0)[2]
    assert draw_grade(1.0, first - 1e-9) == 2 and draw_grade(1.0, first + 1e-9) == 1
    assert draw_grade(1.0, 1 - 1e-12) == -2


def test_a_graded_session_learns_from_the_grades() -> None:
    features = np.random.default_rng(9).random((12, 6))
    settings = LearnerSettings(
        prior_samples=2000, scoring_samples=200, seed=9, answers="graded", model="linear",
        no_preference=0.5,
    )  # fmt: skip
    learner = Learner(features, settings)
    for grade in (2, -1, 0, 1, -2):
        i, j = learner.next_query()
        learner.record(i, j, None, grade=grade)
    assert [a.value for _, _, a in learner.history] == ["A", "B", "equal", "A", "B"]
    assert learner.no_preference() is not None
    with pytest.raises(UsageError, match="a grade must be one of 2, 1, 0, -1, -2, got 3"):
        learner.record(0, 1, None, grade=3)
    binary = _learner(0.0)
    with pytest.raises(UsageError, match=r"a graded answer needs learning\.answers: graded"):
        binary.record(0, 1, None, grade=1)
    spec = protocol_from_text("learning:\n  answers: graded\n")
    assert spec.learning.answers == "graded" and spec.learning.to_document()["answers"] == "graded"
    with pytest.raises(ProtocolError) as caught:
        protocol_from_text("learning:\n  answers: stars\n")
    assert "learning.answers: expected binary or graded, got 'stars'" in str(caught.value)


def test_a_simulated_participant_answers_graded_and_the_run_is_deterministic() -> None:
    from dataclasses import replace as _replace

    from prefex_cli.protocol import ProtocolSpec
    from prefex_cli.simulate import SimulationConfig, run_participant

    spec = ProtocolSpec()
    graded = _replace(spec, learning=_replace(spec.learning, answers="graded", prior_samples=2000))
    config = SimulationConfig(protocol=graded, participants=1, comparisons=3, model_beta=5.0)
    first, again = run_participant(config, 0), run_participant(config, 0)
    np.testing.assert_array_equal(first.top1, again.top1)
    np.testing.assert_array_equal(first.p_best_preferred, again.p_best_preferred)
    binary = _replace(graded, learning=_replace(graded.learning, answers="binary"))
    plain = run_participant(_replace(config, protocol=binary), 0)
    assert not np.array_equal(first.p_best_preferred, plain.p_best_preferred)


def test_the_fit_record_round_trips_its_new_fields_and_reads_old_ones() -> None:
    from prefex_cli.records.fields import decode, encode
    from prefex_cli.records.session import FitRecord
    from prefex_cli.session.learning_record import learning_record

    learner = _learner(0.5)
    for answer in "AB" * 8:
        learner.record(0, 1, answer)
    fit = learning_record(learner.snapshot()).fit
    assert fit is not None
    document = encode(fit)
    assert document["no_preference"] == fit.no_preference is not None
    assert decode(FitRecord, document, "fit") == fit
    old = {k: v for k, v in document.items() if k not in ("no_preference", "predictive_z")}
    old.pop("order_bias", None)
    read = decode(FitRecord, old, "fit")
    assert read.no_preference is None and read.predictive_z is None and read.order_bias is None


def test_a_known_order_bias_is_reported_with_no_spread_and_read_from_the_protocol() -> None:
    features = np.random.default_rng(5).random((12, 6))
    settings = LearnerSettings(
        prior_samples=2000, scoring_samples=200, seed=5, order_bias_mean=1.0, model="linear"
    )
    learner = Learner(features, settings)
    _walk(learner, "BABB")
    assert learner.order_bias() == pytest.approx((1.0, 0.0))
    spec = protocol_from_text("learning:\n  order_bias_mean: -0.3\n")
    assert spec.learning.order_bias_mean == -0.3
    assert spec.learning.to_document()["order_bias_mean"] == -0.3
    assert "order_bias_mean" not in protocol_from_text("name: x\n").learning.to_document()
    with pytest.raises(ProtocolError) as caught:
        protocol_from_text("learning:\n  order_bias_mean: 3\n")
    assert "learning.order_bias_mean: expected a number in [-2, 2], got 3" in str(caught.value)
