"""Many simulated learning sessions: the benchmark engine behind ``prefex simulate``.

Composition. May import: the ground floor, the domain, learning/ and participants.

config.py: the study (SimulationConfig); simulated_study.py: one participant and the whole
study; metrics.py: the traces, per-comparison figures and the report.

Participant p (p = 0..N-1) gets, from the run's seed and p alone: a fresh batch drawn with the
protocol (``generate_batch`` with a per-participant seed), a hidden w* uniform on the unit
sphere (unless fixed), and one uniform u_k per comparison; answer k is A when
u_k < P(A) of the participants' answer model (participants.AnswerModel; by default the
softmax sigmoid(beta (r*_A - r*_B)), r* = w* . phi on the scaled features, with the true
rationality beta). So every method, acquisition and model beta run on the same participants
(common random numbers), and results do not depend on ``jobs``.

``preference`` sets who the participants are: ``linear`` (the above), ``ideal`` (r* an
ideal-point utility, participants.IdealPreference: an ideal and importances drawn from a
stream of their own, so w* and u_k are the same draws as for the linear participants) or
``mixed`` (participant p is ideal-point when a draw from that stream falls below
``ideal_share``, else linear: each is the same person as in the pure populations).

Metrics after comparison k, per participant, then aggregated over participants:
alignment = cos(E[w] / |E[w]|, w*) (linear participants only); top-1 = the preferred profile
is the true best of the batch; regret = (r*(best) - r*(chosen)) / (r*(best) - r*(worst));
p_best_preferred = the learner's P(best) of the profile it prefers (top-1's prediction, for
calibration); misfit = the learner's fit check flags the answers; repeat = pair k was asked
before; update_ms / query_ms = the learner's time to record answer k / choose pair k. With a
stopping rule a participant stops after the comparison where the learner's rule says so;
every later k repeats the values at the stop (``stopped_at``: comparisons walked).
"""

from .config import PREFERENCES, SimulationConfig, check_weights
from .metrics import ComparisonMetrics, ParticipantTrace, SimulationReport, aggregate, linear_fit
from .simulated_study import ProgressCallback, participant_seed, run_participant, simulate

__all__ = [
    "PREFERENCES",
    "ComparisonMetrics",
    "ParticipantTrace",
    "ProgressCallback",
    "SimulationConfig",
    "SimulationReport",
    "aggregate",
    "check_weights",
    "linear_fit",
    "participant_seed",
    "run_participant",
    "simulate",
]
