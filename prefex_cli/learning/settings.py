"""LearnerSettings: everything that configures a learner, checked once, and its protocol section.

A mode carries its own defaults (``MODE_DEFAULTS``): ``LearnerSettings(mode="aprel")`` alone is
APReL's configuration (mutual information, repeated pairs allowed, the pair walked in the order
chosen). The protocol file's ``learning:`` section is read here too (:func:`parse_learning`),
so the learning core owns its keys, its defaults and its checks; the protocol loader only hands
it the section.

Every value has a documented range, checked here once (the README's protocol-key table
repeats it): beta in (0, 100] or infer; beta_prior 0.01 <= min <= max <= 100; equal_delta in
[0, 2]; prior_samples in [100, 1,000,000]; linear_prior in [0.01, 0.99]; fit_threshold in
[1, 1000]; no_preference in [0, 0.99]; predictive_z in [0, 10]; order_bias in [0, 2];
the stop rule's values (stopping.py); seed >= 0; scoring_samples in [10, 100,000];
resample_threshold in (0, 1]; move_sweeps in [1, 100]. A beta above 100 on features scaled to
[0, 1] is a participant who never errs, and more particles than a million only cost memory.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field
from typing import Any

from ..errors import InvalidSetting, UsageError
from ..yaml_section import Section
from .acquisition import ACQUISITION_NAMES, LINEAR_ONLY_ACQUISITIONS
from .fit import MISFIT_BAYES_FACTOR
from .models import LEARNING_MODELS, LearningModel, resolve_model
from .nopreference import NO_PREFERENCE_MAX, PREDICTIVE_Z_MAX
from .pairs import PairLimits
from .schedule import (
    APREL_SCHEDULE,
    AUTO,
    SCHEDULE_STAGES,
    AcquisitionSchedule,
    check_schedule,
    resolve_schedule,
)
from .stopping import AUTO_STOP, NO_STOP, STOP_KEYS, StopRule

BETA_MAX = 100.0
BETA_PRIOR_RANGE = (0.01, 100.0)
EQUAL_DELTA_MAX = 2.0
PRIOR_SAMPLES_RANGE = (100, 1_000_000)
LINEAR_PRIOR_RANGE = (0.01, 0.99)
FIT_THRESHOLD_RANGE = (1.0, 1000.0)
SCORING_SAMPLES_RANGE = (10, 100_000)
MOVE_SWEEPS_RANGE = (1, 100)
ORDER_BIAS_MAX = 2.0
ANSWER_KINDS = ("binary", "graded")


class LearningMode(enum.StrEnum):
    """``prefex``: importance sampling with resample-move (belief.py); ``aprel``: APReL's
    Metropolis-Hastings chain (aprel.py), for comparison with the paper."""

    PREFEX = "prefex"
    APREL = "aprel"


@dataclass(frozen=True)
class ModeDefaults:
    """What a mode sets when the settings do not say otherwise."""

    acquisition: str
    exclude_asked: bool
    shuffle_order: bool


MODE_DEFAULTS: dict[LearningMode, ModeDefaults] = {
    LearningMode.PREFEX: ModeDefaults(AUTO, exclude_asked=True, shuffle_order=True),
    LearningMode.APREL: ModeDefaults(APREL_SCHEDULE, exclude_asked=False, shuffle_order=False),
}
LEARNING_MODES: tuple[str, ...] = tuple(mode.value for mode in LearningMode)


@dataclass(frozen=True, init=False)
class LearnerSettings:
    """The learner's configuration (a protocol's ``learning`` section plus a seed).

    mode: a :class:`LearningMode`; ``acquisition``, ``exclude_asked`` and ``shuffle_order``
    left as None take the mode's defaults. model: the reward model decided with (models.py;
    ``resolved_model`` is ``auto`` resolved); linear_prior: the prior probability of the linear
    family in the ``average`` model; stop: when a session may end early (stopping.py);
    fit_threshold: the Bayes factor at which the fit check warns (fit.py; the default was
    tuned for the default pairs, bench.fit_power --tune-on tunes one for other schedules).
    acquisition: an acquisition schedule (schedule.py), or ``auto`` for the one measured best
    for the model and for how beta is treated; ``schedule`` is the resolved one. beta: fixed
    rationality, or None to infer it with a log-uniform prior over ``beta_prior``.
    equal_delta: the weak-comparison delta of "about equal" answers. exclude_asked: never ask
    a pair twice (while another is left). prior_samples: the number of particles M of each
    family. scoring_samples: S, the equally weighted samples queries are scored on.
    resample_threshold: resample-move when ESS < threshold * M. move_sweeps: MH sweeps per
    rejuvenation. shuffle_order: which profile of a chosen pair is walked first is drawn at
    random (seeded), so order effects in the person average out. no_preference: the prior
    probability of "these answers carry no preference" (nopreference.py; 0: not considered,
    the learner of before). predictive_z: the answers are flagged when the predictive check's
    z is at or below -predictive_z (nopreference.py; 0: no check). order_bias: the prior
    standard deviation of the order bias b the linear belief infers (belief.py; 0: not
    modelled). answers: ``binary`` (A / B / about equal) or ``graded`` (five grades, graded.py).
    Ranges: module doc.
    """

    mode: LearningMode
    model: LearningModel
    acquisition: str
    beta: float | None
    beta_prior: tuple[float, float]
    equal_delta: float
    exclude_asked: bool
    prior_samples: int
    seed: int
    scoring_samples: int
    resample_threshold: float
    move_sweeps: int
    shuffle_order: bool
    linear_prior: float
    stop: StopRule
    fit_threshold: float = MISFIT_BAYES_FACTOR
    pair_limits: PairLimits = field(default_factory=PairLimits)
    no_preference: float = 0.0
    predictive_z: float = 0.0
    order_bias: float = 0.0
    answers: str = "binary"

    def __init__(
        self,
        mode: LearningMode | str = LearningMode.PREFEX,
        acquisition: str | None = None,
        beta: float | None = None,
        beta_prior: tuple[float, float] = (0.5, 20.0),
        equal_delta: float = 0.1,
        exclude_asked: bool | None = None,
        prior_samples: int = 20000,
        seed: int = 0,
        scoring_samples: int = 1000,
        resample_threshold: float = 0.5,
        move_sweeps: int = 5,
        shuffle_order: bool | None = None,
        pair_limits: PairLimits | None = None,
        model: LearningModel | str = LearningModel.AUTO,
        linear_prior: float = 0.5,
        stop: StopRule | None = None,
        fit_threshold: float = MISFIT_BAYES_FACTOR,
        no_preference: float = 0.0,
        predictive_z: float = 0.0,
        order_bias: float = 0.0,
        answers: str = "binary",
    ) -> None:
        checked_mode = _mode(mode)
        defaults = MODE_DEFAULTS[checked_mode]
        values: dict[str, Any] = {
            "mode": checked_mode,
            "model": _model(model, checked_mode),
            "acquisition": _acquisition(
                defaults.acquisition if acquisition is None else acquisition
            ),
            "beta": _beta(beta),
            "beta_prior": _beta_prior(beta_prior),
            "equal_delta": _in_range("equal_delta", equal_delta, 0.0, EQUAL_DELTA_MAX),
            "exclude_asked": defaults.exclude_asked if exclude_asked is None else exclude_asked,
            "prior_samples": _whole("prior_samples", prior_samples, *PRIOR_SAMPLES_RANGE),
            "seed": _whole("seed", seed, 0),
            "scoring_samples": _whole("scoring_samples", scoring_samples, *SCORING_SAMPLES_RANGE),
            "resample_threshold": _fraction("resample_threshold", resample_threshold),
            "move_sweeps": _whole("move_sweeps", move_sweeps, *MOVE_SWEEPS_RANGE),
            "shuffle_order": defaults.shuffle_order if shuffle_order is None else shuffle_order,
            "linear_prior": _in_range("linear_prior", linear_prior, *LINEAR_PRIOR_RANGE),
            "stop": NO_STOP if stop is None else stop,
            "fit_threshold": _in_range("fit_threshold", fit_threshold, *FIT_THRESHOLD_RANGE),
            "pair_limits": PairLimits() if pair_limits is None else pair_limits,
            "no_preference": _in_range("no_preference", no_preference, 0.0, NO_PREFERENCE_MAX),
            "predictive_z": _in_range("predictive_z", predictive_z, 0.0, PREDICTIVE_Z_MAX),
            "order_bias": _in_range("order_bias", order_bias, 0.0, ORDER_BIAS_MAX),
            "answers": _answers(answers, checked_mode),
        }
        for name in ("exclude_asked", "shuffle_order"):
            if not isinstance(values[name], bool):
                raise InvalidSetting(name, "true or false", values[name])
        if not isinstance(values["stop"], StopRule):
            raise InvalidSetting("stop", "a stopping rule", values["stop"])
        for name, value in values.items():
            object.__setattr__(self, name, value)
        _check_acquisition_fits_model(self)

    @property
    def resolved_model(self) -> LearningModel:
        """The reward model decided with, ``auto`` resolved."""
        return resolve_model(self.model, self.mode is LearningMode.APREL)

    @property
    def schedule(self) -> str:
        """The acquisition schedule queries use, ``auto`` resolved."""
        return resolve_schedule(
            self.acquisition,
            self.beta is None,
            self.mode is LearningMode.APREL,
            linear=self.resolved_model is LearningModel.LINEAR,
        )

    @property
    def beta_inferred(self) -> bool:
        return self.beta is None

    def to_document(self) -> dict[str, Any]:
        """The settings a protocol file can hold, in the shape of its ``learning:`` section."""
        document: dict[str, Any] = {
            "mode": self.mode.value,
            "model": self.model.value,
            "acquisition": self.acquisition,
            "beta": "infer" if self.beta is None else self.beta,
            "beta_prior": list(self.beta_prior),
            "equal_delta": self.equal_delta,
            "exclude_asked": self.exclude_asked,
            "prior_samples": self.prior_samples,
            "linear_prior": self.linear_prior,
            "stop": self.stop.to_document(),
            "fit_threshold": self.fit_threshold,
        }
        # the checks of nopreference.py, listed when on (a protocol without them reads as before)
        for name in ("no_preference", "predictive_z", "order_bias"):
            if getattr(self, name):
                document[name] = getattr(self, name)
        if self.answers != "binary":
            document["answers"] = self.answers
        return document


def parse_learning(section: Section) -> LearnerSettings:
    """The protocol's ``learning:`` section: types read here, values checked by the settings.

    Each problem is a ProtocolError naming the file and ``learning.<key>``.
    """
    mode = section.raw("mode", LearningMode.PREFEX.value)
    acquisition = section.raw("acquisition", None)
    beta_raw = section.raw("beta", "infer")
    if beta_raw == "infer":
        beta = None
    elif isinstance(beta_raw, str):
        raise section.error("beta", "expected a positive number or 'infer'", beta_raw)
    else:
        beta = beta_raw
    values = {
        "mode": mode,
        "acquisition": acquisition,
        "beta": beta,
        "beta_prior": section.interval("beta_prior", [0.5, 20.0]),
        "equal_delta": section.raw("equal_delta", 0.1),
        "exclude_asked": section.raw("exclude_asked", None),
        "prior_samples": section.raw("prior_samples", 20000),
        "model": section.raw("model", LearningModel.AUTO.value),
        "linear_prior": section.raw("linear_prior", 0.5),
        "fit_threshold": section.raw("fit_threshold", MISFIT_BAYES_FACTOR),
        "no_preference": section.raw("no_preference", 0.0),
        "predictive_z": section.raw("predictive_z", 0.0),
        "order_bias": section.raw("order_bias", 0.0),
        "answers": section.raw("answers", "binary"),
    }
    try:
        values["stop"] = _parse_stop(section)
        section.finish()
        return LearnerSettings(**values)
    except InvalidSetting as exc:
        raise section.error(exc.name, f"expected {exc.expected}", exc.got) from None


def _parse_stop(section: Section) -> StopRule:
    """``stop``: none (the default), auto (AUTO_STOP), or a mapping of STOP_KEYS."""
    value = section.raw("stop", "none")
    if value in ("none", None):
        return NO_STOP
    if value == "auto":
        return AUTO_STOP
    if not isinstance(value, dict):
        raise InvalidSetting("stop", "none, auto, or a mapping of " + ", ".join(STOP_KEYS), value)
    rule = section.section("stop")
    fields = {key: rule.raw(key, None) for key in STOP_KEYS}
    rule.finish()
    if fields["p_best"] is None and fields["expected_regret"] is None:
        raise InvalidSetting("stop", "a p_best or an expected_regret threshold", value)
    if fields["min_comparisons"] is None:
        fields["min_comparisons"] = 1
    return StopRule(**fields)


# -- checks: one per kind of value, each raising InvalidSetting(name, expected, got) -----------


def _mode(value: object) -> LearningMode:
    if isinstance(value, LearningMode):
        return value
    try:
        return LearningMode(str(value)) if isinstance(value, str) else LearningMode("")
    except ValueError:
        raise InvalidSetting("mode", "one of " + ", ".join(LEARNING_MODES), value) from None


def _answers(value: object, mode: LearningMode) -> str:
    if value not in ANSWER_KINDS:
        raise InvalidSetting("answers", "binary or graded", value)
    if value == "graded" and mode is LearningMode.APREL:
        raise InvalidSetting("answers", "binary in aprel mode", value)
    return str(value)


def _acquisition(value: object) -> str:
    try:
        return check_schedule(value)  # type: ignore[arg-type]  # checked there
    except UsageError:
        expected = "one of " + ", ".join(ACQUISITION_NAMES) + f", auto, or {SCHEDULE_STAGES}"
        raise InvalidSetting("acquisition", expected, value) from None


def _number(name: str, value: object, expected: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise InvalidSetting(name, expected, value)
    return float(value)


def _model(value: object, mode: LearningMode) -> LearningModel:
    try:
        model = LearningModel(value) if isinstance(value, str) else LearningModel("")
    except ValueError:
        raise InvalidSetting("model", "one of " + ", ".join(LEARNING_MODELS), value) from None
    if mode is LearningMode.APREL and model not in (LearningModel.LINEAR, LearningModel.AUTO):
        raise InvalidSetting("model", "linear or auto in aprel mode (APReL is linear)", model.value)
    return model


def _check_acquisition_fits_model(settings: LearnerSettings) -> None:
    """An acquisition on the linear weights needs the linear model."""
    if settings.resolved_model is LearningModel.LINEAR:
        return
    needs_w = LINEAR_ONLY_ACQUISITIONS.intersection(
        AcquisitionSchedule.parse(settings.schedule).names
    )
    if needs_w:
        raise InvalidSetting(
            "acquisition",
            f"an acquisition the {settings.resolved_model.value} model can score "
            f"({', '.join(sorted(needs_w))} needs the linear model's weights)",
            settings.acquisition,
        )


def _beta(value: object) -> float | None:
    if value is None:
        return None
    beta = _number("beta", value, "a positive number")
    if beta <= 0:
        raise InvalidSetting("beta", "a positive number", value)
    if beta > BETA_MAX:
        raise InvalidSetting("beta", f"a number <= {BETA_MAX:g}", value)
    return beta


def _beta_prior(value: object) -> tuple[float, float]:
    low_bound, high_bound = BETA_PRIOR_RANGE
    expected = f"[min, max] with {low_bound:g} <= min <= max <= {high_bound:g}"
    if not isinstance(value, list | tuple) or len(value) != 2:
        raise InvalidSetting("beta_prior", expected, value)
    low, high = (_number("beta_prior", v, expected) for v in value)
    if not low_bound <= low <= high <= high_bound:
        raise InvalidSetting("beta_prior", expected, [low, high])
    return low, high


def _in_range(name: str, value: object, low: float, high: float) -> float:
    expected = f"a number in [{low:g}, {high:g}]"
    number = _number(name, value, expected)
    if not low <= number <= high:
        raise InvalidSetting(name, expected, value)
    return number


def _fraction(name: str, value: object) -> float:
    number = _number(name, value, "a number in (0, 1]")
    if not 0 < number <= 1:
        raise InvalidSetting(name, "a number in (0, 1]", value)
    return number


def _whole(name: str, value: object, minimum: int, maximum: int | None = None) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise InvalidSetting(name, f"a whole number >= {minimum}", value)
    if maximum is not None and value > maximum:
        raise InvalidSetting(name, f"a whole number <= {maximum:,}", value)
    return value
