"""Across subjects: Table II (mean and std of each final feature) and the PR paired test.

Std is the sample standard deviation (ddof = 1, as MATLAB's ``std``), undefined for one subject.
The PR test pairs each subject's mean PR of chosen profiles with that of discarded profiles
(subjects with both) in a two-sided Wilcoxon signed-rank test. Zero differences are dropped
(scipy's default ``zero_method="wilcox"``) and tied magnitudes share their average rank. The
p-value is exact for any m: the distribution of the sum of positive ranks over all 2^m
equally likely signs, counted by dynamic programming over the doubled (integer) ranks, and
p = P(|T+ - mean| >= |t+ - mean|). That is scipy.stats.wilcoxon's exact p-value without ties
and its permutation p-value with them, which scipy 1.17 computes with its permutation_test
in up to 0.7 s for twelve subjects, here in well under a millisecond. With m non-zero
differences the exact two-sided test cannot give a p-value below ``2 / 2^m`` (every sign
the same), which reaches ``ALPHA`` = 0.05 only from m = ``MIN_INFORMATIVE_N`` = 6: below that
the test reports "not informative" and no p-value (m = 5 gives at best p = 0.0625 whatever
the data). When every difference is zero it reports "all differences zero".
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..records.features import FEATURE_NAMES
from .subject import SubjectMetrics

TEST_NAME = "wilcoxon_signed_rank"
STATUS_OK = "ok"
STATUS_NOT_INFORMATIVE = "not informative"
STATUS_ALL_ZERO = "all differences zero"
STATUSES = (STATUS_OK, STATUS_NOT_INFORMATIVE, STATUS_ALL_ZERO)
#: The significance level the informativeness refers to.
ALPHA = 0.05
#: The fewest non-zero differences for which an exact two-sided signed-rank test can give
#: p < ALPHA: the smallest m with 2 / 2^m < ALPHA (6 for 0.05).
MIN_INFORMATIVE_N = next(m for m in itertools.count(1) if 2.0 / 2.0**m < ALPHA)


@dataclass(frozen=True)
class PairedTest:
    n: int
    status: str
    statistic: float | None
    p_value: float | None
    median_difference: float | None  # median of chosen - discarded
    test: str = TEST_NAME
    alternative: str = "two-sided"


@dataclass(frozen=True)
class GroupMetrics:
    subjects: tuple[str, ...]
    feature_n: int
    feature_mean: dict[str, float]  # NaN when no subject has final features
    feature_std: dict[str, float]  # NaN with fewer than two
    pr_test: PairedTest


def group_metrics(subjects: Sequence[SubjectMetrics]) -> GroupMetrics:
    rows = [
        [s.final_features[n] for n in FEATURE_NAMES]
        for s in subjects
        if s.final_features is not None
    ]
    values = np.array(rows, dtype=float).reshape(len(rows), len(FEATURE_NAMES))
    mean = values.mean(axis=0) if len(rows) else np.full(len(FEATURE_NAMES), np.nan)
    std = values.std(axis=0, ddof=1) if len(rows) > 1 else np.full(len(FEATURE_NAMES), np.nan)
    pairs = [
        (s.pr_chosen_mean, s.pr_discarded_mean)
        for s in subjects
        if math.isfinite(s.pr_chosen_mean) and math.isfinite(s.pr_discarded_mean)
    ]
    return GroupMetrics(
        tuple(s.subject for s in subjects),
        len(rows),
        dict(zip(FEATURE_NAMES, mean.tolist(), strict=True)),
        dict(zip(FEATURE_NAMES, std.tolist(), strict=True)),
        paired_test(pairs),
    )


def paired_test(pairs: Sequence[tuple[float, float]]) -> PairedTest:
    """Two-sided Wilcoxon signed-rank test of chosen vs discarded, one pair per subject (no
    p-value below MIN_INFORMATIVE_N non-zero differences, see the module docstring)."""
    n = len(pairs)
    if n == 0:
        return PairedTest(n, STATUS_NOT_INFORMATIVE, None, None, None)
    chosen, discarded = np.array(pairs, dtype=float).reshape(n, 2).T
    difference = chosen - discarded
    median = float(np.median(difference))
    nonzero = int(np.count_nonzero(difference))
    if nonzero == 0:
        return PairedTest(n, STATUS_ALL_ZERO, None, None, median)
    if nonzero < MIN_INFORMATIVE_N:
        return PairedTest(n, STATUS_NOT_INFORMATIVE, None, None, median)
    statistic, p_value = signed_rank_test(difference[difference != 0])
    return PairedTest(n, STATUS_OK, statistic, p_value, median)


def signed_rank_test(difference: np.ndarray) -> tuple[float, float]:
    """The two-sided exact signed-rank test of non-zero ``difference``: min(T+, T-) and p."""
    magnitude = np.abs(difference)
    _, group, count = np.unique(magnitude, return_inverse=True, return_counts=True)
    first = np.concatenate([[0], np.cumsum(count)[:-1]])  # 0-based start of each tie group
    doubled = (2 * first + count + 1)[group]  # twice the average rank: an integer
    total = int(doubled.sum())
    positive = int(doubled[difference > 0].sum())
    # null distribution of the doubled T+: each rank in or out with probability 1/2
    distribution = np.zeros(total + 1)
    distribution[0] = 1.0
    for rank in doubled.tolist():
        shifted = np.zeros_like(distribution)
        shifted[rank:] = distribution[:-rank]  # this rank counted in T+
        distribution = 0.5 * (distribution + shifted)
    distance = np.abs(2 * np.arange(total + 1) - total)  # |2 T+ - total|, in doubled units
    p_value = float(distribution[distance >= abs(2 * positive - total)].sum())
    return min(positive, total - positive) / 2.0, min(p_value, 1.0)
