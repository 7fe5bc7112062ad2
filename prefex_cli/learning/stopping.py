"""Stopping when the answer is clear: the protocol's ``learning.stop``, decided after each answer.

A rule stops the session after comparison k (min_comparisons <= k) as soon as one of the
thresholds it names is crossed by the preferred profile i*:

- ``p_best``: P(i* is the best profile | answers) >= p_best;
- ``expected_regret``: E[(r_best - r_i*) / (r_best - r_worst) | answers] <= expected_regret,
  the posterior mean of the benchmark's normalized regret (decision.py);

and at the latest after ``max_comparisons`` (None: the protocol's ``comparisons``). Without a
threshold (``stop: none``, the default) every planned comparison is walked. ``stop: auto`` is
AUTO_STOP, the rule of a grid of 126 one-threshold rules that reaches fixed-12's top-1 and regret
with linear people (beta known and inferred) in the fewest comparisons on average, chosen on the
tuning seeds; ``python -m bench.studies.learning`` prints the trade-off on the report seeds
(docs/learner.md; the figures in docs/evaluation.md). It saves little: with 12 noisy answers few
people are clear early, so a rule that keeps top-1 stops early for some and walks on for others.
Wider searches on the same seeds save about half a comparison more and no more: both thresholds
together (``python -m bench.studies.tuning``, 27,675 rules) and rules on the value of the next
answer (value.py, ``python -m bench.studies.stop_value``); neither reaches the issue's 10
comparisons, so AUTO_STOP is still the earlier choice.

With the no-preference component on (``learning.no_preference``, nopreference.py), no rule
ends a session early while P(no preference | answers) >= NO_PREFERENCE_STOP: a belief that the
answers may carry nothing is no reason to conclude (the session walks on to its maximum).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from ..errors import InvalidSetting

MAX_COMPARISONS = 100
#: No early stop while P(no preference) is at least this (bench/studies/no_preference.py).
NO_PREFERENCE_STOP = 0.05


@dataclass(frozen=True)
class StopDecision:
    """Whether to stop after ``comparisons`` answers, and why, as one short line."""

    stop: bool
    reason: str
    comparisons: int

    def to_dict(self) -> dict[str, Any]:
        return {"stop": self.stop, "reason": self.reason, "comparisons": self.comparisons}


@dataclass(frozen=True)
class StopRule:
    """``learning.stop``: thresholds (None: not used) and the comparisons' bounds.

    p_best in (0, 1]; expected_regret in [0, 1]; min_comparisons in [1, 100];
    max_comparisons in [min_comparisons, 100], or None for the protocol's ``comparisons``.
    """

    p_best: float | None = None
    expected_regret: float | None = None
    min_comparisons: int = 1
    max_comparisons: int | None = None

    def __post_init__(self) -> None:
        if self.p_best is not None:
            _check_number("stop.p_best", self.p_best, 0.0, 1.0, low_open=True)
        if self.expected_regret is not None:
            _check_number("stop.expected_regret", self.expected_regret, 0.0, 1.0)
        _check_whole("stop.min_comparisons", self.min_comparisons, 1, MAX_COMPARISONS)
        if self.max_comparisons is not None:
            _check_whole(
                "stop.max_comparisons", self.max_comparisons, self.min_comparisons, MAX_COMPARISONS
            )

    @property
    def enabled(self) -> bool:
        """True when the rule can end a session before its planned comparisons."""
        return self.p_best is not None or self.expected_regret is not None

    def limit(self, planned: int | None) -> int | None:
        """The most comparisons walked: max_comparisons, else ``planned``."""
        return self.max_comparisons if self.max_comparisons is not None else planned

    def decide(
        self,
        comparisons: int,
        p_best: float,
        expected_regret: float,
        planned: int | None = None,
        no_preference: float = 0.0,
    ) -> StopDecision:
        """The decision after ``comparisons`` answers, from the preferred profile's P(best)
        and expected regret; ``planned``: the protocol's comparisons (None: no count limit
        other than max_comparisons); ``no_preference``: P(no preference | answers) (module
        doc; 0 without the component)."""
        limit = self.limit(planned) if self.enabled else planned
        if limit is not None and comparisons >= limit:
            return StopDecision(True, f"all {limit} comparisons done", comparisons)
        if not self.enabled:
            return StopDecision(False, "no stopping rule", comparisons)
        crossed = self._crossed(p_best, expected_regret)
        if comparisons < self.min_comparisons:
            return StopDecision(
                False, f"at least {self.min_comparisons} comparisons first", comparisons
            )
        if crossed is not None and no_preference >= NO_PREFERENCE_STOP:
            return StopDecision(
                False,
                f"{crossed}, but the answers may carry no preference "
                f"(P {no_preference:.2f} >= {NO_PREFERENCE_STOP:g})",
                comparisons,
            )
        if crossed is not None:
            return StopDecision(True, crossed, comparisons)
        return StopDecision(False, self._short_of(p_best, expected_regret), comparisons)

    def _crossed(self, p_best: float, expected_regret: float) -> str | None:
        if self.p_best is not None and p_best >= self.p_best:
            return f"P(best) of the preferred profile {p_best:.2f} >= {self.p_best:g}"
        if self.expected_regret is not None and expected_regret <= self.expected_regret:
            return f"expected regret {expected_regret:.3f} <= {self.expected_regret:g}"
        return None

    def _short_of(self, p_best: float, expected_regret: float) -> str:
        parts = []
        if self.p_best is not None:
            parts.append(f"P(best) {p_best:.2f} < {self.p_best:g}")
        if self.expected_regret is not None:
            parts.append(f"expected regret {expected_regret:.3f} > {self.expected_regret:g}")
        return "; ".join(parts)

    def length_lines(self, planned: int) -> list[str]:
        """How long a session under this rule is, for ``prefex protocol show``: the maximum
        the protocol states, and the measured distribution of comparisons for a rule in
        MEASURED_LENGTHS (none for ``stop: none``)."""
        if not self.enabled:
            return []
        limit = self.limit(planned)
        lines = [f"learning.stop: a session walks at most {limit} comparisons"]
        measured = MEASURED_LENGTHS.get(self)
        if measured is not None:
            median, p90, most, source = measured
            lines.append(
                f"measured: median {median:g}, 90th percentile {p90:g}, maximum {most:g} "
                f"comparisons ({source})"
            )
        return lines

    def to_document(self) -> str | dict[str, Any]:
        """``none``, or the rule as a protocol's ``learning.stop`` mapping."""
        if not self.enabled:
            return "none"
        return {
            "p_best": self.p_best,
            "expected_regret": self.expected_regret,
            "min_comparisons": self.min_comparisons,
            "max_comparisons": self.max_comparisons,
        }


