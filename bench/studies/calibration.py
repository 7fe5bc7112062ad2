"""Calibration tests that can fail: recalibration slope, Hosmer-Lemeshow, bootstrap bins.

Given each participant's claimed probability c_i (the learner's P(best) of its preferred
profile) and hit y_i (1 when that profile is the true best):

- Logistic recalibration: logit P(y = 1) = a + b logit(c), fitted by maximum likelihood
  (Newton's method); b = 1 and a = 0 for a calibrated learner, b < 1 an over-confident one.
  The slope's 95 % interval is b +- 1.96 se(b), se from the inverse Fisher information.
- Hosmer-Lemeshow: the claims sorted into G = 10 groups of equal size, H = sum_g (O_g -
  E_g)^2 / (E_g (1 - E_g / n_g)) with O_g the hits and E_g the sum of the claims of group g;
  under calibration H is about chi-square with G degrees of freedom (G, not the G - 2 of a
  model fitted to the same data: the claims are given, not fitted): its p-value.
- Reliability: the claims binned by 0.1, each bin's observed hit rate with a 95 % bootstrap
  interval (participants resampled, 2,000 draws, seed 0).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

EDGES = np.linspace(0.0, 1.0, 11)


def recalibration(claimed: NDArray[np.float64], hits: NDArray[np.float64]) -> dict[str, float]:
    """Intercept a, slope b and se(b) of the logistic recalibration (module doc)."""
    c = np.clip(claimed, 1e-6, 1 - 1e-6)
    x = np.c_[np.ones(len(c)), np.log(c) - np.log1p(-c)]
    theta = np.array([0.0, 1.0])
    for _ in range(50):
        p = 1.0 / (1.0 + np.exp(-(x @ theta)))
        info = x.T @ (x * (p * (1 - p))[:, None]) + 1e-9 * np.eye(2)
        step = np.linalg.solve(info, x.T @ (hits - p))
        theta = theta + step
        if np.max(np.abs(step)) < 1e-10:
            break
    p = 1.0 / (1.0 + np.exp(-(x @ theta)))
    covariance = np.linalg.inv(x.T @ (x * (p * (1 - p))[:, None]))
    se = float(math.sqrt(covariance[1, 1]))
    slope = float(theta[1])
    return {
        "intercept": float(theta[0]),
        "slope": slope,
        "slope_se": se,
        "slope_low": slope - 1.96 * se,
        "slope_high": slope + 1.96 * se,
    }


def chi2_sf(value: float, df: int) -> float:
    """P(X >= value) for X chi-square with ``df`` degrees of freedom (series of the regularized
    lower incomplete gamma function; exact enough for a p-value)."""
    if value <= 0:
        return 1.0
    a, x = df / 2.0, value / 2.0
    term = total = 1.0 / a
    n = 0
    while abs(term) > 1e-15 * abs(total) and n < 10_000:
        n += 1
        term *= x / (a + n)
        total += term
    lower = total * math.exp(-x + a * math.log(x) - math.lgamma(a))
    return float(min(1.0, max(0.0, 1.0 - lower)))


def hosmer_lemeshow(
    claimed: NDArray[np.float64], hits: NDArray[np.float64], groups: int = 10
) -> dict[str, float]:
    order = np.argsort(claimed, kind="stable")
    statistic = 0.0
    for part in np.array_split(order, groups):
        if len(part) == 0:
            continue
        expected, observed, n = claimed[part].sum(), hits[part].sum(), len(part)
        denominator = expected * (1 - expected / n)
        if denominator > 1e-12:
            statistic += (observed - expected) ** 2 / denominator
    df = groups  # the claims are not fitted to these hits: G degrees of freedom
    return {"statistic": float(statistic), "df": df, "p": chi2_sf(statistic, df)}


def reliability(
    claimed: NDArray[np.float64], hits: NDArray[np.float64], draws: int = 2000
) -> list[dict[str, Any]]:
    bins = np.clip(np.digitize(claimed, EDGES) - 1, 0, len(EDGES) - 2)
    rng = np.random.default_rng(0)
    rows = []
    for b in range(len(EDGES) - 1):
        inside = np.flatnonzero(bins == b)
        if len(inside) == 0:
            continue
        samples = rng.choice(hits[inside], size=(draws, len(inside)), replace=True).mean(axis=1)
        low, high = np.quantile(samples, [0.025, 0.975])
        rows.append(
            {
                "bin": f"{EDGES[b]:.1f}-{EDGES[b + 1]:.1f}",
                "participants": len(inside),
                "claimed": float(claimed[inside].mean()),
                "observed": float(hits[inside].mean()),
                "observed_low": float(low),
                "observed_high": float(high),
            }
        )
    return rows


def calibration_report(claimed: NDArray[np.float64], hits: NDArray[np.float64]) -> dict[str, Any]:
    """All three, as one JSON-able dict."""
    claimed, hits = np.asarray(claimed, dtype=float), np.asarray(hits, dtype=float)
    return {
        "participants": len(claimed),
        "recalibration": recalibration(claimed, hits),
        "hosmer_lemeshow": hosmer_lemeshow(claimed, hits),
        "bins": reliability(claimed, hits),
    }


def print_reliability(rows: list[dict[str, Any]]) -> None:
    """The reliability diagram as a table with a bar per bin (observed, claimed as '|')."""
    print("| P(best) | n | claimed | observed (95 % bootstrap) | diagram |\n|---|---|---|---|---|")
    for row in rows:
        bar = [" "] * 21
        for value, mark in ((row["observed"], "#"), (row["claimed"], "|")):
            bar[min(20, round(value * 20))] = mark
        print(
            f"| {row['bin']} | {row['participants']} | {row['claimed']:.3f} | "
            f"{row['observed']:.3f} ({row['observed_low']:.3f}-{row['observed_high']:.3f}) | "
            f"`{''.join(bar)}` |"
        )
