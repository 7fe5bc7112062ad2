"""All report figures, in the paper's order (Fig. 3 to 9), each as PNG and SVG.

Figures without data (no motion capture: no synergies; no known foot-off: no stance/swing) are
left out, and the report says so. Fig. 6 is drawn once per subject with comparisons. Each
figure is one :class:`FigureJob`, so an executor (a process pool) can draw them in parallel:
drawing is most of a report's time.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from concurrent.futures import Executor
from dataclasses import dataclass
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


@dataclass(frozen=True)
class FigureJob:
    kind: str  # preferred | features | weights | pairs | synergies | stance_swing | power_ratio
    label: str
    subject_index: int = -1  # for "pairs"
    stem: str = ""


def figure_jobs(subjects: Sequence[SubjectMetrics]) -> list[FigureJob]:
    """The figures to draw, in report order."""
    if not subjects:
        return []
    learned = [i for i, s in enumerate(subjects) if s.comparisons]
    jobs = [FigureJob("preferred", "preferred torque and power"),
            FigureJob("features", "final features")]
    if learned:
        jobs.append(FigureJob("weights", "weights over comparisons"))
    stems = unique_stems([subjects[i] for i in learned])
    jobs += [FigureJob("pairs", f"pairs and weights {subjects[i].subject}", i, stem)
             for i, stem in zip(learned, stems, strict=True)]
    jobs += [FigureJob("synergies", "synergies"), FigureJob("stance_swing", "stance/swing"),
             FigureJob("power_ratio", "power ratio")]
    return jobs


def draw(job: FigureJob, subjects: Sequence[SubjectMetrics], group: GroupMetrics,
         directory: Path) -> FigureFile | None:
    """Draw one figure (None when it has no data)."""
    sources = source_names(subjects)
    learned = [s for s in subjects if s.comparisons]
    with styled():
        if job.kind == "preferred":
            return preferred_figure(subjects, directory, sources)
        if job.kind == "features":
            return final_features_figure(subjects, directory, sources)
        if job.kind == "weights":
            return weights_figure(learned, directory, source_names(learned))
        if job.kind == "pairs":
            subject = subjects[job.subject_index]
            return pairs_figure(subject, directory, source_names([subject]), job.stem)
        if job.kind == "synergies":
            return synergy_figure(subjects, directory, sources)
        if job.kind == "stance_swing":
            return stance_swing_figure(subjects, directory, sources)
        return power_ratio_figure(subjects, group, directory, sources)


def render_figures(subjects: Sequence[SubjectMetrics], group: GroupMetrics, directory: Path,
                   step: FigureStep | None = None, executor: Executor | None = None
                   ) -> list[FigureFile]:
    """Draw every figure into ``directory`` (in ``executor`` if given), in report order;
    ``step(label)`` is called as each one is done."""
    jobs = figure_jobs(subjects)
    if executor is None:
        drawn = []
        for job in jobs:
            drawn.append(draw(job, subjects, group, directory))
            if step is not None:
                step(job.label)
    else:
        futures = [executor.submit(draw, job, list(subjects), group, directory) for job in jobs]
        drawn = []
        for job, future in zip(jobs, futures, strict=True):
            drawn.append(future.result())
            if step is not None:
                step(job.label)
    return [figure for figure in drawn if figure is not None]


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
