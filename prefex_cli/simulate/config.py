"""SimulationConfig: one simulated study (who the participants are, how the learner is set)."""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import InvalidSetting, UsageError
from ..learning.learner_settings import LEARNING_MODES, LearnerSettings
from ..learning.models import LEARNING_MODELS, LearningModel
from ..learning.schedule import check_schedule
from ..learning.stopping import StopRule
from ..participants import AnswerModel
from ..protocol import ProtocolSpec
from ..records.features import FEATURE_NAMES

PREFERENCES: tuple[str, ...] = ("linear", "ideal", "mixed")


@dataclass(frozen=True)
class SimulationConfig:
    """One simulated study. ``model_beta`` None: the learner infers beta. ``acquisition``,
    ``comparisons``, ``batch_size``, ``exclude_asked`` None: the protocol's (in ``aprel`` mode
    mutual information with repeats allowed, as APReL). ``weights``: a fixed w* (normalized),
    else uniform on the sphere. ``jobs``: worker processes (0: one per core); they are
    spawned, so a script calling :func:`simulate` with jobs > 1 needs the usual
    ``if __name__ == "__main__":`` guard. ``preference`` and ``ideal_share``: who the
    participants are (module doc); ``equal_delta``, ``equal_threshold``, ``position_bias``:
    how they answer (participants.AnswerModel; all 0: strict softmax answers). ``model``,
    ``stop``, ``linear_prior`` None: the protocol's."""

    protocol: ProtocolSpec = field(default_factory=ProtocolSpec)
    participants: int = 200
    seed: int = 0
    beta: float = 5.0
    model_beta: float | None = 5.0
    acquisition: str | None = None
    comparisons: int | None = None
    mode: str = "prefex"
    weights: tuple[float, ...] | None = None
    jobs: int = 1
    batch_size: int | None = None
    exclude_asked: bool | None = None
    preference: str = "linear"
    ideal_share: float = 0.5
    equal_delta: float = 0.0
    equal_threshold: float = 0.0
    position_bias: float = 0.0
    model: str | None = None
    stop: StopRule | None = None
    linear_prior: float | None = None

    def __post_init__(self) -> None:
        if self.participants < 1:
            raise UsageError(f"participants must be at least 1, got {self.participants}")
        if self.seed < 0:
            raise UsageError(f"seed must be a non-negative integer, got {self.seed}")
        for name, value in (("beta", self.beta), ("model beta", self.model_beta)):
            if value is not None and not (np.isfinite(value) and value > 0):
                raise UsageError(f"{name} must be a positive number, got {value:g}")
        if self.mode not in LEARNING_MODES:
            raise InvalidSetting("mode", "one of " + ", ".join(LEARNING_MODES), self.mode)
        if self.acquisition is not None:
            check_schedule(self.acquisition)
        if self.comparisons is not None and self.comparisons < 1:
            raise UsageError(f"comparisons must be at least 1, got {self.comparisons}")
        if self.batch_size is not None and self.batch_size < 2:
            raise UsageError(f"batch size must be at least 2, got {self.batch_size}")
        if self.jobs < 0:
            raise UsageError(f"jobs must be 0 (all cores) or more, got {self.jobs}")
        if self.weights is not None:
            check_weights(self.weights)
        if self.preference not in PREFERENCES:
            raise InvalidSetting("preference", "one of " + ", ".join(PREFERENCES), self.preference)
        if not 0.0 <= self.ideal_share <= 1.0:
            raise InvalidSetting("ideal share", "a number in [0, 1]", self.ideal_share)
        if self.model is not None and self.model not in LEARNING_MODELS:
            raise InvalidSetting("model", "one of " + ", ".join(LEARNING_MODELS), self.model)
        self.answer_model()  # checks the answer settings
        self.learner_settings(0)  # checks the learner's settings

    @property
    def comparison_count(self) -> int:
        return self.comparisons if self.comparisons is not None else self.protocol.comparisons

    @property
    def profile_count(self) -> int:
        return self.batch_size if self.batch_size is not None else self.protocol.batch_size

    @property
    def stop_rule(self) -> StopRule:
        return self.stop if self.stop is not None else self.protocol.learning.stop

    @property
    def max_comparisons(self) -> int:
        """Comparisons of a participant who never stops early."""
        rule = self.stop_rule
        limit = rule.limit(self.comparison_count) if rule.enabled else None
        return self.comparison_count if limit is None else limit

    def answer_model(self) -> AnswerModel:
        return AnswerModel(self.beta, self.equal_delta, self.equal_threshold, self.position_bias)

    def learner_settings(self, seed: int) -> LearnerSettings:
        """The learner of one participant: the protocol's learning section when ``mode`` is
        the protocol's, else that mode's defaults (APReL's mutual information and repeats in
        aprel mode), with this study's model beta, seed and any acquisition or repeat rule."""
        learning = self.protocol.learning
        base = (
            learning
            if self.mode == learning.mode
            else LearnerSettings(
                mode=self.mode,
                beta_prior=learning.beta_prior,
                equal_delta=learning.equal_delta,
                prior_samples=learning.prior_samples,
                model="linear" if self.mode == "aprel" else learning.model,
                linear_prior=learning.linear_prior,
                stop=learning.stop,
                fit_threshold=learning.fit_threshold,
            )
        )
        return replace(
            base,
            acquisition=self.acquisition or base.acquisition,
            beta=self.model_beta,
            exclude_asked=base.exclude_asked if self.exclude_asked is None else self.exclude_asked,
            seed=seed,
            model=base.model if self.model is None else LearningModel(self.model),
            stop=base.stop if self.stop is None else self.stop,
            linear_prior=base.linear_prior if self.linear_prior is None else self.linear_prior,
        )

    def to_dict(self) -> dict[str, Any]:
        settings = self.learner_settings(0)
        return {
            "protocol": self.protocol.name,
            "participants": self.participants,
            "seed": self.seed,
            "beta": self.beta,
            "model_beta": "infer" if self.model_beta is None else self.model_beta,
            "acquisition": settings.schedule,
            "comparisons": self.comparison_count,
            "mode": self.mode,
            "batch_size": self.profile_count,
            "weights": None if self.weights is None else list(self.weights),
            "exclude_asked": settings.exclude_asked,
            "prior_samples": settings.prior_samples,
            "jobs": self.jobs,
            "preference": self.preference,
            "ideal_share": self.ideal_share,
            "equal_delta": self.equal_delta,
            "equal_threshold": self.equal_threshold,
            "position_bias": self.position_bias,
            "model": settings.resolved_model.value,
            "linear_prior": settings.linear_prior,
            "stop": settings.stop.to_document(),
            "fit_threshold": settings.fit_threshold,
        }


def check_weights(weights: tuple[float, ...]) -> NDArray[np.float64]:
    """A fixed w*, normalized to the unit sphere; UsageError if not 6 finite, not all 0."""
    if len(weights) != len(FEATURE_NAMES):
        raise UsageError(
            f"weights: expected {len(FEATURE_NAMES)} values, one per feature "
            f"({', '.join(FEATURE_NAMES)}), got {len(weights)}"
        )
    vector = np.array(weights, dtype=float)
    norm = float(np.linalg.norm(vector))
    if not np.all(np.isfinite(vector)) or norm == 0:
        raise UsageError("weights: expected finite numbers, not all zero")
    return vector / norm
