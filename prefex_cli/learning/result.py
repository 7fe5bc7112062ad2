"""LearningResult: what a finished (or ongoing) learning run concludes."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from ..answers import Answer


@dataclass(frozen=True)
class LearningResult:
    """The learner's conclusion after ``len(history)`` answers.

    preferred_id: the batch profile with the highest expected reward Phi E[w].
    weights_mean: E[w] / |E[w]| per feature name (the paper's normalized weights).
    weights_ci: 95 % equal-tailed credible interval of each weight component.
    p_best: P(profile i is the best), for every profile (sums to 1).
    top_profiles: the five (id, P(best)) with the highest P(best), highest first.
    beta_estimate / beta_median: posterior mean / median of beta (the fixed value if fixed).
    ess: effective sample size of the belief; acceptance: last MH acceptance rate.
    history: the (i, j, answer) recorded, in order (answer A: profile i preferred).
    model: the reward model decided with (models.py; ``linear`` in aprel mode).
    p_best_preferred: P(best) of the preferred profile; expected_regret: its posterior
    expected normalized regret (decision.py).
    family_probabilities: P(family | answers) of ``linear`` and ``ideal`` under the linear
    prior (None in aprel mode). ideal_mean / importance_mean: the ideal-point family's
    posterior mean ideal profile (scaled features, 0 to 1) and importances, per feature
    (None in aprel mode). With a model other than linear, p_best, preferred_id and the beta
    figures are the model's; weights_mean and weights_ci are always the linear family's.
    no_preference: P(no preference | answers) with the no-preference component on
    (nopreference.py; None when off); p_best then includes it. notice: the fit check's warning
    when the answers are flagged (e.g. "these answers do not show a consistent preference
    ..."), else None; :meth:`summary_lines` puts it beside the conclusion. order_bias /
    order_bias_sd: posterior mean and sd of the utility the second-walked profile gains
    (``learning.order_bias``; None when not modelled).
    """

    preferred_id: int
    weights_mean: dict[str, float]
    weights_ci: dict[str, tuple[float, float]]
    p_best: tuple[float, ...]
    top_profiles: tuple[tuple[int, float], ...]
    beta_estimate: float
    beta_median: float
    beta_inferred: bool
    ess: float
    acceptance: float | None
    history: tuple[tuple[int, int, Answer], ...]
    model: str = "linear"
    p_best_preferred: float = 0.0
    expected_regret: float = 0.0
    family_probabilities: dict[str, float] | None = None
    ideal_mean: dict[str, float] | None = None
    importance_mean: dict[str, float] | None = None
    no_preference: float | None = None
    notice: str | None = None
    order_bias: float | None = None
    order_bias_sd: float | None = None

    def summary_lines(self) -> list[str]:
        """The conclusion in words, the fit check's notice first when there is one."""
        lines = [] if self.notice is None else [f"Note: {self.notice}"]
        if self.order_bias is not None and self.order_bias_sd is not None:
            lines.append(
                f"order bias {self.order_bias:+.2f} (sd {self.order_bias_sd:.2f}): utility the "
                "profile walked second gains"
            )
        lines.append(
            f"preferred profile {self.preferred_id} (P(best) {self.p_best_preferred:.2f}, "
            f"expected regret {self.expected_regret:.3f})"
        )
        return lines

    def to_dict(self) -> dict[str, Any]:
        """A JSON-able copy (answers as their values)."""
        return {
            "preferred_id": self.preferred_id,
            "weights_mean": dict(self.weights_mean),
            "weights_ci": {name: list(bounds) for name, bounds in self.weights_ci.items()},
            "p_best": list(self.p_best),
            "top_profiles": [{"id": pid, "p_best": p} for pid, p in self.top_profiles],
            "beta_estimate": self.beta_estimate,
            "beta_median": self.beta_median,
            "beta_inferred": self.beta_inferred,
            "ess": self.ess,
            "acceptance": self.acceptance,
            "history": [[i, j, answer.value] for i, j, answer in self.history],
            "model": self.model,
            "p_best_preferred": self.p_best_preferred,
            "expected_regret": self.expected_regret,
            "family_probabilities": _copy(self.family_probabilities),
            "ideal_mean": _copy(self.ideal_mean),
            "importance_mean": _copy(self.importance_mean),
            "no_preference": self.no_preference,
            "notice": self.notice,
            "order_bias": self.order_bias,
            "order_bias_sd": self.order_bias_sd,
        }


def _copy(values: dict[str, float] | None) -> dict[str, float] | None:
    return None if values is None else dict(values)
