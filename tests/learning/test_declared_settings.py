"""Each learner setting is declared once (learning/learner_settings.py): the protocol section's
keys, the document, the checks and the key reference all follow the declarations."""

from __future__ import annotations

from pathlib import Path

import pytest

from prefex_cli.errors import InvalidSetting
from prefex_cli.learning.learner_settings import (
    LearnerSettings,
    LearningMode,
    Listed,
    learning_keys,
)
from prefex_cli.protocol import protocol_from_text

REFERENCE = Path(__file__).resolve().parents[2] / "docs" / "reference" / "protocol-keys.md"


def test_the_key_reference_shows_each_learning_key_s_declared_range_and_meaning() -> None:
    reference = REFERENCE.read_text(encoding="utf-8")
    for name, declared in learning_keys():
        row = next(line for line in reference.splitlines() if f"| `learning.{name}` |" in line)
        cells = [cell.strip() for cell in row.strip("|").split(" | ")]
        assert cells[2] == declared.check.range.replace("|", "\\|") != "", name
        assert cells[3] == declared.help.replace("|", "\\|"), name


def test_the_document_lists_the_protocol_keys_and_reads_back_to_the_same_settings() -> None:
    listed = [n for n, d in learning_keys() if d.listed is Listed.ALWAYS]
    settings = protocol_from_text("{}", "x.yaml").learning
    assert list(settings.to_document()) == listed
    text = "learning:\n" + "".join(
        f"  {k}: {_yaml(v)}\n" for k, v in settings.to_document().items()
    )
    assert protocol_from_text(text, "y.yaml").learning == settings


def test_the_mode_s_defaults_fill_what_is_not_given_and_text_is_an_enum() -> None:
    aprel = LearnerSettings(mode="aprel")
    assert aprel.mode is LearningMode.APREL
    assert (aprel.acquisition, aprel.exclude_asked, aprel.shuffle_order) == (
        "mutual_information",
        False,
        False,
    )
    assert LearnerSettings(mode="aprel", exclude_asked=True).exclude_asked is True


def test_an_unknown_key_lists_every_declared_protocol_key() -> None:
    with pytest.raises(Exception) as caught:
        protocol_from_text("learning:\n  fit_treshold: 3\n", "x.yaml")
    known = ", ".join(sorted(n for n, _ in learning_keys()))
    assert str(caught.value) == (
        f"x.yaml: learning.fit_treshold: unknown key (known keys here: {known})"
    )


def test_a_check_runs_on_replace_too() -> None:
    from dataclasses import replace

    with pytest.raises(InvalidSetting, match="fit_threshold: expected a number in"):
        replace(LearnerSettings(), fit_threshold=0.5)


def _yaml(value: object) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, list):
        return "[" + ", ".join(str(v) for v in value) + "]"
    return str(value)
