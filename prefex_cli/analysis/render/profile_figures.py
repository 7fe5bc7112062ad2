"""Fig. 2C per subject: the torque profiles the subject tested, the preferred one in bold.

Every profile shown in a comparison is drawn as its nominal torque curve over the gait cycle
(profiles.py, with the protocol's lobe shape and torque limit: what the controller commanded
at full assistance), thin and grey; the preferred profile at the end of the comparisons in
bold blue (the paper's "bold blue line"), also when it was never walked. As Fig. 6, one figure
is built once and redrawn for each subject.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.lines import Line2D

from ...report.figure_file import FigureFile
from ...report.figure_style import Margins, new_figure, source_text, write
from ..preferred import nominal_torque_nm
from ..provenance import PARTICIPANT
from ..subject import SubjectMetrics
from .captions import simulated_note

PERCENT = np.linspace(0.0, 100.0, 101)
TESTED_COLOR = "0.62"
PREFERRED_COLOR = "#1f4e9c"
CAPTION = (
    "Subject {subject}: the nominal torque of each of the {count} profiles tested in the "
    "comparisons (grey) and of the preferred profile at the end, #{preferred} (bold blue) "
    "(cf. the paper's Fig. 2C)."
)


def tested_profiles(subject: SubjectMetrics) -> list[int]:
    """The profile ids shown in the subject's comparisons, in order of first appearance."""
    return list(dict.fromkeys(pid for c in subject.comparisons for pid in c.pair))


class ProfilesCanvas:
    """The reusable Fig. 2C: one axes, a pool of grey lines and the bold preferred line."""

    def __init__(self) -> None:
        self.figure, axes = new_figure(
            6.0, 3.6, margins=Margins(left_in=0.8, right_in=0.2, bottom_in=0.8, top_in=0.45)
        )
        self.ax = axes[0][0]
        self.tested: list[Line2D] = []
        (self.preferred,) = self.ax.plot([], [], color=PREFERRED_COLOR, linewidth=2.6, zorder=3)
        self.ax.axhline(0.0, color="0.5", linewidth=0.6)
        self.ax.set_xlim(0, 100)
        self.ax.set_xlabel("Gait cycle (%), 0 = heel strike")
        self.ax.set_ylabel("Hip torque (Nm), flexion +")
        self.title = self.ax.set_title("", loc="left", fontsize=9)
        self.source = source_text(self.figure)
        self.figure.legend(
            handles=[
                Line2D([], [], color=TESTED_COLOR, linewidth=0.9, label="tested"),
                Line2D([], [], color=PREFERRED_COLOR, linewidth=2.6, label="preferred"),
            ],
            loc="upper right",
            bbox_to_anchor=(1.0, 1.0),
            ncol=2,
        )

    def _lines(self, count: int) -> list[Line2D]:
        while len(self.tested) < count:
            (line,) = self.ax.plot([], [], color=TESTED_COLOR, linewidth=0.9, zorder=2)
            self.tested.append(line)
        for line in self.tested[count:]:
            line.set_data([], [])
        return self.tested[:count]

    def render(
        self, subject: SubjectMetrics, sources: Sequence[str], stem: str, directory: Path
    ) -> FigureFile | None:
        spec, profiles = subject.protocol, subject.profiles
        ids = [pid for pid in tested_profiles(subject) if pid in profiles]
        preferred = subject.preferred_id
        if not ids and preferred not in profiles:
            return None
        curves = [nominal_torque_nm(profiles[pid], spec) for pid in ids]
        for line, curve in zip(self._lines(len(curves)), curves, strict=True):
            line.set_data(PERCENT, curve)
        bold = nominal_torque_nm(profiles[preferred], spec) if preferred in profiles else None
        self.preferred.set_data(PERCENT, bold if bold is not None else [])
        every = [*curves, *([bold] if bold is not None else [])]
        low = min(float(np.min(c)) for c in every)
        high = max(float(np.max(c)) for c in every)
        pad = 0.08 * max(high - low, 1.0)
        self.ax.set_ylim(low - pad, high + pad)
        self.title.set_text(f"{subject.subject}: {len(ids)} profiles tested")
        source_text(self.figure, sources, self.source)
        name = f"fig2c_profiles_{stem}"
        png, svg = write(self.figure, directory, name)
        return FigureFile(
            name,
            f"Profiles tested, {subject.subject}",
            CAPTION.format(subject=subject.subject, count=len(ids), preferred=preferred)
            + simulated_note([subject], (PARTICIPANT,)),
            png,
            svg,
        )
