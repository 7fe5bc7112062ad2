"""DIR/report.html: what a sweep answers, for the lab that asked.

The answer first (per cell: the comparisons reaching the target with their 95 % interval, the
comparisons walked and the final figures with standard errors), then the figures (top-1 and
regret against comparisons, calibration, alignment), then every cell's figures after each
comparison, then how they were computed. Drawn with report/'s blocks and figure style, as
the analysis report is.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from .. import __version__
from ..report.document import Block, render_html
from ..report.figure_file import FigureFile
from ..report.figure_style import Margins, new_figure, save, styled, subject_color
from .cell_estimates import BOOTSTRAP, CellSummary, Estimate
from .sweep_file import SweepSpec, describe_value

LINE_STYLES = ("-", "--", ":", "-.")
SIMULATED = (
    "Every figure here comes from simulated participants (prefex sweep): it predicts what a "
    "study with these settings would find; it is not data from one."
)
METHODS = (
    "Each cell simulates the same participants: participant p's batch, hidden preference and "
    "answers derive from the sweep's seed and p alone, so cells differ by their settings only "
    "(common random numbers) and the results do not depend on how the work was split.",
    "top-1: share of participants whose preferred profile is the true best of their batch; "
    "SE sqrt(p(1-p)/N).",
    "regret: (r_best - r_preferred) / (r_best - r_worst) over the batch, 0 at the best profile; "
    "mean and SE sd/sqrt(N).",
    "alignment: cosine of the learned and true weights, linear participants only; the median, "
    f"its SE from {BOOTSTRAP} resamples of the participants.",
    "calibration gap: the learner's mean P(best) of its preferred profile minus the observed "
    "top-1 (positive: overconfident), SE of the paired differences; Brier score beside it.",
    "With a stopping rule, a participant keeps the values at its stop for every later "
    "comparison; 'walked' is the mean number of comparisons they walked.",
    "Comparisons to reach the target: the first comparison where the mean curve reaches it; "
    f"the 95 % interval from {BOOTSTRAP} resamples of the participants (seeded: the same on "
    "every run); '>K' when more than 2.5 % of the resamples do not reach it within K.",
)


def write_report(
    spec: SweepSpec,
    cells: Sequence[CellSummary],
    directory: Path,
    computed: int,
    reused: int,
    where: str,
) -> Path:
    """report.html (figures in DIR/figures as PNG and SVG); returns its path."""
    figures = draw_figures(spec, cells, directory / "figures")
    blocks = build_report(spec, cells, figures, computed, reused, where)
    path = directory / "report.html"
    path.write_text(render_html(blocks, f"prefex sweep report: {spec.name}"), encoding="utf-8")
    return path


def build_report(
    spec: SweepSpec,
    cells: Sequence[CellSummary],
    figures: Sequence[FigureFile],
    computed: int,
    reused: int,
    where: str,
) -> list[Block]:
    created = datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC")
    blocks = [
        Block("heading", f"prefex sweep report: {spec.name}", 1),
        Block("notice", SIMULATED),
    ]
    if spec.description:
        blocks.append(Block("paragraph", spec.description))
    blocks.append(
        Block(
            "paragraph",
            f"Created {created} by prefex {__version__} from {spec.source} (base protocol "
            f"{spec.protocol_path}); {len(spec.cells)} cell(s) of {spec.participants} "
            f"simulated participants, seed {spec.seed}; {computed} participant run(s) computed "
            f"{where}, {reused} found in the folder.",
        )
    )
    if spec.fixed:
        fixed = "; ".join(f"{k} = {describe_value(v)}" for k, v in spec.fixed)
        blocks.append(Block("paragraph", f"Every cell: {fixed}."))
    blocks += [
        Block("heading", f"Comparisons needed for {spec.target.describe()}"),
        answer_table(spec, cells),
        Block("heading", "Figures"),
    ]
    blocks += [Block("figure", figure=f, level=n) for n, f in enumerate(figures, 1)]
    blocks.append(Block("heading", "After each comparison"))
    for cell in cells:
        blocks += [Block("heading", f"Cell {cell.cell.index + 1}: {cell.cell.label}", 3)]
        blocks.append(per_comparison_table(cell))
    blocks += [Block("heading", "Methods"), Block("items", "\n".join(METHODS))]
    return blocks


def answer_table(spec: SweepSpec, cells: Sequence[CellSummary]) -> Block:
    header = (
        "cell",
        *spec.axis_names,
        "comparisons to target [95% CI]",
        "reached in resamples",
        "walked",
        "final top-1",
        "final regret",
        "median alignment",
        "calibration gap",
    )
    rows = []
    for cell in cells:
        values = dict(cell.cell.values)
        rows.append(
            (
                str(cell.cell.index + 1),
                *(describe_value(values[name]) for name in spec.axis_names),
                cell.reach.describe(),
                f"{100 * cell.reach.reached_share:.0f}%",
                plus_minus(cell.walked, 1),
                plus_minus(cell.top1[-1]),
                plus_minus(cell.regret[-1]),
                plus_minus(cell.alignment[-1]),
                plus_minus(cell.calibration_gap[-1], signed=True),
            )
        )
    return Block("table", header=header, rows=tuple(rows))


def per_comparison_table(cell: CellSummary) -> Block:
    header = (
        "comparison",
        "top-1",
        "regret",
        "median alignment",
        "mean P(best)",
        "calibration gap",
        "Brier",
        "misfit",
        "walking",
    )
    rows = tuple(
        (
            str(k + 1),
            plus_minus(cell.top1[k]),
            plus_minus(cell.regret[k]),
            plus_minus(cell.alignment[k]),
            _fixed(cell.p_best[k]),
            plus_minus(cell.calibration_gap[k], signed=True),
            plus_minus(cell.brier[k]),
            _fixed(cell.misfit[k]),
            _fixed(cell.walking[k]),
        )
        for k in range(cell.comparisons)
    )
    return Block("table", header=header, rows=rows)


def plus_minus(estimate: Estimate, decimals: int = 3, signed: bool = False) -> str:
    if math.isnan(estimate.value):
        return "-"
    value = f"{estimate.value:+.{decimals}f}" if signed else f"{estimate.value:.{decimals}f}"
    if math.isnan(estimate.se):
        return value
    return f"{value} ± {estimate.se:.{decimals}f}"


def _fixed(value: float) -> str:
    return "-" if math.isnan(value) else f"{value:.3f}"


# -- figures ---------------------------------------------------------------------------------


def draw_figures(
    spec: SweepSpec, cells: Sequence[CellSummary], directory: Path
) -> list[FigureFile]:
    if not cells:
        return []
    labels = _labels(cells, spec.short_names)
    with styled():
        figures = [
            _accuracy_figure(spec, cells, labels, directory),
            _calibration_figure(cells, labels, directory),
        ]
        if any(cell.ideal_share < 1 for cell in cells):
            figures.append(_alignment_figure(cells, labels, directory))
    return figures


def _labels(cells: Sequence[CellSummary], names: dict[str, str]) -> list[str]:
    """``2: model=linear, stop=auto``, with ``(same as 1)`` where a cell's top-1 and regret
    curves are those of an earlier cell (a stopping rule that never stopped anyone): drawn on
    top of each other, the earlier one would not show."""
    labels: list[str] = []
    first_of: dict[tuple[float, ...], int] = {}
    for cell in cells:
        curve = tuple(e.value for e in (*cell.top1, *cell.regret))
        same = first_of.setdefault(curve, cell.cell.index)
        label = f"{cell.cell.index + 1}: {cell.cell.short_label(names)}"
        labels.append(label + (f" (same as {same + 1})" if same != cell.cell.index else ""))
    return labels


def _legend_width(labels: Sequence[str]) -> float:
    """Inches for the legend at 8 pt (about 0.07 in a character), at most 5."""
    longest = max(len(label) for label in labels)
    return min(5.0, 0.7 + 0.07 * longest)


def _style(index: int, count: int) -> dict[str, Any]:
    """A color per cell (ten, then line styles); earlier cells drawn wider, so that a curve
    equal to a later one still shows beneath it."""
    return {
        "color": subject_color(index),
        "linestyle": LINE_STYLES[(index // 10) % len(LINE_STYLES)],
        "linewidth": 1.2 + 1.6 * (count - 1 - index) / max(1, count - 1),
    }


def _comparison_axis(ax: Axes) -> None:
    ax.set_xlabel("comparisons walked")
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))


def _band(
    ax: Axes, cell: CellSummary, values: Sequence[Estimate], style: dict[str, Any], label: str
) -> None:
    """The mean curve with a band of one SE; where a stopping rule ended sessions early, a dot
    at (mean comparisons walked, final value) with both SEs."""
    k = np.arange(1, len(values) + 1)
    mean = np.array([e.value for e in values])
    se = np.array([e.se for e in values])
    ax.plot(k, mean, label=label, **style)
    ax.fill_between(k, mean - se, mean + se, color=style["color"], alpha=0.12, lw=0)
    if cell.walked.value < len(values) - 1e-9:
        ax.errorbar(
            cell.walked.value,
            values[-1].value,
            xerr=cell.walked.se,
            yerr=values[-1].se,
            fmt="o",
            color=style["color"],
            ms=4,
        )


def _two_panels(labels: Sequence[str]) -> tuple[Figure, Axes, Axes, float]:
    legend = _legend_width(labels)
    width = 8.0 + legend
    figure, axes = new_figure(width, 3.4, 1, 2, Margins(right_in=legend, bottom_in=0.7))
    return figure, axes[0, 0], axes[0, 1], legend


def _legend(figure: Figure, ax: Axes, legend_in: float) -> None:
    left = 1.0 - (legend_in - 0.05) / figure.get_figwidth()
    figure.legend(*ax.get_legend_handles_labels(), loc="upper left", bbox_to_anchor=(left, 0.98))


def _accuracy_figure(
    spec: SweepSpec, cells: Sequence[CellSummary], labels: Sequence[str], directory: Path
) -> FigureFile:
    figure, top1, regret, legend = _two_panels(labels)
    for index, cell in enumerate(cells):
        style = _style(index, len(cells))
        _band(top1, cell, cell.top1, style, labels[index])
        _band(regret, cell, cell.regret, style, "_")
    top1.set(ylabel="top-1", ylim=(0, 1), title="Top-1")
    regret.set(ylabel="normalized regret", ylim=(0, None), title="Regret")
    for ax in (top1, regret):
        _comparison_axis(ax)
    if spec.target.metric in ("top1", "regret"):
        ax = top1 if spec.target.metric == "top1" else regret
        ax.axhline(spec.target.value, color="0.3", lw=0.8, ls="--")
        ax.annotate(
            f"target {spec.target.value:g}",
            (1, spec.target.value),
            fontsize=7,
            color="0.3",
            xytext=(2, 2),
            textcoords="offset points",
        )
    _legend(figure, top1, legend)
    caption = (
        "Mean over each cell's simulated participants after each comparison, with a band of "
        "one standard error; a dot with error bars marks the comparisons walked and the final "
        "value where a stopping rule ends sessions early."
    )
    return save(
        figure, directory, "sweep_accuracy", "Top-1 and regret against comparisons", caption
    )


def _calibration_figure(
    cells: Sequence[CellSummary], labels: Sequence[str], directory: Path
) -> FigureFile:
    figure, scatter, gap, legend = _two_panels(labels)
    for index, cell in enumerate(cells):
        style = _style(index, len(cells))
        observed = [e.value for e in cell.top1]
        scatter.plot(cell.p_best, observed, marker="o", ms=2.5, label=labels[index], **style)
        _band(gap, cell, cell.calibration_gap, style, "_")
    scatter.plot([0, 1], [0, 1], color="0.5", lw=0.8, ls=":")
    scatter.set(
        xlabel="learner's mean P(best) of its preferred profile",
        ylabel="observed top-1",
        xlim=(0, 1),
        ylim=(0, 1),
        title="Calibration",
    )
    gap.axhline(0, color="0.5", lw=0.8)
    gap.set(ylabel="P(best) - top-1", title="Calibration gap")
    _comparison_axis(gap)
    _legend(figure, scatter, legend)
    caption = (
        "Left: one point per comparison (each curve runs from the first comparison to the "
        "last); on the diagonal the learner's confidence equals its accuracy. Right: the gap "
        "with one standard error; above zero the learner is overconfident."
    )
    return save(figure, directory, "sweep_calibration", "Calibration of the learner", caption)


def _alignment_figure(
    cells: Sequence[CellSummary], labels: Sequence[str], directory: Path
) -> FigureFile:
    legend = _legend_width(labels)
    width = 4.6 + legend
    figure, axes = new_figure(width, 3.4, 1, 1, Margins(right_in=legend, bottom_in=0.7))
    ax = axes[0, 0]
    for index, cell in enumerate(cells):
        if cell.ideal_share < 1:
            style = _style(index, len(cells))
            _band(ax, cell, cell.alignment, style, labels[index])
    ax.set(ylabel="median alignment", ylim=(-0.2, 1), title="Alignment of learned and true weights")
    _comparison_axis(ax)
    _legend(figure, ax, legend)
    caption = (
        "Median cosine of the learned and the hidden weights over the linear participants of "
        "each cell (ideal-point participants have no weights), with one bootstrap standard "
        "error."
    )
    return save(figure, directory, "sweep_alignment", "Alignment against comparisons", caption)