def _check_number(
    name: str, value: object, low: float, high: float, low_open: bool = False
) -> None:
    interval = f"{'(' if low_open else '['}{low:g}, {high:g}]"
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise InvalidSetting(name, f"a number in {interval}", value)
    if value < low or (low_open and value == low) or value > high:
        raise InvalidSetting(name, f"a number in {interval}", value)


def _check_whole(name: str, value: object, low: int, high: int) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
        raise InvalidSetting(name, f"a whole number in [{low}, {high}]", value)


NO_STOP = StopRule()
#: ``stop: auto`` (measured: docs/evaluation.md).
AUTO_STOP = StopRule(p_best=0.45, min_comparisons=8, max_comparisons=16)  # bench/studies/tuning.py
#: A rule whose 90th percentile is its stated maximum of 14 (docs/learner.md, "A plannable
#: day": as good as fixed 12 on the tuning seeds, within a standard error of it on the report
#: seeds): set it as a learning.stop mapping.
PLANNABLE_STOP = StopRule(p_best=0.45, min_comparisons=8, max_comparisons=14)
#: Measured comparisons walked (median, 90th percentile, maximum, where measured).
#: bench/results/no_preference-report.json holds the run (tests/test_bench_no_preference.py
#: checks that these are its figures).
_MEASURED_ON = "1000 simulated linear people of beta 5, beta inferred; docs/evaluation.md"
MEASURED_LENGTHS: dict[StopRule, tuple[float, float, float, str]] = {
    AUTO_STOP: (11, 16, 16, _MEASURED_ON),
    PLANNABLE_STOP: (11, 14, 14, _MEASURED_ON),
}
STOP_KEYS = ("p_best", "expected_regret", "min_comparisons", "max_comparisons")


def parse_stop(text: str) -> StopRule:
    """A rule from one line of text (``prefex simulate --stop``): ``none``, ``auto``, or
    comma-separated ``key=value`` of STOP_KEYS, e.g. ``p_best=0.8,min_comparisons=6``."""
    cleaned = text.strip()
    if cleaned == "none":
        return NO_STOP
    if cleaned == "auto":
        return AUTO_STOP
    values: dict[str, Any] = {}
    for part in cleaned.split(","):
        key, _, raw = (piece.strip() for piece in part.partition("="))
        if key not in STOP_KEYS or not raw:
            raise InvalidSetting(
                "stop", "none, auto, or key=value pairs of " + ", ".join(STOP_KEYS), text
            )
        try:
            values[key] = int(raw) if key.endswith("comparisons") else float(raw)
        except ValueError:
            raise InvalidSetting(f"stop.{key}", "a number", raw) from None
    rule = StopRule(**values)
    if not rule.enabled:
        raise InvalidSetting("stop", "a p_best or an expected_regret threshold", text)
    return rule
