"""special.py against scipy.special (which it replaces): the same bits, edge cases included."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest
import scipy.special
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import array_shapes, arrays

from prefex_cli.learning.special import expit, logsumexp

WIDE = st.floats(min_value=-1000.0, max_value=1000.0, allow_nan=False)
ANY = st.floats(allow_nan=True, allow_infinity=True, width=64)


def _same(a: float, b: float) -> bool:
    return (math.isnan(a) and math.isnan(b)) or a == b


@settings(max_examples=300, deadline=None)
@given(arrays(np.float64, array_shapes(max_dims=2, max_side=50), elements=WIDE))
def test_expit_gives_scipys_bits(x: np.ndarray) -> None:
    assert np.array_equal(expit(x), scipy.special.expit(x))


def test_expit_at_the_edges() -> None:
    x = np.array([-np.inf, -800.0, -745.2, -709.0, 0.0, 36.8, 800.0, np.inf, np.nan])
    with np.errstate(over="raise", invalid="raise", divide="raise"):  # no warning leaks out
        got = expit(x)
    assert np.array_equal(got, scipy.special.expit(x), equal_nan=True)
    assert got[0] == 0.0 and got[1] == 0.0 and got[4] == 0.5 and got[6] == 1.0
    assert math.isnan(got[-1])


@settings(max_examples=400, deadline=None)
@given(
    arrays(
        np.float64,
        array_shapes(max_dims=2, max_side=60),
        elements=st.one_of(WIDE, st.just(-np.inf), st.sampled_from([0.0, 1.5, -3.25])),
    )
)
def test_logsumexp_gives_scipys_bits(a: np.ndarray) -> None:
    """Repeated maxima (the sampled values tie), -inf entries (an impossible answer), 2-D."""
    assert _same(logsumexp(a), float(scipy.special.logsumexp(a)))


@settings(max_examples=200, deadline=None)
@given(arrays(np.float64, st.integers(1, 8), elements=ANY))
def test_logsumexp_with_infinities_and_nans_is_scipys(a: np.ndarray) -> None:
    with np.errstate(over="raise", invalid="raise", divide="raise"):
        got = logsumexp(a)
    assert _same(got, float(scipy.special.logsumexp(a)))


def test_logsumexp_by_hand() -> None:
    assert logsumexp([]) == -np.inf
    assert logsumexp([3.0]) == 3.0
    assert logsumexp([0.0, 0.0]) == pytest.approx(math.log(2.0), abs=0.0)
    assert logsumexp([1000.0, 1000.0 + math.log(3.0)]) == pytest.approx(1000.0 + math.log(4.0))
    assert logsumexp([-np.inf, -np.inf]) == -np.inf
    assert logsumexp([np.inf, 1.0]) == np.inf
    assert math.isnan(logsumexp([np.nan, 1.0]))
    assert logsumexp(np.array([[-2.0, -2.0], [-1.0, -np.inf]]) * math.log(2.0)) == 0.0


def test_the_learner_loads_no_scipy() -> None:
    """The reason for special.py: scipy.special costs about 0.2 s of every session's start."""
    code = (
        "import sys, prefex_cli.session.jobs; print(sorted(m for m in sys.modules if 'scipy' in m))"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "[]"
