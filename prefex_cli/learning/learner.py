"""The Learner: which pair to ask next, what the answers so far say. No I/O.

    learner = Learner(features_scaled, settings)   # (N, 6) features scaled to [0, 1]
    for _ in range(spec.comparisons):
        i, j = learner.next_query()          # walk profile i (A), then profile j (B)
        learner.record(i, j, answer)          # Answer.A: profile i preferred
        log(learner.snapshot())
    learner.result().preferred_id

The belief (``prefex`` mode: belief.ParticleBelief; ``aprel`` mode: aprel.AprelBelief) and
every random choice are a deterministic function of the seed and the answers recorded, so
``Learner.replay(features, settings, history)`` rebuilds a session's learner bit for bit.

In ``prefex`` mode the ideal-point belief (ideal.py) learns from the same answers beside the
linear one, on streams of its own; ``settings.model`` (models.py) decides which of them the
queries, P(best) and the preferred profile come from. With ``model: linear`` every query and
decision is computed exactly as before the other family existed. After each answer:

    learner.fit_check()            # FitCheck: do the answers fit the model in use? (fit.py)
    learner.stop_decision(12)      # StopDecision: stop now? (stopping.py; 12 planned)

With ``learning.no_preference`` > 0 the hypothesis "no preference" stands beside the model
(nopreference.py): P(best) is averaged with 1/K by its probability and the stopping rule
does not stop on a belief that the answers may carry nothing; the preferred profile and the
queries are unchanged. ``learning.predictive_z`` adds the predictive check to fit_check().
"""

from __future__ import annotations

import time
from collections.abc import Iterable, Iterator
from dataclasses import replace
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..answers import Answer, answer_of_grade
from ..errors import UsageError
from ..records.features import FEATURE_NAMES
from .acquisition import FAMILY_ACQUISITIONS, AcquisitionContext, get_acquisition
from .aprel import AprelBelief
from .average import Families
from .belief import ParticleBelief
from .decision import RewardChunk, RewardSummary, summarize_rewards
from .fit import FitCheck, fit_check
from .graded import GRADES, no_preference_log_probability
from .ideal import CHUNK, IdealPointBelief
from .learner_settings import LearnerSettings, LearningMode
from .likelihood import answer_code, require_equal_delta
from .models import LearningModel
from .nopreference import (
    PredictiveCheck,
    mixture_log_predictive,
    no_preference_log_evidence,
    no_preference_probability,
    predictive_check,
)
from .pairs import candidate_pairs
from .posterior_summary import BeliefSummary, best_probabilities, mean_direction, summarize
from .result import LearningResult
from .schedule import AcquisitionSchedule
from .snapshot import LearnerSnapshot
from .stopping import StopDecision
from .streams import Purpose, RandomStreams

SNAPSHOT_SAMPLES = 200
TOP_PROFILES = 5


class Belief(Protocol):
    """What the learner needs of a belief (ParticleBelief and AprelBelief)."""

    ess: float
    acceptance: float | None
    beta_inferred: bool

    def record(self, difference: NDArray[np.float64], code: int) -> None: ...

    @property
    def beta(self) -> NDArray[np.float64]: ...

    def samples(self) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]: ...

    def equal_weight_samples(
        self, count: int, rng: np.random.Generator
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]: ...


