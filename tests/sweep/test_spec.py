"""Sweep files: cells, their identity, and one line for every mistake."""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from prefex_cli.errors import ProtocolError
from prefex_cli.sweep.sweep_file import chunks, load_sweep
from tests.support.sweeps import PAPER_PROTOCOL, TINY, write_sweep


def test_the_cells_are_every_combination_of_the_axes_in_file_order(tmp_path: Path) -> None:
    spec = load_sweep(write_sweep(tmp_path))
    assert [cell.label for cell in spec.cells] == [
        "participant.model=linear, learning.stop=none",
        "participant.model=linear, learning.stop={p_best: 0.3, min_comparisons: 2}",
        "participant.model=ideal, learning.stop=none",
        "participant.model=ideal, learning.stop={p_best: 0.3, min_comparisons: 2}",
    ]
    first, second, third, _ = (cell.config for cell in spec.cells)
    assert (first.preference, third.preference) == ("linear", "ideal")
    assert first.profile_count == 10 and first.comparison_count == 4
    assert first.protocol.learning.prior_samples == 2000
    assert not first.stop_rule.enabled
    assert second.stop_rule.p_best == 0.3 and second.stop_rule.min_comparisons == 2
    assert first.beta == 5.0 and first.model_beta is None  # the protocol's beta: infer
    assert len({cell.key for cell in spec.cells}) == 4


def test_a_cells_key_depends_on_its_settings_not_on_the_count_or_the_spelling(
    tmp_path: Path,
) -> None:
    base = load_sweep(write_sweep(tmp_path)).cells[0].key
    more = TINY.replace("participants: 6", "participants: 60").replace("chunk: 4", "chunk: 7")
    assert load_sweep(write_sweep(tmp_path, more, "more.yaml")).cells[0].key == base
    spelled = TINY.replace("comparisons: 4", "comparisons: 4\n  participant.beta: 5")
    assert load_sweep(write_sweep(tmp_path, spelled, "spelled.yaml")).cells[0].key == base
    reseeded = TINY.replace("seed: 3", "seed: 4")
    assert load_sweep(write_sweep(tmp_path, reseeded, "seed.yaml")).cells[0].key != base
    other = TINY.replace("batch.size: 10", "batch.size: 12")
    assert load_sweep(write_sweep(tmp_path, other, "other.yaml")).cells[0].key != base


def test_the_shipped_example_loads() -> None:
    spec = load_sweep(PAPER_PROTOCOL.parent / "ramella2024-sweep.yaml")
    assert len(spec.cells) == 6 and spec.target.describe() == "top1 >= 0.5"
    assert {cell.config.preference for cell in spec.cells} == {"linear", "ideal", "mixed"}


HEADER = f"protocol: {PAPER_PROTOCOL}\nparticipants: 5\ntarget: {{top1: 0.5}}\n"
MISTAKES = [
    ("participants: 5\ntarget: {top1: 0.5}\n", "protocol: missing required key"),
    (
        HEADER + "axes:\n  learning.acquistion: [auto]\n",
        "axes.learning.acquistion: unknown key (known keys here: acquisition, answers, beta, "
        "beta_prior, equal_delta, exclude_asked, fit_threshold, linear_prior, mode, model, "
        "no_preference, order_bias, order_bias_mean, predictive_z, prior_samples, stop)",
    ),
    (
        HEADER + "axes:\n  learning.acquisition: [auto, bogus]\n",
        "axes.learning.acquisition: expected one of ",
    ),
    (
        HEADER + "axes:\n  participant.beta: [1, -2]\n",
        "axes.participant.beta: expected a positive number, got -2",
    ),
    (
        HEADER + "axes:\n  participant.colour: [1]\n",
        "axes.participant.colour: unknown participant setting (known: participant.model, "
        "participant.beta, participant.ideal_share, participant.equal_delta, "
        "participant.equal_threshold, participant.position_bias)",
    ),
    (
        HEADER + "axes:\n  comparisons: 12\n",
        "axes.comparisons: expected a list of the values to try, got 12",
    ),
    (HEADER + "axes:\n  comparisons: [12, 12]\n", "axes.comparisons: expected distinct values"),
    (
        HEADER + "set: {comparisons: 3}\naxes:\n  comparisons: [12]\n",
        "axes.comparisons: is also under set; give a setting either a value or an axis",
    ),
    (
        HEADER + "set: {batch.size: 1}\n",
        "set.batch.size: expected a whole number in [2, 1000] profiles, got 1",
    ),
    (
        HEADER.replace("{top1: 0.5}", "{top2: 0.5}"),
        "target: expected one of top1, regret, alignment with the value to reach, got a mapping",
    ),
    (HEADER.replace("0.5", "1.5"), "target.top1: expected a number <= 1, got 1.5"),
    (
        HEADER + "seeds: 4\n",
        "seeds: unknown key (known keys here: axes, chunk, description, "
        "format_version, name, participants, protocol, seed, set, target)",
    ),
    (
        HEADER.replace("participants: 5", "participants: 0"),
        "participants: expected a whole number >= 1, got 0",
    ),
    (
        "format_version: 2\n" + HEADER,
        "format_version: expected 1 or lower (this file is for a newer prefex), got 2",
    ),
    (
        HEADER + "axes:\n  learning.mode: [aprel]\n  learning.model: [ideal]\n",
        "cell learning.mode=aprel, learning.model=ideal: learning.model: ",
    ),
    ("protocol: [\n", "malformed YAML at line 2, column 1"),
]


@pytest.mark.parametrize(("text", "message"), MISTAKES)
def test_every_mistake_is_one_line_naming_the_file_and_key(
    tmp_path: Path, text: str, message: str
) -> None:
    path = write_sweep(tmp_path, text, "bad.yaml")
    with pytest.raises(ProtocolError) as caught:
        load_sweep(path)
    assert str(caught.value).startswith(f"{path}: {message}")
    assert "\n" not in str(caught.value)


def test_a_missing_base_protocol_is_named(tmp_path: Path) -> None:
    path = write_sweep(tmp_path, HEADER.replace(str(PAPER_PROTOCOL), "nothere.yaml"), "s.yaml")
    with pytest.raises(ProtocolError) as caught:
        load_sweep(path)
    assert str(caught.value) == (
        f"{path}: protocol: the base protocol does not load ({tmp_path / 'nothere.yaml'}: no "
        "such file)"
    )


@given(
    st.sets(st.integers(0, 300), max_size=200).map(sorted),
    st.integers(1, 40),
)
def test_chunks_cover_the_missing_participants_cut_at_multiples_of_the_size(
    missing: list[int], size: int
) -> None:
    ranges = chunks(missing, size)
    assert [i for start, stop in ranges for i in range(start, stop)] == missing
    for start, stop in ranges:
        assert 0 < stop - start <= size
        assert start // size == (stop - 1) // size  # never across a multiple of size
