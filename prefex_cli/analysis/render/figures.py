"""Drawing the planned figure jobs (plan.py), here or in a process pool: the figure functions of
each kind, called by kind. Importing it loads matplotlib (slow to import): the pipeline imports
it before it forks its pool, whose workers inherit it.
"""

from __future__ import annotations

import errno
from collections.abc import Sequence
from concurrent.futures import Executor
from pathlib import Path

from ...report.figure_file import FigureFile
from ...report.figure_style import styled
from ..group import GroupMetrics
from ..subject import SubjectMetrics
from .gait_figures import power_ratio_figure, preferred_figure
from .kinematic_figures import stance_swing_figure, synergy_figure
from .learning_figures import final_features_figure, weights_figure
from .pair_figures import PairsCanvas
from .plan import (
    PER_SUBJECT_KINDS,
    FigureJob,
    FigureStep,
    figure_jobs,
    source_names,
    subjects_for,
)
from .profile_figures import ProfilesCanvas

#: What a full disk, a file-size limit or a read-only folder raises: the whole report fails
#: in one line (pipeline.analyze_paths), not figure by figure.
_CANNOT_WRITE = frozenset(
    {errno.ENOSPC, errno.EFBIG, errno.EROFS, errno.EACCES, errno.EDQUOT, errno.EIO}
)


def render_figures(
    subjects: Sequence[SubjectMetrics],
    group: GroupMetrics,
    directory: Path,
    step: FigureStep | None = None,
    executor: Executor | None = None,
) -> tuple[list[FigureFile], list[str]]:
    """Draw every figure into ``directory`` (in ``executor`` if given), in report order;
    ``step(label)`` is called as each job is done. Returns the figures and the problems."""
    jobs = figure_jobs(subjects)
    if executor is None:
        results = []
        for job in jobs:
            results.append(draw(job, subjects_for(job, subjects), group, directory))
            if step is not None:
                step(job.label)
    else:
        futures = [
            executor.submit(draw, job, subjects_for(job, subjects), group, directory)
            for job in jobs
        ]
        results = []
        for job, future in zip(jobs, futures, strict=True):
            results.append(future.result())
            if step is not None:
                step(job.label)
    figures = [figure for drawn, _ in results for figure in drawn]
    return figures, [error for _, error in results if error is not None]


def draw(
    job: FigureJob, subjects: Sequence[SubjectMetrics], group: GroupMetrics, directory: Path
) -> tuple[list[FigureFile], str | None]:
    """Draw one job's figures (none when there is no data), and what went wrong if anything:
    a figure that cannot be drawn must not cost the report. A per-subject job takes only its
    own subjects (plan.subjects_for), a group figure all of them."""
    try:
        with styled():
            drawn = _draw(job, subjects, group, directory)
    except OSError as exc:
        if exc.errno in _CANNOT_WRITE:  # the disk, not the figure: the report cannot be written
            raise
        return [], f"figure '{job.label}' could not be drawn ({type(exc).__name__}: {exc})"
    except Exception as exc:  # reported as one line, the report goes on
        return [], f"figure '{job.label}' could not be drawn ({type(exc).__name__}: {exc})"
    if isinstance(drawn, list):
        return drawn, None
    return ([drawn] if drawn is not None else []), None


def _draw(
    job: FigureJob, subjects: Sequence[SubjectMetrics], group: GroupMetrics, directory: Path
) -> FigureFile | list[FigureFile] | None:
    if job.kind in PER_SUBJECT_KINDS:
        return _per_subject_figures(job, subjects, directory)
    sources = source_names(subjects)
    learned = [s for s in subjects if s.comparisons]
    if job.kind == "preferred":
        return preferred_figure(subjects, directory, sources)
    if job.kind == "features":
        return final_features_figure(subjects, directory, sources)
    if job.kind == "weights":
        return weights_figure(learned, directory, source_names(learned))
    if job.kind == "synergies":
        return synergy_figure(subjects, directory, sources)
    if job.kind == "stance_swing":
        return stance_swing_figure(subjects, directory, sources)
    return power_ratio_figure(subjects, group, directory, sources)


def _per_subject_figures(
    job: FigureJob, subjects: Sequence[SubjectMetrics], directory: Path
) -> list[FigureFile]:
    """Fig. 2C or Fig. 6 of each of ``subjects``, on one figure redrawn for each."""
    canvas = ProfilesCanvas() if job.kind == "profiles" else PairsCanvas()
    drawn = [
        canvas.render(s, source_names([s]), stem, directory)
        for s, stem in zip(subjects, job.stems, strict=True)
    ]
    return [figure for figure in drawn if figure is not None]
