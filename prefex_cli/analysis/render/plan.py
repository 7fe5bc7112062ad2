"""Which report figures to draw, and drawing them here or in a process pool, without matplotlib.

The figures are the paper's (Fig. 2C, 3 to 9), in its order. Figures without data (no motion
capture: no synergies; no known foot-off: no stance/swing) are left out, and the report says
so. Fig. 2C and Fig. 6 are drawn once per subject with comparisons, ``PER_SUBJECT_JOB``
subjects to a job on one reused figure. Each job is one :class:`FigureJob`, so an executor (a
process pool) draws them in parallel, and a job is sent only the subjects it draws.

This module plans and dispatches; figures.py draws. matplotlib (0.3 s to import) is not
loaded with this module: the pipeline (pipeline.py) loads it with :func:`warm_up` while a
process pool reads the sessions, then forks the figures' pool, whose workers inherit it.

Figures of ``RECORD_KINDS`` read nothing of a subject but its learning records (``record_view``
says what exactly), so the pipeline draws them ahead (:func:`draw_ahead`) from a read of the
records alone while the pool still reads the telemetry. ``render_figures`` keeps a figure
drawn ahead only when the full analysis gives its subjects the same record view, and draws it
again otherwise; the files of a figure it does not keep are removed.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures import Executor, Future
from dataclasses import dataclass
from pathlib import Path

from ..group import GroupMetrics
from ..provenance import PARTICIPANT
from ..subject import SubjectMetrics

FigureStep = Callable[[str], None]

#: Fig. 2C or Fig. 6 of this many subjects is one job (one reused figure).
PER_SUBJECT_JOB = 4
PER_SUBJECT_KINDS = ("profiles", "pairs")
#: The figures drawn from the learning records alone (no telemetry, no motion capture).
RECORD_KINDS = frozenset({"profiles", "features", "weights", "pairs"})


@dataclass(frozen=True)
class FigureFile:
    """One rendered figure: its name (file stem), title and caption, and its two files."""

    name: str
    title: str
    caption: str
    png: Path
    svg: Path


@dataclass(frozen=True)
class FigureJob:
    kind: str  # profiles | preferred | features | weights | pairs | synergies | ...
    label: str
    subject_indices: tuple[int, ...] = ()  # for the per-subject kinds
    stems: tuple[str, ...] = ()


def figure_jobs(subjects: Sequence[SubjectMetrics]) -> list[FigureJob]:
    """The figures to draw, in report order."""
    if not subjects:
        return []
    learned = [i for i, s in enumerate(subjects) if s.comparisons]
    jobs = _per_subject(subjects, learned, "profiles", "profiles tested")
    jobs += [
        FigureJob("preferred", "preferred torque and power"),
        FigureJob("features", "final features"),
    ]
    if learned:
        jobs.append(FigureJob("weights", "weights over comparisons"))
    jobs += _per_subject(subjects, learned, "pairs", "pairs and weights")
    jobs += [
        FigureJob("synergies", "synergies"),
        FigureJob("stance_swing", "stance/swing"),
        FigureJob("power_ratio", "power ratio"),
    ]
    return jobs


def _per_subject(
    subjects: Sequence[SubjectMetrics], indices: list[int], kind: str, what: str
) -> list[FigureJob]:
    stems = unique_stems([subjects[i] for i in indices])
    jobs = []
    for start in range(0, len(indices), PER_SUBJECT_JOB):
        chunk = tuple(indices[start : start + PER_SUBJECT_JOB])
        names = ", ".join(subjects[i].subject for i in chunk)
        stem = tuple(stems[start : start + PER_SUBJECT_JOB])
        jobs.append(FigureJob(kind, f"{what} {names}", chunk, stem))
    return jobs


def warm_up() -> None:
    """Load the drawing code (matplotlib) in this process."""
    from . import figures  # noqa: F401  (the import is the work)


def draw_job(
    job: FigureJob, subjects: Sequence[SubjectMetrics], group: GroupMetrics, directory: Path
) -> tuple[list[FigureFile], str | None]:
    """figures.draw, loaded in the process that draws (a pool worker, or this one)."""
    from .figures import draw

    return draw(job, subjects, group, directory)


Drawn = tuple[list[FigureFile], str | None]  # a job's figures, and what went wrong


@dataclass(frozen=True)
class DrawnAhead:
    """A figure job sent ahead to a pool, and the record views of the subjects it draws."""

    future: Future[Drawn]
    views: tuple[tuple[object, ...], ...]


def record_view(s: SubjectMetrics) -> tuple[object, ...]:
    """Everything a figure of RECORD_KINDS reads of a subject: equal views, equal figures."""
    return (
        s.subject,
        s.session_file,
        s.segments,
        s.validation_files,
        s.protocol,
        s.profiles,
        s.preferred_id,
        s.final_features,
        PARTICIPANT in s.provenance.simulated_sides(),  # their captions' simulated note
        tuple(
            (c.comparison, c.pair, c.answer, c.chosen_id, c.weights_after, c.preferred_after)
            for c in s.comparisons
        ),
    )


def draw_ahead(
    subjects: Sequence[SubjectMetrics], group: GroupMetrics, directory: Path, executor: Executor
) -> dict[FigureJob, DrawnAhead]:
    """Send the RECORD_KINDS jobs of ``subjects`` (analyzed from their records alone) to
    ``executor``, in report order."""
    ahead = {}
    for job in figure_jobs(subjects):
        if job.kind in RECORD_KINDS:
            mine = subjects_for(job, subjects)
            ahead[job] = DrawnAhead(
                executor.submit(draw_job, job, mine, group, directory),
                tuple(record_view(s) for s in mine),
            )
    return ahead


def render_figures(
    subjects: Sequence[SubjectMetrics],
    group: GroupMetrics,
    directory: Path,
    step: FigureStep | None = None,
    executor: Executor | None = None,
    ahead: Mapping[FigureJob, DrawnAhead] | None = None,
) -> tuple[list[FigureFile], list[str]]:
    """Draw every figure into ``directory`` (in ``executor`` if given), in report order,
    keeping those drawn ahead whose subjects' record views are unchanged; ``step(label)`` is
    called as each job is done. Returns the figures and the problems."""
    ahead = ahead or {}
    jobs = figure_jobs(subjects)
    kept = {
        job: ahead[job].future
        for job in jobs
        if job in ahead
        and ahead[job].views == tuple(record_view(s) for s in subjects_for(job, subjects))
    }
    # those drawn ahead and not kept finish and lose their files before any is drawn again
    # (the group figures among RECORD_KINDS read no group statistics: the views cover them)
    discard([early for job, early in ahead.items() if job not in kept])
    results: list[Drawn] = []
    if executor is None:
        for job in jobs:
            mine = subjects_for(job, subjects)
            results.append(
                kept[job].result() if job in kept else draw_job(job, mine, group, directory)
            )
            if step is not None:
                step(job.label)
    else:
        futures = {
            job: kept.get(job)
            or executor.submit(draw_job, job, subjects_for(job, subjects), group, directory)
            for job in jobs
        }
        for job in jobs:
            results.append(futures[job].result())
            if step is not None:
                step(job.label)
    figures = [figure for drawn, _ in results for figure in drawn]
    return figures, [error for _, error in results if error is not None]


def discard(ahead: Iterable[DrawnAhead]) -> None:
    """Wait for figures drawn ahead and remove their files (the report does not have them)."""
    for early in ahead:
        drawn, _ = early.future.result()
        for figure in drawn:
            figure.png.unlink(missing_ok=True)
            figure.svg.unlink(missing_ok=True)


def subjects_for(job: FigureJob, subjects: Sequence[SubjectMetrics]) -> list[SubjectMetrics]:
    """What ``job`` draws from: its own subjects, or all of them for a group figure."""
    if job.kind in PER_SUBJECT_KINDS:
        return [subjects[i] for i in job.subject_indices]
    return list(subjects)


def source_names(subjects: Sequence[SubjectMetrics]) -> list[str]:
    """``S1: s1.mcap + s1-2.mcap + s1-val.mcap`` per subject: every segment of its session
    (a resumed session's data come from all of them), then its validation files."""
    names = []
    for s in subjects:
        files = [f for f in (*(s.segments or (s.session_file,)), *s.validation_files) if f]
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