class Learner:
    """Chooses pairs and learns w from answers on a batch of scaled features (N, 6)."""

    def __init__(
        self, features_scaled: ArrayLike, settings: LearnerSettings = LearnerSettings()
    ) -> None:
        features = np.array(features_scaled, dtype=float)
        if features.ndim != 2 or features.shape[1] != len(FEATURE_NAMES) or features.shape[0] < 2:
            raise UsageError(
                f"features must be an (N, {len(FEATURE_NAMES)}) array with N >= 2, "
                f"got shape {features.shape}"
            )
        if not np.all(np.isfinite(features)):
            raise UsageError("features must be finite numbers")
        self.features = features
        self.settings = settings
        self.streams = RandomStreams(settings.seed)
        self.schedule = AcquisitionSchedule.parse(settings.schedule)
        self.model = settings.resolved_model
        self.belief: Belief = _make_belief(settings, self.streams, features.shape[1])
        self.families = _make_families(settings, self.streams, self.belief, features)
        self._history: list[tuple[int, int, Answer]] = []
        self._grades: list[int | None] = []
        self._query: tuple[int, tuple[int, int]] | None = None
        self._summary: tuple[int, BeliefSummary] | None = None
        self._decision: tuple[int, RewardSummary, int] | None = None
        self.last_query_ms = 0.0
        self.last_update_ms = 0.0

    @classmethod
    def replay(
        cls,
        features_scaled: ArrayLike,
        settings: LearnerSettings,
        history: Iterable[tuple[int, int, Answer | str]],
    ) -> Learner:
        """A learner that has recorded ``history``: identical to the one that lived it."""
        learner = cls(features_scaled, settings)
        for i, j, answer in history:
            learner.record(i, j, answer)
        return learner

    @property
    def profile_count(self) -> int:
        return int(self.features.shape[0])

    @property
    def history(self) -> tuple[tuple[int, int, Answer], ...]:
        return tuple(self._history)

    def next_query(self) -> tuple[int, int]:
        """The pair (i, j) to walk next, i first; the same until the next ``record``."""
        step = len(self._history)
        if self._query is not None and self._query[0] == step:
            return self._query[1]
        started = time.perf_counter()
        rng = self.streams.generator(Purpose.QUERY, step)
        name = self.schedule.name_at(step)
        context = self._scoring_context(rng, name in FAMILY_ACQUISITIONS)
        pairs = context.pairs
        scores = get_acquisition(name)(context)
        first, second = (int(v) for v in pairs[int(np.argmax(scores))])
        if self.settings.shuffle_order and rng.random() < 0.5:
            first, second = second, first
        self._query = (step, (first, second))
        self.last_query_ms = (time.perf_counter() - started) * 1000.0
        return first, second

    def _scoring_context(
        self, rng: np.random.Generator, mixture: bool = False
    ) -> AcquisitionContext:
        """The samples queries are scored on and the candidate pairs: the linear belief's
        w for the linear model, the decision mixture's rewards for the others, both
        families' posterior mixture for ``mixture`` (model_information)."""
        count = self.settings.scoring_samples
        linear = not mixture and (self.families is None or self.model is LearningModel.LINEAR)
        labels = None
        if linear:
            w, beta = self.belief.equal_weight_samples(count, rng)
            rewards = w @ self.features.T
        else:
            assert self.families is not None  # settings refuse model_information in aprel mode
            rewards, beta, labels = self.families.reward_samples(count, rng, mixture)
        best_counts = np.bincount(np.argmax(rewards, axis=1), minlength=self.profile_count)
        pairs = candidate_pairs(
            self.profile_count,
            best_counts.astype(float),
            ((i, j) for i, j, _ in self._history),
            self.settings.exclude_asked,
            rng,
            self.settings.pair_limits,
        )
        if linear:
            return AcquisitionContext(w, beta, self.features, pairs, rng)
        return AcquisitionContext.from_rewards(rewards, beta, self.features, pairs, rng, labels)

    def record(self, i: int, j: int, answer: Answer | str | None, grade: int | None = None) -> None:
        """Record the answer to the pair (i, j): A means profile i preferred, B profile j.
        With ``learning.answers: graded``, ``grade`` in -2..2 (graded.py) instead: the answer
        is then its sign (``answer`` is ignored; pass None)."""
        if grade is not None:
            if self.settings.answers != "graded" or not isinstance(self.belief, ParticleBelief):
                raise UsageError("a graded answer needs learning.answers: graded (prefex mode)")
            if isinstance(grade, bool) or grade not in GRADES:
                raise UsageError(f"a grade must be one of 2, 1, 0, -1, -2, got {grade!r}")
            answer = answer_of_grade(grade)
        if answer is None:
            raise UsageError("an answer (A, B or equal) is needed")
        for name, index in (("i", i), ("j", j)):
            if (
                isinstance(index, bool)
                or not isinstance(index, int | np.integer)
                or not 0 <= index < self.profile_count
            ):
                raise UsageError(
                    f"profile index {name} must be an integer in "
                    f"0..{self.profile_count - 1}, got {index!r}"
                )
        if i == j:
            raise UsageError(f"a comparison needs two different profiles, got {i} twice")
        code = answer_code(answer)
        if code == 0:
            require_equal_delta(self.settings.equal_delta)
        started = time.perf_counter()
        if grade is not None and isinstance(self.belief, ParticleBelief):
            self.belief.record(self.features[i] - self.features[j], code, int(grade))
        else:
            self.belief.record(self.features[i] - self.features[j], code)
        self._grades.append(None if grade is None else int(grade))
        if self.families is not None:
            self.families.ideal.record(int(i), int(j), code, None if grade is None else int(grade))
        self._history.append((int(i), int(j), Answer(answer)))
        self.last_update_ms = (time.perf_counter() - started) * 1000.0
        if self._query is None or self._query[0] != len(self._history) - 1:
            self.last_query_ms = 0.0

    def mean_direction(self) -> NDArray[np.float64]:
        """E[w] / |E[w]| (6,), cheap (no full summary)."""
        w, _, weights = self.belief.samples()
        return mean_direction(w, weights)

    def preferred_id(self) -> int:
        """The preferred profile: argmax_i phi_i . E[w] for the linear model (cheap, no full
        summary), the profile of lowest expected regret for the others."""
        if self.families is None or self.model is LearningModel.LINEAR:
            return int(np.argmax(self.features @ self.mean_direction()))
        return self.decision()[1]

    def decision(self) -> tuple[RewardSummary, int]:
        """The model's P(best) and expected utilities, and the preferred profile (cached per
        answer)."""
        step = len(self._history)
        if self._decision is None or self._decision[0] != step:
            if self.families is None:
                summary = summarize_rewards(self._linear_chunks(), self.profile_count)
            else:
                summary = self.families.summary()
            if self.families is None or self.model is LearningModel.LINEAR:
                # P(best) exactly as the belief summary computes it
                summary = replace(summary, p_best=best_probabilities(*self._linear_samples()))
                preferred = int(np.argmax(self.features @ self.mean_direction()))
            else:
                preferred = summary.lowest_regret_id
            chance = self.no_preference()
            if chance is not None:
                uniform = chance / self.profile_count
                summary = replace(summary, p_best=(1.0 - chance) * summary.p_best + uniform)
            self._decision = (step, summary, preferred)
        return self._decision[1], self._decision[2]

    def _linear_samples(
        self,
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        w, _, weights = self.belief.samples()
        return w, weights, self.features

    def _linear_chunks(self) -> Iterator[RewardChunk]:
        w, _, weights = self.belief.samples()
        for start in range(0, len(weights), CHUNK):
            block = slice(start, start + CHUNK)
            yield w[block] @ self.features.T, weights[block]

    def _model_log_predictive(self) -> list[float]:
        """log p(D_k | D_<k) of each answer under the model in use (prefex mode)."""
        assert self.families is not None
        linear = self.families.linear.log_predictive
        ideal = self.families.ideal.log_predictive
        if self.model is LearningModel.LINEAR:
            return list(linear)
        if self.model is LearningModel.IDEAL:
            return list(ideal)
        return mixture_log_predictive(linear, ideal, self.settings.linear_prior)

    def no_preference_log_factor(self) -> float | None:
        """log Z0 / Z, the Bayes factor of no preference against the model in use
        (nopreference.py); None in aprel mode."""
        if self.families is None:
            return None
        equal = [
            answer is Answer.EQUAL and grade is None
            for (_, _, answer), grade in zip(self._history, self._grades, strict=True)
        ]
        strict = [grade is None for grade in self._grades]
        log_z0 = no_preference_log_evidence(
            [e for e, s in zip(equal, strict, strict=True) if s], self.settings.equal_delta
        )
        log_z0 += sum(no_preference_log_probability(g) for g in self._grades if g is not None)
        return log_z0 - float(sum(self._model_log_predictive()))

    def no_preference(self) -> float | None:
        """P(no preference | answers) (nopreference.py); None when the protocol does not
        consider it (``no_preference`` 0) and in aprel mode."""
        prior = self.settings.no_preference
        log_factor = self.no_preference_log_factor()
        if log_factor is None or prior <= 0:
            return None
        return no_preference_probability(prior, log_factor, 0.0)

    def predictive(self) -> PredictiveCheck | None:
        """The predictive check of the answers so far under the model in use
        (nopreference.py); None in aprel mode."""
        if self.families is None:
            return None
        # "about equal" and graded answers are left out (nopreference.py)
        left_out = [
            answer is Answer.EQUAL or grade is not None
            for (_, _, answer), grade in zip(self._history, self._grades, strict=True)
        ]
        return predictive_check(self._model_log_predictive(), left_out)

    def order_bias(self) -> tuple[float, float] | None:
        """Posterior mean and standard deviation of the order bias b (the utility the
        second-walked profile gains; belief.py), None when it is not modelled."""
        bias = getattr(self.belief, "bias", None)
        if bias is None:
            return None
        weights = self.belief.samples()[2]
        mean = float(weights @ bias)
        return mean, float(np.sqrt(max(0.0, float(weights @ (bias - mean) ** 2))))

    def fit_check(self) -> FitCheck | None:
        """Do the answers fit the model in use (fit.py)? None in aprel mode."""
        if self.families is None:
            return None
        threshold = self.settings.predictive_z
        predictive = self.predictive() if threshold > 0 else None
        log_factor = self.no_preference_log_factor()
        return fit_check(
            self.model,
            self.families.linear.log_evidence,
            self.families.ideal.log_evidence,
            self.families.family_probabilities()[0],
            self.settings.fit_threshold,
            no_preference=self.no_preference(),
            predictive_z=None if predictive is None else predictive.z,
            predictive_threshold=threshold,
            order_bias=self.order_bias(),
            no_preference_factor=(
                None if log_factor is None else float(np.exp(min(700.0, log_factor)))
            ),
        )

    def stop_decision(self, planned: int | None = None) -> StopDecision:
        """Whether the settings' stopping rule ends the session after the answers so far;
        ``planned``: the protocol's comparisons (the rule's maximum when it sets none)."""
        summary, preferred = self.decision()
        chance = self.no_preference()
        return self.settings.stop.decide(
            len(self._history),
            float(summary.p_best[preferred]),
            summary.expected_regret(preferred),
            planned,
            0.0 if chance is None else chance,
        )

    def summary(self) -> BeliefSummary:
        """The full posterior summary after the answers so far (cached per answer)."""
        step = len(self._history)
        if self._summary is None or self._summary[0] != step:
            w, beta, weights = self.belief.samples()
            self._summary = (
                step,
                summarize(w, beta, weights, self.features, self.belief.ess, self.belief.acceptance),
            )
        return self._summary[1]

    def result(self) -> LearningResult:
        summary = self.summary()
        decision, preferred = self.decision()
        beta_fixed = self.belief.samples()[1][0]
        beta_mean, beta_median = summary.beta_mean, summary.beta_median
        p_best = decision.p_best
        if self.families is not None and self.model is not LearningModel.LINEAR:
            beta_mean, beta_median = self.families.beta_summary()
        top = np.argsort(-p_best, kind="stable")[:TOP_PROFILES]
        check = self.fit_check()
        bias = self.order_bias()
        return LearningResult(
            preferred_id=preferred,
            weights_mean=dict(zip(FEATURE_NAMES, map(float, summary.mean_direction), strict=True)),
            weights_ci={
                name: (float(low), float(high))
                for name, (low, high) in zip(FEATURE_NAMES, summary.credible_intervals, strict=True)
            },
            p_best=tuple(float(p) for p in p_best),
            top_profiles=tuple((int(k), float(p_best[k])) for k in top),
            beta_estimate=beta_mean if self.belief.beta_inferred else float(beta_fixed),
            beta_median=beta_median if self.belief.beta_inferred else float(beta_fixed),
            beta_inferred=self.belief.beta_inferred,
            ess=summary.ess,
            acceptance=summary.acceptance,
            history=self.history,
            model=self.model.value,
            p_best_preferred=float(p_best[preferred]),
            expected_regret=decision.expected_regret(preferred),
            **self._family_figures(),
            no_preference=self.no_preference(),
            order_bias=None if bias is None else bias[0],
            order_bias_sd=None if bias is None else bias[1],
            notice=check.message if check is not None and check.misfit else None,
        )

    def _family_figures(self) -> dict[str, dict[str, float] | None]:
        if self.families is None:
            return {"family_probabilities": None, "ideal_mean": None, "importance_mean": None}
        p_linear, p_ideal = self.families.family_probabilities()
        ideal, importance = self.families.ideal_estimate()
        return {
            "family_probabilities": {"linear": p_linear, "ideal": p_ideal},
            "ideal_mean": dict(zip(FEATURE_NAMES, map(float, ideal), strict=True)),
            "importance_mean": dict(zip(FEATURE_NAMES, map(float, importance), strict=True)),
        }

    def snapshot(
        self,
        next_pair: tuple[int, int] | None = None,
        compute_ms: float | None = None,
        planned: int | None = None,
    ) -> LearnerSnapshot:
        """The learner after its last answer, as the session records it (the file's record is
        built from it in session/learning_record.py).

        :meth:`result`, ``samples``: 200 equally weighted belief samples of w (and of beta),
        ``next_pair``: the pair chosen next (None after the last comparison), ``compute_ms``:
        the time to update the belief and choose that pair (default: the learner's own timing
        of its last update and query), ``fit``: :meth:`fit_check` (None in aprel mode) and
        ``stop``: :meth:`stop_decision` for ``planned`` comparisons.
        """
        if not self._history:
            raise UsageError("a learning record describes an answer; none was recorded yet")
        result = self.result()
        rng = self.streams.generator(Purpose.SNAPSHOT, len(self._history))
        w, beta = self.belief.equal_weight_samples(SNAPSHOT_SAMPLES, rng)
        i, j, answer = self._history[-1]
        elapsed_ms = self.last_query_ms + self.last_update_ms if compute_ms is None else compute_ms
        return LearnerSnapshot(
            comparison=len(self._history),
            pair=(i, j),
            answer=answer,
            result=result,
            samples=w,
            beta_samples=beta if self.belief.beta_inferred else None,
            compute_ms=elapsed_ms,
            next_pair=next_pair,
            fit=self.fit_check(),
            stop=self.stop_decision(planned),
        )


def _make_families(
    settings: LearnerSettings, streams: RandomStreams, belief: Belief, features: NDArray[np.float64]
) -> Families | None:
    """The ideal-point belief beside the linear one (None in aprel mode)."""
    if not isinstance(belief, ParticleBelief):
        return None
    ideal = IdealPointBelief(
        streams,
        features,
        settings.prior_samples,
        settings.beta,
        settings.beta_prior,
        settings.equal_delta,
        settings.resample_threshold,
        settings.move_sweeps,
    )
    return Families(belief, ideal, features, settings.resolved_model, settings.linear_prior)


def _make_belief(settings: LearnerSettings, streams: RandomStreams, dimension: int) -> Belief:
    if settings.mode is LearningMode.APREL:
        return AprelBelief(streams, settings.beta, settings.equal_delta, dimension)
    return ParticleBelief(
        streams,
        settings.prior_samples,
        settings.beta,
        settings.beta_prior,
        settings.equal_delta,
        dimension,
        settings.resample_threshold,
        settings.move_sweeps,
        settings.order_bias,
        settings.order_bias_mean,
    )
