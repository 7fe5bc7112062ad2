"""The response model: how likely an answer is, given the weights w and the rationality beta.

Reward r(xi) = w . phi(xi), with phi the six features min-max scaled to [0, 1] by the
protocol's ranges and w on the unit sphere. Every function takes ``z = beta (r_A - r_B)``,
the scaled reward difference of the pair as walked (A first), of any shape.

Strict answer (the paper's softmax over the two profiles of a pair)::

    P(A | w, beta) = exp(beta r_A) / (exp(beta r_A) + exp(beta r_B)) = sigmoid(z)
    P(B | w, beta) = sigmoid(-z)

"About equal" answer (APReL's weak comparison, delta >= 0)::

    P0 = 1 / (1 + exp(delta + beta (r_B - r_A))) = sigmoid(z - delta)    (A clearly better)
    P1 = 1 / (1 + exp(delta + beta (r_A - r_B))) = sigmoid(-z - delta)   (B clearly better)
    P(equal) = (exp(2 delta) - 1) P0 P1,          P0 + P1 + P(equal) = 1

Choice: strict answers always use the plain softmax, also in sessions where "about equal" is
allowed, and "about equal" answers use the weak model's P(equal). The learner asks for a
preference and takes "equal" as an escape; with the paper's softmax for A and B, a session
without "equal" answers (every simulation, the paper's protocol) gets exactly the paper's
model, and with delta = 0.1 the weak model's P0 differs from sigmoid(z) by a factor between
exp(-delta) = 0.905 and 1 only. Acquisition functions accordingly consider the two strict
answers.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.special import expit

from ..answers import Answer
from ..errors import UsageError

#: Answer -> code used in the data arrays: +1 profile i (A) preferred, -1 j (B), 0 equal.
ANSWER_CODES: dict[Answer, int] = {Answer.A: 1, Answer.B: -1, Answer.EQUAL: 0}


def answer_code(answer: Answer | str) -> int:
    """The data code of an answer (``Answer`` or its value ``"A"``, ``"B"``, ``"equal"``)."""
    try:
        return ANSWER_CODES[Answer(answer)]
    except ValueError:
        raise UsageError(
            f"unknown answer {answer!r}; valid: " + ", ".join(a.value for a in Answer)
        ) from None


def log_sigmoid(x: NDArray[np.floating]) -> NDArray[np.floating]:
    """log sigmoid(x) = min(x, 0) - log(1 + exp(-|x|)), stable for any x, in x's dtype.

    ``log(1 + e)`` instead of ``log1p(e)`` (e in (0, 1]) is 30 % faster on this hot path; it
    loses only values of e below 1e-16, an absolute error under 1e-16.
    """
    magnitude = np.abs(x)
    np.negative(magnitude, out=magnitude)
    np.exp(magnitude, out=magnitude)
    magnitude += 1.0
    np.log(magnitude, out=magnitude)
    return np.asarray(np.minimum(x, 0.0) - magnitude)


def probability_a(z: NDArray[np.float64]) -> NDArray[np.float64]:
    """Strict P(A) = sigmoid(z), z = beta (r_A - r_B)."""
    return np.asarray(expit(z), dtype=float)


def weak_probabilities(
    z: NDArray[np.float64], delta: float
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """APReL's weak comparison: (P0 = A better, P1 = B better, P(equal)), each of z's shape."""
    first = np.asarray(expit(z - delta), dtype=float)
    second = np.asarray(expit(-z - delta), dtype=float)
    return first, second, np.expm1(2.0 * delta) * first * second


def log_likelihood(
    z: NDArray[np.float64], codes: NDArray[np.int64] | int, delta: float
) -> NDArray[np.float64]:
    """log P(answer | z) elementwise; ``codes`` broadcast against ``z`` (last axis: answers).

    Code +1: log sigmoid(z); -1: log sigmoid(-z); 0: log((e^{2 delta} - 1) P0 P1).
    """
    z = np.asarray(z, dtype=float)
    code = np.broadcast_to(np.asarray(codes), z.shape)
    return np.asarray(
        signed_log_likelihood(np.where(code < 0, -z, z), code == 0, delta), dtype=float
    )


def signed_log_likelihood(
    signed_z: NDArray[np.floating], equal: NDArray[np.bool_] | bool, delta: float
) -> NDArray[np.floating]:
    """log P(answer) from z signed towards the answer: ``signed_z`` = z for A, -z for B (any
    sign for equal, whose likelihood is even in z); ``equal`` broadcasts against it."""
    strict = log_sigmoid(signed_z)
    if not np.any(equal):
        return strict
    require_equal_delta(delta)
    tie = (
        np.log(np.expm1(2.0 * delta))
        + log_sigmoid(signed_z - delta)
        + log_sigmoid(-signed_z - delta)
    )
    return np.asarray(np.where(equal, tie, strict))


def require_equal_delta(delta: float) -> None:
    """UsageError unless delta > 0, the condition for "about equal" to have probability > 0."""
    if not delta > 0:
        raise UsageError(
            "an 'equal' answer needs learning.equal_delta above 0 (with 0, the "
            "model gives it probability 0)"
        )


def answer_sign(code: int) -> float:
    """The factor that signs z towards the answer: -1 for B, +1 for A and equal."""
    return -1.0 if code < 0 else 1.0
