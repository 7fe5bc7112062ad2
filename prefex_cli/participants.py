"""Simulated participants: answer A, B or about equal from the two trials they walked.

Each model has a utility u(trial) and answers with the weak-comparison softmax that the learner
assumes (APReL's), with rationality ``beta``, ``equal_delta`` >= 0 and a
position bias b (utility the second profile of a pair gets for free, >= 0 or not):

    z        = beta (u_A - u_B - b)
    P(A)     = 1 / (1 + exp(delta - z))
    P(B)     = 1 / (1 + exp(delta + z))
    P(equal) = 1 - P(A) - P(B) = (exp(2 delta) - 1) P(A) P(B)    (delta 0: never equal)

and, with ``equal_threshold`` t > 0, says "about equal" whenever |u_A - u_B| < t (a person who
cannot tell two near-identical trials apart), else as above (:class:`AnswerModel`). b > 0 is the
position bias of a person who, between two similar profiles, prefers the one walked last.

Utilities (features scaled to [0, 1] with the protocol's ranges, ``FeatureSpace.scale``):

- ``linear``: u = w . phi, hidden weights w (default: uniform on the unit sphere);
- ``ideal``:  u = -sqrt(sum_i v_i (phi_i - c_i)^2), an ideal profile c (default: uniform in
  the scaled box) and importances v (default: v = 6 g / sum(g), g_i ~ Exp(1) i.i.d., i.e.
  uniform on the simplex scaled to sum 6: mean 1 like equal importances, but typically two or
  three features matter most). Over the paper's 40-profile batches this utility's spread
  (0.28) matches the linear one's (0.29), and a least-squares linear fit explains a median
  84 % of its variance over the batch: ideal-point people look nearly linear, except around
  their best profile;
- ``power``:  u = -PR / POWER_RATIO_SCALE, PR = mean|P-| / mean(P+) of the trial, with
  P = omega * measured torque of both legs over the assisted samples (gain > 0) of the
  trial's telemetry (prefex_cli.power). The scale makes a beta mean about what it means for
  the linear model: with unit weights the linear utility's spread over random profiles is
  sqrt(1/12) = 0.29; PR's spread over 40 random profiles of the paper's ranges, 20 s each, on
  the default walker (stance-to-swing 1.5) is 0.057, so scale = 0.2 gives 0.29 too. The spread
  grows with the ratio (0.18 at 1.9: a decisive subject) and nearly vanishes at 1.0 (0.001:
  every profile meets that gait about as well, so that subject answers nearly at random).

The linear and ideal utilities are :class:`LinearPreference` and :class:`IdealPreference`,
functions of scaled features shared by the session's participants (below) and by
``prefex simulate`` (simulate/), which also draws mixed populations of the two.

The walker's kinematics are fixed (the torque does not change the gait), so the power model's
landscape is set by how each profile's timing meets that walker's gait, and it changes with the
walker's stance-to-swing ratio: measured over 40 random profiles, at 1.0 PR follows mostly the
extension peak time (later is better), at 1.5 and 1.9 mostly the flexion peak time.
Participants see only the trials; they never see the learner's state.
"""

from __future__ import annotations

import math
import weakref
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .answers import Answer
from .errors import UsageError
from .power import joint_power_w, power_ratio
from .profiles import FeatureSpace, TorqueProfile
from .protocol import ProtocolSpec
from .records.telemetry import TelemetryBlock


@dataclass(frozen=True, eq=False)
class Trial:
    """One assisted trial as the person walked it: the profile and the telemetry of the trial."""

    profile: TorqueProfile
    telemetry: TelemetryBlock


class Participant(Protocol):
    """Answers from what a person has (the two trials they walked), never the learner's state."""

    def answer(self, trial_a: Trial, trial_b: Trial) -> Answer: ...


#: PR per unit of utility (module doc: matches the linear model's spread on the default walker).
POWER_RATIO_SCALE = 0.2
PARTICIPANT_NAMES: tuple[str, ...] = ("linear", "power", "ideal")
#: The importances of an ideal-point participant sum to this (module doc).
IMPORTANCE_TOTAL = 6.0


