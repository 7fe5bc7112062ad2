"""report.html and report.md: the analysis as a document people read.

The report is built once as a list of blocks (headings, paragraphs, tables, figures, lists),
report/document.py's, and rendered twice there: HTML, self-contained (opens offline in any
browser), and Markdown (figures linked from ``figures/``).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from ...answers import answer_words
from ...records.features import FEATURE_LABELS, FEATURE_NAMES, FEATURE_UNITS
from ...report.document import Block
from ...report.figure_file import FigureFile
from ..group import GroupMetrics
from ..subject import SubjectMetrics
from ..summary_json import RunInfo
from .captions import data_source_lines, describe_test
from .report_text import METHOD_NOTES, TABLE2_NOTE
from .tables import cell, source


def build_report(
    subjects: Sequence[SubjectMetrics],
    group: GroupMetrics,
    figures: Sequence[FigureFile],
    run: RunInfo,
) -> list[Block]:
    blocks = [
        Block("heading", "prefex analysis report", 1),
        Block(
            "paragraph",
            f"Created {run.created_utc}; {len(subjects)} subject(s) from "
            f"{len(run.analyzed)} file(s). Method: Ramella, Ijspeert, Bouri, "
            "'Rapid Online Learning of Hip Exoskeleton Assistance Preferences'.",
        ),
    ]
    blocks += _data_source(subjects)
    blocks += _inputs(run)
    blocks += [Block("heading", "Subjects"), _overview(subjects)]
    blocks += [
        Block("heading", "Final features across subjects (Table II)"),
        _table2(group),
        Block("paragraph", TABLE2_NOTE),
        Block("heading", "Power ratio, chosen vs discarded"),
        Block("paragraph", describe_test(group) + ". " + _pr_sentence(subjects)),
    ]
    blocks.append(Block("heading", "Figures"))
    blocks += [Block("figure", figure=f, level=n) for n, f in enumerate(figures, 1)]
    for s in subjects:
        blocks += _subject(s)
    blocks += [Block("heading", "Methods"), Block("items", "\n".join(METHOD_NOTES))]
    return blocks


def _data_source(subjects: Sequence[SubjectMetrics]) -> list[Block]:
    """First, before any number: which data are simulated (the figures repeat it)."""
    simulated = [s.subject for s in subjects if s.provenance.simulated]
    blocks = []
    if simulated:
        everyone = len(simulated) == len(subjects)
        who = "every subject" if everyone else f"subject(s) {', '.join(simulated)}"
        blocks.append(
            Block(
                "notice",
                f"Simulated data: the data of {who} come from prefex's simulator (a simulated "
                "exoskeleton, walker or participant, as listed below), not from a person "
                "walking with a device. Their gait, torque, power and answers show what the "
                "simulation models, not a result about people.",
            )
        )
    blocks.append(Block("items", "\n".join(data_source_lines(subjects))))
    return blocks


def _inputs(run: RunInfo) -> list[Block]:
    blocks = [
        Block("heading", "Inputs"),
        Block("items", "\n".join(run.analyzed) or "no file could be analyzed"),
    ]
    if run.skipped:
        blocks += [
            Block("paragraph", "Files not analyzed:"),
            Block("items", "\n".join(f"{f}: {p}" for f, p in run.skipped)),
        ]
    if run.warnings:
        blocks += [Block("paragraph", "Warnings:"), Block("items", "\n".join(run.warnings))]
    return blocks


def _overview(subjects: Sequence[SubjectMetrics]) -> Block:
    rows = []
    for s in subjects:
        validation = (
            ", ".join(
                f"{group_words(g)}: {'yes' if ok else 'no'}"
                for g, ok in s.validation_by_group().items()
            )
            or "none"
        )
        state = _state(s)
        rows.append(
            (
                s.subject,
                cell(s.preferred_id),
                cell(s.p_best_preferred, 3),
                str(len(s.comparisons)),
                cell(s.pr_chosen_mean, 3),
                cell(s.pr_discarded_mean, 3),
                cell(s.stance_swing_ratio_mean, 3),
                validation,
                state,
                source(s),
            )
        )
    return Block(
        "table",
        header=(
            "subject",
            "preferred profile",
            "P(best)",
            "comparisons",
            "PR chosen",
            "PR discarded",
            "stance/swing",
            "validation (preferred chosen)",
            "session",
            "source file",
        ),
        rows=tuple(rows),
    )


def _table2(group: GroupMetrics) -> Block:
    rows = tuple(
        (
            FEATURE_LABELS[n].lower(),
            FEATURE_UNITS[n],
            _fixed(group.feature_mean[n]),
            _fixed(group.feature_std[n]),
        )
        for n in FEATURE_NAMES
    )
    return Block(
        "table", header=("feature", "unit", f"mean (n = {group.feature_n})", "std"), rows=rows
    )


def _fixed(value: float, decimals: int = 2) -> str:
    return cell(value) if value != value else f"{value:.{decimals}f}"


def _pr_sentence(subjects: Sequence[SubjectMetrics]) -> str:
    pairs = [
        s
        for s in subjects
        if s.pr_chosen_mean == s.pr_chosen_mean and s.pr_discarded_mean == s.pr_discarded_mean
    ]
    lower = sum(1 for s in pairs if s.pr_chosen_mean < s.pr_discarded_mean)
    return (
        f"Chosen profiles had the lower mean PR in {lower} of {len(pairs)} subject(s) "
        "with both values."
    )


#: A validation group in the words of the rest of the report, and what its sign does.
_GROUP_WORDS = {
    "peak_torques": ("peak torques", "raised", "lowered"),
    "peak_times": ("peak times", "later", "earlier"),
    "rise_times": ("rise times", "longer", "shorter"),
}


def group_words(group: str) -> str:
    """A validation group as the report writes it ('peak torques')."""
    return _GROUP_WORDS.get(group, (group.replace("_", " "), "+", "-"))[0]


def perturbation_words(group: str, sign: int) -> str:
    """The perturbed profile of a validation comparison as the report names it: 'the
    preferred, peak torques raised' (the file's id, 2000 + k, is no profile of the batch)."""
    words, up, down = _GROUP_WORDS.get(group, (group.replace("_", " "), "+", "-"))
    return f"the preferred, {words} {up if sign > 0 else down}"


def _session_files(s: SubjectMetrics) -> tuple[str, ...]:
    """Every segment of the subject's session, in order (none without a session)."""
    return s.segments or ((s.session_file,) if s.session_file else ())


