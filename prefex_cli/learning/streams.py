"""Random streams of a learner: one numpy Generator per (purpose, step), all from one seed.

Each random choice draws from its own stream, keyed by what it is for and by the number of
answers recorded so far, so the belief after k answers depends only on the seed and those k
answers: replaying the answers of a session (without re-asking its queries) rebuilds the
belief bit for bit, and asking for a query twice gives the same query.
"""

from __future__ import annotations

import enum

import numpy as np

from ..errors import UsageError


class Purpose(enum.IntEnum):
    """What a stream is used for (its first spawn key)."""

    PRIOR = 0
    BELIEF = 1
    QUERY = 2
    SNAPSHOT = 3
    IDEAL_PRIOR = 4
    IDEAL_BELIEF = 5
    ORDER_PRIOR = 6


class RandomStreams:
    """Generators derived from ``seed`` with numpy's SeedSequence spawn keys."""

    def __init__(self, seed: int) -> None:
        if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
            raise UsageError(f"seed must be a non-negative integer, got {seed!r}")
        self.seed = int(seed)

    def generator(self, purpose: Purpose, step: int) -> np.random.Generator:
        """The generator for ``purpose`` after ``step`` recorded answers."""
        sequence = np.random.SeedSequence(self.seed, spawn_key=(int(purpose), int(step)))
        return np.random.default_rng(sequence)
