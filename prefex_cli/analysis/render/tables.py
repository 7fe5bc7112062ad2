"""The report's tables as rows (for HTML and Markdown) and as CSV files in ``tables/``.

Column names carry their units (``_nm``, ``_pct``, ``_ms``; ratios are unitless); each
per-subject row names its source files (every segment of a resumed session). Missing values
are empty cells.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from pathlib import Path

from ...records.features import FEATURE_NAMES, FEATURE_UNITS
from ..gait import CYCLE_GRID
from ..group import GroupMetrics
from ..subject import SubjectMetrics

Row = list[object]
UNIT_SUFFIX = {"Nm": "nm", "%GC": "pct"}
LEG_NAMES = ("right", "left")


def feature_column(name: str) -> str:
    return f"{name}_{UNIT_SUFFIX[FEATURE_UNITS[name]]}"


def source(s: SubjectMetrics) -> str:
    """The session's files (every segment of a resumed one: ``s1.mcap + s1-2.mcap``), or the
    validation files of a subject without a session."""
    if s.session_file:
        return " + ".join(Path(f).name for f in (s.segments or (s.session_file,)))
    return "; ".join(Path(v).name for v in s.validation_files)


def build_tables(
    subjects: Sequence[SubjectMetrics], group: GroupMetrics
) -> dict[str, tuple[list[str], list[Row]]]:
    """Table name -> (header, rows)."""
    return {
        "table2_feature_distribution": _table2(group),
        "final_features": (
            [
                "subject",
                "preferred_id",
                *map(feature_column, FEATURE_NAMES),
                "p_best_preferred",
                "source_file",
            ],
            [
                [
                    s.subject,
                    s.preferred_id,
                    *(_get(s.final_features, n) for n in FEATURE_NAMES),
                    s.p_best_preferred,
                    source(s),
                ]
                for s in subjects
            ],
        ),
        "final_weights": (
            ["subject", *FEATURE_NAMES, "source_file"],
            [
                [s.subject, *(_get(s.final_weights, n) for n in FEATURE_NAMES), source(s)]
                for s in subjects
            ],
        ),
        "comparisons": _comparisons(subjects),
        "profile_power": _profile_power(subjects),
        "power_ratio": (
            ["subject", "pr_chosen_mean", "pr_discarded_mean", "difference", "source_file"],
            [
                [
                    s.subject,
                    s.pr_chosen_mean,
                    s.pr_discarded_mean,
                    s.pr_chosen_mean - s.pr_discarded_mean,
                    source(s),
                ]
                for s in subjects
            ],
        ),
        "pr_test": (
            ["test", "alternative", "n", "statistic", "p_value", "median_difference", "status"],
            [
                [
                    group.pr_test.test,
                    group.pr_test.alternative,
                    group.pr_test.n,
                    group.pr_test.statistic,
                    group.pr_test.p_value,
                    group.pr_test.median_difference,
                    group.pr_test.status,
                ]
            ],
        ),
        "stance_swing": (
            ["subject", "comparison", "stance_swing_ratio", "ratio_source", "source_file"],
            [
                [s.subject, c.comparison, c.stance_swing_ratio, s.stance_swing_source, source(s)]
                for s in subjects
                for c in s.comparisons
            ],
        ),
        "validation": _validation(subjects),
        "gait_agreement": _agreement(subjects),
        "preferred_curves": _curves(subjects),
    }


def write_tables(tables: dict[str, tuple[list[str], list[Row]]], directory: Path) -> list[Path]:
    directory.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, (header, rows) in tables.items():
        path = directory / f"{name}.csv"
        with path.open("w", newline="", encoding="utf-8") as handle:
            writer = csv.writer(handle)
            writer.writerow(header)
            writer.writerows([[cell(v) for v in row] for row in rows])
        paths.append(path)
    return paths


def cell(value: object, digits: int = 6) -> str:
    """A table cell: numbers to ``digits`` significant digits, NaN and None empty."""
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return "" if not math.isfinite(value) else f"{value:.{digits}g}"
    return str(value)


def _table2(group: GroupMetrics) -> tuple[list[str], list[Row]]:
    return (
        ["feature", "unit", "mean", "std", "n_subjects"],
        [
            [
                name,
                FEATURE_UNITS[name],
                group.feature_mean[name],
                group.feature_std[name],
                group.feature_n,
            ]
            for name in FEATURE_NAMES
        ],
    )


def _comparisons(subjects: Sequence[SubjectMetrics]) -> tuple[list[str], list[Row]]:
    header = [
        "subject",
        "comparison",
        "profile_a",
        "profile_b",
        "answer",
        "grade",
        "chosen_id",
        "pr_a",
        "pr_b",
        "stance_swing_ratio",
        *(f"weight_{n}" for n in FEATURE_NAMES),
        "preferred_after",
        "source_file",
    ]
    rows: list[Row] = [
        [
            s.subject,
            c.comparison,
            c.pair[0],
            c.pair[1],
            c.answer,
            c.grade,  # empty for a binary answer
            c.chosen_id,
            c.pr_a,
            c.pr_b,
            c.stance_swing_ratio,
            *(_get(c.weights_after, n) for n in FEATURE_NAMES),
            c.preferred_after,
            source(s),
        ]
        for s in subjects
        for c in s.comparisons
    ]
    return header, rows


def _profile_power(subjects: Sequence[SubjectMetrics]) -> tuple[list[str], list[Row]]:
    rows: list[Row] = []
    for s in subjects:
        chosen = [c.chosen_id for c in s.comparisons]
        shown = [pid for c in s.comparisons for pid in c.pair]
        for pid, entry in sorted(s.profile_power.items()):
            profile = s.profiles.get(pid)
            rows.append(
                [
                    s.subject,
                    pid,
                    profile.label if profile else "",
                    entry.cycles,
                    entry.pr_mean,
                    entry.pr_std,
                    shown.count(pid),
                    chosen.count(pid),
                    source(s),
                ]
            )
    return (
        [
            "subject",
            "profile_id",
            "label",
            "cycles",
            "pr_mean",
            "pr_std",
            "times_shown",
            "times_chosen",
            "source_file",
        ],
        rows,
    )


def _validation(subjects: Sequence[SubjectMetrics]) -> tuple[list[str], list[Row]]:
    rows: list[Row] = [
        [
            s.subject,
            o.index,
            o.group,
            o.sign,
            o.preferred_id,
            o.perturbed_id,
            o.answer,
            o.preferred_chosen,
            "; ".join(Path(v).name for v in s.validation_files),
        ]
        for s in subjects
        for o in s.validation
    ]
    return (
        [
            "subject",
            "index",
            "group",
            "sign",
            "preferred_id",
            "perturbed_id",
            "answer",
            "preferred_chosen",
            "source_file",
        ],
        rows,
    )


def _agreement(subjects: Sequence[SubjectMetrics]) -> tuple[list[str], list[Row]]:
    rows: list[Row] = [
        [
            s.subject,
            LEG_NAMES[a.leg],
            a.reference_count,
            a.other_count,
            a.matched,
            a.mean_abs_dt_ms,
            a.mean_dt_ms,
            s.mocap_source,
            source(s),
        ]
        for s in subjects
        for a in s.strike_agreement
    ]
    return (
        [
            "subject",
            "leg",
            "mocap_strikes",
            "exo_strikes",
            "matched",
            "mean_abs_dt_ms",
            "mean_dt_ms",
            "mocap_source",
            "source_file",
        ],
        rows,
    )


def _curves(subjects: Sequence[SubjectMetrics]) -> tuple[list[str], list[Row]]:
    rows: list[Row] = []
    for s in subjects:
        p = s.preferred
        if p is None:
            continue
        for i, phase in enumerate(CYCLE_GRID * 100.0):
            rows.append(
                [
                    s.subject,
                    p.profile_id,
                    p.source,
                    round(float(phase), 3),
                    float(p.torque_nm[i]),
                    float(p.torque_std_nm[i]),
                    float(p.power_w[i]) if p.power_w is not None else None,
                    source(s),
                ]
            )
    return (
        [
            "subject",
            "profile_id",
            "curve_source",
            "gait_cycle_pct",
            "torque_nm",
            "torque_std_nm",
            "power_w",
            "source_file",
        ],
        rows,
    )


def _get(values: dict[str, float] | None, name: str) -> float | None:
    return None if values is None else values.get(name)
