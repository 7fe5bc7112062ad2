"""The exoskeleton figures: preferred torque and power (Fig. 3) and the PR of chosen vs
discarded profiles (Fig. 9); the kinematic ones (Fig. 7, 8) are in kinematic_figures.py."""

from __future__ import annotations

import textwrap
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.lines import Line2D

from ...power import joint_power_w
from ...report.figure_file import FigureFile
from ...report.figure_style import (
    INITIAL_COLOR,
    Margins,
    add_source,
    legend_right,
    new_figure,
    save,
    subject_color,
)
from ..gait import CYCLE_GRID
from ..group import GroupMetrics
from ..preferred import SOURCE_NOMINAL, nominal_torque_nm
from ..provenance import EXOSKELETON, PARTICIPANT
from ..subject import SubjectMetrics
from .captions import describe_test, simulated_note

PERCENT = CYCLE_GRID * 100.0
#: Characters of an 8.5 pt title line across Fig. 9's axes (5.45 in wide).
TITLE_CHARS = 80


def preferred_figure(
    subjects: Sequence[SubjectMetrics], directory: Path, sources: Sequence[str]
) -> FigureFile:
    figure, axes = new_figure(
        6.5,
        5.2,
        2,
        1,
        Margins(left_in=0.8, right_in=1.5, bottom_in=0.8, top_in=0.2, hspace=0.1),
        sharex=True,
    )
    torque_ax, power_ax = axes[0][0], axes[1][0]
    first = subjects[0].protocol
    initial = nominal_torque_nm(first.familiarization.profile, first)
    torque_ax.plot(PERCENT, initial, color=INITIAL_COLOR, linewidth=2.6, label="Initial", zorder=1)
    velocities = [s.mean_velocity_deg_s for s in subjects if s.mean_velocity_deg_s is not None]
    if velocities:
        power_ax.plot(
            PERCENT,
            joint_power_w(np.mean(velocities, axis=0), initial),
            color=INITIAL_COLOR,
            linewidth=2.6,
            label="Initial (estimated)",
            zorder=1,
        )
    for index, s in enumerate(subjects):
        if s.preferred is None:
            continue
        nominal = s.preferred.source == SOURCE_NOMINAL
        style = {"color": subject_color(index), "linestyle": "--" if nominal else "-"}
        torque_ax.plot(
            PERCENT,
            s.preferred.torque_nm,
            label=s.subject + (" (nominal)" if nominal else ""),
            **style,
        )
        if s.preferred.power_w is not None:
            power_ax.plot(PERCENT, s.preferred.power_w, **style)
    for ax in (torque_ax, power_ax):
        ax.axhline(0.0, color="0.5", linewidth=0.6)
        ax.set_xlim(0, 100)
    torque_ax.set_ylabel("Hip torque (Nm), flexion +")
    power_ax.set_ylabel("Hip power P = ω·τ (W)")
    power_ax.set_xlabel("Gait cycle (%), 0 = heel strike")
    legend_right(figure, torque_ax, 1.45)
    add_source(figure, sources)
    return save(
        figure,
        directory,
        "fig3_preferred_torque_power",
        "Preferred torque and power profiles",
        "Mean measured torque (above) and power P = ω·τ with the commanded torque "
        "(below) over the normalized gait cycles walked with each subject's preferred "
        "profile; dashed: the nominal curve where that profile was never walked. "
        "Initial: the familiarization profile (its power estimated with the subjects' "
        "mean hip velocity) (cf. the paper's Fig. 3)."
        + simulated_note(subjects, (EXOSKELETON, PARTICIPANT)),
    )


def power_ratio_figure(
    subjects: Sequence[SubjectMetrics], group: GroupMetrics, directory: Path, sources: Sequence[str]
) -> FigureFile:
    # the test's description is one long line when it is not informative (n < 6): wrapped to
    # the axes' width, with room above them for every line
    title = textwrap.fill(describe_test(group), TITLE_CHARS)
    top_in = 0.2 + 0.15 * (title.count("\n") + 1)
    figure, axes = new_figure(6.5, 3.4, margins=Margins(left_in=0.85, top_in=top_in))
    ax = axes[0][0]
    for index, s in enumerate(subjects):
        color = subject_color(index)
        ax.plot(
            [index - 0.15, index + 0.15],
            [s.pr_chosen_mean, s.pr_discarded_mean],
            color="0.6",
            linewidth=0.8,
            zorder=1,
        )
        ax.plot(index - 0.15, s.pr_chosen_mean, "o", color=color, markersize=7, zorder=2)
        ax.plot(
            index + 0.15, s.pr_discarded_mean, "o", color=color, alpha=0.35, markersize=7, zorder=2
        )
    ax.set_xticks(range(len(subjects)), [s.subject for s in subjects])
    ax.set_xlim(-0.6, len(subjects) - 0.4)
    ax.set_ylabel("Power ratio PR (–)\nmean|P−| / mean(P+)")
    ax.grid(axis="x", visible=False)
    ax.set_title(title, fontsize=8.5)
    ax.legend(
        handles=[
            Line2D([], [], marker="o", color="0.3", linestyle="none", label="chosen (left)"),
            Line2D(
                [],
                [],
                marker="o",
                color="0.3",
                alpha=0.35,
                linestyle="none",
                label="discarded (right)",
            ),
        ],
        loc="best",
    )
    add_source(figure, sources)
    return save(
        figure,
        directory,
        "fig9_power_ratio",
        "Power ratio, chosen vs discarded",
        "Mean PR of the chosen (left, filled) and the discarded (right, light) profiles "
        "of each subject's comparisons (cf. the paper's Fig. 9)."
        + simulated_note(subjects, (EXOSKELETON, PARTICIPANT)),
    )
