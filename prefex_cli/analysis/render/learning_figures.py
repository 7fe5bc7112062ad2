"""The algorithm's figures: final features against their ranges (Fig. 4) and the weights over
the comparisons (Fig. 5); the pairs shown with the weights (Fig. 6) are in figures_pairs.py."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from ...records.features import FEATURE_LABELS, FEATURE_NAMES, FEATURE_UNITS
from ...report.figure_file import FigureFile
from ...report.figure_style import (
    FEATURE_COLORS,
    Margins,
    add_source,
    grid_shape,
    hide_unused,
    new_figure,
    save,
    subject_color,
)
from ..provenance import PARTICIPANT
from ..subject import SubjectMetrics
from .captions import simulated_note


def final_features_figure(
    subjects: Sequence[SubjectMetrics], directory: Path, sources: Sequence[str]
) -> FigureFile:
    figure, axes = new_figure(
        7.5,
        4.6,
        2,
        3,
        Margins(left_in=0.6, right_in=0.15, bottom_in=0.8, top_in=0.3, wspace=0.45, hspace=0.6),
    )
    space = subjects[0].protocol.features
    names = [s.subject for s in subjects]
    for index, name in enumerate(FEATURE_NAMES):
        ax = axes[index // 3][index % 3]
        low, high = space.ranges[index].low, space.ranges[index].high
        ax.axhspan(low, high, color="0.88", zorder=0, label="range")
        for i, s in enumerate(subjects):
            if s.final_features is not None:
                ax.plot(
                    i, s.final_features[name], "o", color=subject_color(i), markersize=6, zorder=3
                )
        margin = 0.25 * (high - low)
        ax.set_ylim(low - margin, high + margin)
        ax.set_xlim(-0.6, len(subjects) - 0.4)
        ax.set_xticks(range(len(subjects)), names, rotation=45 if len(names) > 6 else 0)
        ax.set_title(FEATURE_LABELS[name])
        ax.set_ylabel(f"({FEATURE_UNITS[name]})")
        ax.grid(axis="x", visible=False)
    add_source(figure, sources)
    return save(
        figure,
        directory,
        "fig4_final_features",
        "Final preferred features",
        "Features of each subject's preferred profile at the end of the comparisons; "
        "grey bands: the protocol's range of each feature (cf. the paper's Fig. 4)."
        + simulated_note(subjects, (PARTICIPANT,)),
    )


def weights_figure(
    subjects: Sequence[SubjectMetrics], directory: Path, sources: Sequence[str]
) -> FigureFile:
    rows, columns = grid_shape(len(subjects))
    figure, axes = new_figure(
        2.5 * columns + 0.8,
        2.0 * rows + 1.3,
        rows,
        columns,
        Margins(left_in=0.7, right_in=0.15, bottom_in=0.8, top_in=0.8, wspace=0.12, hspace=0.65),
        sharey=True,
    )
    for index, s in enumerate(subjects):
        ax = axes[index // columns][index % columns]
        steps = [c.comparison for c in s.comparisons if c.weights_after]
        for name in FEATURE_NAMES:
            values = [c.weights_after[name] for c in s.comparisons if c.weights_after]
            ax.plot(
                steps,
                values,
                marker="o",
                markersize=2.5,
                color=FEATURE_COLORS[name],
                label=FEATURE_LABELS[name],
            )
        ax.axhline(0.0, color="0.6", linewidth=0.6)
        ax.set_title(s.subject)
        ax.set_xlabel("Comparison")
        if index % columns == 0:
            ax.set_ylabel("Normalized weight (–)")
        if steps:
            ax.set_xticks(comparison_ticks(max(steps)))
    hide_unused(axes, len(subjects))
    handles, labels = axes[0][0].get_legend_handles_labels()
    order = [0, 3, 1, 4, 2, 5]  # legend columns fill first: extension above flexion
    figure.legend(
        [handles[i] for i in order],
        [labels[i] for i in order],
        loc="upper center",
        bbox_to_anchor=(0.5, 1.0),
        ncol=3,
    )
    add_source(figure, sources)
    return save(
        figure,
        directory,
        "fig5_weights",
        "Reward weights over the comparisons",
        "Normalized weights of the reward function (belief mean) after each answer, "
        "per subject (cf. the paper's Fig. 5)." + simulated_note(subjects, (PARTICIPANT,)),
    )


def comparison_ticks(last: int, most: int = 12) -> list[int]:
    step = 1 if last <= most else -(-last // most)
    return list(range(1, last + 1, step))
