"""LearnerSnapshot: the learner's state after an answer, in the learner's own types.

What the session writes to its file after each answer is built from this one, outside the
learner (session/learning_record.py turns it into the file's ``LearningRecord``): the file
format is not the learner's concern.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..answers import Answer
from .fit import FitCheck
from .result import LearningResult
from .stopping import StopDecision


@dataclass(frozen=True, eq=False)
class LearnerSnapshot:
    """After answer ``comparison`` (``pair`` answered ``answer``, A: the first preferred).

    result: :meth:`Learner.result` after it. samples: equally weighted belief samples of w,
    (count, 6); beta_samples: beta beside each of them when beta is inferred, else None.
    compute_ms: the time to update the belief and choose ``next_pair`` (None after the last
    comparison). fit: the fit check (None in aprel mode); stop: the stopping rule's decision.
    Not comparable with ``==`` (the samples are arrays).
    """

    comparison: int
    pair: tuple[int, int]
    answer: Answer
    result: LearningResult
    samples: NDArray[np.float64]
    beta_samples: NDArray[np.float64] | None
    compute_ms: float
    next_pair: tuple[int, int] | None
    fit: FitCheck | None
    stop: StopDecision
