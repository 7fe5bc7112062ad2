"""Across subjects: Table II statistics and the paired Wilcoxon test of PR."""

from __future__ import annotations

import math
import warnings
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from prefex_cli.analysis.group import (
    MIN_INFORMATIVE_N,
    STATUS_ALL_ZERO,
    STATUS_NOT_INFORMATIVE,
    STATUS_OK,
    group_metrics,
    paired_test,
    signed_rank_test,
)
from prefex_cli.analysis.render.captions import describe_test
from prefex_cli.analysis.subject import analyze_subject
from prefex_cli.records.features import FEATURE_NAMES


@pytest.fixture(scope="module")
def base(subject_data):
    return analyze_subject(subject_data.session, [subject_data.validation])


def test_table2_is_mean_and_sample_std_per_feature(base) -> None:
    values = [5.0, 6.0, 8.0]
    subjects = [
        replace(
            base, subject=f"S{i}", final_features={n: v + k for k, n in enumerate(FEATURE_NAMES)}
        )
        for i, v in enumerate(values)
    ]
    group = group_metrics(subjects)
    assert group.feature_n == 3
    for k, name in enumerate(FEATURE_NAMES):
        assert group.feature_mean[name] == pytest.approx(19.0 / 3 + k)
        # sample std of 5, 6, 8: sqrt(((4/3)^2 + (1/3)^2 + (5/3)^2) / 2) = sqrt(7/3)
        assert group.feature_std[name] == pytest.approx(math.sqrt(7.0 / 3.0))


def test_one_subject_has_no_std_and_no_test(base) -> None:
    group = group_metrics([base])
    assert all(math.isnan(v) for v in group.feature_std.values())
    assert group.pr_test.status == STATUS_NOT_INFORMATIVE and group.pr_test.n == 1
    assert group.pr_test.p_value is None


def test_six_is_the_fewest_pairs_an_exact_two_sided_test_can_find_significant() -> None:
    # m differences of one sign: exact two-sided p = 2 / 2^m; 0.0625 for m = 5, 0.03125 for 6
    assert MIN_INFORMATIVE_N == 6
    assert 2 / 2**5 > 0.05 > 2 / 2**6


def test_wilcoxon_exact_p_for_six_subjects_all_lower() -> None:
    # all six differences negative, distinct: exact two-sided p = 2 / 2^6
    pairs = [(0.1, 0.2), (0.1, 0.25), (0.2, 0.5), (0.05, 0.45), (0.3, 0.9), (0.1, 0.8)]
    test = paired_test(pairs)
    assert test.status == STATUS_OK and test.n == 6
    assert test.p_value == pytest.approx(2 / 64)
    assert test.statistic == pytest.approx(0.0)
    assert test.median_difference == pytest.approx(-0.35)


@pytest.mark.parametrize("seed", range(6))
def test_the_exact_p_value_is_scipys_with_and_without_ties(seed: int) -> None:
    from scipy import stats

    rng = np.random.default_rng(seed)
    n = 6 + seed  # 6 to 11 subjects
    distinct = rng.normal(0.1, 0.3, n)
    tied = np.round(distinct, 1)  # tied magnitudes, and perhaps a zero
    expected = stats.wilcoxon(distinct, method="exact")
    assert signed_rank_test(distinct) == pytest.approx((expected.statistic, expected.pvalue))
    nonzero = tied[tied != 0]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        permutation = stats.wilcoxon(nonzero)  # scipy's exact permutation p-value with ties
    assert len(np.unique(np.abs(nonzero))) < len(nonzero)
    assert signed_rank_test(nonzero) == pytest.approx((permutation.statistic, permutation.pvalue))


def test_ties_share_their_average_rank_by_hand() -> None:
    # |d| = 1, 1, 2, 3, 4, 5 -> ranks 1.5, 1.5, 3, 4, 5, 6; one negative of rank 1.5: T- = 1.5.
    # Doubled ranks 3, 3, 6, 8, 10, 12 (total 42); the doubled T- = 3 or fewer: T- in {0, 3}
    # ({} and each of the two 3s), so P(T- <= 1.5) = 3 / 64 and two-sided p = 6 / 64.
    statistic, p_value = signed_rank_test(np.array([-1.0, 1.0, 2.0, 3.0, 4.0, 5.0]))
    assert statistic == 1.5
    assert p_value == pytest.approx(6 / 64)


def test_two_subjects_are_reported_as_not_informative_in_words() -> None:
    test = paired_test([(0.1, 0.2), (0.3, 0.25)])
    assert test.status == STATUS_NOT_INFORMATIVE and test.p_value is None
    assert test.statistic is None and test.median_difference == pytest.approx(-0.025)
    group = replace(group_metrics([]), pr_test=test)
    assert describe_test(group) == (
        "Wilcoxon signed-rank, chosen vs discarded: not informative at n = 2 (an exact "
        "two-sided test reaches p < 0.05 only from 6 subjects with a non-zero difference); "
        "no p-value"
    )


@given(st.lists(st.tuples(st.floats(0.0, 2.0), st.floats(0.0, 2.0)), min_size=0, max_size=12))
@settings(max_examples=60, deadline=None)
def test_a_p_value_only_from_six_non_zero_differences(pairs) -> None:
    test = paired_test(pairs)
    nonzero = sum(1 for a, b in pairs if a - b != 0)
    assert test.n == len(pairs)
    assert (test.p_value is not None) == (nonzero >= MIN_INFORMATIVE_N)
    if test.p_value is not None:
        assert test.status == STATUS_OK and 0.0 < test.p_value <= 1.0


@pytest.mark.parametrize(
    ("pairs", "status"),
    [
        ([], STATUS_NOT_INFORMATIVE),
        ([(0.1, 0.2)], STATUS_NOT_INFORMATIVE),
        ([(0.1, 0.2)] * 5 + [(0.3, 0.3)] * 4, STATUS_NOT_INFORMATIVE),
        ([(0.1, 0.1), (0.3, 0.3)], STATUS_ALL_ZERO),
    ],
)
def test_degenerate_tests_say_why(pairs, status) -> None:
    test = paired_test(pairs)
    assert test.status == status and test.p_value is None and test.n == len(pairs)


def test_subjects_without_pr_are_left_out_of_the_test(base) -> None:
    missing = replace(base, subject="S9", pr_chosen_mean=float("nan"))
    others = [
        replace(base, subject=f"S{i}", pr_chosen_mean=0.1 * i, pr_discarded_mean=0.75)
        for i in range(1, 7)
    ]
    group = group_metrics([missing, *others])
    assert group.pr_test.n == 6 and group.pr_test.status == STATUS_OK
    assert group.pr_test.p_value == pytest.approx(2 / 64)
    assert np.isfinite(group.feature_mean[FEATURE_NAMES[0]])
