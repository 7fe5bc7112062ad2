"""The check's result: one verdict per item (measured value, bound, pass or fail), and JSON."""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field
from typing import Any

Value = float | int | str | bool | None


class Verdict(enum.StrEnum):
    PASS = "pass"
    FAIL = "FAIL"
    NOT_RUN = "not run"  # the check stopped before it (counts as a failure: nothing proven)
    NOT_APPLICABLE = "n/a"  # the device has no part in it (an in-process device has no key)


_OK = (Verdict.PASS, Verdict.NOT_APPLICABLE)


@dataclass(frozen=True)
class Item:
    """One contract item: what was measured, the bound it is held to, the verdict and, when it
    failed, one line naming the failure."""

    key: str
    name: str
    measured: str
    bound: str
    verdict: Verdict
    failure: str = ""
    values: dict[str, Value] = field(default_factory=dict)

    @property
    def line(self) -> str:
        """``FAIL name: failure`` (or ``not run name: why``); empty when it passed."""
        if self.verdict in _OK:
            return ""
        return f"{self.verdict.value} {self.name}: {self.failure}"


@dataclass(frozen=True)
class CheckReport:
    target: str
    device_name: str
    protocol: str
    quick: bool
    duration_s: float
    items: tuple[Item, ...]
    notes: tuple[str, ...] = ()  # what happened that is no verdict (a re-arm, say)

    @property
    def passed(self) -> bool:
        return bool(self.items) and all(i.verdict in _OK for i in self.items)

    @property
    def failures(self) -> list[str]:
        return [i.line for i in self.items if i.verdict not in _OK]

    def summary(self) -> str:
        bad = len(self.failures)
        checked = sum(i.verdict is not Verdict.NOT_APPLICABLE for i in self.items)
        verdict = "passed" if self.passed else f"FAILED ({bad} of {checked} items)"
        skipped = len(self.items) - checked
        return (
            f"{self.device_name or self.target} {verdict}: {checked - bad} of "
            f"{checked} items within the contract"
            + (f" ({skipped} not applicable)" if skipped else "")
            + f", in {self.duration_s:.1f} s"
        )

    def to_json(self) -> dict[str, Any]:
        return {
            "format": "prefex-exo-check/1",
            "target": self.target,
            "device": self.device_name,
            "protocol": self.protocol,
            "quick": self.quick,
            "duration_s": round(self.duration_s, 3),
            "passed": self.passed,
            "items": [
                {
                    "key": i.key,
                    "name": i.name,
                    "verdict": i.verdict.value,
                    "measured": i.measured,
                    "bound": i.bound,
                    "failure": i.failure or None,
                    "values": {k: _json_value(v) for k, v in i.values.items()},
                }
                for i in self.items
            ],
            "failures": self.failures,
            "notes": list(self.notes),
        }

    def text(self) -> str:
        """The table as plain text (the CLI draws it with rich; benches and logs use this)."""
        rows = [("item", "measured", "bound", "verdict")] + [
            (i.name, i.measured, i.bound, i.verdict.value) for i in self.items
        ]
        widths = [max(len(r[c]) for r in rows) for c in range(3)]
        lines = ["  ".join(r[c].ljust(widths[c]) for c in range(3)) + "  " + r[3] for r in rows]
        notes = [f"note: {n}" for n in self.notes]
        return "\n".join([*lines, *self.failures, *notes, self.summary()])


def _json_value(value: Value) -> Value:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, float):
        return round(value, 6)
    return value
