"""All report figures, in the paper's order (Fig. 3 to 9), each as PNG and SVG.

Figures without data (no motion capture: no synergies; no known foot-off: no stance/swing) are
left out, and the report says so. Fig. 6 is drawn once per subject with comparisons.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path

from .figstyle import FigureFile, styled
from .figures_gait import (
    power_ratio_figure,
    preferred_figure,
    stance_swing_figure,
    synergy_figure,
)
from .figures_learning import final_features_figure, pairs_figure, weights_figure
from .group import GroupMetrics
from .subject import SubjectMetrics

FigureStep = Callable[[str], None]


def render_figures(subjects: Sequence[SubjectMetrics], group: GroupMetrics, directory: Path,
                   step: FigureStep | None = None) -> list[FigureFile]:
    """Draw every figure into ``directory``; ``step(name)`` is called after each one."""
    if not subjects:
        return []
    sources = source_names(subjects)
    learned = [s for s in subjects if s.comparisons]
    drawers: list[tuple[str, Callable[[], FigureFile | None]]] = [
        ("preferred torque and power", lambda: preferred_figure(subjects, directory, sources)),
        ("final features", lambda: final_features_figure(subjects, directory, sources)),
    ]
    if learned:
        drawers.append(("weights", lambda: weights_figure(learned, directory, sources)))
    for subject, stem in zip(learned, unique_stems(learned), strict=True):
        drawers.append((f"pairs {subject.subject}", _pairs(subject, directory, stem)))
    drawers += [
        ("synergies", lambda: synergy_figure(subjects, directory, sources)),
        ("stance/swing", lambda: stance_swing_figure(subjects, directory, sources)),
        ("power ratio", lambda: power_ratio_figure(subjects, group, directory, sources)),
    ]
    figures = []
    with styled():
        for name, draw in drawers:
            drawn = draw()
            if drawn is not None:
                figures.append(drawn)
            if step is not None:
                step(name)
    return figures


def figure_count(subjects: Sequence[SubjectMetrics]) -> int:
    """How many drawing steps render_figures will report (for a progress bar)."""
    if not subjects:
        return 0
    learned = sum(1 for s in subjects if s.comparisons)
    return 5 + (1 + learned if learned else 0)


def source_names(subjects: Sequence[SubjectMetrics]) -> list[str]:
    names = []
    for s in subjects:
        files = [f for f in (s.session_file, *s.validation_files) if f]
        names.append(f"{s.subject}: " + " + ".join(Path(f).name for f in files))
    return names


def unique_stems(subjects: Sequence[SubjectMetrics]) -> list[str]:
    """File-name-safe, distinct stems for the subjects' ids."""
    stems: list[str] = []
    for index, s in enumerate(subjects):
        safe = "".join(ch if ch.isalnum() or ch in "-_" else "_" for ch in s.subject)
        stem = safe or f"subject{index + 1}"
        stems.append(stem if stem not in stems else f"{stem}_{index + 1}")
    return stems


def _pairs(subject: SubjectMetrics, directory: Path, stem: str
           ) -> Callable[[], FigureFile | None]:
    return lambda: pairs_figure(subject, directory, [source_names([subject])[0]], stem)
