"""Graded answers (``learning.answers: graded``): how strongly the participant prefers.

Five grades of the pair (A walked first, B second): +2 "A clearly", +1 "A slightly", 0 "about
equal", -1 "B slightly", -2 "B clearly". The ordinal (cumulative logit) likelihood on the
latent preference y = z + eps, eps standard logistic, z = beta (r_A - r_B):

    P(+2) = sigmoid(z - c2)
    P(+1) = sigmoid(z - c1) - sigmoid(z - c2)
    P( 0) = sigmoid(z + c1) - sigmoid(z - c1)
    P(-1) = sigmoid(z + c2) - sigmoid(z + c1)
    P(-2) = sigmoid(-z - c2)

with the documented thresholds c1 = GRADE_THRESHOLDS[0] = 0.5 and c2 = GRADE_THRESHOLDS[1] =
2.0 (in units of z: "about equal" is most likely while |z| < 0.5, "clearly" once |z| > 2; a
person of beta 5 says "clearly" for a utility gap above 0.4, more than the spread of a batch's
utilities, 0.29). Sums to 1 for every z, symmetric (P(g | z) = P(-g | -z)). Simulated
participants answer with the same model (``draw_grade``: simulate/simulated_study.py, and a
simulated participant's ``grade`` in a session), so the learner's likelihood is the true one in
the simulation; the thresholds of real people are to be measured. A person answers with the keys
1 to 5 of the live screen (session/frontend.py GRADE_KEYS, docs/live-screen.md).

The learner takes a graded answer by its sign into the strict-answer world (A, B, equal) where
it must (the ideal-point family and the queries), and by its grade in the linear belief.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from .likelihood import log_sigmoid

GRADE_THRESHOLDS = (0.5, 2.0)
GRADES = (2, 1, 0, -1, -2)
GRADE_NAMES = {2: "A clearly", 1: "A slightly", 0: "about equal", -1: "B slightly", -2: "B clearly"}


def _log_difference(larger: NDArray[np.floating], smaller: NDArray[np.floating]) -> NDArray:
    """log(sigmoid(larger) - sigmoid(smaller)) for larger > smaller, stably:
    sigmoid(a) - sigmoid(b) = sigmoid(a) sigmoid(-b) (1 - exp(b - a))."""
    gap = np.minimum(smaller - larger, -1e-12)
    return np.asarray(log_sigmoid(larger) + log_sigmoid(-smaller) + np.log(-np.expm1(gap)))


def graded_log_likelihood(
    signed_z: NDArray[np.floating], magnitude: NDArray[np.integer] | int
) -> NDArray[np.floating]:
    """log P(grade) from z signed towards the grade's side (z for A, -z for B, either for 0)
    and the grade's magnitude 0, 1 or 2 (broadcast against ``signed_z``)."""
    c1, c2 = GRADE_THRESHOLDS
    size = np.broadcast_to(np.asarray(magnitude), np.shape(signed_z))
    clearly = log_sigmoid(signed_z - c2)
    slightly = _log_difference(signed_z - c1, signed_z - c2)
    equal = _log_difference(signed_z + c1, signed_z - c1)
    return np.asarray(np.where(size == 2, clearly, np.where(size == 1, slightly, equal)))


def grade_probabilities(z: float) -> dict[int, float]:
    """P(grade | z) for each of GRADES (sums to 1)."""
    c1, c2 = GRADE_THRESHOLDS
    s = lambda x: 1.0 / (1.0 + np.exp(-x))  # noqa: E731
    return {
        2: float(s(z - c2)),
        1: float(s(z - c1) - s(z - c2)),
        0: float(s(z + c1) - s(z - c1)),
        -1: float(s(z + c2) - s(z + c1)),
        -2: float(s(-z - c2)),
    }


def draw_grade(z: float, uniform: float) -> int:
    """The grade a simulated participant gives (the module's model, z = beta (u_A - u_B - b)
    with the person's own beta and position bias b): the first grade of +2, +1, 0, -1, -2
    whose cumulative probability exceeds ``uniform`` (in [0, 1))."""
    total = 0.0
    probabilities = grade_probabilities(z)
    for grade in GRADES:
        total += probabilities[grade]
        if uniform < total:
            return grade
    return GRADES[-1]


def no_preference_log_probability(grade: int) -> float:
    """log P(grade | z = 0): the no-preference hypothesis's probability of a grade."""
    return float(np.log(grade_probabilities(0.0)[grade]))