def answer_probabilities(
    utility_a: float,
    utility_b: float,
    beta: float,
    equal_delta: float,
    position_bias: float = 0.0,
) -> tuple[float, float, float]:
    """(P(A), P(B), P(equal)) of the module doc (without the equal threshold). numpy's exp
    (not math's, which differs from it in the last bit for about 5 % of arguments), so that
    ``prefex simulate`` draws exactly the answers it always drew."""
    z = beta * (utility_a - utility_b - position_bias)
    p_a = float(1.0 / (1.0 + np.exp(min(700.0, equal_delta - z))))
    p_b = float(1.0 / (1.0 + np.exp(min(700.0, equal_delta + z))))
    p_equal = max(0.0, 1.0 - p_a - p_b)
    return p_a, p_b, p_equal


@dataclass(frozen=True)
class AnswerModel:
    """How a participant turns two utilities into an answer (module doc): rationality
    ``beta`` >= 0, weak-comparison ``equal_delta`` >= 0, ``equal_threshold`` >= 0 (|u_A - u_B|
    below it: "about equal"), ``position_bias`` b (utility added to the second profile)."""

    beta: float
    equal_delta: float = 0.0
    equal_threshold: float = 0.0
    position_bias: float = 0.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.beta) and self.beta >= 0):
            raise UsageError(f"participant beta must be a number >= 0, got {self.beta}")
        if not (math.isfinite(self.equal_delta) and self.equal_delta >= 0):
            raise UsageError(
                f"participant equal delta must be a number >= 0, got {self.equal_delta}"
            )
        if not (math.isfinite(self.equal_threshold) and self.equal_threshold >= 0):
            raise UsageError(
                f"participant equal threshold must be a number >= 0, got {self.equal_threshold}"
            )
        if not math.isfinite(self.position_bias):
            raise UsageError(
                f"participant position bias must be a finite number, got {self.position_bias}"
            )

    def probabilities(self, utility_a: float, utility_b: float) -> tuple[float, float, float]:
        """(P(A), P(B), P(equal))."""
        if abs(utility_a - utility_b) < self.equal_threshold:
            return 0.0, 0.0, 1.0
        return answer_probabilities(
            utility_a, utility_b, self.beta, self.equal_delta, self.position_bias
        )

    def answer(self, utility_a: float, utility_b: float, uniform: float) -> Answer:
        """The answer a uniform draw in [0, 1) gives: A below P(A), B below P(A) + P(B)."""
        p_a, p_b, _ = self.probabilities(utility_a, utility_b)
        if uniform < p_a:
            return Answer.A
        return Answer.B if uniform < p_a + p_b else Answer.EQUAL


@dataclass(frozen=True, eq=False)
class LinearPreference:
    """u = w . phi on scaled features; ``weights`` (6,)."""

    weights: NDArray[np.float64]

    def utilities(self, features_scaled: NDArray[np.float64]) -> NDArray[np.float64]:
        """u of each row of features (N, 6), shape (N,)."""
        return np.asarray(features_scaled @ self.weights)


@dataclass(frozen=True, eq=False)
class IdealPreference:
    """u = -sqrt(sum_i v_i (phi_i - c_i)^2) on scaled features; ``ideal`` c and
    ``importances`` v (6,) each, c scaled (0 to 1 inside the protocol's ranges)."""

    ideal: NDArray[np.float64]
    importances: NDArray[np.float64]

    def utilities(self, features_scaled: NDArray[np.float64]) -> NDArray[np.float64]:
        """u of each row of features (N, 6), shape (N,)."""
        gap = np.atleast_2d(features_scaled) - self.ideal
        return np.asarray(-np.sqrt(np.sum(self.importances * gap * gap, axis=-1)))


def draw_importances(rng: np.random.Generator) -> NDArray[np.float64]:
    """v = 6 g / sum(g), g_i ~ Exp(1) (module doc)."""
    g = rng.standard_exponential(6)
    return np.asarray(IMPORTANCE_TOTAL * g / g.sum())


