"""The learner's two special functions in numpy: the logistic sigmoid and log-sum-exp.

scipy.special has both, but importing it loads scipy's array-API layer and numpy.f2py: about
0.22 s, a tenth of a whole simulated four-comparison session, paid by every ``prefex session``,
``validate`` and ``simulate`` before it starts. And scipy's logsumexp changed its formula in
scipy 1.15, so the learner's bits depended on the scipy release.

These are the formulas of scipy 1.17, with numpy's exp and log, so on one machine they give
scipy 1.17's bits (tests/learning/test_special.py checks that against scipy):

- ``expit(x) = 1 / (1 + exp(-x))``: 0 below x = -745 (exp overflows, silently), NaN for NaN.
- ``logsumexp(a) = log1p(s) + log(m) + M`` over all of ``a``: M the largest value, m how many
  times it occurs, s the sum of exp(a - M) over the others, divided by m. A non-finite result
  (a value +inf, every value -inf, a NaN) is ``log(sum(exp(a)))`` instead; an empty ``a`` -inf.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray


def expit(x: ArrayLike) -> NDArray[np.float64]:
    """The logistic sigmoid 1 / (1 + exp(-x)), elementwise, as float64."""
    with np.errstate(over="ignore"):
        return np.asarray(1.0 / (1.0 + np.exp(-np.asarray(x, dtype=np.float64))))


def logsumexp(values: ArrayLike) -> float:
    """log(sum(exp(values))) over every element, without overflow (module doc)."""
    a = np.asarray(values, dtype=np.float64)
    if a.size == 0:
        return -np.inf
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        peak = a.max()
        at_peak = a == peak
        count = np.float64(np.count_nonzero(at_peak))
        shifted = np.where(at_peak, -np.inf, a)
        shifted -= peak
        np.exp(shifted, out=shifted)
        rest = shifted.sum()
        if rest != 0.0:
            rest = rest / count
        out = np.log1p(rest) + np.log(count) + peak
        if not np.isfinite(out):
            out = np.log(np.exp(a).sum())
    return float(out)
