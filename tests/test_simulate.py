"""Simulated studies: metrics, common participants, jobs independence, the CLI and its JSON."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from prefex_cli.cli.app import app
from prefex_cli.errors import UsageError
from prefex_cli.learning.learner import Learner
from prefex_cli.learning.stopping import StopRule
from prefex_cli.simulate import SimulationConfig, check_weights, run_participant, simulate

runner = CliRunner()
METRIC_KEYS = {
    "comparison",
    "alignment_median",
    "alignment_mean",
    "top1_rate",
    "regret_mean",
    "repeat_rate",
    "update_ms_median",
    "query_ms_median",
    "p_best_preferred_mean",
    "misfit_rate",
    "walking_rate",
}
PER_PARTICIPANT = {"p_best_preferred", "true_best"}


def _without_times(report_json: dict) -> list[dict]:
    return [
        {k: v for k, v in row.items() if not k.endswith("_ms_median")}
        for row in report_json["per_comparison"]
    ]


def test_jobs_do_not_change_the_results_and_progress_is_reported() -> None:
    calls: list[tuple[int, int]] = []
    serial = simulate(
        SimulationConfig(participants=4, comparisons=3),
        lambda done, total: calls.append((done, total)),
    )
    parallel = simulate(SimulationConfig(participants=4, comparisons=3, jobs=2))
    assert calls == [(1, 4), (2, 4), (3, 4), (4, 4)]
    assert _without_times(serial.to_json()) == _without_times(parallel.to_json())
    rows = serial.to_json()["per_comparison"]
    assert [row["comparison"] for row in rows] == [1, 2, 3]
    assert all(set(row) == METRIC_KEYS | PER_PARTICIPANT for row in rows)
    assert all(-1 <= row["alignment_median"] <= 1 and 0 <= row["regret_mean"] <= 1 for row in rows)


def test_a_participant_is_the_same_person_for_every_method() -> None:
    prefex = run_participant(SimulationConfig(comparisons=2, model_beta=None), 3)
    aprel = run_participant(SimulationConfig(comparisons=2, mode="aprel"), 3)
    again = run_participant(SimulationConfig(comparisons=2, model_beta=None), 3)
    assert np.array_equal(prefex.alignment, again.alignment)
    assert prefex.index == aprel.index == 3


def test_fixed_weights_are_the_hidden_weights_of_everyone() -> None:
    weights = (1.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    config = SimulationConfig(
        participants=2, comparisons=12, weights=weights, beta=20.0, model_beta=20.0, model="linear"
    )
    report = simulate(config)
    last = report.per_comparison[-1]
    # the true best maximizes extension peak torque alone: 12 sharp answers find the axis
    assert last.alignment_median > 0.8
    assert report.to_json()["config"]["weights"] == list(weights)


@pytest.mark.parametrize(
    "weights, message",
    [
        (
            (1.0, 2.0),
            "weights: expected 6 values, one per feature (extension_peak_torque, "
            "extension_peak_time, extension_rise_time, flexion_peak_torque, flexion_peak_time, "
            "flexion_rise_time), got 2",
        ),
        ((0.0,) * 6, "weights: expected finite numbers, not all zero"),
    ],
)
def test_bad_weights_are_named(weights: tuple[float, ...], message: str) -> None:
    with pytest.raises(UsageError) as error:
        check_weights(weights)
    assert str(error.value) == message


def test_cli_writes_the_json_and_prints_the_table(tmp_path: Path, demo_protocol_path: Path) -> None:
    out = tmp_path / "sim.json"
    result = runner.invoke(
        app,
        [
            "simulate",
            "--protocol",
            str(demo_protocol_path),
            "--participants",
            "3",
            "--seed",
            "2",
            "--beta",
            "5",
            "--infer-beta",
            "--comparisons",
            "2",
            "--json",
            str(out),
        ],
    )
    assert result.exit_code == 0, result.output
    document = json.loads(out.read_text())
    assert set(document) == {"config", "per_comparison", "participants", "comparisons_walked_mean"}
    assert document["config"]["model_beta"] == "infer"
    assert document["config"]["participants"] == 3 and document["config"]["batch_size"] == 12
    assert [set(row) for row in document["per_comparison"]] == [METRIC_KEYS | PER_PARTICIPANT] * 2
    assert all(len(row["p_best_preferred"]) == 3 for row in document["per_comparison"])
    assert f"Wrote {out}" in result.output


@pytest.mark.parametrize(
    "arguments, line",
    [
        (
            ["--model-beta", "2", "--infer-beta"],
            "Error: --model-beta, --infer-beta and --known-beta exclude each other; give one",
        ),
        (
            ["--acquisition", "entropy"],
            "Error: unknown acquisition 'entropy'; valid: "
            "best_profile_information, mutual_information, volume_removal, thompson, disagreement, "
            "random, best_pair_information, expected_alignment, decision_value, "
            "expected_alignment_lookahead, model_information",
        ),
        (["--beta", "-1"], "Error: beta must be a positive number, got -1"),
        (["--weights", "1,2,3"], "Error: --weights: expected 6 comma-separated numbers, got 3"),
        (["--mode", "botorch"], "Error: mode: expected one of prefex, aprel, got 'botorch'"),
        (
            ["--preference", "power"],
            "Error: preference: expected one of linear, ideal, mixed, got 'power'",
        ),
        (["--model", "gp"], "Error: model: expected one of linear, ideal, average, auto, got 'gp'"),
        (
            ["--stop", "p_best=2"],
            "Error: stop.p_best: expected a number in (0, 1], got 2.0",
        ),
        (
            ["--mode", "aprel", "--model", "average"],
            "Error: model: expected linear or auto in aprel mode (APReL is linear), got 'average'",
        ),
        (
            ["--preference", "mixed", "--ideal-share", "1.5"],
            "Error: ideal share: expected a number in [0, 1], got 1.5",
        ),
    ],
)
def test_cli_errors_are_one_line(arguments: list[str], line: str) -> None:
    result = runner.invoke(app, ["simulate", "--participants", "1", *arguments])
    assert result.exit_code == 1
    assert result.output.strip().splitlines()[-1] == line


#: Participants 0-7 of seed 5, beta 5 known, after 12 comparisons, with this code (numpy 2.4.6,
#: scipy 1.17.1, OpenBLAS Haswell kernels on an AMD EPYC): 6 of 8 best profiles found, mean
#: regret 0.032. Other kernels sum the particle reductions in another order and so draw other
#: particles: SkylakeX's give the same 6 of 8 and 0.029. The tolerance (one fewer pick, regret
#: within 0.03, about one standard error of 8 people) admits such draws and catches a learner
#: that has become worse (a random pick finds the best of 40 profiles 1 time in 40).
RECORDED_FOUND, RECORDED_REGRET = 6, 0.032


def test_the_linear_model_reproduces_its_figures_within_a_stated_tolerance() -> None:
    config = SimulationConfig(participants=8, seed=5, model_beta=5.0, model="linear")
    runs = [run_participant(config, index) for index in range(8)]
    found = sum(bool(run.top1[-1]) for run in runs)
    regret = float(np.mean([run.regret[-1] for run in runs]))
    assert found >= RECORDED_FOUND - 1
    assert abs(regret - RECORDED_REGRET) <= 0.03


def test_a_mixed_participant_is_the_same_person_as_in_a_pure_population() -> None:
    base = SimulationConfig(participants=1, comparisons=3, model="average", model_beta=None)
    kinds = set()
    for index in range(6):
        mixed = run_participant(replace(base, preference="mixed"), index)
        pure = run_participant(replace(base, preference=mixed.preference), index)
        kinds.add(mixed.preference)
        for name in ("top1", "regret", "p_best_preferred", "bayes_factor"):
            np.testing.assert_array_equal(getattr(mixed, name), getattr(pure, name))
    assert kinds == {"linear", "ideal"}
    ideal = run_participant(replace(base, preference="ideal"), 0)
    assert np.all(np.isnan(ideal.alignment)) and ideal.linear_fit < 1.0


def test_stopping_cuts_the_unstopped_run_where_the_rule_says_so() -> None:
    rule = StopRule(p_best=0.12, min_comparisons=2, max_comparisons=8)
    base = SimulationConfig(participants=1, comparisons=8, model="linear", model_beta=5.0)
    for index in range(3):
        stopped = run_participant(replace(base, stop=rule), index)
        full = run_participant(base, index)
        k = stopped.stopped_at
        assert 2 <= k <= 8
        np.testing.assert_array_equal(stopped.top1[:k], full.top1[:k])
        np.testing.assert_array_equal(stopped.p_best_preferred[:k], full.p_best_preferred[:k])
        assert np.all(stopped.regret[k:] == stopped.regret[k - 1])  # frozen after the stop
        crossed = np.flatnonzero(full.p_best_preferred[1:] >= 0.12)
        assert k == (int(crossed[0]) + 2 if len(crossed) else 8)


def test_an_observer_sees_the_learner_after_every_answer_and_changes_nothing() -> None:
    config = SimulationConfig(participants=1, comparisons=4, model="linear", model_beta=5.0)
    seen: list[tuple[int, int]] = []

    def observe(learner: Learner) -> None:
        # asking for the next pair early is what a stopping rule on the next answer does
        seen.append((len(learner.history), learner.preferred_id()))
        learner.next_query()

    observed = run_participant(config, 2, observe)
    plain = run_participant(config, 2)
    assert [answers for answers, _ in seen] == [1, 2, 3, 4]
    np.testing.assert_array_equal(observed.p_best_preferred, plain.p_best_preferred)
    np.testing.assert_array_equal(observed.regret, plain.regret)


@pytest.mark.parametrize(
    "extra, model_beta, said",
    [
        ([], "infer", "The learner infers beta, as the protocol's learning.beta says"),
        (["--known-beta"], 5.0, None),
        (["--model-beta", "2"], 2.0, None),
    ],
)
def test_simulate_learns_beta_as_the_protocol_says_unless_told(
    tmp_path: Path, demo_protocol_path: Path, extra: list[str], model_beta: object, said: str | None
) -> None:
    """By default the learner does what a session on the protocol does (the demo and the
    paper's protocols infer beta), and says so; --known-beta gives it the true --beta."""
    out = tmp_path / "sim.json"
    words = ["simulate", "-p", str(demo_protocol_path), "-n", "1", "--comparisons", "1"]
    result = runner.invoke(app, [*words, "--json", str(out), *extra])
    assert result.exit_code == 0, result.output
    assert json.loads(out.read_text())["config"]["model_beta"] == model_beta
    if said is None:
        assert "The learner infers beta" not in result.stderr
    else:
        assert said in " ".join(result.stderr.split())
