"""LearnerSettings: everything that configures a learner, checked once, and its protocol section.

Each setting is declared once, as a field of :class:`LearnerSettings` made by :func:`key`:
its default, its check (and so its range), its meaning, whether a protocol file's
``learning:`` section holds it and how :meth:`LearnerSettings.to_document` lists it. The
protocol section's parsing (:func:`parse_learning`), the checks, the document and the protocol
key reference (docs/reference/protocol-keys.md: each learning key's range and meaning,
:func:`learning_keys`) all come from these declarations; the protocol loader only hands the
section over.

A mode carries its own defaults (``MODE_DEFAULTS``): ``LearnerSettings(mode="aprel")`` alone is
APReL's configuration (mutual information, repeated pairs allowed, the pair walked in the order
chosen). A beta above 100 on features scaled to [0, 1] is a participant who never errs, and
more particles than a million only cost memory.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field, fields
from typing import Any, Generic, TypeVar, overload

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


class Listed(enum.Enum):
    """How :meth:`LearnerSettings.to_document` lists a setting."""

    ALWAYS = "always"
    WHEN_SET = "when not its default"  # a protocol without it reads as before
    NEVER = "never"  # not a protocol key


@dataclass(frozen=True)
class Check:
    """A setting's check: the value as kept, or InvalidSetting(name, expected, got); ``range``
    is what the key reference shows."""

    run: Callable[[str, Any, Any], Any]  # (name, value, the settings checked so far)
    range: str = ""

    def __call__(self, name: str, value: Any, settings: Any) -> Any:
        return self.run(name, value, settings)


@dataclass(frozen=True)
class LearningKey:
    """One learner setting, declared once (see :func:`key`)."""

    default: Any
    check: Check
    help: str
    listed: Listed = Listed.ALWAYS
    read: Callable[[Section, str], Any] | None = None  # how the protocol section gives it
    write: Callable[[Any], Any] | None = None  # how the document shows it

    @property
    def protocol(self) -> bool:
        return self.listed is not Listed.NEVER


E = TypeVar("E", bound=enum.Enum)


class Named(Generic[E]):
    """A declared setting whose value is an enum, given as a member or as its text (the check
    makes it the member): ``LearnerSettings(mode="aprel")`` type-checks, ``settings.mode`` is a
    LearningMode. The field's declaration is the descriptor's ``declared``."""

    def __init__(self, declared: LearningKey) -> None:
        self.declared = declared

    def __set_name__(self, owner: type, name: str) -> None:
        self.name = name

    @overload
    def __get__(self, obj: None, owner: Any) -> E: ...
    @overload
    def __get__(self, obj: object, owner: Any) -> E: ...
    def __get__(self, obj: object | None, owner: Any) -> E:
        if obj is None:
            return self.declared.default
        return obj.__dict__[self.name]

    def __set__(self, obj: object, value: E | str) -> None:
        obj.__dict__[self.name] = value


def named(default: E, check: Check, help: str) -> Named[E]:
    """A LearnerSettings field of an enum (see :class:`Named`), declared as :func:`key`."""
    return Named(LearningKey(default, check, help))


def key(
    default: Any,
    check: Check,
    help: str,
    listed: Listed = Listed.ALWAYS,
    read: Callable[[Section, str], Any] | None = None,
    write: Callable[[Any], Any] | None = None,
) -> Any:
    """A field of LearnerSettings with its declaration in the field's metadata."""
    declared = LearningKey(default, check, help, listed, read, write)
    return field(default=default, metadata={"key": declared})


# -- checks: one per kind of value, each raising InvalidSetting(name, expected, got) -----------


