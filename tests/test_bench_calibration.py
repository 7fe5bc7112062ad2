"""bench/studies/calibration.py: the recalibration slope, Hosmer-Lemeshow and the bootstrap bins."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bench.studies.calibration import calibration_report, chi2_sf, hosmer_lemeshow, recalibration


def test_chi_square_tail_against_known_quantiles() -> None:
    assert chi2_sf(3.841459, 1) == pytest.approx(0.05, abs=1e-5)
    assert chi2_sf(18.307038, 10) == pytest.approx(0.05, abs=1e-5)
    assert chi2_sf(2.0, 2) == pytest.approx(math.exp(-1.0), abs=1e-9)  # exp(-x / 2) for df 2
    assert chi2_sf(0.0, 4) == 1.0


def test_a_calibrated_learner_passes_and_an_over_confident_one_fails() -> None:
    rng = np.random.default_rng(1)
    claimed = rng.random(3000)
    hits = (rng.random(3000) < claimed).astype(float)
    fine = recalibration(claimed, hits)
    assert fine["slope_low"] <= 1.0 <= fine["slope_high"]
    assert hosmer_lemeshow(claimed, hits)["p"] > 0.01
    # claims pushed away from 1/2: logit doubled, the truth stays
    logit = np.log(claimed) - np.log1p(-claimed)
    loud = 1.0 / (1.0 + np.exp(-2.0 * logit))
    over = recalibration(loud, hits)
    assert over["slope"] == pytest.approx(0.5, abs=0.06) and over["slope_high"] < 1.0
    assert hosmer_lemeshow(loud, hits)["p"] < 1e-6


def test_the_reliability_bins_carry_bootstrap_intervals() -> None:
    claimed = np.array([0.05] * 10 + [0.95] * 10)
    hits = np.array([0.0] * 10 + [1.0] * 9 + [0.0])
    bins = calibration_report(claimed, hits)["bins"]
    assert [b["bin"] for b in bins] == ["0.0-0.1", "0.9-1.0"]
    assert bins[0]["observed"] == 0.0 and bins[0]["observed_low"] == bins[0]["observed_high"] == 0.0
    assert bins[1]["observed"] == pytest.approx(0.9)
    assert bins[1]["observed_low"] < 0.9 <= bins[1]["observed_high"] <= 1.0
