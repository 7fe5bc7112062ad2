"""Which reward model the learner decides with: ``learning.model``.

- ``linear``: R = w . phi (belief.py), the paper's model; every figure before the model choice
  existed was measured with it, and with it the learner decides exactly as it always has.
- ``ideal``: R = -|diag(sqrt v) (phi - c)|, an ideal profile c and importances v (ideal.py).
- ``average``: Bayesian model averaging over the two, P(family | answers) proportional to
  ``linear_prior`` (or 1 - it) times the family's evidence p(answers | family) (average.py).
- ``auto``: the model measured best on simulated participants (AUTO_MODEL; docs/evaluation.md
  has the table it was chosen by).

Both families are kept up to date whatever the model (the other one is what the fit check
compares against, fit.py); the model decides which of them the queries, P(best) and the
preferred profile come from. APReL's mode is linear only.
"""

from __future__ import annotations

import enum


class LearningModel(enum.StrEnum):
    LINEAR = "linear"
    IDEAL = "ideal"
    AVERAGE = "average"
    AUTO = "auto"


LEARNING_MODELS: tuple[str, ...] = tuple(model.value for model in LearningModel)

#: What ``auto`` resolves to (measured: docs/evaluation.md).
AUTO_MODEL = LearningModel.LINEAR


def resolve_model(model: LearningModel, aprel: bool = False) -> LearningModel:
    """The model ``model`` names: ``auto`` resolved (linear in APReL's mode)."""
    if model is not LearningModel.AUTO:
        return model
    return LearningModel.LINEAR if aprel else AUTO_MODEL
