"""Fig. 6 per subject: the two profiles' features at each comparison and the weights learned.

One figure object is built once and redrawn for each subject (only the data, limits and texts
change): building a twelve-axes figure costs about as much as saving it.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.lines import Line2D

from ...records.features import FEATURE_LABELS, FEATURE_NAMES, FEATURE_UNITS
from ...report.figure_file import FigureFile
from ...report.figure_style import FEATURE_COLORS, Margins, new_figure, source_text, write
from ..provenance import PARTICIPANT
from ..subject import SubjectMetrics
from .captions import simulated_note
from .learning_figures import comparison_ticks

CAPTION = (
    "Subject {subject}: the two profiles' feature values at each comparison (right "
    "axis; filled circle: chosen, open square: discarded or about equal) and the weight "
    "of that feature after the answer (left axis, line) (cf. the paper's Fig. 6)."
)


class PairsCanvas:
    """The reusable Fig. 6: six weight axes, each with a twin axis for the feature values."""

    def __init__(self) -> None:
        self.figure, axes = new_figure(
            7.5,
            4.9,
            2,
            3,
            Margins(left_in=0.6, right_in=0.6, bottom_in=0.8, top_in=0.6, wspace=0.8, hspace=0.45),
            sharex=True,
        )
        self.axes = list(axes.ravel())
        self.twins = [ax.twinx() for ax in self.axes]
        self.weights: list[Line2D] = []
        self.chosen: list[Line2D] = []
        self.other: list[Line2D] = []
        for f, (ax, twin) in enumerate(zip(self.axes, self.twins, strict=True)):
            self._dress(f, ax, twin)
        self.title = self.figure.suptitle("", x=0.01, y=0.995, ha="left", fontsize=10)
        self.source = source_text(self.figure)
        self.figure.legend(
            handles=[
                Line2D(
                    [], [], color="0.3", marker="o", markersize=2.5, label="weight after answer"
                ),
                Line2D([], [], color="black", marker="o", linestyle="none", label="chosen"),
                Line2D(
                    [],
                    [],
                    color="black",
                    marker="s",
                    markerfacecolor="none",
                    linestyle="none",
                    label="discarded / equal",
                ),
            ],
            loc="upper right",
            bbox_to_anchor=(1.0, 1.0),
            ncol=3,
        )

    def _dress(self, f: int, ax: Axes, twin: Axes) -> None:
        name = FEATURE_NAMES[f]
        (line,) = ax.plot([], [], color=FEATURE_COLORS[name], marker="o", markersize=2.5)
        self.weights.append(line)
        ax.set_ylim(-1.05, 1.05)
        ax.set_yticks([-1.0, -0.5, 0.0, 0.5, 1.0], ["−1", "", "0", "", "1"])
        ax.set_title(FEATURE_LABELS[name])
        if f % 3 == 0:
            ax.set_ylabel("Weight (–)")
        if f // 3 == 1:
            ax.set_xlabel("Comparison")
        for store, marker, face in ((self.chosen, "o", "black"), (self.other, "s", "none")):
            (points,) = twin.plot(
                [],
                [],
                marker,
                markersize=4,
                color="black",
                markerfacecolor=face,
                markeredgewidth=0.8,
                linestyle="none",
            )
            store.append(points)
        twin.set_ylabel(f"Feature ({FEATURE_UNITS[name]})", color="0.3")
        twin.grid(False)
        twin.spines["right"].set_visible(True)

    def render(
        self, subject: SubjectMetrics, sources: Sequence[str], stem: str, directory: Path
    ) -> FigureFile:
        steps = [c.comparison for c in subject.comparisons]
        for f, name in enumerate(FEATURE_NAMES):
            self.weights[f].set_data(
                steps,
                [c.weights_after[name] if c.weights_after else np.nan for c in subject.comparisons],
            )
            chosen, other = _pair_points(subject, f)
            self.chosen[f].set_data(*chosen)
            self.other[f].set_data(*other)
            span = subject.protocol.features.ranges[f]
            pad = 0.1 * span.width
            self.twins[f].set_ylim(span.low - pad, span.high + pad)
            self.twins[f].set_yticks([span.low, (span.low + span.high) / 2, span.high])
        last = max(steps) if steps else 1
        self.axes[0].set_xlim(0.4, last + 0.6)
        self.axes[0].set_xticks(comparison_ticks(last, 6))
        self.title.set_text(f"{subject.subject}: profiles compared and weights learned")
        source_text(self.figure, sources, self.source)
        name = f"fig6_pairs_{stem}"
        png, svg = write(self.figure, directory, name)
        return FigureFile(
            name,
            f"Pairs and weights, {subject.subject}",
            CAPTION.format(subject=subject.subject) + simulated_note([subject], (PARTICIPANT,)),
            png,
            svg,
        )


def _pair_points(
    subject: SubjectMetrics, feature: int
) -> tuple[tuple[list[float], list[float]], tuple[list[float], list[float]]]:
    """(x, y) of the chosen and of the other profiles' values of one feature."""
    chosen: tuple[list[float], list[float]] = ([], [])
    other: tuple[list[float], list[float]] = ([], [])
    for c in subject.comparisons:
        for position, pid in enumerate(c.pair):
            if pid in subject.profiles:
                target = chosen if c.chosen_id == pid else other
                target[0].append(c.comparison + (position - 0.5) * 0.3)
                target[1].append(subject.profiles[pid].features[feature])
    return chosen, other