def draw_ideal_preference(rng: np.random.Generator) -> IdealPreference:
    """An ideal uniform in the scaled box, then importances (module doc), from ``rng``."""
    ideal = rng.random(6)
    return IdealPreference(ideal, draw_importances(rng))


class _SoftmaxParticipant:
    """Draws an answer from an :class:`AnswerModel` of two utilities."""

    def __init__(
        self,
        beta: float,
        rng: np.random.Generator,
        equal_delta: float,
        equal_threshold: float = 0.0,
        position_bias: float = 0.0,
    ) -> None:
        self.model = AnswerModel(beta, equal_delta, equal_threshold, position_bias)
        self.beta = float(beta)
        self.equal_delta = float(equal_delta)
        self._rng = rng

    def utility(self, trial: Trial) -> float:
        raise NotImplementedError

    def probabilities(self, trial_a: Trial, trial_b: Trial) -> tuple[float, float, float]:
        return self.model.probabilities(self.utility(trial_a), self.utility(trial_b))

    def answer(self, trial_a: Trial, trial_b: Trial) -> Answer:
        return self.model.answer(
            self.utility(trial_a), self.utility(trial_b), float(self._rng.random())
        )

    def grade(self, trial_a: Trial, trial_b: Trial, draw: Callable[[float, float], int]) -> int:
        """A graded answer (``learning.answers: graded``): ``draw(z, uniform)`` of the latent
        preference z = beta (u_A - u_B - position bias) and the comparison's uniform draw (the
        one :meth:`answer` would take), as ``prefex simulate`` grades (the session passes
        learning/graded.py's ``draw_grade``, which this module does not import)."""
        utility_a, utility_b = self.utility(trial_a), self.utility(trial_b)
        z = self.beta * (utility_a - utility_b - self.model.position_bias)
        return int(draw(float(z), float(self._rng.random())))


class LinearParticipant(_SoftmaxParticipant):
    """u = w . scaled features (module doc)."""

    def __init__(
        self,
        weights: ArrayLike,
        beta: float,
        space: FeatureSpace,
        rng: np.random.Generator,
        equal_delta: float = 0.1,
        equal_threshold: float = 0.0,
        position_bias: float = 0.0,
    ) -> None:
        super().__init__(beta, rng, equal_delta, equal_threshold, position_bias)
        self.weights = _feature_vector("linear participant weights", weights)
        self.preference = LinearPreference(self.weights)
        self.space = space

    def utility(self, trial: Trial) -> float:
        return float(self.weights @ self.space.scale(trial.profile.vector()))


class IdealParticipant(_SoftmaxParticipant):
    """u = -weighted Euclidean distance to the ideal profile in scaled features (module doc);
    ``ideal_features`` in the features' units, ``weights`` the importances v (default: all 1)."""

    def __init__(
        self,
        ideal_features: ArrayLike,
        beta: float,
        space: FeatureSpace,
        rng: np.random.Generator,
        weights: ArrayLike | None = None,
        equal_delta: float = 0.1,
        equal_threshold: float = 0.0,
        position_bias: float = 0.0,
    ) -> None:
        super().__init__(beta, rng, equal_delta, equal_threshold, position_bias)
        self.ideal = _feature_vector("ideal participant profile", ideal_features)
        self.weights = (
            np.ones(6) if weights is None else _feature_vector("ideal participant weights", weights)
        )
        if np.any(self.weights < 0):
            raise UsageError("ideal participant weights must not be negative")
        self.space = space
        self.preference = IdealPreference(space.scale(self.ideal), self.weights)

    def utility(self, trial: Trial) -> float:
        return float(self.preference.utilities(self.space.scale(trial.profile.vector()))[0])


