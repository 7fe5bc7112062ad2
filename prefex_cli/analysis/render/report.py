"""report.html and report.md: the analysis as a document people read.

The report is built once as a list of blocks (headings, paragraphs, tables, figures, lists) and
rendered twice: HTML, self-contained (inline CSS, figures inlined as base64 PNG, opens offline
in any browser), and Markdown (figures linked from ``figures/``).
"""

from __future__ import annotations

import base64
import html
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from ...answers import answer_words
from ...records.features import FEATURE_LABELS, FEATURE_NAMES, FEATURE_UNITS
from ..group import GroupMetrics
from ..subject import SubjectMetrics
from ..summary import RunInfo
from .captions import data_source_lines, describe_test
from .plan import FigureFile
from .report_text import METHOD_NOTES, TABLE2_NOTE
from .tables import cell, source


@dataclass(frozen=True)
class Block:
    kind: str  # heading | paragraph | notice | table | figure | items
    text: str = ""
    level: int = 2
    header: tuple[str, ...] = ()
    rows: tuple[tuple[str, ...], ...] = ()
    figure: FigureFile | None = None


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


def render_html(blocks: Sequence[Block], title: str = "prefex analysis report") -> str:
    body = [_html_block(b) for b in blocks]
    return (
        '<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
        f"<title>{html.escape(title)}</title>\n<style>{_CSS}</style>\n</head>\n<body>\n"
        + "\n".join(body)
        + "\n</body>\n</html>\n"
    )


def render_markdown(blocks: Sequence[Block], root: Path) -> str:
    return "\n\n".join(_md_block(b, root) for b in blocks) + "\n"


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


def _html_block(block: Block) -> str:
    text = html.escape(block.text)
    if block.kind == "heading":
        return f"<h{block.level}>{text}</h{block.level}>"
    if block.kind == "paragraph":
        return f"<p>{text}</p>"
    if block.kind == "notice":
        return f'<p class="notice">{text}</p>'
    if block.kind == "items":
        items = "".join(f"<li>{html.escape(line)}</li>" for line in block.text.splitlines())
        return f"<ul>{items}</ul>"
    if block.kind == "table":
        head = "".join(f"<th>{html.escape(h)}</th>" for h in block.header)
        rows = "".join(
            "<tr>" + "".join(f"<td>{html.escape(v)}</td>" for v in row) + "</tr>"
            for row in block.rows
        )
        return f"<table><thead><tr>{head}</tr></thead><tbody>{rows}</tbody></table>"
    figure = block.figure
    if figure is None:
        return ""
    data = base64.b64encode(figure.png.read_bytes()).decode("ascii")
    return (
        f'<figure><img alt="{html.escape(figure.title)}" '
        f'src="data:image/png;base64,{data}"><figcaption><b>Figure {block.level}. '
        f"{html.escape(figure.title)}.</b> {html.escape(figure.caption)} "
        f"Files: figures/{html.escape(figure.png.name)}, "
        f"figures/{html.escape(figure.svg.name)}.</figcaption></figure>"
    )


def _md_block(block: Block, root: Path) -> str:
    if block.kind == "heading":
        return "#" * block.level + " " + block.text
    if block.kind == "paragraph":
        return block.text
    if block.kind == "notice":
        return f"> **{block.text}**"
    if block.kind == "items":
        return "\n".join(f"- {line}" for line in block.text.splitlines())
    if block.kind == "table":
        lines = [
            "| " + " | ".join(block.header) + " |",
            "|" + "|".join("---" for _ in block.header) + "|",
        ]
        lines += [
            "| " + " | ".join(v.replace("|", "\\|") for v in row) + " |" for row in block.rows
        ]
        return "\n".join(lines)
    figure = block.figure
    if figure is None:
        return ""
    link = figure.png.relative_to(root).as_posix()
    return (
        f"![{figure.title}]({link})\n\n**Figure {block.level}. {figure.title}.** "
        f"{figure.caption} (SVG: {figure.svg.relative_to(root).as_posix()})"
    )


_CSS = """
body{font-family:system-ui,-apple-system,'Segoe UI',Helvetica,Arial,sans-serif;max-width:1100px;
margin:2em auto;padding:0 1em;color:#222;line-height:1.45}
h1{font-size:1.7em}h2{font-size:1.3em;border-bottom:1px solid #ccc;padding-bottom:.2em;
margin-top:1.8em}
table{border-collapse:collapse;margin:.8em 0;font-size:.88em}
th,td{border:1px solid #ccc;padding:.25em .55em;text-align:left}th{background:#f3f3f3}
tbody tr:nth-child(even){background:#fafafa}
figure{margin:1.5em 0}figure img{max-width:100%;height:auto}
figcaption{font-size:.9em;color:#444;margin-top:.4em}
.notice{background:#fff3cd;border:1px solid #e0b000;padding:.6em .8em;font-weight:600}
"""


def _state(s: SubjectMetrics) -> str:
    """Complete or not, and what a crash took: the report states every salvage."""
    done = "complete" if s.completed else "incomplete"
    resumed = f", {len(s.segments)} segments" if len(s.segments) > 1 else ""
    if s.lost_ends:
        lost = ", ".join(Path(p).name for p in s.lost_ends)
        return f"{done}{resumed}; end lost in a crash: {lost}"
    return f"{done}{resumed}"
