"""What the next answer is worth: a one-step value of information for a stopping rule.

From weighted reward samples r_m (M, N) with weights W_m (sum 1) and rationality beta_m (M,),
and the pair (i, j) the learner would ask next, p_m = P(A | m) = sigmoid(beta_m (r_mi - r_mj))
and, for each strict answer a in {A, B} with p_m,A = p_m and p_m,B = 1 - p_m:

- P(a) = sum_m W_m p_m,a, and the posterior after a has weights W_m p_m,a / P(a);
- c_a = the profile the learner would choose after a: argmax_k E[r_k | a] (the linear model's
  argmax_k phi_k . E[w | a]) or argmax_k E[u_k | a] (lowest expected regret, the others);
- with u_mk the normalized utility (decision.py), the expected regret of the final choice is
  ER_now = 1 - sum_m W_m u_m,c and after the answer E_a[ER_a] = 1 - sum_a sum_m W_m p_m,a u_m,c_a.

``regret_reduction`` = ER_now - E_a[ER_a]: the one-step knowledge gradient of the posterior
expected regret (Frazier, Powell and Dayanik 2008), >= 0 when c is the Bayes choice;
``p_best_gain`` = E_a[P(c_a best | a)] - P(c best): the same for P(best) of the choice;
``can_change``: c_A != c or c_B != c, whether some answer to the next pair changes the choice.

The one-step gradient undervalues a question whose single answer cannot move the choice but
whose several answers could (the value of information is not concave in the answers). The
KG(*) fix (Frazier and Powell 2010) asks the pair n times: with s answers A out of n,
P(s | m) = C(n, s) p_m^s (1 - p_m)^(n - s), the choice c_s after s, and
KG_n = ER_now - sum_s sum_m W_m P(s | m) (1 - u_m,c_s); ``regret_reduction_per_answer`` =
max over n in 1..REPEATS of KG_n / n, the most regret one comparison can be expected to buy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.special import expit

from .decision import normalized_utilities

REPEATS = 8


@dataclass(frozen=True)
class AnswerValue:
    regret_reduction: float
    p_best_gain: float
    can_change: bool
    regret_reduction_per_answer: float


def next_answer_value(
    rewards: NDArray[np.float64],
    weights: NDArray[np.float64],
    beta: NDArray[np.float64],
    pair: tuple[int, int],
    by_mean_reward: bool,
) -> AnswerValue:
    """The :class:`AnswerValue` of asking ``pair`` (module doc); ``by_mean_reward``: the choice
    is argmax E[r] (linear model), else argmax E[u]."""
    i, j = pair
    weights = weights / weights.sum()
    utility = normalized_utilities(rewards)
    best = np.argmax(rewards, axis=1)
    p_a = expit(beta * (rewards[:, i] - rewards[:, j]))
    score = rewards if by_mean_reward else utility
    choice = int(np.argmax(weights @ score))
    regret_after = 1.0
    p_best_after = 0.0
    changes = False
    for likelihood in (p_a, 1.0 - p_a):
        joint = weights * likelihood  # W_m p_m,a: P(a) times the posterior weights
        chosen = int(np.argmax(joint @ score))
        changes = changes or chosen != choice
        regret_after -= float(joint @ utility[:, chosen])
        p_best_after += float(joint[best == chosen].sum())
    regret_now = 1.0 - float(weights @ utility[:, choice])
    one_step = regret_now - regret_after  # KG_1, the n = 1 term of KG(*)
    per_answer = max(
        one_step,
        *(
            (regret_now - _regret_after_repeats(weights, p_a, score, utility, n)) / n
            for n in range(2, REPEATS + 1)
        ),
    )
    return AnswerValue(
        regret_reduction=one_step,
        p_best_gain=p_best_after - float(weights[best == choice].sum()),
        can_change=changes,
        regret_reduction_per_answer=per_answer,
    )


def _regret_after_repeats(
    weights: NDArray[np.float64],
    p_a: NDArray[np.float64],
    score: NDArray[np.float64],
    utility: NDArray[np.float64],
    n: int,
) -> float:
    """sum_s sum_m W_m P(s | m) (1 - u_m,c_s): the expected regret of the choice after n
    answers to the pair, s of them A."""
    regret = 1.0
    for s in range(n + 1):
        joint = weights * (math.comb(n, s) * p_a**s * (1.0 - p_a) ** (n - s))
        chosen = int(np.argmax(joint @ score))
        regret -= float(joint @ utility[:, chosen])
    return regret