def _number(name: str, value: object, expected: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise InvalidSetting(name, expected, value)
    return float(value)


def in_range(low: float, high: float) -> Check:
    def run(name: str, value: object, _: Any) -> float:
        expected = f"a number in [{low:g}, {high:g}]"
        number = _number(name, value, expected)
        if not low <= number <= high:
            raise InvalidSetting(name, expected, value)
        return number

    return Check(run, f"[{low:g}, {high:g}]")


def fraction() -> Check:
    def run(name: str, value: object, _: Any) -> float:
        number = _number(name, value, "a number in (0, 1]")
        if not 0 < number <= 1:
            raise InvalidSetting(name, "a number in (0, 1]", value)
        return number

    return Check(run, "(0, 1]")


def whole(minimum: int, maximum: int | None = None) -> Check:
    def run(name: str, value: object, _: Any) -> int:
        if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
            raise InvalidSetting(name, f"a whole number >= {minimum}", value)
        if maximum is not None and value > maximum:
            raise InvalidSetting(name, f"a whole number <= {maximum:,}", value)
        return value

    shown = f">= {minimum}" if maximum is None else f"[{minimum}, {maximum:,}]"
    return Check(run, shown)


def mode_default(attribute: str) -> Check:
    """True or false, or None for the mode's default (``MODE_DEFAULTS``)."""

    def run(name: str, value: object, settings: Any) -> bool:
        if value is None:
            value = getattr(MODE_DEFAULTS[settings.mode], attribute)
        if not isinstance(value, bool):
            raise InvalidSetting(name, "true or false", value)
        return value

    return Check(run, "true, false")


def _mode(name: str, value: object, _: Any) -> LearningMode:
    if isinstance(value, LearningMode):
        return value
    try:
        return LearningMode(str(value)) if isinstance(value, str) else LearningMode("")
    except ValueError:
        raise InvalidSetting("mode", "one of " + ", ".join(LEARNING_MODES), value) from None


def _model(name: str, value: object, settings: Any) -> LearningModel:
    try:
        model = LearningModel(value) if isinstance(value, str) else LearningModel("")
    except ValueError:
        raise InvalidSetting("model", "one of " + ", ".join(LEARNING_MODELS), value) from None
    if settings.mode is LearningMode.APREL and model not in (
        LearningModel.LINEAR,
        LearningModel.AUTO,
    ):
        raise InvalidSetting("model", "linear or auto in aprel mode (APReL is linear)", model.value)
    return model


def _acquisition(name: str, value: object, settings: Any) -> str:
    if value is None:
        value = MODE_DEFAULTS[settings.mode].acquisition
    try:
        return check_schedule(value)  # type: ignore[arg-type]  # checked there
    except UsageError:
        expected = "one of " + ", ".join(ACQUISITION_NAMES) + f", auto, or {SCHEDULE_STAGES}"
        raise InvalidSetting("acquisition", expected, value) from None


def _beta(name: str, value: object, _: Any) -> float | None:
    if value is None:
        return None
    beta = _number("beta", value, "a positive number")
    if beta <= 0:
        raise InvalidSetting("beta", "a positive number", value)
    if beta > BETA_MAX:
        raise InvalidSetting("beta", f"a number <= {BETA_MAX:g}", value)
    return beta


def _read_beta(section: Section, name: str) -> float | None:
    raw = section.raw(name, "infer")
    if raw == "infer":
        return None
    if isinstance(raw, str):
        raise section.error(name, "expected a positive number or 'infer'", raw)
    return raw  # checked by the settings


def _beta_prior(name: str, value: object, _: Any) -> tuple[float, float]:
    low_bound, high_bound = BETA_PRIOR_RANGE
    expected = f"[min, max] with {low_bound:g} <= min <= max <= {high_bound:g}"
    if not isinstance(value, list | tuple) or len(value) != 2:
        raise InvalidSetting("beta_prior", expected, value)
    low, high = (_number("beta_prior", v, expected) for v in value)
    if not low_bound <= low <= high <= high_bound:
        raise InvalidSetting("beta_prior", expected, [low, high])
    return low, high


def _stop(name: str, value: object, _: Any) -> StopRule:
    if value is None:
        return NO_STOP
    if not isinstance(value, StopRule):
        raise InvalidSetting("stop", "a stopping rule", value)
    return value


def _pair_limits(name: str, value: object, _: Any) -> PairLimits:
    return PairLimits() if value is None else value  # type: ignore[return-value]


def _answers(name: str, value: object, settings: Any) -> str:
    if value not in ANSWER_KINDS:
        raise InvalidSetting("answers", "binary or graded", value)
    if value == "graded" and settings.mode is LearningMode.APREL:
        raise InvalidSetting("answers", "binary in aprel mode", value)
    return str(value)


@dataclass(frozen=True)
class LearnerSettings:
    """The learner's configuration (a protocol's ``learning`` section plus a seed).

    Each field is declared once with its default, its check and its meaning (:func:`key`);
    ``acquisition``, ``exclude_asked`` and ``shuffle_order`` left as None take the mode's
    defaults. ``resolved_model`` is ``model`` with ``auto`` resolved, ``schedule`` the
    acquisition schedule (schedule.py) with ``auto`` resolved.
    """

    mode: Named[LearningMode] = named(
        LearningMode.PREFEX,
        Check(_mode, "prefex, aprel"),
        "prefex | aprel (APReL's exact settings, for comparison)",
    )
    model: Named[LearningModel] = named(
        LearningModel.AUTO,
        Check(_model, "linear, ideal, average, auto"),
        "reward model: linear (the paper's), ideal, average, auto (docs/learner.md)",
    )
    acquisition: str = key(
        None,
        Check(_acquisition, "auto, a name, or a schedule"),
        "how pairs are chosen: auto, a name, or a schedule (docs/learner.md)",
    )
    beta: float | None = key(
        None,
        Check(_beta, f"(0, {BETA_MAX:g}] or infer"),
        "rationality: a number to fix it, or infer (the prior below)",
        read=_read_beta,
        write=lambda beta: "infer" if beta is None else beta,
    )
    beta_prior: tuple[float, float] = key(
        (0.5, 20.0),
        Check(_beta_prior, f"{BETA_PRIOR_RANGE[0]:g} <= min <= max <= {BETA_PRIOR_RANGE[1]:g}"),
        "log-uniform prior of beta when inferred",
        read=lambda section, name: section.interval(name, [0.5, 20.0]),
    )
    equal_delta: float = key(
        0.1,
        in_range(0.0, EQUAL_DELTA_MAX),
        'APReL\'s weak-comparison delta for "about equal" answers',
    )
    exclude_asked: bool = key(None, mode_default("exclude_asked"), "never ask the same pair twice")
    prior_samples: int = key(
        20000, whole(*PRIOR_SAMPLES_RANGE), "prior draws of the belief (importance sampling)"
    )
    linear_prior: float = key(
        0.5,
        in_range(*LINEAR_PRIOR_RANGE),
        "prior probability of the linear family in the average model",
    )
    stop: StopRule = key(
        NO_STOP,
        Check(_stop, "none, auto, or a rule"),
        "end early once the best is clear: none, auto, or a rule (docs/learner.md)",
        read=lambda section, name: _parse_stop(section),
        write=lambda rule: rule.to_document(),
    )
    fit_threshold: float = key(
        MISFIT_BAYES_FACTOR,
        in_range(*FIT_THRESHOLD_RANGE),
        "the Bayes factor at which the fit check warns (the default was tuned for the default "
        "pairs; bench.studies.fit_power --tune-on tunes one for other schedules)",
    )
    no_preference: float = key(
        0.0,
        in_range(0.0, NO_PREFERENCE_MAX),
        'the prior probability of "these answers carry no preference" (nopreference.py; 0: not '
        "considered, the learner of before)",
        Listed.WHEN_SET,
    )
    predictive_z: float = key(
        2.0,
        in_range(0.0, PREDICTIVE_Z_MAX),
        "the answers are flagged when the predictive check's z is at or below -predictive_z "
        "(nopreference.py; 0: no check)",
        Listed.ALWAYS,
    )
    order_bias: float = key(
        0.0,
        in_range(0.0, ORDER_BIAS_MAX),
        "the prior standard deviation of the order bias b the linear belief infers (belief.py; "
        "0: not modelled)",
        Listed.WHEN_SET,
    )
    order_bias_mean: float = key(
        0.0,
        in_range(-ORDER_BIAS_MAX, ORDER_BIAS_MAX),
        "the prior mean of the order bias b (belief.py); with order_bias 0, b is known and "
        "fixed at this value, an order effect measured beforehand (0: none)",
        Listed.WHEN_SET,
    )
    answers: str = key(
        "binary",
        Check(_answers, "binary, graded"),
        "binary (A / B / about equal) or graded (five grades, A clearly to B clearly: the keys "
        "1 to 5 in a session; graded.py)",
        Listed.WHEN_SET,
    )
    seed: int = key(0, whole(0), "the learner's seed", Listed.NEVER)
    scoring_samples: int = key(
        1000,
        whole(*SCORING_SAMPLES_RANGE),
        "S, the equally weighted samples queries are scored on",
        Listed.NEVER,
    )
    resample_threshold: float = key(
        0.5, fraction(), "resample-move when ESS < threshold * M", Listed.NEVER
    )
    move_sweeps: int = key(5, whole(*MOVE_SWEEPS_RANGE), "MH sweeps per rejuvenation", Listed.NEVER)
    shuffle_order: bool = key(
        None,
        mode_default("shuffle_order"),
        "which profile of a chosen pair is walked first is drawn at random (seeded), so order "
        "effects in the person average out",
        Listed.NEVER,
    )
    pair_limits: PairLimits = key(
        None, Check(_pair_limits), "which pairs may be asked (pairs.py)", Listed.NEVER
    )

    def __post_init__(self) -> None:
        for name, declared in _declared():
            object.__setattr__(self, name, declared.check(name, getattr(self, name), self))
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
        document: dict[str, Any] = {}
        for name, declared in _declared():
            value = getattr(self, name)
            if declared.listed is Listed.NEVER:
                continue
            if declared.listed is Listed.WHEN_SET and value == declared.default:
                continue
            document[name] = _plain(value) if declared.write is None else declared.write(value)
        return document


def _declared() -> Iterator[tuple[str, LearningKey]]:
    for each in fields(LearnerSettings):
        declared = each.metadata.get("key") or getattr(
            vars(LearnerSettings).get(each.name), "declared", None
        )
        if declared is not None:
            yield each.name, declared


def _plain(value: Any) -> Any:
    if isinstance(value, enum.Enum):
        return value.value
    if isinstance(value, tuple):
        return list(value)
    return value


def learning_keys() -> Iterator[tuple[str, LearningKey]]:
    """The protocol's learning keys and their declarations, in the document's order (the key
    reference's ranges and meanings)."""
    return ((name, declared) for name, declared in _declared() if declared.protocol)


def parse_learning(section: Section) -> LearnerSettings:
    """The protocol's ``learning:`` section: types read here, values checked by the settings.

    Each problem is a ProtocolError naming the file and ``learning.<key>``.
    """
    values: dict[str, Any] = {}
    try:
        for name, declared in learning_keys():
            if declared.read is not None:
                values[name] = declared.read(section, name)
            else:
                values[name] = section.raw(name, _plain(declared.default))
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
    given = {name: rule.raw(name, None) for name in STOP_KEYS}
    rule.finish()
    if given["p_best"] is None and given["expected_regret"] is None:
        raise InvalidSetting("stop", "a p_best or an expected_regret threshold", value)
    if given["min_comparisons"] is None:
        given["min_comparisons"] = 1
    return StopRule(**given)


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
