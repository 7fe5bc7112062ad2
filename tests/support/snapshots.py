"""Comparing two learner snapshots (their samples are arrays, so ``==`` cannot)."""

from __future__ import annotations

import numpy as np

from prefex_cli.learning.snapshot import LearnerSnapshot


def same_snapshot(a: LearnerSnapshot, b: LearnerSnapshot) -> bool:
    """Every field equal, the samples element by element; ``compute_ms`` (a measured time)
    left out."""
    fields = ("comparison", "pair", "answer", "result", "next_pair", "fit", "stop")
    if any(getattr(a, name) != getattr(b, name) for name in fields):
        return False
    if a.beta_samples is None or b.beta_samples is None:
        betas_equal = a.beta_samples is None and b.beta_samples is None
    else:
        betas_equal = np.array_equal(a.beta_samples, b.beta_samples)
    return bool(np.array_equal(a.samples, b.samples) and betas_equal)
