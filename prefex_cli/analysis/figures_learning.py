"""The algorithm's figures: final features against their ranges (Fig. 4), weights over the
comparisons (Fig. 5), and the pairs shown with the weights after each answer (Fig. 6)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..profiles import FEATURE_LABELS, FEATURE_NAMES, FEATURE_UNITS
from .figstyle import (
    FEATURE_COLORS,
    FigureFile,
    add_source,
    grid_shape,
    hide_unused,
    new_figure,
    save,
    subject_color,
)
from .subject import SubjectMetrics


def final_features_figure(subjects: Sequence[SubjectMetrics], directory: Path,
                          sources: Sequence[str]) -> FigureFile:
    figure, axes = new_figure(7.5, 4.6, 2, 3)
    space = subjects[0].protocol.features
    names = [s.subject for s in subjects]
    for index, name in enumerate(FEATURE_NAMES):
        ax = axes[index // 3][index % 3]
        low, high = space.ranges[index].low, space.ranges[index].high
        ax.axhspan(low, high, color="0.88", zorder=0, label="range")
        for i, s in enumerate(subjects):
            if s.final_features is not None:
                ax.plot(i, s.final_features[name], "o", color=subject_color(i), markersize=6,
                        zorder=3)
        margin = 0.25 * (high - low)
        ax.set_ylim(low - margin, high + margin)
        ax.set_xlim(-0.6, len(subjects) - 0.4)
        ax.set_xticks(range(len(subjects)), names, rotation=45 if len(names) > 6 else 0)
        ax.set_title(FEATURE_LABELS[name])
        ax.set_ylabel(f"({FEATURE_UNITS[name]})")
        ax.grid(axis="x", visible=False)
    add_source(figure, sources)
    return save(figure, directory, "fig4_final_features", "Final preferred features",
                "Features of each subject's preferred profile at the end of the comparisons; "
                "grey bands: the protocol's range of each feature (cf. the paper's Fig. 4).")


def weights_figure(subjects: Sequence[SubjectMetrics], directory: Path,
                   sources: Sequence[str]) -> FigureFile:
    rows, columns = grid_shape(len(subjects))
    figure, axes = new_figure(2.6 * columns + 0.6, 2.1 * rows + 0.5, rows, columns,
                              sharey=True)
    for index, s in enumerate(subjects):
        ax = axes[index // columns][index % columns]
        steps = [c.comparison for c in s.comparisons if c.weights_after]
        for name in FEATURE_NAMES:
            values = [c.weights_after[name] for c in s.comparisons if c.weights_after]
            ax.plot(steps, values, marker="o", markersize=2.5, color=FEATURE_COLORS[name],
                    label=FEATURE_LABELS[name])
        ax.axhline(0.0, color="0.6", linewidth=0.6)
        ax.set_title(s.subject)
        ax.set_xlabel("Comparison")
        if index % columns == 0:
            ax.set_ylabel("Normalized weight (–)")
        if steps:
            ax.set_xticks(_ticks(max(steps)))
    hide_unused(axes, len(subjects))
    handles, labels = axes[0][0].get_legend_handles_labels()
    figure.legend(handles, labels, loc="outside upper center", ncol=3)
    add_source(figure, sources)
    return save(figure, directory, "fig5_weights", "Reward weights over the comparisons",
                "Normalized weights of the reward function (belief mean) after each answer, "
                "per subject (cf. the paper's Fig. 5).")


def pairs_figure(subject: SubjectMetrics, directory: Path, sources: Sequence[str],
                 stem: str) -> FigureFile:
    figure, axes = new_figure(7.5, 4.6, 2, 3, sharex=True)
    profiles = subject.profiles
    steps = [c.comparison for c in subject.comparisons]
    for f, name in enumerate(FEATURE_NAMES):
        ax = axes[f // 3][f % 3]
        weights = [c.weights_after[name] if c.weights_after else np.nan
                   for c in subject.comparisons]
        ax.plot(steps, weights, color=FEATURE_COLORS[name], marker="o", markersize=2.5,
                label="weight after answer")
        ax.set_ylim(-1.05, 1.05)
        ax.set_title(FEATURE_LABELS[name])
        if f % 3 == 0:
            ax.set_ylabel("Weight (–)")
        if f // 3 == 1:
            ax.set_xlabel("Comparison")
        right = ax.twinx()
        right.grid(False)
        right.spines["right"].set_visible(True)
        for c in subject.comparisons:
            for position, pid in enumerate(c.pair):
                if pid not in profiles:
                    continue
                chosen = c.chosen_id == pid
                right.plot(c.comparison + (position - 0.5) * 0.25,
                           profiles[pid].features[f], "o" if chosen else "s",
                           markersize=4, color="black" if chosen else "none",
                           markeredgecolor="black", markeredgewidth=0.8)
        low = subject.protocol.features.ranges[f].low
        high = subject.protocol.features.ranges[f].high
        right.set_ylim(low - 0.1 * (high - low), high + 0.1 * (high - low))
        right.set_ylabel(f"Feature ({FEATURE_UNITS[name]})", color="0.3")
        if steps:
            ax.set_xticks(_ticks(max(steps)))
    add_source(figure, sources)
    return save(figure, directory, f"fig6_pairs_{stem}",
                f"Pairs and weights, {subject.subject}",
                f"Subject {subject.subject}: the two profiles' feature values at each comparison "
                "(right axis; filled circle: chosen, open square: discarded or about equal) and "
                "the weight of that feature after the answer (left axis, line) "
                "(cf. the paper's Fig. 6).")


def _ticks(last: int) -> list[int]:
    step = 1 if last <= 12 else max(1, last // 10)
    return list(range(1, last + 1, step))

