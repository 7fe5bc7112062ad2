"""The file's learning record is built from the learner's snapshot outside the learner:
session/learning_record.py rounds, renames and types what the learner concluded."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import orjson

from prefex_cli.answers import Answer
from prefex_cli.batch import generate_batch
from prefex_cli.learning.fit import FitCheck
from prefex_cli.learning.learner import Learner
from prefex_cli.learning.learner_settings import LearnerSettings
from prefex_cli.learning.result import LearningResult
from prefex_cli.learning.snapshot import LearnerSnapshot
from prefex_cli.learning.stopping import StopDecision
from prefex_cli.protocol import ProtocolSpec
from prefex_cli.records.features import FEATURE_NAMES
from prefex_cli.records.session import FitRecord, LearningRecord, StopRecord, TopProfile
from prefex_cli.session.learning_record import learning_record

RESULT = LearningResult(
    preferred_id=2,
    weights_mean=dict(zip(FEATURE_NAMES, (0.5, -0.5, 0.5, -0.5, 0.0, 0.0), strict=True)),
    weights_ci={name: (-1.0, 1.0) for name in FEATURE_NAMES},
    p_best=(0.1, 0.2, 0.7),
    top_profiles=((2, 0.7), (1, 0.2), (0, 0.1)),
    beta_estimate=4.0,
    beta_median=3.5,
    beta_inferred=True,
    ess=812.5,
    acceptance=None,
    history=((0, 2, Answer.B),),
    model="average",
    p_best_preferred=0.7,
    expected_regret=0.125,
    family_probabilities={"linear": 0.25, "ideal": 0.75},
)


def _snapshot(beta: np.ndarray | None) -> LearnerSnapshot:
    return LearnerSnapshot(
        comparison=1,
        pair=(0, 2),
        answer=Answer.B,
        result=RESULT,
        samples=np.array([[0.123456, -0.987654, 0.5, 0.00004, 1.0, -0.33335]]),
        beta_samples=beta,
        compute_ms=12.34567,
        next_pair=(1, 2),
        fit=FitCheck(False, "average", 1.234567, 2.0, 0.456789, "fine", no_preference=0.1),
        stop=StopDecision(False, "no stopping rule", 1),
    )


def test_the_record_holds_the_snapshot_rounded_as_the_file_keeps_it() -> None:
    record = learning_record(_snapshot(np.array([3.14159])))
    assert (record.comparison, record.pair, record.answer) == (1, (0, 2), Answer.B)
    assert record.preferred_id == 2 and record.p_best == (0.1, 0.2, 0.7)
    assert record.p_best_preferred == 0.7
    assert record.top_profiles == (TopProfile(2, 0.7), TopProfile(1, 0.2), TopProfile(0, 0.1))
    assert record.samples == [[0.1235, -0.9877, 0.5, 0.0, 1.0, -0.3334]]
    assert record.beta_samples == [3.1416]
    assert record.compute_ms == 12.346 and record.next_pair == (1, 2)
    assert (record.model, record.expected_regret) == ("average", 0.125)
    assert record.family_probabilities == {"linear": 0.25, "ideal": 0.75}
    assert record.ideal_mean is None and record.importance_mean is None
    assert record.fit == FitRecord(
        misfit=False,
        model="average",
        bayes_factor=1.2346,
        threshold=2.0,
        p_linear=0.4568,
        message="fine",
        no_preference=0.1,
    )
    assert record.stop == StopRecord(stop=False, reason="no stopping rule", comparisons=1)


def test_without_inferred_beta_or_fit_check_the_record_leaves_them_out() -> None:
    record = learning_record(replace(_snapshot(None), fit=None))  # aprel mode: no fit check
    assert record.beta_samples is None and record.fit is None
    assert "beta_samples" not in record.to_json() and "fit" not in record.to_json()


def test_a_learners_record_reads_back_as_written() -> None:
    spec = ProtocolSpec()
    features = spec.features.scale(generate_batch(spec.features, 12, 0).features())
    learner = Learner(features, LearnerSettings(model="average", seed=2, prior_samples=2000))
    for _ in range(3):
        i, j = learner.next_query()
        learner.record(i, j, Answer.A)
    snapshot = learner.snapshot(planned=12)
    record = learning_record(snapshot)
    assert LearningRecord.from_json(orjson.loads(orjson.dumps(record.to_json()))) == record
    assert record.p_best_preferred == snapshot.result.p_best_preferred
    assert np.array(record.samples).shape == (200, 6) and len(record.beta_samples) == 200
