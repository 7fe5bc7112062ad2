"""The kinematic figures: hip-knee synergies (Fig. 7) and stance-to-swing ratios (Fig. 8).

Both are drawn so that what lies on top of what stays visible:

- Synergies: the mean loop of every trial of a subject, side by side in time order (trial j's
  loop shifted right by j slot widths, a slot 1.15 times the widest loop's hip range), so
  loops that coincide do not hide each other; the chosen profile's trials in the subject's
  color, the other profile's in grey. Each row says how far the loops lie from their mean
  (kinematics.synergy_spread_deg).
- Stance/swing: the y axis spans at least ``MIN_RATIO_SPAN`` (0.5 of a ratio, about the
  spread between the paper's subjects, 1.0 to 1.5) around the data, so a walker's noise of a
  few hundredths does not fill the axis and look like an effect; subjects are dodged
  sideways by a small step and drawn with open markers of different shapes, so identical
  curves stay distinguishable.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.lines import Line2D

from ...report.figure_file import FigureFile
from ...report.figure_style import (
    Margins,
    add_source,
    legend_right,
    new_figure,
    save,
    subject_color,
    subject_marker,
)
from ..kinematics import SynergyCurve, synergy_spread_deg
from ..provenance import EXOSKELETON, MOTION_CAPTURE
from ..subject import SubjectMetrics
from .captions import flat_kinematics_note, simulated_note

MIN_RATIO_SPAN = 0.5
SLOT_FACTOR = 1.15
OTHER_COLOR = "0.6"


def synergy_figure(
    subjects: Sequence[SubjectMetrics], directory: Path, sources: Sequence[str]
) -> FigureFile | None:
    shown = [(i, s) for i, s in enumerate(subjects) if s.synergies]
    if not shown:
        return None
    rows = len(shown)
    figure, axes = new_figure(
        7.5,
        1.75 * rows + 1.2,
        rows,
        1,
        Margins(left_in=0.7, right_in=0.2, bottom_in=0.85, top_in=0.55, hspace=0.75),
    )
    for row, (index, s) in enumerate(shown):
        _synergy_row(axes[row][0], s, subject_color(index))
    axes[-1][0].set_xlabel("Hip flexion (deg), trial j's loop shifted right by j slots")
    figure.legend(
        handles=[
            Line2D([], [], color="0.2", label="trial of the chosen profile"),
            Line2D([], [], color=OTHER_COLOR, label="trial of the other profile (or equal)"),
        ],
        loc="upper right",
        bbox_to_anchor=(1.0, 1.0),
        ncol=2,
    )
    add_source(figure, sources)
    return save(
        figure,
        directory,
        "fig7_synergies",
        "Hip-knee synergies",
        "Hip against knee flexion (right leg), the mean cycle of each trial, side by side in "
        "the order walked (labels: comparison and trial A or B; each loop shifted right by one "
        "slot, so loops that coincide stay visible); the title gives the largest RMS distance "
        "of a trial's loop from the subject's mean loop (cf. the paper's Fig. 7)."
        + simulated_note([s for _, s in shown], (MOTION_CAPTURE,))
        + flat_kinematics_note([s for _, s in shown], (EXOSKELETON, MOTION_CAPTURE)),
    )


def _synergy_row(ax: Axes, subject: SubjectMetrics, color: str) -> None:
    curves = sorted(subject.synergies, key=lambda c: (c.comparison, str(c.phase)))
    chosen = {c.comparison: c.chosen_id for c in subject.comparisons}
    width = SLOT_FACTOR * max(max(float(np.ptp(c.hip_deg)) for c in curves), 10.0)
    centers = []
    for slot, curve in enumerate(curves):
        shift = slot * width
        own = chosen.get(curve.comparison) == curve.profile_id
        ax.plot(
            curve.hip_deg + shift,
            curve.knee_deg,
            color=color if own else OTHER_COLOR,
            linewidth=0.9,
        )
        centers.append(shift + float(np.mean(curve.hip_deg)))
    step = 1 if len(curves) <= 30 else 2
    ax.set_xticks(centers[::step], [_trial_label(c) for c in curves][::step], fontsize=6)
    ax.set_ylabel("Knee flexion (deg)")
    ax.set_title(
        f"{subject.subject}: {len(curves)} trials; largest RMS distance of a loop from the "
        f"mean loop {synergy_spread_deg(curves):.1f} deg",
        loc="left",
        fontsize=8.5,
    )


def _trial_label(curve: SynergyCurve) -> str:
    phase = str(curve.phase)
    return {"trial_a": f"{curve.comparison}A", "trial_b": f"{curve.comparison}B"}.get(phase, "F")


def stance_swing_figure(
    subjects: Sequence[SubjectMetrics], directory: Path, sources: Sequence[str]
) -> FigureFile | None:
    shown = [
        (i, s)
        for i, s in enumerate(subjects)
        if any(math.isfinite(c.stance_swing_ratio) for c in s.comparisons)
    ]
    if not shown:
        return None
    figure, axes = new_figure(6.5, 3.4, margins=Margins(left_in=0.75, right_in=0.9, top_in=0.4))
    ax = axes[0][0]
    step = min(0.12, 0.6 / len(shown))
    for k, (index, s) in enumerate(shown):
        offset = (k - (len(shown) - 1) / 2) * step
        ax.plot(
            [c.comparison + offset for c in s.comparisons],
            [c.stance_swing_ratio for c in s.comparisons],
            marker=subject_marker(index),
            markersize=4.5,
            markerfacecolor="none",
            markeredgewidth=1.1,
            linewidth=1.0,
            alpha=0.9,
            color=subject_color(index),
            label=s.subject,
        )
    ax.set_ylim(*ratio_limits([c.stance_swing_ratio for _, s in shown for c in s.comparisons]))
    ax.axhline(1.0, color="0.5", linestyle=":", linewidth=0.9)
    ax.set_xlabel("Comparison")
    ax.set_ylabel("Stance / swing time ratio (–)")
    last = max(c.comparison for _, s in shown for c in s.comparisons)
    ax.set_xticks(range(1, last + 1, 1 if last <= 12 else max(1, last // 10)))
    legend_right(figure, ax, 0.85)
    sources_used = sorted({s.stance_swing_source for _, s in shown})
    ax.set_title(f"Stance/swing from {' and '.join(sources_used)}", fontsize=8.5)
    add_source(figure, sources)
    return save(
        figure,
        directory,
        "fig8_stance_swing",
        "Stance-to-swing ratios",
        "Stance over swing time during the trials of each comparison, both legs; the axis "
        f"spans at least {MIN_RATIO_SPAN:g} so that small variations are not magnified, and "
        "subjects are dodged sideways with open markers of their own shape so that equal "
        "curves stay visible (cf. the paper's Fig. 8)."
        + simulated_note([s for _, s in shown], (EXOSKELETON, MOTION_CAPTURE))
        + flat_kinematics_note([s for _, s in shown], (EXOSKELETON, MOTION_CAPTURE)),
    )


def ratio_limits(values: Sequence[float], min_span: float = MIN_RATIO_SPAN) -> tuple[float, float]:
    """Axis limits around the finite ``values``: their range padded by 10 % each side, widened
    about its middle to at least ``min_span``."""
    finite = np.array([v for v in values if math.isfinite(v)], dtype=float)
    low, high = float(finite.min()), float(finite.max())
    pad = 0.1 * (high - low)
    low, high = low - pad, high + pad
    if high - low < min_span:
        middle = (low + high) / 2
        low, high = middle - min_span / 2, middle + min_span / 2
    return low, high
