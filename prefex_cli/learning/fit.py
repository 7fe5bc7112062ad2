"""Do the answers fit the model in use? The Bayes factor against the other reward family.

With the evidences Z_lin and Z_ideal of the two families (average.py), the Bayes factor of the
other family against the one in use, K = Z_other / Z_used, says how many times better the
other family predicted the answers given so far. For the ``linear`` and ``ideal`` models the
answers are flagged as not fitting when K >= MISFIT_BAYES_FACTOR: then the model's P(best) is
not to be trusted (on simulated ideal-point participants the linear model claims P(best) 0.4
and is right 0.2 of the time). The ``average`` model uses both families, so it is never
flagged; its check reports which family the answers favour.

MISFIT_BAYES_FACTOR is the lowest threshold whose false-alarm rate on linear participants stays
within 10 % with a margin of two standard errors on the tuning seeds (``python -m
bench.studies.tuning`` prints the rates it was chosen by); ``python -m bench.studies.learning``
measures the rates on the report seeds. Twelve
answers carry little evidence about the family: a warning is a reason to look, and its absence
is no proof of fit (docs/learner.md; the figures in docs/evaluation.md).

Absolute checks (nopreference.py, docs/learner.md), which flag the ``average`` model too:
with ``learning.no_preference`` the answers are flagged when the Bayes factor Z0 / Z of "no
preference" against the model in use is at least NO_PREFERENCE_BAYES_FACTOR ("these answers do
not show a consistent preference"), and with ``learning.order_bias`` when the inferred order
bias b is strong (|E[b]| >= ORDER_BIAS_FLAG and >= 2 sd(b)); these two come before the family
comparison. ``learning.predictive_z`` (on by default, 2) flags answers whose predictive
check's z is at or below -predictive_z (less predictable than the model in use expects) when
the family comparison has not flagged them already: its message, which family explains the
answers better, says more.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from .models import LearningModel

MISFIT_BAYES_FACTOR = 2.0  # bench/studies/tuning.py
#: Flag "no consistent preference" when the Bayes factor Z0 / Z of no preference against the
#: model in use is at least this (bench/studies/no_preference.py; independent of the prior pi0).
NO_PREFERENCE_BAYES_FACTOR = 2.0
NO_PREFERENCE_MESSAGE = "these answers do not show a consistent preference"
#: Flag an order effect when |E[b]| >= ORDER_BIAS_FLAG and |E[b]| >= 2 sd(b) (docs/learner.md).
ORDER_BIAS_FLAG = 0.3
FAMILY_NAMES = {LearningModel.LINEAR: "a linear", LearningModel.IDEAL: "an ideal-point"}


@dataclass(frozen=True)
class FitCheck:
    """misfit: the answers do not fit the model in use. bayes_factor: Z_other / Z_used (for
    ``average``: Z_ideal / Z_lin). p_linear: P(linear | answers) under the linear prior.
    message: one line for the experimenter. no_preference: P(no preference | answers) and
    predictive_z: the predictive check's z (None when the protocol does not turn them on)."""

    misfit: bool
    model: str
    bayes_factor: float
    threshold: float
    p_linear: float
    message: str
    no_preference: float | None = None
    predictive_z: float | None = None
    order_bias: float | None = None

    def to_dict(self) -> dict[str, Any]:
        document: dict[str, Any] = {
            "misfit": self.misfit,
            "model": self.model,
            "bayes_factor": round(self.bayes_factor, 4),
            "threshold": self.threshold,
            "p_linear": round(self.p_linear, 4),
            "message": self.message,
        }
        for name in ("no_preference", "predictive_z", "order_bias"):
            value = getattr(self, name)
            if value is not None:
                document[name] = round(value, 4)
        return document


