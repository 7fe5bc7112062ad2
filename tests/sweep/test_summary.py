"""The figures of a cell against values computed by hand."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from prefex_cli.sweep.cell_estimates import summarize_cell
from prefex_cli.sweep.rows import ChunkRows
from prefex_cli.sweep.sweep_file import Cell, SweepSpec, load_sweep
from tests.support.sweeps import write_sweep


def rows(
    top1: list[list[int]],
    regret: list[list[float]],
    p_best: list[list[float]],
    alignment: list[list[float]],
    stopped_at: list[int],
    preference: tuple[str, ...],
) -> ChunkRows:
    count = len(top1)
    return ChunkRows(
        start=0,
        stop=count,
        preference=preference,
        stopped_at=np.array(stopped_at),
        linear_fit=np.ones(count),
        traces={
            "top1": np.array(top1, dtype=bool),
            "regret": np.array(regret, dtype=float),
            "alignment": np.array(alignment, dtype=float),
            "p_best_preferred": np.array(p_best, dtype=float),
            "misfit": np.zeros((count, len(top1[0])), dtype=bool),
        },
    )


NAN = math.nan
FOUR = rows(
    top1=[[0, 1, 1], [0, 0, 1], [1, 1, 1], [0, 0, 0]],
    regret=[[0.4, 0.0, 0.0], [0.6, 0.2, 0.0], [0.0, 0.0, 0.0], [0.8, 0.5, 0.3]],
    p_best=[[0.2, 0.5, 0.6], [0.1, 0.3, 0.7], [0.4, 0.6, 0.8], [0.1, 0.2, 0.3]],
    alignment=[[0.1, 0.5, 0.9], [0.3, 0.6, 0.8], [NAN, NAN, NAN], [0.2, 0.4, 0.7]],
    stopped_at=[3, 3, 2, 3],
    preference=("linear", "linear", "ideal", "linear"),
)


@pytest.fixture
def cell(tmp_path: Path) -> tuple[SweepSpec, Cell]:
    spec = load_sweep(write_sweep(tmp_path))
    return spec, spec.cells[0]


def test_the_figures_after_each_comparison(cell: tuple[SweepSpec, Cell]) -> None:
    spec, first = cell
    summary = summarize_cell(spec, first, FOUR)
    assert [e.value for e in summary.top1] == [0.25, 0.5, 0.75]
    assert summary.top1[1].se == pytest.approx(math.sqrt(0.5 * 0.5 / 4))
    assert summary.regret[0].value == pytest.approx(0.45)
    assert summary.regret[0].se == pytest.approx(np.std([0.4, 0.6, 0.0, 0.8], ddof=1) / 2)
    assert [e.value for e in summary.alignment] == pytest.approx([0.2, 0.5, 0.8])  # medians
    assert summary.p_best == pytest.approx((0.2, 0.4, 0.6))
    gap = np.array([0.6, 0.7, 0.8, 0.3]) - np.array([1, 1, 1, 0])
    assert summary.calibration_gap[2].value == pytest.approx(gap.mean())
    assert summary.calibration_gap[2].se == pytest.approx(gap.std(ddof=1) / 2)
    assert summary.brier[2].value == pytest.approx((gap**2).mean())
    assert summary.walking == pytest.approx((1.0, 1.0, 0.75))
    assert summary.walked.value == pytest.approx(2.75)
    assert summary.walked.se == pytest.approx(np.std([3, 3, 2, 3], ddof=1) / 2)
    assert summary.ideal_share == 0.25


def test_the_target_is_reached_at_the_first_comparison_the_mean_curve_reaches(
    cell: tuple[SweepSpec, Cell],
) -> None:
    spec, first = cell
    reach = summarize_cell(spec, first, FOUR).reach  # top1 >= 0.5: at comparison 2
    assert reach.comparisons == 2
    assert reach.low is not None and 1 <= reach.low <= 2
    assert 0 < reach.reached_share <= 1
    never = rows(
        [[0, 0]] * 3, [[1.0, 1.0]] * 3, [[0.1, 0.1]] * 3, [[0.0, 0.0]] * 3, [2] * 3, ("linear",) * 3
    )
    missed = summarize_cell(spec, first, never).reach
    assert (missed.comparisons, missed.reached_share) == (None, 0.0)
    assert missed.describe() == "not reached in 2"


def test_the_bootstrap_is_the_same_on_every_run(cell: tuple[SweepSpec, Cell]) -> None:
    spec, first = cell
    a, b = summarize_cell(spec, first, FOUR), summarize_cell(spec, first, FOUR)
    assert a.to_dict() == b.to_dict()


def test_alignment_is_nan_without_linear_participants(cell: tuple[SweepSpec, Cell]) -> None:
    spec, first = cell
    ideal = rows(
        [[1, 1]] * 2,
        [[0.0, 0.0]] * 2,
        [[0.5, 0.5]] * 2,
        [[NAN, NAN]] * 2,
        [2, 2],
        ("ideal", "ideal"),
    )
    summary = summarize_cell(spec, first, ideal)
    assert all(math.isnan(e.value) for e in summary.alignment)
    assert summary.to_dict()["final"]["alignment_median"] == {"value": None, "se": None}