def _subject(s: SubjectMetrics) -> list[Block]:
    blocks = [
        Block("heading", f"Subject {s.subject}"),
        Block(
            "paragraph",
            f"Session file: {' + '.join(_session_files(s)) or 'none'}; validation: "
            f"{', '.join(s.validation_files) or 'none'}; motion capture: "
            f"{s.mocap_source}; stance/swing from {s.stance_swing_source}.",
        ),
    ]
    if s.misfit is not None:
        blocks.append(Block("notice", f"The learner warned: {s.misfit}."))
    if s.stop_reason is not None:
        blocks.append(
            Block(
                "paragraph",
                f"The stopping rule ended the session after {len(s.comparisons)} "
                f"comparison(s): {s.stop_reason}.",
            )
        )
    if s.notes:
        blocks.append(Block("items", "\n".join(s.notes)))
    features = s.final_features or {}
    weights = s.final_weights or {}
    blocks.append(
        Block(
            "table",
            header=("feature", "final value", "unit", "final weight"),
            rows=tuple(
                (
                    FEATURE_LABELS[n],
                    cell(features.get(n), 4),
                    FEATURE_UNITS[n],
                    cell(weights.get(n), 3),
                )
                for n in FEATURE_NAMES
            ),
        )
    )
    if s.comparisons:
        blocks.append(
            Block(
                "table",
                header=(
                    "comparison",
                    "pair (A, B)",
                    "answer",
                    "chosen",
                    "PR A",
                    "PR B",
                    "stance/swing",
                    *(f"w {FEATURE_LABELS[n].lower()}" for n in FEATURE_NAMES),
                ),
                rows=tuple(
                    (
                        str(c.comparison),
                        f"{c.pair[0]}, {c.pair[1]}",
                        answer_words(c.answer, c.grade),
                        cell(c.chosen_id),
                        cell(c.pr_a, 3),
                        cell(c.pr_b, 3),
                        cell(c.stance_swing_ratio, 3),
                        *(cell((c.weights_after or {}).get(n), 2) for n in FEATURE_NAMES),
                    )
                    for c in s.comparisons
                ),
            )
        )
    if s.validation:
        blocks.append(
            Block(
                "table",
                header=(
                    "validation comparison",
                    "preferred profile",
                    "against it",
                    "answer",
                    "preferred chosen",
                ),
                rows=tuple(
                    (
                        str(o.index + 1),
                        str(o.preferred_id),
                        perturbation_words(o.group, o.sign),
                        o.answer,
                        {True: "yes", False: "no", None: "about equal"}[o.preferred_chosen],
                    )
                    for o in s.validation
                ),
            )
        )
    if s.strike_agreement:
        blocks.append(
            Block(
                "table",
                header=(
                    "leg",
                    "mocap strikes",
                    "exo strikes",
                    "matched",
                    "mean |dt| (ms)",
                    "mean dt (ms)",
                ),
                rows=tuple(
                    (
                        "right" if a.leg == 0 else "left",
                        str(a.reference_count),
                        str(a.other_count),
                        str(a.matched),
                        cell(a.mean_abs_dt_ms, 3),
                        cell(a.mean_dt_ms, 3),
                    )
                    for a in s.strike_agreement
                ),
            )
        )
    return blocks


def _state(s: SubjectMetrics) -> str:
    """Complete or not, and what a crash took: the report states every salvage."""
    done = "complete" if s.completed else "incomplete"
    resumed = f", {len(s.segments)} segments" if len(s.segments) > 1 else ""
    if s.lost_ends:
        lost = ", ".join(Path(p).name for p in s.lost_ends)
        return f"{done}{resumed}; end lost in a crash: {lost}"
    return f"{done}{resumed}"
