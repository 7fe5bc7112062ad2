"""The studies' floor for the calibration gap (bench/studies/common.py) and the tuned threshold
(bench/studies/fit_power.py)."""

from __future__ import annotations

import numpy as np
import pytest

from bench.studies.common import calibrated_worst_gap
from prefex_cli.simulate import ParticipantTrace


def _traces(claims: list[float]) -> list[ParticipantTrace]:
    one = np.ones(1)
    return [
        ParticipantTrace(
            index=i,
            alignment=one,
            top1=np.zeros(1, dtype=bool),
            regret=one,
            repeated=np.zeros(1, dtype=bool),
            update_ms=one,
            query_ms=one,
            p_best_preferred=np.array([p]),
            expected_regret=one,
            misfit=np.zeros(1, dtype=bool),
            bayes_factor=one,
            preference="linear",
            stopped_at=1,
            linear_fit=1.0,
        )
        for i, p in enumerate(claims)
    ]


def test_one_bin_of_a_hundred_claiming_one_half_is_binomial() -> None:
    # 100 hits drawn with probability 0.55: their rate has a standard deviation of
    # sqrt(0.55 x 0.45 / 100) = 0.050, so it is within 1.96 x 0.050 = 0.098 of 0.55 about 95 %
    # of the time (the count is discrete: the quantile is 0.09 or 0.10)
    floor = calibrated_worst_gap(_traces([0.55] * 100), 1)
    assert floor == pytest.approx(0.10, abs=0.011)


def test_more_bins_raise_the_floor_and_small_bins_are_left_out() -> None:
    one_bin = calibrated_worst_gap(_traces([0.35] * 60), 1)
    two_bins = calibrated_worst_gap(_traces([0.35] * 60 + [0.65] * 60), 1)
    assert two_bins > one_bin
    assert calibrated_worst_gap(_traces([0.35] * 60 + [0.95] * 29), 1) == one_bin
    assert np.isnan(calibrated_worst_gap(_traces([0.35] * 29), 1))


def test_the_fit_threshold_is_tuned_with_two_standard_errors_of_margin() -> None:
    from bench.studies.fit_power import tuned_threshold

    # 100 distinct log factors 0..99, flagged at >= t: t = 95 flags 5 %, and 0.05 + 2 x
    # sqrt(0.05 x 0.95 / 100) = 0.094 <= 0.10; t = 94 flags 6 %: 0.06 + 0.047 = 0.107 > 0.10
    assert tuned_threshold(np.arange(100.0)) == 95.0
    # 1,000 people: 8.2 % + 2 x 0.87 % = 9.9 % passes, 8.3 % + 1.74 % = 10.04 % does not
    assert tuned_threshold(np.arange(1000.0)) == 918.0
    assert tuned_threshold(np.zeros(10)) == float("inf")  # everyone flagged at any threshold


def _trace(index: int, top1: list[bool], regret: list[float]) -> ParticipantTrace:
    ones = np.ones(len(top1))
    return ParticipantTrace(
        index=index,
        alignment=ones,
        top1=np.array(top1),
        regret=np.array(regret),
        repeated=np.zeros(len(top1), dtype=bool),
        update_ms=ones,
        query_ms=ones,
        p_best_preferred=ones / 2,
        expected_regret=ones,
        misfit=np.zeros(len(top1), dtype=bool),
        bayes_factor=ones,
        preference="linear",
        stopped_at=len(top1),
        linear_fit=1.0,
    )


def test_the_curve_is_each_comparisons_mean_and_standard_error_across_seeds() -> None:
    from bench.studies.models import per_comparison

    per_seed: dict[int, tuple[ParticipantTrace, ...]] = {
        1: (_trace(0, [False, True], [0.4, 0.1]), _trace(1, [False, False], [0.2, 0.3])),
        2: (_trace(0, [True, True], [0.0, 0.0]), _trace(1, [False, True], [0.2, 0.0])),
    }
    curve = per_comparison(per_seed)
    # top-1 per seed: (0, 0.5) after the first comparison, (0.5, 1) after the second; two
    # seeds half a unit apart have a standard error of 0.5 / 2 = 0.25 (sd 0.354 / sqrt 2)
    assert np.allclose(curve["top1"], [[0.25, 0.25], [0.75, 0.25]], atol=1e-12)
    # regret per seed: (0.3, 0.1) then (0.2, 0.0): means 0.2 and 0.1, standard error 0.1
    assert np.allclose(curve["regret"], [[0.2, 0.1], [0.1, 0.1]], atol=1e-12)
    one_seed = per_comparison({1: per_seed[1]})
    assert one_seed["top1"] == [[0.0, None], [0.5, None]]  # one seed: no standard error
