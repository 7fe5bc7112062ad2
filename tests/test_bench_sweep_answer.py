"""bench/studies/sweep_answer.py on a real sweep: a tiny sweep file run by the real command."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from bench.studies.sweep_answer import _reach, table
from tests.support.sweeps import write_sweep

REPO = Path(__file__).resolve().parents[1]
RULE = '{"min_comparisons": 2, "p_best": 0.3}'  # the tiny sweep's stop rule, as a cell name


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict[str, Any], str, Path]:
    folder = tmp_path_factory.mktemp("sweep-answer")
    sweep_file = write_sweep(folder)
    out = folder / "out"
    study = [sys.executable, "-m", "bench.studies.sweep_answer"]
    done = subprocess.run(
        [*study, "--sweep", str(sweep_file), "--out", str(out)],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert len(lines) == 1 and lines[0].startswith("{")  # the one JSON line, nothing else
    return json.loads(lines[0]), done.stderr, out


def test_the_line_holds_every_cell_of_the_sweep_with_its_runs(
    tiny_run: tuple[dict[str, Any], str, Path],
) -> None:
    figures, stderr, _ = tiny_run
    assert "Sweep tiny: 4 cell(s) x 6 simulated participants (24 runs)" in stderr  # progress
    assert list(figures["cells"]) == [
        "linear, none",
        f"linear, {RULE}",
        "ideal, none",
        f"ideal, {RULE}",
    ]
    assert figures["participants_per_cell"] == 6
    assert figures["participant_runs"] == 24
    assert figures["target"] == {"metric": "top1", "value": 0.5}
    assert figures["wall_s"] > 0
    walked = figures["cells"]["linear, none"]
    assert walked["stop_rule"] == "none" and walked["learner_model"] == "linear"
    assert walked["comparisons_walked"] == {"value": 4.0, "se": 0.0}
    stopping = figures["cells"][f"linear, {RULE}"]["stop_rule"]
    assert stopping["p_best"] == 0.3 and stopping["min_comparisons"] == 2


def test_top1_after_each_comparison_is_a_share_of_six_with_its_binomial_error(
    tiny_run: tuple[dict[str, Any], str, Path],
) -> None:
    figures, _, _ = tiny_run
    for name, cell in figures["cells"].items():
        assert len(cell["top1"]) == len(cell["regret"]) == 4, name
        for point in cell["top1"]:
            p = point["value"]
            assert p * 6 == pytest.approx(round(p * 6), abs=1e-5), name
            assert point["se"] == pytest.approx(math.sqrt(p * (1 - p) / 6), abs=1e-5), name
        for point in cell["regret"]:
            assert point["value"] >= 0, name


def test_the_comparisons_to_the_target_are_where_the_mean_curve_first_reaches_it(
    tiny_run: tuple[dict[str, Any], str, Path],
) -> None:
    figures, _, _ = tiny_run
    for name, cell in figures["cells"].items():
        curve = [point["value"] for point in cell["top1"]]
        first = next((k for k, p in enumerate(curve, 1) if p >= 0.5), None)
        assert cell["target"]["comparisons"] == first, name
        assert cell["target"]["within"] == 4, name


def test_the_figures_are_the_sweeps_summary_as_it_wrote_it(
    tiny_run: tuple[dict[str, Any], str, Path],
) -> None:
    figures, _, out = tiny_run
    summary = json.loads((out / "summary.json").read_text())
    assert [c["label"] for c in figures["cells"].values()] == [c["label"] for c in summary["cells"]]
    for cell, written in zip(figures["cells"].values(), summary["cells"], strict=True):
        assert cell["top1"] == [step["top1"] for step in written["per_comparison"]]
        assert cell["regret"] == [step["regret"] for step in written["per_comparison"]]
        assert cell["target"] == written["target"]


def test_the_table_has_a_row_a_cell_with_its_answer_and_last_figures(
    tiny_run: tuple[dict[str, Any], str, Path],
) -> None:
    figures, _, _ = tiny_run
    built = table(figures)
    assert built["columns"][:3] == [
        "participants",
        "learning.stop",
        "comparisons to top1 >= 0.5 (95 % interval)",
    ]
    first = figures["cells"]["linear, none"]
    assert built["rows"][0][:2] == ["linear", "none"]
    last = [first["comparisons_walked"], first["top1"][-1], first["regret"][-1]]
    assert built["rows"][0][3:] == last
    assert [row[0] for row in built["rows"]] == ["linear", "linear", "ideal-point", "ideal-point"]


def test_the_answer_reads_as_comparisons_with_the_interval_or_not_within() -> None:
    assert _reach({"comparisons": 17, "ci95": [10, 22], "within": 30}) == "17 (10 to 22)"
    assert _reach({"comparisons": 17, "ci95": [4, None], "within": 30}) == "17 (4 to beyond 30)"
    assert _reach({"comparisons": None, "ci95": [None, None], "within": 16}) == "not within 16"
