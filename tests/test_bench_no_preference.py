"""bench/no_preference.py: the figures at another prior from a run at the reference prior, the
prior's trade-off, the slope's width and the people it needs."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bench.studies.no_preference import (
    REFERENCE_PRIOR,
    TRADEOFF_PRIORS,
    at_prior,
    prior_tradeoff,
    slope_width,
)
from prefex_cli.simulate import ParticipantTrace

K = 40


def _trace(index: int, chance: float, plain: float, top1: bool = False) -> ParticipantTrace:
    """12 comparisons recorded at REFERENCE_PRIOR with P(no preference) ``chance`` and the
    model's own P(best) ``plain`` at every comparison."""
    n = 12
    ones = np.ones(n)
    recorded = (1 - chance) * plain + chance / K
    return ParticipantTrace(
        index=index,
        alignment=ones,
        top1=np.full(n, top1),
        regret=np.zeros(n) if top1 else ones * 0.5,
        repeated=np.zeros(n, dtype=bool),
        update_ms=ones,
        query_ms=ones,
        p_best_preferred=np.full(n, recorded),
        expected_regret=ones,
        misfit=np.zeros(n, dtype=bool),
        bayes_factor=np.zeros(n),
        no_preference=np.full(n, chance),
        predictive_z=np.zeros(n),
    )


def test_a_claim_at_another_prior_follows_from_the_bayes_factor() -> None:
    # recorded P0 0.6 at pi0 0.5: Z0 / Z = 1.5; at pi0 0.9: odds 9 x 1.5 = 13.5, P0 13.5 / 14.5
    trace = _trace(0, 0.6, 0.5)
    chance, claimed = at_prior(trace, 0.9, K)
    assert chance[-1] == pytest.approx(13.5 / 14.5, abs=1e-12)
    assert claimed[-1] == pytest.approx((1 / 14.5) * 0.5 + (13.5 / 14.5) / K, abs=1e-12)
    off_chance, off_claimed = at_prior(trace, 0.0, K)
    assert off_chance[-1] == 0.0 and off_claimed[-1] == pytest.approx(0.5, abs=1e-12)
    same = at_prior(trace, REFERENCE_PRIOR, K)[0]
    assert same[-1] == pytest.approx(0.6, abs=1e-12)


def test_the_trade_off_finds_the_first_prior_that_brings_the_claim_to_six_percent() -> None:
    # Z0 / Z = 1 for every random answerer (P0 at pi0 is pi0) and a model claim of 0.3:
    # claimed (1 - pi0) 0.3 + pi0 / 40 <= 0.06 from pi0 = 0.24 / 0.275 = 0.8727 on, so 0.88
    random = [[_trace(i, 0.5, 0.3) for i in range(3)] for _ in range(2)]
    linear = [[_trace(i, 0.5, 0.6, top1=True) for i in range(3)] for _ in range(2)]
    result = prior_tradeoff({"random": random, "linear5": linear}, K)
    assert result["smallest_prior_random_claim_0.06"] == 0.88
    linear_claim = result["at_smallest"]["linear5"]["p_best_claimed_12"][0]
    assert linear_claim == pytest.approx(0.12 * 0.6 + 0.88 / K, abs=1e-12)
    assert set(result["priors"]) == {f"{p:g}" for p in TRADEOFF_PRIORS}


def test_the_people_a_slope_interval_of_width_0_2_needs_scale_with_its_square() -> None:
    width = slope_width({"slope_low": 0.6, "slope_high": 1.0}, 250)
    assert width["width"] == pytest.approx(0.4)
    assert width["participants_for_0.2"] == pytest.approx(1000.0)
    assert math.isclose(
        slope_width({"slope_low": 0.9, "slope_high": 1.1}, 80)["participants_for_0.2"], 80
    )


def test_the_lengths_protocol_show_prints_are_the_report_s_figures() -> None:
    """`prefex protocol show` prints a stopping rule's measured lengths from MEASURED_LENGTHS:
    they are the report's linear people, the no-preference component off."""
    import json
    from pathlib import Path

    from prefex_cli.learning.stopping import AUTO_STOP, MEASURED_LENGTHS, PLANNABLE_STOP

    report = Path(__file__).parents[1] / "bench" / "results" / "no_preference-report.json"
    linear = json.loads(report.read_text(encoding="utf-8"))["figures"]["linear5"]["prior_0"]
    for rule, key in ((AUTO_STOP, "auto"), (PLANNABLE_STOP, "plannable")):
        shown = linear[f"{key}_walked_distribution"]
        median, p90, most, _ = MEASURED_LENGTHS[rule]
        assert (median, p90, most) == (shown["median"], shown["p90"], shown["max"])