class PowerParticipant(_SoftmaxParticipant):
    """u = -PR / scale of the trial's telemetry (module doc)."""

    def __init__(
        self,
        beta: float,
        rng: np.random.Generator,
        equal_delta: float = 0.1,
        scale: float = POWER_RATIO_SCALE,
        equal_threshold: float = 0.0,
        position_bias: float = 0.0,
    ) -> None:
        super().__init__(beta, rng, equal_delta, equal_threshold, position_bias)
        if not scale > 0:
            raise UsageError(f"power participant scale must be positive, got {scale}")
        self.scale = float(scale)
        self._ratios: weakref.WeakKeyDictionary[Trial, float] = weakref.WeakKeyDictionary()

    def utility(self, trial: Trial) -> float:
        ratio = self._ratios.get(trial)
        if ratio is None:
            ratio = self._ratios[trial] = trial_power_ratio(trial)
        return -ratio / self.scale


def trial_power_ratio(trial: Trial) -> float:
    """PR of the assisted samples (gain > 0) of a trial, both legs (UsageError if none)."""
    telemetry = trial.telemetry
    assisted = telemetry.assistance > 0
    ratio = power_ratio(
        joint_power_w(
            telemetry.hip_velocity_deg_s[assisted], telemetry.torque_measured_nm[assisted]
        )
    )
    if not math.isfinite(ratio):
        raise UsageError(
            "power participant: the trial has no assisted samples with positive "
            "power, so there is nothing to judge"
        )
    return ratio


def _feature_vector(what: str, values: ArrayLike) -> NDArray[np.float64]:
    array = np.asarray(values, dtype=float).reshape(-1)
    if array.shape != (6,) or not np.all(np.isfinite(array)):
        raise UsageError(f"{what}: expected six finite numbers, got {array.size}")
    return array


def _unit_sphere(rng: np.random.Generator) -> NDArray[np.float64]:
    w = rng.standard_normal(6)
    return w / np.linalg.norm(w)


def make_participant(
    name: str,
    space: FeatureSpace | ProtocolSpec,
    seed: int,
    beta: float = 5.0,
    weights: ArrayLike | None = None,
    ideal: ArrayLike | None = None,
    equal_delta: float | None = None,
    equal_threshold: float = 0.0,
    position_bias: float = 0.0,
) -> LinearParticipant | PowerParticipant | IdealParticipant:
    """A seeded participant by name: ``linear``, ``power`` or ``ideal``.

    ``space``: the feature space, or a protocol (its features; its ``learning.equal_delta`` is
    then the default ``equal_delta``, else 0.1). ``weights``: the linear model's w, or the ideal
    model's importances v (their magnitudes: a distance weight has no sign); the power model
    ignores them. The hidden parameters not given (linear weights; ideal profile, then
    importances) are drawn from one stream of ``seed`` and the answers from another, so they
    do not depend on how many answers were drawn. ``equal_threshold`` and ``position_bias``:
    :class:`AnswerModel`.
    """
    if isinstance(space, ProtocolSpec):
        delta = space.learning.equal_delta if equal_delta is None else equal_delta
        features = space.features
    else:
        delta = 0.1 if equal_delta is None else equal_delta
        features = space
    hidden_seed, answer_seed = np.random.SeedSequence(seed).spawn(2)
    hidden, answers = np.random.default_rng(hidden_seed), np.random.default_rng(answer_seed)
    answering = {"equal_threshold": equal_threshold, "position_bias": position_bias}
    if name == "linear":
        w = _unit_sphere(hidden) if weights is None else weights
        return LinearParticipant(w, beta, features, answers, delta, **answering)
    if name == "power":
        return PowerParticipant(beta, answers, delta, **answering)
    if name == "ideal":
        drawn = draw_ideal_preference(hidden)
        target = features.unscale(drawn.ideal) if ideal is None else ideal
        v = (
            drawn.importances
            if weights is None
            else np.abs(_feature_vector("ideal participant weights", weights))
        )
        return IdealParticipant(target, beta, features, answers, v, delta, **answering)
    raise UsageError(f"unknown participant model {name!r}; valid: " + ", ".join(PARTICIPANT_NAMES))
