"""The protocol's learning section: every key's documented range, one bad value each; the
round trip through ``prefex protocol show``; the settings that are not protocol keys."""

from __future__ import annotations

from pathlib import Path

import pytest
from typer.testing import CliRunner

from prefex_cli.cli.app import app
from prefex_cli.errors import InvalidSetting, ProtocolError
from prefex_cli.learning.learner_settings import LearnerSettings
from prefex_cli.learning.models import LearningModel
from prefex_cli.learning.stopping import AUTO_STOP, NO_STOP, StopRule
from prefex_cli.protocol import protocol_from_text

runner = CliRunner()

BAD = [
    ("mode: botorch", "learning.mode: expected one of prefex, aprel, got 'botorch'"),
    ("model: gp", "learning.model: expected one of linear, ideal, average, auto, got 'gp'"),
    (
        "{mode: aprel, model: ideal}",
        "learning.model: expected linear or auto in aprel mode (APReL is linear), got 'ideal'",
    ),
    (
        "{model: average, acquisition: 'expected_alignment:6, best_profile_information'}",
        "learning.acquisition: expected an acquisition the average model can score "
        "(expected_alignment needs the linear model's weights), got "
        "'expected_alignment:6, best_profile_information'",
    ),
    ("beta: 0", "learning.beta: expected a positive number, got 0"),
    ("beta: 1000", "learning.beta: expected a number <= 100, got 1000"),
    (
        "beta_prior: [0.5, 1.0e+308]",
        "learning.beta_prior: expected [min, max] with 0.01 <= min <= max <= 100, "
        "got [0.5, 1e+308]",
    ),
    (
        "beta_prior: [0.001, 5]",
        "learning.beta_prior: expected [min, max] with 0.01 <= min <= max <= 100, got [0.001, 5]",
    ),
    ("equal_delta: -0.1", "learning.equal_delta: expected a number in [0, 2], got -0.1"),
    ("equal_delta: 3", "learning.equal_delta: expected a number in [0, 2], got 3"),
    ("exclude_asked: 1", "learning.exclude_asked: expected true or false, got 1"),
    ("prior_samples: 50", "learning.prior_samples: expected a whole number >= 100, got 50"),
    (
        "prior_samples: 2000000",
        "learning.prior_samples: expected a whole number <= 1,000,000, got 2000000",
    ),
    ("prior_samples: many", "learning.prior_samples: expected a whole number >= 100, got 'many'"),
    ("linear_prior: 0", "learning.linear_prior: expected a number in [0.01, 0.99], got 0"),
    ("linear_prior: 1.0", "learning.linear_prior: expected a number in [0.01, 0.99], got 1.0"),
    ("fit_threshold: 0.5", "learning.fit_threshold: expected a number in [1, 1000], got 0.5"),
    ("fit_threshold: high", "learning.fit_threshold: expected a number in [1, 1000], got 'high'"),
    (
        "stop: sometimes",
        "learning.stop: expected none, auto, or a mapping of p_best, expected_regret, "
        "min_comparisons, max_comparisons, got 'sometimes'",
    ),
    (
        "stop: {min_comparisons: 3}",
        "learning.stop: expected a p_best or an expected_regret threshold, got a mapping",
    ),
    ("stop: {p_best: 2}", "learning.stop.p_best: expected a number in (0, 1], got 2"),
    (
        "stop: {expected_regret: 1.0e+308}",
        "learning.stop.expected_regret: expected a number in [0, 1], got 1e+308",
    ),
    (
        "stop: {p_best: 0.8, min_comparisons: 0}",
        "learning.stop.min_comparisons: expected a whole number in [1, 100], got 0",
    ),
    (
        "stop: {p_best: 0.8, min_comparisons: 6, max_comparisons: 4}",
        "learning.stop.max_comparisons: expected a whole number in [6, 100], got 4",
    ),
    (
        "stop: {p_best: 0.8, when: 3}",
        "learning.stop.when: unknown key (known keys here: expected_regret, max_comparisons, "
        "min_comparisons, p_best)",
    ),
]


@pytest.mark.parametrize(("line", "message"), BAD, ids=[m.split(",")[0] for _, m in BAD])
def test_each_bad_learning_value_is_named(line: str, message: str) -> None:
    key, _, value = line.partition(": ")
    text = f"learning: {line}\n" if line.startswith("{") else f"learning:\n  {key}: {value}\n"
    with pytest.raises(ProtocolError) as caught:
        protocol_from_text(text, "x.yaml")
    assert str(caught.value) == f"x.yaml: {message}"


@pytest.mark.parametrize(
    ("settings", "message"),
    [
        (dict(seed=-1), "seed: expected a whole number >= 0, got -1"),
        (dict(scoring_samples=5), "scoring_samples: expected a whole number >= 10, got 5"),
        (
            dict(scoring_samples=200_000),
            "scoring_samples: expected a whole number <= 100,000, got 200000",
        ),
        (dict(resample_threshold=1.5), "resample_threshold: expected a number in (0, 1], got 1.5"),
        (dict(move_sweeps=0), "move_sweeps: expected a whole number >= 1, got 0"),
        (dict(move_sweeps=101), "move_sweeps: expected a whole number <= 100, got 101"),
        (dict(stop="auto"), "stop: expected a stopping rule, got 'auto'"),
    ],
)
def test_bad_settings_outside_the_protocol_are_named(settings: dict, message: str) -> None:
    with pytest.raises(InvalidSetting) as caught:
        LearnerSettings(**settings)
    assert str(caught.value) == message


@pytest.mark.parametrize(
    "section, model, stop",
    [
        ("", LearningModel.AUTO, NO_STOP),
        ("  model: linear\n  stop: none\n", LearningModel.LINEAR, NO_STOP),
        ("  model: ideal\n  stop: auto\n", LearningModel.IDEAL, AUTO_STOP),
        (
            "  model: average\n  linear_prior: 0.7\n  stop:\n    p_best: 0.8\n"
            "    min_comparisons: 5\n",
            LearningModel.AVERAGE,
            StopRule(p_best=0.8, min_comparisons=5),
        ),
    ],
)
def test_model_and_stop_are_read_shown_and_read_back(
    section: str, model: LearningModel, stop: StopRule
) -> None:
    spec = protocol_from_text("learning:\n" + section if section else "name: x\n", "x.yaml")
    assert spec.learning.model is model and spec.learning.stop == stop
    document = spec.learning.to_document()
    assert document["model"] == model.value and document["stop"] == stop.to_document()
    again = protocol_from_text(
        "learning:\n" + "".join(f"  {k}: {_yaml(v)}\n" for k, v in document.items()), "y.yaml"
    )
    assert again.learning == spec.learning


def _yaml(value: object) -> str:
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k}: {'null' if v is None else v}" for k, v in value.items()) + "}"
    if isinstance(value, bool):
        return "true" if value else "false"
    return str(value)


def test_protocol_show_prints_the_model_and_the_stopping_rule(tmp_path: Path) -> None:
    path = tmp_path / "p.yaml"
    path.write_text("learning:\n  model: average\n  stop: auto\n", encoding="utf-8")
    result = runner.invoke(app, ["protocol", "show", str(path)])
    assert result.exit_code == 0
    shown = result.stdout
    assert "  model: average\n" in shown
    assert (
        "  stop:\n    p_best: 0.45\n    expected_regret: null\n    min_comparisons: 8\n"
        "    max_comparisons: 16\n"
    ) in shown
    assert protocol_from_text(shown, "shown.yaml").learning.stop == AUTO_STOP
