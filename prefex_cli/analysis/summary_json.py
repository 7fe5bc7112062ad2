"""summary.json: the analysis in one machine-readable file, and the JSON Schema it follows.

docs/summary-format.md describes every key. Numbers that cannot be computed (no cycles, one
subject's std, ...) are null, never NaN, so any JSON parser reads the file.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .. import __version__
from ..records.features import FEATURE_NAMES
from .gait import StrikeAgreement
from .group import STATUSES, GroupMetrics
from .render.tables import LEG_NAMES
from .subject import ComparisonMetrics, SubjectMetrics

SUMMARY_FORMAT = "prefex-analysis-summary"
SUMMARY_FORMAT_VERSION = 1


@dataclass(frozen=True)
class RunInfo:
    """What the run was given and what it could not use."""

    created_utc: str
    analyzed: tuple[str, ...] = ()
    skipped: tuple[tuple[str, str], ...] = ()  # (file, problem)
    warnings: tuple[str, ...] = field(default_factory=tuple)


def build_summary(
    subjects: Sequence[SubjectMetrics], group: GroupMetrics, run: RunInfo
) -> dict[str, Any]:
    return {
        "format": SUMMARY_FORMAT,
        "format_version": SUMMARY_FORMAT_VERSION,
        "software": f"prefex {__version__}",
        "created_utc": run.created_utc,
        "inputs": {
            "analyzed": list(run.analyzed),
            "skipped": [{"file": f, "problem": p} for f, p in run.skipped],
            "warnings": list(run.warnings),
        },
        "subjects": {s.subject: _subject(s) for s in subjects},
        "group": {
            "n_subjects": len(group.subjects),
            "n_with_features": group.feature_n,
            "feature_mean": _feature_values(group.feature_mean),
            "feature_std": _feature_values(group.feature_std),
            "pr_test": {
                "test": group.pr_test.test,
                "alternative": group.pr_test.alternative,
                "n": group.pr_test.n,
                "statistic": _number(group.pr_test.statistic),
                "p_value": _number(group.pr_test.p_value),
                "median_difference": _number(group.pr_test.median_difference),
                "status": group.pr_test.status,
            },
        },
    }


def write_summary(summary: dict[str, Any], path: Path) -> Path:
    path.write_text(json.dumps(summary, indent=2, allow_nan=False) + "\n", encoding="utf-8")
    return path


def _subject(s: SubjectMetrics) -> dict[str, Any]:
    return {
        "session_file": s.session_file,
        "validation_files": list(s.validation_files),
        "truncated": s.truncated,
        "segments": list(s.segments),
        "lost_ends": list(s.lost_ends),
        "completed": s.completed,
        "preferred_id": s.preferred_id,
        "p_best_preferred": _number(s.p_best_preferred),
        "learning_model": s.learning_model,
        "stop_reason": s.stop_reason,
        "misfit": s.misfit,
        "final_features": _feature_values(s.final_features),
        "final_weights": _feature_values(s.final_weights),
        "pr_chosen_mean": _number(s.pr_chosen_mean),
        "pr_discarded_mean": _number(s.pr_discarded_mean),
        "stance_swing_ratio_mean": _number(s.stance_swing_ratio_mean),
        "stance_swing_source": s.stance_swing_source,
        "validation": s.validation_by_group(),
        "comparisons": [_comparison(c) for c in s.comparisons],
        "gait_agreement": [_agreement(a) for a in s.strike_agreement],
        "mocap_source": s.mocap_source,
        "notes": list(s.notes),
        "data_source": {
            "exoskeleton": s.provenance.exoskeleton,
            "participant": s.provenance.participant,
            "simulated_exoskeleton": s.provenance.simulated_exoskeleton,
            "simulated_participant": s.provenance.simulated_participant,
            "simulated_motion_capture": s.provenance.simulated_mocap,
        },
    }


def _comparison(c: ComparisonMetrics) -> dict[str, Any]:
    document = {
        "comparison": c.comparison,
        "pair": list(c.pair),
        "answer": c.answer,
        "chosen_id": c.chosen_id,
        "weights_after": _feature_values(c.weights_after) if c.weights_after else None,
        "stance_swing_ratio": _number(c.stance_swing_ratio),
        "pr_a": _number(c.pr_a),
        "pr_b": _number(c.pr_b),
    }
    if c.grade is not None:  # a graded session's answers only
        document["grade"] = c.grade
    return document


def _agreement(a: StrikeAgreement) -> dict[str, Any]:
    return {
        "leg": LEG_NAMES[a.leg],
        "mocap_strikes": a.reference_count,
        "exo_strikes": a.other_count,
        "matched": a.matched,
        "mean_abs_dt_ms": _number(a.mean_abs_dt_ms),
        "mean_dt_ms": _number(a.mean_dt_ms),
    }


def _feature_values(values: dict[str, float] | None) -> dict[str, float | None]:
    return {name: _number(values.get(name)) if values else None for name in FEATURE_NAMES}


def _number(value: object) -> float | None:
    if isinstance(value, bool) or not isinstance(value, int | float):
        return None
    return float(value) if math.isfinite(value) else None


_NUMBER = {"type": ["number", "null"]}
_SIX = {
    "type": "object",
    "required": list(FEATURE_NAMES),
    "additionalProperties": False,
    "properties": {name: _NUMBER for name in FEATURE_NAMES},
}
_COMPARISON = {
    "type": "object",
    "additionalProperties": False,
    "required": [
        "comparison",
        "pair",
        "answer",
        "chosen_id",
        "weights_after",
        "stance_swing_ratio",
        "pr_a",
        "pr_b",
    ],
    "properties": {
        "comparison": {"type": "integer", "minimum": 1},
        "pair": {"type": "array", "items": {"type": "integer"}, "minItems": 2, "maxItems": 2},
        "answer": {"enum": ["A", "B", "equal"]},
        "chosen_id": {"type": ["integer", "null"]},
        "weights_after": {"anyOf": [_SIX, {"type": "null"}]},
        "stance_swing_ratio": _NUMBER,
        "pr_a": _NUMBER,
        "pr_b": _NUMBER,
        "grade": {"enum": [2, 1, 0, -1, -2]},
    },
}
_AGREEMENT = {
    "type": "object",
    "additionalProperties": False,
    "required": ["leg", "mocap_strikes", "exo_strikes", "matched", "mean_abs_dt_ms", "mean_dt_ms"],
    "properties": {
        "leg": {"enum": list(LEG_NAMES)},
        "mocap_strikes": {"type": "integer", "minimum": 0},
        "exo_strikes": {"type": "integer", "minimum": 0},
        "matched": {"type": "integer", "minimum": 0},
        "mean_abs_dt_ms": _NUMBER,
        "mean_dt_ms": _NUMBER,
    },
}
_STRINGS = {"type": "array", "items": {"type": "string"}}
_DATA_SOURCE = {
    "type": "object",
    "additionalProperties": False,
    "required": [
        "exoskeleton",
        "participant",
        "simulated_exoskeleton",
        "simulated_participant",
        "simulated_motion_capture",
    ],
    "properties": {
        "exoskeleton": {"type": "string"},
        "participant": {"type": "string"},
        "simulated_exoskeleton": {"type": "boolean"},
        "simulated_participant": {"type": "boolean"},
        "simulated_motion_capture": {"type": "boolean"},
    },
}
_SUBJECT = {
    "type": "object",
    "additionalProperties": False,
    "required": [
        "session_file",
        "validation_files",
        "truncated",
        "segments",
        "lost_ends",
        "completed",
        "preferred_id",
        "p_best_preferred",
        "learning_model",
        "stop_reason",
        "misfit",
        "final_features",
        "final_weights",
        "pr_chosen_mean",
        "pr_discarded_mean",
        "stance_swing_ratio_mean",
        "stance_swing_source",
        "validation",
        "comparisons",
        "gait_agreement",
        "mocap_source",
        "notes",
        "data_source",
    ],
    "properties": {
        "session_file": {"type": ["string", "null"]},
        "validation_files": _STRINGS,
        "truncated": {"type": "boolean"},
        "segments": _STRINGS,
        "lost_ends": _STRINGS,
        "completed": {"type": "boolean"},
        "preferred_id": {"type": ["integer", "null"]},
        "p_best_preferred": _NUMBER,
        "learning_model": {"type": "string"},
        "stop_reason": {"type": ["string", "null"]},
        "misfit": {"type": ["string", "null"]},
        "final_features": _SIX,
        "final_weights": _SIX,
        "pr_chosen_mean": _NUMBER,
        "pr_discarded_mean": _NUMBER,
        "stance_swing_ratio_mean": _NUMBER,
        "stance_swing_source": {"type": "string"},
        "validation": {"type": "object", "additionalProperties": {"type": "boolean"}},
        "comparisons": {"type": "array", "items": _COMPARISON},
        "gait_agreement": {"type": "array", "items": _AGREEMENT},
        "mocap_source": {"type": "string"},
        "notes": _STRINGS,
        "data_source": _DATA_SOURCE,
    },
}
_PR_TEST = {
    "type": "object",
    "additionalProperties": False,
    "required": ["test", "alternative", "n", "statistic", "p_value", "median_difference", "status"],
    "properties": {
        "test": {"const": "wilcoxon_signed_rank"},
        "alternative": {"const": "two-sided"},
        "n": {"type": "integer", "minimum": 0},
        "statistic": _NUMBER,
        "p_value": {"type": ["number", "null"], "minimum": 0, "maximum": 1},
        "median_difference": _NUMBER,
        "status": {"enum": list(STATUSES)},
    },
}
#: The JSON Schema (draft 2020-12) of summary.json.
SUMMARY_SCHEMA: dict[str, Any] = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "title": "prefex analysis summary",
    "type": "object",
    "additionalProperties": False,
    "required": [
        "format",
        "format_version",
        "software",
        "created_utc",
        "inputs",
        "subjects",
        "group",
    ],
    "properties": {
        "format": {"const": SUMMARY_FORMAT},
        "format_version": {"const": SUMMARY_FORMAT_VERSION},
        "software": {"type": "string"},
        "created_utc": {"type": "string"},
        "inputs": {
            "type": "object",
            "additionalProperties": False,
            "required": ["analyzed", "skipped", "warnings"],
            "properties": {
                "analyzed": _STRINGS,
                "warnings": _STRINGS,
                "skipped": {
                    "type": "array",
                    "items": {
                        "type": "object",
                        "additionalProperties": False,
                        "required": ["file", "problem"],
                        "properties": {"file": {"type": "string"}, "problem": {"type": "string"}},
                    },
                },
            },
        },
        "subjects": {"type": "object", "additionalProperties": _SUBJECT},
        "group": {
            "type": "object",
            "additionalProperties": False,
            "required": ["n_subjects", "n_with_features", "feature_mean", "feature_std", "pr_test"],
            "properties": {
                "n_subjects": {"type": "integer", "minimum": 0},
                "n_with_features": {"type": "integer", "minimum": 0},
                "feature_mean": _SIX,
                "feature_std": _SIX,
                "pr_test": _PR_TEST,
            },
        },
    },
}