def fit_check(
    model: LearningModel,
    log_evidence_linear: float,
    log_evidence_ideal: float,
    p_linear: float,
    threshold: float = MISFIT_BAYES_FACTOR,
    no_preference: float | None = None,
    predictive_z: float | None = None,
    predictive_threshold: float = 0.0,
    order_bias: tuple[float, float] | None = None,
    no_preference_factor: float | None = None,
) -> FitCheck:
    """The :class:`FitCheck` of ``model`` (resolved: linear, ideal or average), with the
    absolute checks first when given (module doc)."""
    check = family_check(model, log_evidence_linear, log_evidence_ideal, p_linear, threshold)
    check = replace(check, order_bias=None if order_bias is None else order_bias[0])
    if (
        no_preference is not None
        and no_preference_factor is not None
        and no_preference_factor >= NO_PREFERENCE_BAYES_FACTOR
    ):
        message = (
            f"{NO_PREFERENCE_MESSAGE} (P(no preference) {no_preference:.2f}, Bayes factor "
            f"{no_preference_factor:.1f}); P(best) is near chance"
        )
        return replace(
            check,
            misfit=True,
            message=message,
            no_preference=no_preference,
            predictive_z=predictive_z,
        )
    if order_bias is not None and abs(order_bias[0]) >= max(ORDER_BIAS_FLAG, 2 * order_bias[1]):
        mean, sd = order_bias
        message = (
            f"the answers follow the walking order: the profile walked "
            f"{'second' if mean > 0 else 'first'} gains {abs(mean):.2f} (sd {sd:.2f}) of utility "
            "whatever it is; the learner allows for it, but the answers say less"
        )
        return replace(
            check, misfit=True, message=message, no_preference=no_preference,
            predictive_z=predictive_z,
        )  # fmt: skip
    if (
        predictive_z is not None
        and predictive_threshold > 0
        and predictive_z <= -predictive_threshold
        and not check.misfit  # the family check's message says more: which family fits
    ):
        used = "the averaged" if model is LearningModel.AVERAGE else FAMILY_NAMES[model]
        message = (
            f"the answers were less predictable than {used} preference expects (predictive z "
            f"{predictive_z:.1f} <= -{predictive_threshold:g}): random answers, an order "
            "effect or a preference no model explains; P(best) is unreliable"
        )
        return replace(
            check,
            misfit=True,
            message=message,
            no_preference=no_preference,
            predictive_z=predictive_z,
        )
    return replace(check, no_preference=no_preference, predictive_z=predictive_z)


def family_check(
    model: LearningModel,
    log_evidence_linear: float,
    log_evidence_ideal: float,
    p_linear: float,
    threshold: float = MISFIT_BAYES_FACTOR,
) -> FitCheck:
    """The family comparison alone: the Bayes factor of the other family."""
    log_ratio = log_evidence_ideal - log_evidence_linear  # log Z_ideal / Z_lin
    if model is LearningModel.AVERAGE:
        factor = float(np.exp(np.clip(log_ratio, -700, 700)))
        favoured = "ideal-point" if p_linear < 0.5 else "linear"
        share = max(p_linear, 1.0 - p_linear)
        message = (
            f"the answers favour the {favoured} family (P {share:.2f}); the learner averages both"
        )
        return FitCheck(False, model.value, factor, threshold, p_linear, message)
    if model is LearningModel.IDEAL:
        log_ratio = -log_ratio
    factor = float(np.exp(np.clip(log_ratio, -700, 700)))
    other = LearningModel.IDEAL if model is LearningModel.LINEAR else LearningModel.LINEAR
    if factor >= threshold:
        message = (
            f"the answers are not consistent with {FAMILY_NAMES[model]} preference "
            f"({FAMILY_NAMES[other]} preference explains them {factor:.1f} times better); "
            "P(best) is unreliable"
        )
        return FitCheck(True, model.value, factor, threshold, p_linear, message)
    message = (
        f"the answers fit {FAMILY_NAMES[model]} preference "
        f"(Bayes factor {factor:.1f} for {FAMILY_NAMES[other]} one, below {threshold:g})"
    )
    return FitCheck(False, model.value, factor, threshold, p_linear, message)
