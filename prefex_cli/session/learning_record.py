"""The session file's learning record, built from the learner's snapshot after an answer.

The learner knows nothing of the file (learning/ imports no records.session); this is where
its :class:`LearnerSnapshot` becomes the ``LearningRecord`` of /prefex/learning
(docs/session-format.md): samples rounded to 4 decimals, the compute time to 3, the top
profiles, fit check and stopping decision as their record types.
"""

from __future__ import annotations

import numpy as np

from ..learning.snapshot import LearnerSnapshot
from ..records.session import FitRecord, LearningRecord, StopRecord, TopProfile


def learning_record(snapshot: LearnerSnapshot) -> LearningRecord:
    """What the session file stores after each answer (/prefex/learning)."""
    result = snapshot.result
    beta = snapshot.beta_samples
    return LearningRecord(
        comparison=snapshot.comparison,
        pair=snapshot.pair,
        answer=snapshot.answer,
        preferred_id=result.preferred_id,
        weights_mean=dict(result.weights_mean),
        weights_ci=dict(result.weights_ci),
        p_best=result.p_best,
        top_profiles=tuple(TopProfile(pid, p) for pid, p in result.top_profiles),
        beta_estimate=result.beta_estimate,
        beta_median=result.beta_median,
        beta_inferred=result.beta_inferred,
        ess=result.ess,
        acceptance=result.acceptance,
        samples=np.round(snapshot.samples, 4).tolist(),
        beta_samples=None if beta is None else np.round(beta, 4).tolist(),
        compute_ms=round(snapshot.compute_ms, 3),
        next_pair=snapshot.next_pair,
        model=result.model,
        expected_regret=result.expected_regret,
        family_probabilities=result.family_probabilities,
        ideal_mean=result.ideal_mean,
        importance_mean=result.importance_mean,
        fit=None if snapshot.fit is None else FitRecord(**snapshot.fit.to_dict()),
        stop=StopRecord(**snapshot.stop.to_dict()),
    )
